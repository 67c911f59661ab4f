// Joint tables: OpenXR names and hierarchy, MediaPipe mapping, proportions, limits.
#include <string>

#include "handrig/core/error.h"
#include "handrig/rig/skeleton.h"

namespace handrig {

namespace {

const char* const kRigJointNames[kNumRigJoints] = {
    "wrist",
    "thumb-metacarpal",
    "thumb-phalanx-proximal",
    "thumb-phalanx-distal",
    "thumb-tip",
    "index-finger-metacarpal",
    "index-finger-phalanx-proximal",
    "index-finger-phalanx-intermediate",
    "index-finger-phalanx-distal",
    "index-finger-tip",
    "middle-finger-metacarpal",
    "middle-finger-phalanx-proximal",
    "middle-finger-phalanx-intermediate",
    "middle-finger-phalanx-distal",
    "middle-finger-tip",
    "ring-finger-metacarpal",
    "ring-finger-phalanx-proximal",
    "ring-finger-phalanx-intermediate",
    "ring-finger-phalanx-distal",
    "ring-finger-tip",
    "pinky-finger-metacarpal",
    "pinky-finger-phalanx-proximal",
    "pinky-finger-phalanx-intermediate",
    "pinky-finger-phalanx-distal",
    "pinky-finger-tip",
};

// Bone length (joint -> child) / hand length. Buchholz, Armstrong & Goldstein (1992), Ergonomics
// 35(3): thumb .251 .196 .158; index .374 .265 .143 .097; middle .373 .277 .170 .108; ring .336
// .259 .165 .107; little .295 .206 .117 .093 (metacarpal, proximal, middle, distal).
const double kBoneRatio[kNumRigJoints] = {
    0,                          // wrist (carpus: ~.072 to the finger metacarpal bases)
    .251, .196, .158, 0,        // thumb
    .374, .265, .143, .097, 0,  // index
    .373, .277, .170, .108, 0,  // middle
    .336, .259, .165, .107, 0,  // ring
    .295, .206, .117, .093, 0,  // pinky
};

void CheckJoint(int joint) {
  HR_CHECK(joint >= 0 && joint < kNumRigJoints, "rig joint index out of range");
}

}  // namespace

const char* RigJointName(int joint) {
  CheckJoint(joint);
  return kRigJointNames[joint];
}

int RigJointDigit(int joint) {
  CheckJoint(joint);
  if (joint == kRigWrist) return -1;
  if (joint <= 4) return 0;
  return 1 + (joint - 5) / 5;
}

int RigDigitJoint(int digit, int k) {
  HR_CHECK(digit >= 0 && digit < kNumRigDigits, "digit out of range");
  HR_CHECK(k >= 0 && k < (digit == 0 ? 4 : 5), "digit joint out of range");
  return digit == 0 ? 1 + k : 5 + 5 * (digit - 1) + k;
}

bool RigJointIsTip(int joint) {
  CheckJoint(joint);
  return joint == 4 || (joint >= 5 && (joint - 5) % 5 == 4);
}

int RigJointParent(int joint) {
  CheckJoint(joint);
  if (joint == kRigWrist) return -1;
  if (joint == 1 || (joint >= 5 && (joint - 5) % 5 == 0)) return kRigWrist;
  return joint - 1;
}

int RigJointChild(int joint) {
  CheckJoint(joint);
  if (joint == kRigWrist) return RigDigitJoint(2, 0);
  if (RigJointIsTip(joint)) return -1;
  return joint + 1;
}

int RigJointFromDetected(int detected) {
  HR_CHECK(detected >= 0 && detected < kNumHandJoints, "detected joint out of range");
  if (detected == 0) return kRigWrist;
  const int digit = (detected - 1) / 4, k = (detected - 1) % 4;
  return digit == 0 ? RigDigitJoint(0, k) : RigDigitJoint(digit, k + 1);
}

double ExpectedBoneRatio(int rig_joint) {
  CheckJoint(rig_joint);
  return kBoneRatio[rig_joint];
}

JointLimits DefaultJointLimits(int joint) {
  CheckJoint(joint);
  // Active ranges of motion of adult hands (AAOS; Hume et al. 1990 for functional ranges).
  if (joint == kRigWrist) return {80, 70, 25};
  if (RigJointIsTip(joint)) return {0, 0, 0};
  const int digit = RigJointDigit(joint);
  if (digit == 0) {
    const int k = joint - 1;
    if (k == 0) return {50, 15, 45};  // carpometacarpal (opposition)
    if (k == 1) return {60, 10, 10};  // metacarpophalangeal
    return {80, 20, 0};               // interphalangeal
  }
  const int k = (joint - 5) % 5;
  switch (k) {
    case 0:
      return {digit >= 3 ? 15.0 : 3.0, 0, 0};  // carpometacarpal: ring and little cup the palm
    case 1:
      return {90, 30, 20};  // metacarpophalangeal
    case 2:
      return {110, 0, 0};  // proximal interphalangeal
    default:
      return {80, 5, 0};  // distal interphalangeal
  }
}

}  // namespace handrig
