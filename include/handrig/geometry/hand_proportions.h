#pragma once
// The adult hand's proportions (Buchholz, Armstrong & Goldstein 1992) and the prior they put on
// detected joints, shared by keypoints3d (joint centres from the detections) and the skeleton.
//
// Joints in MediaPipe order (core/hand_joints.h). Positions are in any one frame and unit; the
// hand length is the wrist -> middle fingertip length along the bones, in that unit.
#include <Eigen/Core>
#include <array>

#include "handrig/core/hand_joints.h"

namespace handrig {

// The hand that lengths in "hand mm" refer to (options scaled by the measured hand length): an
// adult hand 185 mm from the wrist crease to the middle fingertip.
inline constexpr double kReferenceHandMm = 185.0;

// Bone parent(joint) -> joint over the hand length, for joints 1..20 (0 for the wrist): segment
// ratios of Buchholz 1992; wrist -> thumb CMC .167, wrist -> finger MCP = carpus .072 +
// metacarpal (the synthetic hand of synth/hand_anatomy.h is built from the same table).
double HandBoneRatio(int joint);

// The hand length from the detected bones: the median of length / ratio over the bones with both
// ends known, leaving out those the detector's bases make too long (wrist -> thumb CMC) or too
// short (thumb metacarpal, the fingers' proximal phalanges; see PlaceBasesByProportions). With
// `confidence` (per joint, >= 0) the median is weighted by each bone's less confident end, so
// that the guessed bones of fingers hidden in a fist count less. 0 when no such bone is known.
double EstimateHandLength(const std::array<Eigen::Vector3d, kNumHandJoints>& joints,
                          const std::array<bool, kNumHandJoints>& known,
                          const std::array<double, kNumHandJoints>* confidence = nullptr);

// How far to trust the detected bases against the proportions, in the positions' unit.
struct ProportionPrior {
  double detection_sd = 0;   // of a detected joint along its bone
  double proportion_sd = 0;  // of a bone's length between adults; 0: the prior is off
};

// MediaPipe marks a finger's MCP at the base of the finger, the thumb's CMC on the thenar and the
// wrist at its crease: toward the fingertips, by 2-18 mm on the bench's captures, so the detected
// proximal phalanges, thumb metacarpal and middle metacarpal come out short. Each such bone's
// length becomes the inverse-variance mean of its detected length (detection_sd) and its share
// of the hand length (proportion_sd), with the bone's far end fixed: each finger's MCP slides
// along its proximal phalanx (from the PIP), then the wrist along the middle finger's metacarpal
// (from its MCP) and the thumb's CMC along its metacarpal (from the thumb MCP). There is no dead
// band around the proportion: the detector's offset is a bias, so a length inside the adults'
// range is still displaced. Joints not `known` are neither moved nor used.
void PlaceBasesByProportions(const ProportionPrior& prior, double hand_length,
                             const std::array<bool, kNumHandJoints>& known,
                             std::array<Eigen::Vector3d, kNumHandJoints>* joints);

}  // namespace handrig
