#include "handrig/synth/hand_anatomy.h"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "handrig/core/error.h"

namespace handrig {

namespace {

constexpr double kDegree = std::numbers::pi / 180;

// Per pose: thumb, index, middle, ring, pinky. Abductions fan the fingers from the middle finger;
// the flat pose flexes the fingers a few degrees so that the pads reach the table like a hand
// resting on it.
struct PoseTable {
  HandPose pose;
  DigitAngles digits[kNumDigits];
};

const PoseTable kPoseTables[] = {
    {HandPose::kFlat,
     {{32, -3, {0, 3, 3}},
      {-1, 0, {4, 2, 1}},
      {0, 0, {4, 2, 1}},
      {1.5, 0, {4, 2, 1}},
      {3, 0, {4, 2, 1}}}},
    {HandPose::kSpread,
     {{52, -3, {0, 4, 4}},
      {13, 0, {3, 5, 3}},
      {2, 0, {3, 5, 3}},
      {-11, 0, {3, 5, 3}},
      {-24, 0, {3, 5, 3}}}},
    {HandPose::kCurl,
     {{35, 20, {5, 25, 30}},
      {2, 0, {45, 55, 40}},
      {0, 0, {45, 55, 40}},
      {-2, 0, {45, 55, 40}},
      {-4, 0, {45, 55, 40}}}},
    {HandPose::kFist,
     {{18, 45, {10, 40, 45}},
      {0, 0, {85, 100, 55}},
      {0, 0, {85, 100, 55}},
      {0, 0, {85, 100, 55}},
      {0, 0, {85, 100, 55}}}},
    {HandPose::kPoint,
     {{18, 45, {10, 40, 45}},
      {2, 0, {5, 3, 2}},
      {0, 0, {85, 100, 55}},
      {0, 0, {85, 100, 55}},
      {0, 0, {85, 100, 55}}}},
};

// The palm-ward unit direction perpendicular to `forward` that flexion bends the digit toward.
// Fingers flex toward -z; the thumb flexes across the palm, toward +x and -z.
Eigen::Vector3d FlexionDirection(int digit, const Eigen::Vector3d& forward) {
  const Eigen::Vector3d toward =
      digit == 0 ? Eigen::Vector3d(1, 0, -1).normalized() : Eigen::Vector3d(0, 0, -1);
  return (toward - toward.dot(forward) * forward).normalized();
}

}  // namespace

DigitAngles PoseAngles(HandPose pose, int digit) {
  HR_CHECK(digit >= 0 && digit < kNumDigits, "digit index out of range");
  for (const PoseTable& table : kPoseTables)
    if (table.pose == pose) return table.digits[digit];
  HR_CHECK(false, "pose without angles");
}

HandSkeleton BuildSkeleton(HandPose pose) {
  HandSkeleton skeleton;
  skeleton.joints[kWristJoint] = Eigen::Vector3d::Zero();
  skeleton.dorsal[kWristJoint] = Eigen::Vector3d::UnitZ();
  for (int digit = 0; digit < kNumDigits; ++digit) {
    const DigitAnatomy& anatomy = kDigitAnatomy[digit];
    const DigitAngles angles = PoseAngles(pose, digit);
    const double abduction = angles.abduction * kDegree, elevation = angles.elevation * kDegree;
    Eigen::Vector3d forward(-std::sin(abduction) * std::cos(elevation),
                            std::cos(abduction) * std::cos(elevation), -std::sin(elevation));
    Eigen::Vector3d palmward = FlexionDirection(digit, forward);
    Eigen::Vector3d position = anatomy.base;
    skeleton.joints[DigitJoint(digit, 0)] = position;
    skeleton.dorsal[DigitJoint(digit, 0)] = -palmward;
    for (int k = 0; k < 3; ++k) {
      const Eigen::AngleAxisd flex(angles.flexion[k] * kDegree, forward.cross(palmward));
      forward = (flex * forward).normalized();
      palmward = (flex * palmward).normalized();
      position += anatomy.segment_length[k] * forward;
      skeleton.joints[DigitJoint(digit, k + 1)] = position;
      skeleton.dorsal[DigitJoint(digit, k + 1)] = -palmward;
    }
  }
  return skeleton;
}

double BoneLengthMm(int joint) {
  HR_CHECK(joint >= 1 && joint < kNumHandJoints, "BoneLengthMm: joint must be 1..20");
  const int digit = (joint - 1) / 4, k = (joint - 1) % 4;
  const DigitAnatomy& anatomy = kDigitAnatomy[digit];
  return k == 0 ? anatomy.base.norm() : anatomy.segment_length[k - 1];
}

}  // namespace handrig
