#pragma once
// The synthetic hand's skeleton: 21 joints in MediaPipe order, the anthropometric table they are
// built from, and the joint angles of each pose. Forward kinematics only; the surface is in
// synth/hand_model.h.
//
// Hand frame (right hand, millimetres at scale 1): origin at the wrist joint, +y distal (toward the
// fingertips), +z dorsal (back of the hand), +x = y x z toward the little finger. The left hand is
// the mirror image (x -> -x), built by synth/hand_model.h.
#include <Eigen/Core>
#include <array>
#include <string>
#include <utility>

#include "handrig/core/hand_joints.h"
#include "handrig/core/options.h"

namespace handrig {

enum class HandPose { kFlat, kSpread, kCurl, kFist, kPoint };

template <>
struct EnumNames<HandPose> {
  static constexpr std::array<std::pair<HandPose, const char*>, 5> kNames = {{
      {HandPose::kFlat, "flat"},      // fingers together and straight
      {HandPose::kSpread, "spread"},  // fingers abducted 10-15 degrees, slightly flexed
      {HandPose::kCurl, "curl"},      // every finger joint flexed 40-60 degrees
      {HandPose::kFist, "fist"},      // closed fist, thumb over the middle phalanges
      {HandPose::kPoint, "point"},    // fist with the index finger extended
  }};
};

// Joints in MediaPipe order: core/hand_joints.h.

// Anthropometry of one digit of an adult hand with hand length (wrist crease to middle fingertip)
// kHandLengthMm, in the hand frame, millimetres.
struct DigitAnatomy {
  const char* name;
  Eigen::Vector3d base;      // MCP joint (thumb: CMC) relative to the wrist joint
  double segment_length[3];  // base->next->next->tip (fingers MCP-PIP, PIP-DIP, DIP-TIP;
                             // thumb CMC-MCP, MCP-IP, IP-TIP)
  double surface_radius[4];  // finger surface radius at the 4 joints (tip: of the distal pad)
};

inline constexpr double kHandLengthMm = 185.0;

// Segment lengths are Buchholz, Armstrong & Goldstein (1992), "Anthropometric data for describing
// the kinematics of the human hand", Ergonomics 35(3):261-273 (segment length / hand
// length: thumb .251 .196 .158, index .374(MC) .265 .143 .097, middle .373 .277 .170 .108, ring
// .336 .259 .165 .107, little .295 .206 .117 .093), times kHandLengthMm, with the distal segment
// ending at the fingertip. The wrist-to-MCP distance is carpal row (.072) + metacarpal; MCP
// spacing (~18 mm), the transverse arch and the radii (finger breadth 16-20 mm at the base,
// ~14 mm at the tip; thumb ~21 mm) follow common adult anthropometry (e.g. Greiner 1991, US Army
// hand survey) and are rounded.
inline const std::array<DigitAnatomy, kNumDigits> kDigitAnatomy = {{
    {"thumb", {-19.0, 23.0, -8.0}, {46.4, 36.3, 29.2}, {12.0, 10.6, 9.8, 8.0}},
    {"index", {-23.0, 78.8, -8.0}, {49.0, 26.5, 17.9}, {9.6, 9.0, 7.9, 7.0}},
    {"middle", {-3.0, 81.9, -7.5}, {51.2, 31.5, 20.0}, {9.9, 9.2, 8.1, 7.1}},
    {"ring", {15.0, 73.6, -8.0}, {47.9, 30.5, 19.8}, {9.3, 8.6, 7.6, 6.8}},
    {"pinky", {31.0, 59.7, -9.5}, {38.1, 21.6, 17.2}, {8.3, 7.7, 6.9, 6.2}},
}};

// Joint angles of one digit, degrees. abduction: rotation of the base direction about +z toward
// the thumb side (-x); elevation: tilt of the base direction toward the palm (-z); flexion[k]:
// rotation toward the palm before segment k (thumb: flexion[0] at the CMC).
struct DigitAngles {
  double abduction = 0, elevation = 0;
  double flexion[3] = {0, 0, 0};
};

DigitAngles PoseAngles(HandPose pose, int digit);

// The 21 joints of a right hand in the hand frame, millimetres at scale 1, by forward kinematics,
// and for each joint j > 0 the dorsal unit direction of the bone parent(j) -> j (the back of the
// finger; nails face it). dorsal[0] is +z.
struct HandSkeleton {
  std::array<Eigen::Vector3d, kNumHandJoints> joints;
  std::array<Eigen::Vector3d, kNumHandJoints> dorsal;
};
HandSkeleton BuildSkeleton(HandPose pose);

// The configured length of the bone parent(joint) -> joint, millimetres at scale 1 (joint >= 1).
double BoneLengthMm(int joint);

}  // namespace handrig
