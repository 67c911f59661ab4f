#pragma once
// The 21 hand joints in MediaPipe's order and the hand's side: the one vocabulary of joints that
// synth's ground truth, keypoints, segment, rig and eval share.
//
// Order: 0 wrist; per digit (thumb, index, middle, ring, pinky) 4 joints from the base (thumb:
// CMC, MCP, IP, TIP; fingers: MCP, PIP, DIP, TIP). Names are MediaPipe's ("WRIST", "THUMB_CMC",
// ..., "INDEX_FINGER_MCP", ..., "PINKY_TIP"); the parent of a digit's base joint is the wrist.
#include <array>
#include <utility>

#include "handrig/core/options.h"

namespace handrig {

inline constexpr int kNumHandJoints = 21;
inline constexpr int kNumDigits = 5;
inline constexpr int kWristJoint = 0;

constexpr int DigitJoint(int digit, int k) { return 1 + 4 * digit + k; }  // k = 0 base .. 3 tip
constexpr int ParentJoint(int joint) {                                    // -1 for the wrist
  return joint == kWristJoint ? -1 : (joint - 1) % 4 == 0 ? kWristJoint : joint - 1;
}
constexpr bool IsTipJoint(int joint) { return joint > 0 && (joint - 1) % 4 == 3; }
const char* HandJointName(int joint);  // throws Error for an index outside 0..20

// Whose hand: the person's left or right (not as it appears in a mirrored selfie).
enum class Handedness { kLeft, kRight };
template <>
struct EnumNames<Handedness> {
  static constexpr std::array<std::pair<Handedness, const char*>, 2> kNames{
      {{Handedness::kLeft, "left"}, {Handedness::kRight, "right"}}};
};

}  // namespace handrig
