#include "handrig/eval/joint_metrics.h"

#include <gtest/gtest.h>

#include "handrig/core/error.h"

namespace handrig {
namespace {

// A plausible right hand, metres: wrist at the origin, digits fanned out along +y.
HandJoints GtHand() {
  HandJoints joints;
  joints[0] = Eigen::Vector3d::Zero();
  for (int digit = 0; digit < 5; ++digit) {
    const Eigen::Vector3d dir = Eigen::Vector3d(0.4 - 0.2 * digit, 1, 0.05 * digit).normalized();
    for (int k = 0; k < 4; ++k) joints[1 + 4 * digit + k] = (0.05 + 0.025 * k) * dir;
  }
  return joints;
}

TEST(CompareJoints, ConstantOffsetGivesItsLengthAndNoBoneError) {
  const HandJoints gt = GtHand();
  HandJoints rec = gt;
  for (auto& j : rec) *j += Eigen::Vector3d(0.003, -0.006, 0.002);  // 7 mm
  const JointMetrics m = CompareJoints(rec, gt);
  EXPECT_EQ(m.num_gt, 21);
  EXPECT_EQ(m.num_reconstructed, 21);
  EXPECT_NEAR(m.mpjpe_m, 0.007, 1e-12);
  EXPECT_NEAR(m.max_error_m, 0.007, 1e-12);
  EXPECT_EQ(m.pck_5mm, 0);
  EXPECT_EQ(m.pck_10mm, 1);
  EXPECT_EQ(m.pck_20mm, 1);
  EXPECT_EQ(m.num_bones, 20);
  EXPECT_NEAR(m.bone_length_error_m, 0, 1e-12);
}

TEST(CompareJoints, LongerFingertipsAndAMissingJoint) {
  const HandJoints gt = GtHand();
  HandJoints rec = gt;
  for (int tip : {4, 8, 12, 16, 20}) {  // each distal bone 12 mm longer
    *rec[tip] += 0.012 * (*gt[tip] - *gt[tip - 1]).normalized();
  }
  rec[20].reset();
  const JointMetrics m = CompareJoints(rec, gt);
  EXPECT_EQ(m.num_reconstructed, 20);
  EXPECT_NEAR(m.mpjpe_m, 4 * 0.012 / 20, 1e-12);
  EXPECT_NEAR(m.max_error_m, 0.012, 1e-12);
  EXPECT_NEAR(m.pck_5mm, 16.0 / 21, 1e-12);  // the 4 long tips miss, and the missing one
  EXPECT_NEAR(m.pck_20mm, 20.0 / 21, 1e-12);
  EXPECT_EQ(m.num_bones, 19);
  EXPECT_NEAR(m.bone_length_error_m, 4 * 0.012 / 19, 1e-12);
  const nlohmann::json json = ToJson(m);
  EXPECT_NEAR(json["mpjpe_mm"].get<double>(), 2.4, 1e-9);
  EXPECT_NEAR(json["per_joint_error_mm"][8].get<double>(), 12, 1e-9);
  EXPECT_NEAR(json["per_joint_error_mm"][7].get<double>(), 0, 1e-9);
  EXPECT_TRUE(json["per_joint_error_mm"][20].is_null());
}

TEST(ParseHandJoints, ReadsTheJoints3dFormat) {
  const nlohmann::json json = nlohmann::json::parse(R"({"joints": [
      {"index": 0, "name": "WRIST", "position": [0.1, 0.2, 0.3]},
      {"index": 8, "name": "INDEX_FINGER_TIP", "position": [1, 2, 3]}]})");
  const HandJoints joints = ParseHandJoints(json);
  ASSERT_TRUE(joints[0] && joints[8]);
  EXPECT_EQ(*joints[8], Eigen::Vector3d(1, 2, 3));
  EXPECT_FALSE(joints[1]);
  EXPECT_THROW(ParseHandJoints(
                   nlohmann::json::parse(R"({"joints": [{"index": 21, "position": [0, 0, 0]}]})")),
               Error);
  EXPECT_THROW(
      ParseHandJoints(nlohmann::json::parse(R"({"joints": [{"index": 1, "position": [0, 0]}]})")),
      Error);
  EXPECT_THROW(ParseHandJoints(nlohmann::json::parse(R"([1, 2])")), Error);
}

TEST(ParseHandJoints, ReadsTheRigSkeletonByMediapipeIndex) {
  const nlohmann::json json = nlohmann::json::parse(R"({"joints": [
      {"index": 0, "name": "wrist", "mediapipe_index": 0, "position": [0.1, 0.2, 0.3]},
      {"index": 5, "name": "index-finger-metacarpal", "mediapipe_index": -1, "position": [9, 9, 9]},
      {"index": 6, "name": "index-finger-phalanx-proximal", "mediapipe_index": 5,
       "position": [1, 2, 3]}]})");
  const HandJoints joints = ParseHandJoints(json);
  ASSERT_TRUE(joints[0] && joints[5]);
  EXPECT_EQ(*joints[5], Eigen::Vector3d(1, 2, 3));
  EXPECT_FALSE(joints[6]);
}

TEST(ParseHandedness, ReadsTheSideOfEachJointsFile) {
  using nlohmann::json;
  EXPECT_EQ(ParseHandedness(json::parse(R"({"hand": "left"})")), Handedness::kLeft);
  EXPECT_EQ(ParseHandedness(json::parse(R"({"handedness": "right"})")), Handedness::kRight);
  EXPECT_EQ(ParseHandedness(json::parse(R"({"side": "left"})")), Handedness::kLeft);
  EXPECT_EQ(ParseHandedness(json::parse(R"({"side": "both"})")), std::nullopt);
  EXPECT_EQ(ParseHandedness(json::parse(R"({"joints": []})")), std::nullopt);
}

}  // namespace
}  // namespace handrig
