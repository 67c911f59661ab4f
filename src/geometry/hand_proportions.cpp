#include "handrig/geometry/hand_proportions.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "handrig/core/error.h"

namespace handrig {

namespace {

const double kBoneRatio[kNumHandJoints] = {
    0,    .167, .251, .196, .158,  // thumb
    .446, .265, .143, .097,        // index
    .445, .277, .170, .108,        // middle
    .408, .259, .165, .107,        // ring
    .367, .206, .117, .093,        // pinky
};

// The bones that start at a digit's base, or end at the thumb's: MediaPipe's base offsets bias
// their detected length.
bool BaseBiased(int joint) {
  const int parent = ParentJoint(joint);
  return joint == DigitJoint(0, 0) || (parent != kWristJoint && ParentJoint(parent) == kWristJoint);
}

}  // namespace

double HandBoneRatio(int joint) {
  HR_CHECK(joint >= 0 && joint < kNumHandJoints, "HandBoneRatio: joint out of range");
  return kBoneRatio[joint];
}

double EstimateHandLength(const std::array<Eigen::Vector3d, kNumHandJoints>& joints,
                          const std::array<bool, kNumHandJoints>& known,
                          const std::array<double, kNumHandJoints>* confidence) {
  std::vector<std::pair<double, double>> estimates;  // hand length, weight
  double total = 0;
  for (int j = 1; j < kNumHandJoints; ++j) {
    const int parent = ParentJoint(j);
    if (BaseBiased(j) || !known[j] || !known[parent]) continue;
    const double weight = confidence ? std::min((*confidence)[j], (*confidence)[parent]) : 1.0;
    if (!(weight > 0)) continue;
    estimates.push_back({(joints[j] - joints[parent]).norm() / kBoneRatio[j], weight});
    total += weight;
  }
  if (estimates.empty()) return 0;
  std::sort(estimates.begin(), estimates.end());
  double below = 0;
  for (const auto& [length, weight] : estimates) {
    below += weight;
    if (below >= 0.5 * total) return length;
  }
  return estimates.back().first;
}

void PlaceBasesByProportions(const ProportionPrior& prior, double hand_length,
                             const std::array<bool, kNumHandJoints>& known,
                             std::array<Eigen::Vector3d, kNumHandJoints>* joints) {
  if (prior.proportion_sd <= 0 || hand_length <= 0) return;
  const double var_detected = prior.detection_sd * prior.detection_sd;
  const double var_proportion = prior.proportion_sd * prior.proportion_sd;
  const double w_proportion = var_detected / (var_detected + var_proportion);
  auto& q = *joints;
  // Moves `base` along the bone base -> end, whose expected ratio is that of `ratio_joint`.
  auto slide = [&](int base, int end, int ratio_joint) {
    if (!known[base] || !known[end]) return;
    const Eigen::Vector3d bone = q[base] - q[end];
    const double length = bone.norm();
    if (length <= 0) return;
    const double expected = kBoneRatio[ratio_joint] * hand_length;
    const double change = w_proportion * (expected - length);
    q[base] = q[end] + (length + change) / length * bone;
  };
  for (int digit = 1; digit < kNumDigits; ++digit)
    slide(DigitJoint(digit, 0), DigitJoint(digit, 1), DigitJoint(digit, 1));
  slide(kWristJoint, DigitJoint(2, 0), DigitJoint(2, 0));
  slide(DigitJoint(0, 0), DigitJoint(0, 1), DigitJoint(0, 1));
}

}  // namespace handrig
