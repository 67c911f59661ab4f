#include "handrig/io/hand_joints3d.h"

#include <limits>
#include <string>

#include "handrig/core/error.h"

namespace handrig {

HandJoints3d HandJoints3dFromJson(const nlohmann::json& json) {
  HandJoints3d out;
  try {
    out.metres_per_unit = json.at("metres_per_unit").get<double>();
    if (!EnumFromString(json.at("handedness").get<std::string>(), &out.side))
      throw Error("joints3d.json: unknown handedness", json.at("handedness").dump(),
                  "re-run the keypoints3d stage");
    for (const auto& j : json.at("joints")) {
      const int i = j.at("index").get<int>();
      if (i < 0 || i >= kNumHandJoints)
        throw Error("joints3d.json: a joint index is outside 0..20", std::to_string(i),
                    "re-run the keypoints3d stage");
      if (j.at("source") == "missing") {
        out.position[i].setConstant(std::numeric_limits<double>::quiet_NaN());
        out.confidence[i] = 0;
        continue;
      }
      const auto& p = j.at("position");
      out.position[i] = {p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>()};
      out.confidence[i] = j.at("confidence").get<double>();
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error("joints3d.json is malformed", e.what(), "re-run the keypoints3d stage");
  }
  return out;
}

}  // namespace handrig
