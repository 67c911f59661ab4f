#include "handrig/geometry/hand_proportions.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "handrig/core/files.h"

namespace handrig {
namespace {

// The bundled sample's GT joints (samples/hand24/gt: a 185 mm right hand, joints on the bone
// axes, built from the same proportions), metres.
std::array<Eigen::Vector3d, kNumHandJoints> SampleJoints() {
  const nlohmann::json json =
      ReadJson(std::filesystem::path(HANDRIG_SOURCE_DIR) / "samples/hand24/gt/joints.json");
  std::array<Eigen::Vector3d, kNumHandJoints> joints;
  for (const nlohmann::json& j : json.at("joints"))
    for (int c = 0; c < 3; ++c) joints[j.at("index").get<int>()][c] = j["position"][c];
  return joints;
}

std::array<bool, kNumHandJoints> AllKnown() {
  std::array<bool, kNumHandJoints> known;
  known.fill(true);
  return known;
}

ProportionPrior Prior(double hand_length) {
  return {5 * hand_length / 185, 2.5 * hand_length / 185};
}

TEST(HandProportions, BoneRatiosAddUpToTheHandAlongTheMiddleFinger) {
  double middle = 0;
  for (int j = DigitJoint(2, 0); j <= DigitJoint(2, 3); ++j) middle += HandBoneRatio(j);
  EXPECT_NEAR(middle, 1.0, 1e-9);
  EXPECT_EQ(HandBoneRatio(kWristJoint), 0);
}

// The sample's hand has the table's proportions: only the hand length's estimate (within 2 mm of
// 185) moves its bases, by less than a millimetre.
TEST(HandProportions, TheGroundTruthHandStaysWhereItIs) {
  const auto gt = SampleJoints();
  const double length = EstimateHandLength(gt, AllKnown());
  EXPECT_NEAR(length, 0.185, 0.002);
  auto placed = gt;
  PlaceBasesByProportions(Prior(length), length, AllKnown(), &placed);
  for (int j = 0; j < kNumHandJoints; ++j)
    EXPECT_LT((placed[j] - gt[j]).norm(), 0.001) << HandJointName(j);
  for (int j : {2, 3, 4, 6, 7, 8, 20}) EXPECT_EQ(placed[j], gt[j]) << HandJointName(j);
  std::array<bool, kNumHandJoints> none{};
  EXPECT_EQ(EstimateHandLength(gt, none), 0);
}

// A hand whose index proximal phalanx is 2 mm longer than the table's (within the adults'
// range), detected exactly: the bone's length becomes the inverse-variance mean of the detected
// length (sd 5) and the table's (sd 2.5), (25 * expected + 6.25 * detected) / 31.25, so the MCP
// moves 1.6 mm toward the PIP, along the bone.
TEST(HandProportions, ABoneLengthIsTheInverseVarianceMeanOfDetectionAndProportion) {
  const auto gt = SampleJoints();
  const double length = EstimateHandLength(gt, AllKnown());
  const int mcp = DigitJoint(1, 0), pip = DigitJoint(1, 1);
  auto detected = gt;
  const Eigen::Vector3d axis = (gt[mcp] - gt[pip]).normalized();
  const double expected = HandBoneRatio(pip) * length;
  detected[mcp] = gt[pip] + (expected + 0.002) * axis;
  auto placed = detected;
  PlaceBasesByProportions(Prior(length), length, AllKnown(), &placed);
  const double var_detected = std::pow(5 * length / 185, 2),
               var_proportion = std::pow(2.5 * length / 185, 2);
  const double combined = (var_detected * expected + var_proportion * (expected + 0.002)) /
                          (var_detected + var_proportion);
  EXPECT_NEAR((placed[mcp] - gt[pip]).norm(), combined, 1e-9);
  EXPECT_NEAR((placed[mcp] - gt[pip]).normalized().dot(axis), 1.0, 1e-12);
  EXPECT_NEAR((detected[mcp] - placed[mcp]).norm(), 0.0016, 0.0001);
}

// A fist with the index out (the bench's point30): the thumb's and the curled fingers' last two
// bones are hidden, and the detector's guesses for them (here 40 % short, 8 of the 14 bones the
// estimate uses) are less confident. The weighted median keeps to the seen bones.
TEST(HandProportions, HiddenBonesCountLessInTheHandLength) {
  const auto gt = SampleJoints();
  auto joints = gt;
  std::array<double, kNumHandJoints> confidence;
  confidence.fill(0.9);
  for (int digit : {0, 2, 3, 4})
    for (int k = 2; k <= 3; ++k) {  // the bones ending at the digit's joints 2 and 3
      const int j = DigitJoint(digit, k);
      const Eigen::Vector3d shortening = 0.4 * (gt[j] - gt[ParentJoint(j)]);
      for (int later = j; later <= DigitJoint(digit, 3); ++later) joints[later] -= shortening;
      confidence[j] = 0.3;
    }
  const double plain = EstimateHandLength(joints, AllKnown());
  const double weighted = EstimateHandLength(joints, AllKnown(), &confidence);
  std::printf("hand length %.1f mm unweighted, %.1f mm weighted (185)\n", 1e3 * plain,
              1e3 * weighted);
  EXPECT_LT(plain, 0.175);
  EXPECT_NEAR(weighted, 0.185, 0.003);
}

// MediaPipe marks a finger's MCP at the finger's base, the thumb's CMC on the thenar and the wrist
// at its crease: toward the fingertips, on the bench's captures by 2-13, 8-18 and 8-11 mm.
// Detected like that (MCPs 8 mm, the CMC 15 mm, the wrist 9 mm along their bones), the bones they
// start are shorter than an adult's, the hand length does not see it, and the bases go back four
// fifths of the way (the inverse-variance weight) to where the proportions put them; the wrist
// less, since its middle MCP came back too. With a dead band of one proportion sd around the
// table (sessions 15-16) they stayed 45 % (the MCPs), 33 % (the CMC) and 74 % (the wrist) of the
// way off.
TEST(HandProportions, BasesDetectedTowardTheFingertipsGoBackAlongTheirBones) {
  const auto gt = SampleJoints();
  auto detected = gt;
  auto shift = [&](int joint, int toward, double metres) {
    detected[joint] += metres * (gt[toward] - gt[joint]).normalized();
  };
  for (int digit = 1; digit < kNumDigits; ++digit)
    shift(DigitJoint(digit, 0), DigitJoint(digit, 1), 0.008);
  shift(DigitJoint(0, 0), DigitJoint(0, 1), 0.015);
  shift(kWristJoint, DigitJoint(2, 0), 0.009);
  const double length = EstimateHandLength(detected, AllKnown());
  EXPECT_NEAR(length, 0.185, 0.004);
  auto placed = detected;
  PlaceBasesByProportions(Prior(length), length, AllKnown(), &placed);
  for (int j : {0, 1, 5, 9, 13, 17}) {
    const double before = (detected[j] - gt[j]).norm(), after = (placed[j] - gt[j]).norm();
    std::printf("%s: %.1f mm from GT as detected, %.1f mm placed\n", HandJointName(j),
                1e3 * before, 1e3 * after);
    EXPECT_LT(after, (j == kWristJoint ? 0.5 : 0.25) * before) << HandJointName(j);
  }
  for (int j : {2, 3, 4, 6, 7, 8, 20}) EXPECT_EQ(placed[j], detected[j]) << HandJointName(j);
  // An unknown end leaves its base alone.
  auto unknown = AllKnown();
  unknown[DigitJoint(1, 1)] = false;
  auto partly = detected;
  PlaceBasesByProportions(Prior(length), length, unknown, &partly);
  EXPECT_EQ(partly[DigitJoint(1, 0)], detected[DigitJoint(1, 0)]);
}

}  // namespace
}  // namespace handrig
