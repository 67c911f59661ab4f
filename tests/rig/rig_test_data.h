#pragma once
// The bundled synthetic capture's ground truth (samples/hand24/gt): a right hand in the spread
// pose, palm down (world z up, fingers +y), 61 708 faces, joints on the bone axes.
#include <filesystem>

#include "handrig/core/files.h"
#include "handrig/io/ply.h"
#include "handrig/rig/skeleton.h"

namespace handrig::testing {

inline std::filesystem::path SampleGt() {
  return std::filesystem::path(HANDRIG_SOURCE_DIR) / "samples/hand24/gt";
}

inline const TriangleMesh& SampleMesh() {
  static const TriangleMesh mesh = ReadPlyMesh(SampleGt() / "hand_mesh.ply");
  return mesh;
}

inline HandJoints3d SampleJoints() {
  const nlohmann::json json = ReadJson(SampleGt() / "joints.json");
  HandJoints3d joints;
  joints.side = json.at("hand") == "left" ? Handedness::kLeft : Handedness::kRight;
  for (const nlohmann::json& j : json.at("joints")) {
    const int i = j.at("index").get<int>();
    joints.position[i] = {j["position"][0].get<double>(), j["position"][1].get<double>(),
                           j["position"][2].get<double>()};
    joints.confidence[i] = 1.0;
  }
  return joints;
}

}  // namespace handrig::testing
