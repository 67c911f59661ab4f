#pragma once
// keypoints/joints3d.json as the stages after keypoints3d read it (segment, mesh, skeleton). The
// keypoints module writes the file (keypoints/joints3d.h, ToJson(Joints3dResult)).
#include <Eigen/Core>
#include <array>
#include <nlohmann/json.hpp>

#include "handrig/core/hand_joints.h"

namespace handrig {

// 21 hand joints in MediaPipe order (core/hand_joints.h), in the sparse model's world frame and
// units.
struct HandJoints3d {
  std::array<Eigen::Vector3d, kNumHandJoints> position;
  std::array<double, kNumHandJoints> confidence{};  // 0..1; 0 = not detected ("missing")
  Handedness side = Handedness::kRight;
  double metres_per_unit = 1;  // of the world frame (metric or nominal: joints3d.json's scale)
};

// Throws Error naming the problem when the document is not a joints3d.json.
HandJoints3d HandJoints3dFromJson(const nlohmann::json& json);

}  // namespace handrig
