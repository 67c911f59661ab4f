#pragma once
// The hand skeleton: 21 detected joints (MediaPipe order) + the closed hand mesh -> 25 joints with
// OpenXR / WebXR names and hierarchy, centred inside the mesh, with joint frames and anatomical
// limits, and the hand frame of the exported glTF.
//
// How the stage wrappers call it (pipeline/stage_rig.cpp):
//
//   skeleton:  HandJoints3d joints = ...;                         // keypoints/joints3d.json
//              TriangleMesh mesh = ReadPlyMesh(WS / "mesh/hand.ply");
//              SkeletonSummary summary;
//              Skeleton skeleton = BuildRigSkeleton(joints, mesh, options, &summary);
//              WriteJson(tmp / "skeleton.json", SkeletonToJson(skeleton));    // rig/skeleton.json
//   skin, export: Skeleton skeleton = SkeletonFromJson(ReadJson(WS / "rig/skeleton.json"));
//
// Frames and units: positions are in the mesh's frame and units ("world"; metres when the scale
// is metric, model units otherwise). Every length option is given in millimetres of a 185 mm hand
// ("hand mm") and scaled by the measured hand length, so the stage works in any unit.
//
// Joint frames (Skeleton::rotation, world from joint, columns = the joint's x, y, z axes): +y
// along the bone toward the joint's child (tips: the direction of the distal bone; the wrist:
// toward the middle finger's metacarpal base), +z toward the back of the hand (the nail side of a
// finger), x = y cross z. Flexion is a rotation about the joint's -x (positive angles about +x
// extend), abduction a rotation about z. The frames are right-handed for both hands.
//
// Hand frame (HandFrame): the similarity from world to the exported glTF scene: metres, wrist at
// the origin, fingers along +Y (wrist -> middle finger MCP), palm facing +Z (the back of the hand
// toward -Z), X = Y cross Z (toward the thumb for a right hand).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "handrig/core/hand_joints.h"
#include "handrig/core/options.h"
#include "handrig/io/hand_joints3d.h"
#include "handrig/io/ply.h"

namespace handrig {

// ---- Joint sets ------------------------------------------------------------------------------

// Detected joints: the 21 MediaPipe hand landmarks (core/hand_joints.h).
// OpenXR / WebXR hand joints without `palm`: 0 wrist; thumb 1..4 (metacarpal, phalanx-proximal,
// phalanx-distal, tip); each finger f = 0..3 (index..pinky) at 5 + 5 f: metacarpal,
// phalanx-proximal, phalanx-intermediate, phalanx-distal, tip.
inline constexpr int kNumRigJoints = 25;
inline constexpr int kRigWrist = 0;
inline constexpr int kNumRigDigits = 5;

const char* RigJointName(int joint);  // "wrist", "thumb-metacarpal", ..., "pinky-finger-tip"
int RigJointParent(int joint);        // -1 for the wrist; parents come before children
int RigJointDigit(int joint);         // -1 wrist, 0 thumb, 1 index .. 4 pinky
bool RigJointIsTip(int joint);
int RigJointChild(int joint);  // the child that sets +y (wrist: middle metacarpal); -1 tips
int RigJointFromDetected(int detected);  // MediaPipe index -> rig index (21 -> 25, injective)
// The rig joint index of the k-th joint of a digit (thumb k = 0..3, fingers k = 0..4).
int RigDigitJoint(int digit, int k);

// The detected joints are the keypoints3d result (io/hand_joints3d.h), in the mesh's frame and
// units (both are the sparse model's world).

// ---- Skeleton --------------------------------------------------------------------------------

// Range of motion of one joint, degrees, from the rest pose of an extended hand.
struct JointLimits {
  double flexion = 0;    // toward the palm (rotation about -x)
  double extension = 0;  // away from the palm (rotation about +x)
  double abduction = 0;  // to either side (rotation about +-z)
};

// How a joint's position came about.
enum class RigJointSource { kCentred, kDetected, kAnatomical, kFitted };
template <>
struct EnumNames<RigJointSource> {
  static constexpr std::array<std::pair<RigJointSource, const char*>, 4> kNames{
      {{RigJointSource::kCentred, "centred"},    // detected, moved to the cross-section centre
       {RigJointSource::kDetected, "detected"},  // detected, centring failed: kept as is
       // not detected, or a tip the mesh lacks that was detected short: placed by proportions
       {RigJointSource::kAnatomical, "anatomical"},
       {RigJointSource::kFitted, "fitted"}}};  // tip: on the surface of the fingertip
};

struct Skeleton {
  Handedness side = Handedness::kRight;
  double hand_length = 0;  // wrist -> middle fingertip along the bones, world units
  std::array<Eigen::Vector3d, kNumRigJoints> position;
  std::array<Eigen::Matrix3d, kNumRigJoints> rotation;  // world from joint (see header comment)
  std::array<double, kNumRigJoints> confidence{};       // of the detection; metacarpals: wrist's
  std::array<RigJointSource, kNumRigJoints> source{};
  std::array<JointLimits, kNumRigJoints> limits{};
  std::vector<std::string> warnings;  // plausibility problems, fallbacks, curled fingers
};

// How finger PIP and DIP joints are centred in the mesh.
enum class FingerCentring { kBelowDorsalSurface, kCrossSection };
template <>
struct EnumNames<FingerCentring> {
  static constexpr std::array<std::pair<FingerCentring, const char*>, 2> kNames{
      {{FingerCentring::kBelowDorsalSurface, "below_dorsal_surface"},  // lateral chord + back
       {FingerCentring::kCrossSection, "cross_section"}}};             // all chords
};

struct SkeletonOptions {
  int centring_directions = 12;  // chord directions in each cross-section (over 180 degrees)
  int centring_iterations = 3;   // re-measure the cross-section at the moved joint
  double max_centring_shift_hand_mm = 12;  // a larger move is refused (joint kept, warning)
  double tip_inset_hand_mm = 1.0;          // tip joint lies this far inside the fingertip's end
  double min_confidence = 0.2;             // joints detected with less are treated as missing
  // Finger PIP/DIP: centred laterally on the finger's width and half that width below the back
  // of the finger (the palmar side of a hand on a table is never seen), or in the full section.
  FingerCentring finger_centring = FingerCentring::kBelowDorsalSurface;
  // Adult fingers are 16-23 mm wide at the PIP joint (0.09-0.12 of the hand length): a wider
  // chord across a finger spans a touching neighbour. Such a joint is centred under the ridge of
  // the finger's back, half the spacing to its neighbour below it.
  double max_finger_width_hand_mm = 28;
  // ... and at the DIP at least 13 mm (0.07): a much narrower chord cuts a sliver of the mesh (a
  // curled fingertip no camera saw, partly carved away), not the finger's cross-section.
  double min_finger_width_hand_mm = 10;
  // Inner joints of a digit (finger PIP, DIP; thumb IP) along the digit: the inverse-variance
  // mean of where they were detected and where the digit's proportions put them between its
  // centred base and fitted tip (keypoints3d has already moved the bases back along their
  // bones: geometry/hand_proportions.h). The sds are of the position along the finger, hand mm.
  // MediaPipe's along-finger error (hand24: 3-8 mm); a tip fitted to the mesh may end at most
  // this short of the detected tip.
  double along_detection_sd_hand_mm = 5;
  // Between adults (Buchholz 1992 ratio sds); also the shortfall from its proportion beyond which
  // a detected distal bone is lengthened where the mesh lacks the fingertip. 0: off (both).
  double along_proportion_sd_hand_mm = 2.5;
  double bone_ratio_tolerance = 0.35;  // |bone / expected - 1| above this warns (Buchholz 1992)
  double max_outside_fraction = 0.1;   // a bone with more of its length outside the mesh warns

  void Describe(Fields& f);
  void Check() const;  // throws InputError naming the bad option
};

struct SkeletonSummary {
  double mean_shift = 0, max_shift = 0;  // centring moves of detected joints, world units
  int num_centred = 0, num_anatomical = 0, num_detected_kept = 0;
  double max_outside_fraction = 0;  // worst bone: fraction of its length outside the mesh
  double hand_length = 0;
  std::vector<std::string> warnings;  // = Skeleton::warnings
  double seconds = 0;
};

// Throws InputError when the mesh has no faces, the wrist or a whole digit's base is missing
// (nothing to place the digit from), or options are bad.
Skeleton BuildRigSkeleton(const HandJoints3d& joints, const TriangleMesh& mesh,
                          const SkeletonOptions& options, SkeletonSummary* summary = nullptr);

// Recomputes rotation[] from position[] and side (used by BuildRigSkeleton; exposed for tests and
// for skeletons made by hand).
void ComputeJointFrames(Skeleton* skeleton);

// Anatomical limits per joint (flexion/extension/abduction ranges of adult hands).
JointLimits DefaultJointLimits(int rig_joint);

// Expected bone length (joint -> child) / hand length, Buchholz, Armstrong & Goldstein (1992);
// 0 for tips and the wrist.
double ExpectedBoneRatio(int rig_joint);

// rig/skeleton.json: {"format": "handrig-skeleton", "version": 1, "side", "hand_length",
// "joints": [{"index", "name", "parent", "position": [x,y,z], "rotation": [[row0],[row1],[row2]],
// "confidence", "source", "limits": {"flexion_deg", "extension_deg", "abduction_deg"}}],
// "warnings": [...]}. SkeletonFromJson throws Error on a malformed document.
nlohmann::json SkeletonToJson(const Skeleton& skeleton);
Skeleton SkeletonFromJson(const nlohmann::json& json);

// ---- Hand frame and poses ----------------------------------------------------------------------

enum class ScaleSource { kMetric, kNominal };
template <>
struct EnumNames<ScaleSource> {
  static constexpr std::array<std::pair<ScaleSource, const char*>, 2> kNames{
      {{ScaleSource::kMetric, "metric"}, {ScaleSource::kNominal, "nominal"}}};
};

// p_gltf = scale * rotation * (p_world - origin). Directions rotate by `rotation` only.
struct HandFrame {
  double scale = 1;  // metres per world unit
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // the wrist, world

  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const {
    return scale * (rotation * (p - origin));
  }
};

// metric: world units are metres (scale 1); nominal: scaled so that the hand length is
// nominal_hand_length_m.
HandFrame ComputeHandFrame(const Skeleton& skeleton, ScaleSource source,
                           double nominal_hand_length_m);
// The skeleton and mesh in the glTF frame (rotations become glTF-from-joint).
Skeleton TransformSkeleton(const Skeleton& skeleton, const HandFrame& frame);
TriangleMesh TransformMesh(const TriangleMesh& mesh, const HandFrame& frame);

// The rest pose's flexion at a joint, degrees: the angle of its bone from its parent's about the
// parent's -x (positive toward the palm; 0 for the wrist).
double RestFlexionDeg(const Skeleton& skeleton, int rig_joint);

// kFist flexes every digit joint to a fist's angles (fingers 85 / 100 / 55 degrees at MCP / PIP /
// DIP) counted from a straight digit, so a hand captured curled closes only the rest of the way;
// kSpread and kIndexFlex45 rotate from the captured pose.
enum class RigPose { kRest, kFist, kSpread, kIndexFlex45 };
// Per joint, the rotation of the joint relative to its rest frame, expressed in the joint's own
// frame: posed world rotation = rest world rotation of the parent chain composed with these, i.e.
// glTF local rotation = rest local rotation * PoseRotation[j].
std::array<Eigen::Quaterniond, kNumRigJoints> PoseRotations(const Skeleton& skeleton, RigPose pose);

// Forward kinematics of a pose: world transforms (world from joint) of every joint.
std::array<Eigen::Isometry3d, kNumRigJoints> PosedJointTransforms(
    const Skeleton& skeleton, const std::array<Eigen::Quaterniond, kNumRigJoints>& pose);

}  // namespace handrig
