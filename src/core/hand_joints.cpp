#include "handrig/core/hand_joints.h"

#include "handrig/core/error.h"

namespace handrig {

const char* HandJointName(int joint) {
  static constexpr std::array<const char*, kNumHandJoints> kNames = {"WRIST",
                                                                     "THUMB_CMC",
                                                                     "THUMB_MCP",
                                                                     "THUMB_IP",
                                                                     "THUMB_TIP",
                                                                     "INDEX_FINGER_MCP",
                                                                     "INDEX_FINGER_PIP",
                                                                     "INDEX_FINGER_DIP",
                                                                     "INDEX_FINGER_TIP",
                                                                     "MIDDLE_FINGER_MCP",
                                                                     "MIDDLE_FINGER_PIP",
                                                                     "MIDDLE_FINGER_DIP",
                                                                     "MIDDLE_FINGER_TIP",
                                                                     "RING_FINGER_MCP",
                                                                     "RING_FINGER_PIP",
                                                                     "RING_FINGER_DIP",
                                                                     "RING_FINGER_TIP",
                                                                     "PINKY_MCP",
                                                                     "PINKY_PIP",
                                                                     "PINKY_DIP",
                                                                     "PINKY_TIP"};
  HR_CHECK(joint >= 0 && joint < kNumHandJoints, "hand joint index out of range");
  return kNames[joint];
}

}  // namespace handrig
