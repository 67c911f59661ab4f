#pragma once
// 3D hand joints from the 2D hand keypoints of many views (the keypoints3d stage).
//
// Per joint: RANSAC over pairs of views (two-view triangulation, reprojection threshold scaled to
// the hand's size in each view), then a Ceres refinement of the inliers with a Cauchy loss, each
// residual weighted by the 2D confidence. The depth maps give, per inlier view, the visible skin
// point on the keypoint's ray (bilinear, with a small search across holes); the triangulated
// point estimates the joint centre inside the finger, so the skin points serve as a check (a
// centre must not be in front of the skin it lies under) and as the fallback for a joint seen
// confidently in fewer than two views: its skin point pushed along the ray by the median
// skin-to-centre offset of the triangulated joints.
//
// The digits' bases and the wrist, which MediaPipe marks toward the fingertips, are then moved
// back along their bones toward the hand's proportions (base_proportion_sd_hand_mm).
//
// One hand is reconstructed: the majority handedness over the views (weighted by presence and
// handedness score). Per view the candidate hand whose keypoints agree best with the 3D joints is
// kept, and a view whose best candidate still disagrees (a second hand, swapped fingers) is
// dropped; the joints are then estimated again from the kept views.
//
// Frames and units: 3D positions in the sparse model's world frame and units. Pixels are in the
// undistorted images, top-left pixel centre at (0.5, 0.5) (geometry/camera.h). A depth map is
// COLMAP's z-depth (io/depth_map.h) and may be smaller than its image: pixel coordinates are
// scaled by map.width / camera.width.
#include <Eigen/Core>
#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "handrig/core/hand_joints.h"
#include "handrig/core/options.h"
#include "handrig/geometry/camera.h"
#include "handrig/io/depth_map.h"

namespace handrig {

// One hand detected in one view.
struct HandObservation {
  std::array<Eigen::Vector2d, kNumHandJoints> points;  // px
  std::array<double, kNumHandJoints> confidence{};     // [0, 1] per point
  double presence = 0;                                 // [0, 1]
  Handedness handedness = Handedness::kRight;
  double handedness_score = 0;  // [0, 1], confidence in `handedness`
};

// One registered view with its detections.
struct JointView {
  std::string name;
  Camera camera;  // undistorted
  Rigid3d cam_from_world;
  std::vector<HandObservation> hands;  // may be empty
  FloatMap depth;                      // geometric depth map; width 0 when there is none
};

struct Joints3dOptions {
  double min_point_confidence = 0.5;   // 2D points below this confidence are not used
  double min_presence = 0.5;           // hands below this presence are not used
  double inlier_threshold = 0.04;      // reprojection inlier limit, fraction of the hand's 2D size
  double min_inlier_threshold_px = 3;  // ... but never below this
  double min_triangulation_angle_deg = 3;  // two-view hypotheses with less parallax are skipped
  int max_ransac_pairs = 300;              // view pairs tried per joint (all pairs when fewer)
  // A view's hand is dropped (another hand, fingers swapped) when the median reprojection error
  // of its joints exceeds this fraction of its 2D size, or when more than
  // max_view_outlier_fraction of its joints are off by more than twice the inlier limit.
  double max_view_error = 0.12;
  double max_view_outlier_fraction = 0.3;
  int depth_search_radius_px = 3;  // hole search around a keypoint in the depth map
  // MediaPipe marks the digits' bases (finger MCP at the finger's base, thumb CMC on the thenar)
  // and the wrist (at its crease) toward the fingertips: the bone a base starts takes the
  // inverse-variance mean of its detected length and its share of the hand length, the base
  // moving along it (geometry/hand_proportions.h, PlaceBasesByProportions). Hand mm: of a 185 mm
  // hand.
  double base_detection_sd_hand_mm = 5;     // MediaPipe's along-bone error (hand24: 3-8 mm)
  double base_proportion_sd_hand_mm = 2.5;  // between adults (Buchholz 1992 ratio sds); 0: off
  // The scale of a reconstruction without a metric reference: the length of the middle finger's
  // chain (wrist, MCP, PIP, DIP, tip; pose-independent) is taken to be this, metres. (The export
  // stage scales the glb so that the rig's chain, after the skeleton stage, has this length.)
  double nominal_hand_length_m = 0.185;

  void Describe(Fields& f);
  void Check() const;
};

enum class JointSource { kTriangulated, kDepth, kMissing };
template <>
struct EnumNames<JointSource> {
  static constexpr std::array<std::pair<JointSource, const char*>, 3> kNames{
      {{JointSource::kTriangulated, "triangulated"},
       {JointSource::kDepth, "depth"},
       {JointSource::kMissing, "missing"}}};
};

struct Joint3d {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // joint centre; zero when missing
  JointSource source = JointSource::kMissing;
  std::vector<std::string> views;  // views whose 2D point supports the position
  int num_observations = 0;        // confident 2D points of this joint before RANSAC
  double reprojection_rms_px = 0;  // over `views`
  double confidence = 0;           // [0, 1]: mean 2D confidence × inlier fraction
  // Median distance along the view rays from the visible skin (depth maps) to the centre, in
  // model units; positive when the centre lies behind the skin. NaN without depth.
  double skin_offset = 0;
};

struct Joints3dResult {
  // Metres per model unit and where it comes from: "nominal" (nominal_hand_length_m over the
  // middle finger chain); later stages convert their millimetre options with it.
  double metres_per_unit = 1;
  std::string scale_source = "nominal";
  Handedness handedness = Handedness::kRight;
  double handedness_agreement = 0;  // weighted fraction of hands voting for `handedness`
  std::array<Joint3d, kNumHandJoints> joints;
  std::vector<std::string> views_used;
  std::vector<std::string> views_rejected;  // a hand was found but disagreed with the others
  std::vector<std::string> warnings;
};

// Throws Error when no hand is seen in at least two views or no joint can be triangulated.
Joints3dResult EstimateJoints3d(const std::vector<JointView>& views,
                                const Joints3dOptions& options);

// keypoints/joints3d.json: {"handedness", "joints": [{"index", "name", "position", "source",
// "views", "reprojection_rms_px", "confidence", "skin_offset"}], "views_used", ...}.
nlohmann::json ToJson(const Joints3dResult& result);

// Length of the chain wrist → middle MCP → PIP → DIP → tip, model units; 0 when a joint of it
// is missing.
double MiddleFingerChainLength(const std::array<Joint3d, kNumHandJoints>& joints);

// A hand's 2D size: the diagonal of its 21 points' bounding box, px. Thresholds that compare
// keypoints (view agreement, RANSAC inliers, tracking) are fractions of it.
double HandSizePx(const std::array<Eigen::Vector2d, kNumHandJoints>& points);

// Linear (DLT) triangulation of one point from two or more views; pixels as above. Returns false
// when the point is behind a camera or the system is degenerate.
bool TriangulatePoint(const std::vector<const Camera*>& cameras,
                      const std::vector<const Rigid3d*>& poses,
                      const std::vector<Eigen::Vector2d>& pixels, Eigen::Vector3d* point);

// Depth at a pixel of the image (not of the map): bilinear over valid neighbours; when the
// pixel falls in a hole, the median of the valid depths within `search_radius` map pixels.
// Returns 0 when there is none.
double SampleDepth(const FloatMap& depth, const Camera& camera, const Eigen::Vector2d& pixel,
                   int search_radius);

}  // namespace handrig
