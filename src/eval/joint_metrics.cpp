#include "handrig/eval/joint_metrics.h"

#include <cmath>
#include <string>

#include "handrig/core/error.h"

namespace handrig {

namespace {

Eigen::Vector3d ParsePosition(const nlohmann::json& position) {
  if (!position.is_array() || position.size() != 3) {
    throw Error("a joint position is not [x, y, z]", "found " + position.dump());
  }
  return {position[0].get<double>(), position[1].get<double>(), position[2].get<double>()};
}

}  // namespace

HandJoints ParseHandJoints(const nlohmann::json& json) {
  if (!json.is_object() || !json.contains("joints") || !json["joints"].is_array()) {
    throw Error("the joints file has no \"joints\" list",
                "expected {\"joints\": [{\"index\": i, \"name\": ..., \"position\": [x, y, z]}]}");
  }
  HandJoints joints;
  const nlohmann::json& list = json["joints"];
  try {
    for (size_t i = 0; i < list.size(); ++i) {
      // A rig skeleton (rig/skeleton.json) names each joint's MediaPipe index; -1 for the
      // metacarpal joints MediaPipe has no counterpart of.
      const bool rig = list[i].contains("mediapipe_index");
      const int index =
          rig ? list[i]["mediapipe_index"].get<int>() : list[i].value("index", static_cast<int>(i));
      if (rig && index == -1) continue;
      if (index < 0 || index >= kNumHandJoints) {
        throw Error("a joint index is outside 0.." + std::to_string(kNumHandJoints - 1),
                    "found index " + std::to_string(index));
      }
      joints[index] = ParsePosition(list[i].at("position"));
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error("a joint entry is malformed", e.what());
  }
  return joints;
}

std::optional<Handedness> ParseHandedness(const nlohmann::json& json) {
  for (const char* key : {"hand", "handedness", "side"}) {
    if (!json.contains(key) || !json[key].is_string()) continue;
    Handedness side;
    if (EnumFromString(json[key].get<std::string>(), &side)) return side;
  }
  return std::nullopt;
}

namespace {

double BoneLength(const HandJoints& joints, int joint) {
  return (*joints[joint] - *joints[ParentJoint(joint)]).norm();
}

// Mean |length_rec - length_gt| over the bones with both ends in both sets.
void AddBoneErrors(const HandJoints& rec, const HandJoints& gt, JointMetrics* metrics) {
  double sum = 0;
  for (int j = 1; j < kNumHandJoints; ++j) {
    const int parent = ParentJoint(j);
    if (!rec[j] || !rec[parent] || !gt[j] || !gt[parent]) continue;
    sum += std::abs(BoneLength(rec, j) - BoneLength(gt, j));
    ++metrics->num_bones;
  }
  metrics->bone_length_error_m = metrics->num_bones > 0 ? sum / metrics->num_bones : 0;
}

}  // namespace

JointMetrics CompareJoints(const HandJoints& rec, const HandJoints& gt) {
  JointMetrics metrics;
  double sum = 0;
  int within[3] = {0, 0, 0};
  const double thresholds[3] = {0.005, 0.010, 0.020};
  for (int j = 0; j < kNumHandJoints; ++j) {
    if (!gt[j]) continue;
    ++metrics.num_gt;
    if (!rec[j]) continue;
    ++metrics.num_reconstructed;
    const double error = (*rec[j] - *gt[j]).norm();
    metrics.error_m[j] = error;
    sum += error;
    metrics.max_error_m = std::max(metrics.max_error_m, error);
    for (int t = 0; t < 3; ++t) within[t] += error <= thresholds[t] ? 1 : 0;
  }
  if (metrics.num_reconstructed > 0) metrics.mpjpe_m = sum / metrics.num_reconstructed;
  if (metrics.num_gt > 0) {
    metrics.pck_5mm = static_cast<double>(within[0]) / metrics.num_gt;
    metrics.pck_10mm = static_cast<double>(within[1]) / metrics.num_gt;
    metrics.pck_20mm = static_cast<double>(within[2]) / metrics.num_gt;
  }
  AddBoneErrors(rec, gt, &metrics);
  return metrics;
}

nlohmann::json ToJson(const JointMetrics& m) {
  nlohmann::json per_joint = nlohmann::json::array();
  for (const auto& e : m.error_m) per_joint.push_back(e ? nlohmann::json(*e * 1e3) : nullptr);
  return {{"num_gt", m.num_gt},
          {"num_reconstructed", m.num_reconstructed},
          {"mpjpe_mm", m.mpjpe_m * 1e3},
          {"max_error_mm", m.max_error_m * 1e3},
          {"pck_5mm", m.pck_5mm},
          {"pck_10mm", m.pck_10mm},
          {"pck_20mm", m.pck_20mm},
          {"num_bones", m.num_bones},
          {"bone_length_error_mm", m.bone_length_error_m * 1e3},
          {"per_joint_error_mm", per_joint}};
}

}  // namespace handrig
