#include "handrig/io/hand_joints3d.h"

#include <gtest/gtest.h>

#include "handrig/core/error.h"

namespace handrig {
namespace {

nlohmann::json Document() {
  nlohmann::json joints = nlohmann::json::array();
  for (int j = 0; j < kNumHandJoints; ++j)
    joints.push_back({{"index", j},
                      {"position", {0.1 * j, 0.2, -0.3}},
                      {"source", j == 7 ? "missing" : "triangulated"},
                      {"confidence", 0.5}});
  joints[7]["position"] = {nullptr, nullptr, nullptr};  // NaN, as the writer dumps it
  return {{"metres_per_unit", 0.085}, {"handedness", "left"}, {"joints", joints}};
}

TEST(HandJoints3d, ReadsPositionsConfidenceSideAndScale) {
  const HandJoints3d j = HandJoints3dFromJson(Document());
  EXPECT_EQ(j.side, Handedness::kLeft);
  EXPECT_DOUBLE_EQ(j.metres_per_unit, 0.085);
  EXPECT_DOUBLE_EQ(j.position[20].x(), 2.0);
  EXPECT_DOUBLE_EQ(j.position[20].z(), -0.3);
  EXPECT_DOUBLE_EQ(j.confidence[20], 0.5);
  EXPECT_EQ(j.confidence[7], 0);  // missing: no confidence, no position
  EXPECT_FALSE(j.position[7].allFinite());
}

TEST(HandJoints3d, MalformedDocumentsFailClearly) {
  nlohmann::json bad_side = Document();
  bad_side["handedness"] = "both";
  EXPECT_THROW(HandJoints3dFromJson(bad_side), Error);
  nlohmann::json bad_index = Document();
  bad_index["joints"][3]["index"] = 21;
  EXPECT_THROW(HandJoints3dFromJson(bad_index), Error);
  nlohmann::json no_scale = Document();
  no_scale.erase("metres_per_unit");
  EXPECT_THROW(HandJoints3dFromJson(no_scale), Error);
}

}  // namespace
}  // namespace handrig
