#pragma once
// Hand joint accuracy: the 21 joints in MediaPipe order (core/hand_joints.h; bones are
// (ParentJoint(j), j), 20 of them), positions in metres in the GT frame.
#include <Eigen/Core>
#include <array>
#include <nlohmann/json.hpp>
#include <optional>

#include "handrig/core/hand_joints.h"

namespace handrig {

// A joint that was not reconstructed is nullopt.
using HandJoints = std::array<std::optional<Eigen::Vector3d>, kNumHandJoints>;

// Parses {"joints": [{"index": i, "name": "...", "position": [x, y, z]}, ...]} (entries without
// "index" take their array position). Throws Error on another shape or an index outside 0..20.
HandJoints ParseHandJoints(const nlohmann::json& json);

// The side a joints file names: "hand" (synth's gt/joints.json), "handedness"
// (keypoints/joints3d.json) or "side" (rig/skeleton.json); nullopt when it names none.
std::optional<Handedness> ParseHandedness(const nlohmann::json& json);

struct JointMetrics {
  int num_gt = 0;             // GT joints present (21 for a complete GT)
  int num_reconstructed = 0;  // of those, reconstructed
  double mpjpe_m = 0;         // mean joint position error over the reconstructed joints
  double max_error_m = 0;
  // Fraction of the GT joints within 5 / 10 / 20 mm (a missing joint counts as a miss).
  double pck_5mm = 0, pck_10mm = 0, pck_20mm = 0;
  int num_bones = 0;               // bones with both ends in both sets (20 when complete)
  double bone_length_error_m = 0;  // mean |length_rec - length_gt| over those bones
  std::array<std::optional<double>, kNumHandJoints> error_m;  // per joint; nullopt when missing
};

// Both in the same frame and units (metres).
JointMetrics CompareJoints(const HandJoints& rec, const HandJoints& gt);

// Keys: num_gt, num_reconstructed, mpjpe_mm, max_error_mm, pck_5mm, pck_10mm, pck_20mm,
// num_bones, bone_length_error_mm, per_joint_error_mm (21 numbers, null where missing).
nlohmann::json ToJson(const JointMetrics& metrics);

}  // namespace handrig
