#include "handrig/eval/finger_separation.h"

#include <gtest/gtest.h>

#include "handrig/eval/surface_metrics.h"
#include "test_meshes.h"

namespace handrig {
namespace {

using testing::Box;
using testing::Merged;

// Five straight digits along +y, 20 mm apart in x, each a 16 mm wide box (4 mm gaps), from
// y = 0 to 80 mm; their joints on the box axes.
constexpr double kPitch = 0.020, kHalfWidth = 0.008, kLength = 0.080;

std::array<Eigen::Vector3d, kNumHandJoints> Joints() {
  std::array<Eigen::Vector3d, kNumHandJoints> joints;
  joints[kWristJoint] = {2 * kPitch, -0.03, 0};
  for (int d = 0; d < kNumDigits; ++d)
    for (int k = 0; k < 4; ++k) joints[DigitJoint(d, k)] = {d * kPitch, 0.01 + 0.02 * k, 0};
  return joints;
}

TriangleMesh DigitBox(int first, int last, double length = kLength) {
  return Box({first * kPitch - kHalfWidth, 0, -kHalfWidth},
             {last * kPitch + kHalfWidth, length, kHalfWidth});
}

TriangleMesh Digits(std::vector<TriangleMesh> extra = {}) {
  for (int d = 0; d < kNumDigits; ++d) extra.push_back(DigitBox(d, d));
  return Merged(extra);
}

TEST(FingerSeparation, SeparateFingersAreSeparate) {
  const TriangleMesh gt = Digits();
  ASSERT_TRUE(AnalyseTopology(gt).watertight());
  const FingerSeparation s = CompareFingerSeparation(gt, gt, Joints(), 20);
  for (int pair = 0; pair < kNumDigitPairs; ++pair) {
    EXPECT_EQ(s.gap_samples[pair], 20);
    EXPECT_DOUBLE_EQ(s.separated[pair], 1.0);
  }
  EXPECT_DOUBLE_EQ(s.min_separated, 1.0);
}

TEST(FingerSeparation, WebbedFingersAreNotAndPartlyWebbedArePartly) {
  const TriangleMesh gt = Digits();
  // Index and middle joined along their whole length; middle and ring over the proximal half.
  const TriangleMesh rec = Digits({DigitBox(1, 2), DigitBox(2, 3, 0.04)});
  const FingerSeparation s = CompareFingerSeparation(rec, gt, Joints(), 20);
  EXPECT_DOUBLE_EQ(s.separated[0], 1.0);
  EXPECT_DOUBLE_EQ(s.separated[1], 0.0);
  EXPECT_NEAR(s.separated[2], 0.5, 0.05 + 1e-9);
  EXPECT_DOUBLE_EQ(s.separated[3], 1.0);
  EXPECT_DOUBLE_EQ(s.finger_separated[0], 1.0);          // thumb
  EXPECT_DOUBLE_EQ(s.finger_separated[2], 0.0);          // middle
  EXPECT_NEAR(s.finger_separated[3], 0.5, 0.05 + 1e-9);  // ring
  EXPECT_DOUBLE_EQ(s.min_separated, 0.0);
  EXPECT_EQ(ToJson(s)["pairs"][1]["digits"][0], "index");
}

TEST(FingerSeparation, NarrowGapsAreLeftOutOfTheWideGapFigureOnly) {
  // Index and middle 1 mm apart (each box 1.5 mm wider toward the other), the others 4 mm.
  const TriangleMesh index = Box({kPitch - kHalfWidth, 0, -kHalfWidth},
                                 {kPitch + kHalfWidth + 0.0015, kLength, kHalfWidth});
  const TriangleMesh middle = Box({2 * kPitch - kHalfWidth - 0.0015, 0, -kHalfWidth},
                                  {2 * kPitch + kHalfWidth, kLength, kHalfWidth});
  const TriangleMesh gt = Merged({DigitBox(0, 0), index, middle, DigitBox(3, 3), DigitBox(4, 4)});
  // The reconstruction joins index and middle along their whole length, and middle and ring
  // over the proximal half.
  const TriangleMesh rec = Merged(
      {DigitBox(0, 0), DigitBox(1, 2), DigitBox(2, 3, 0.04), DigitBox(3, 3), DigitBox(4, 4)});
  // Off the boxes' mid-plane: a ray along a box face's diagonal may slip between its triangles.
  std::array<Eigen::Vector3d, kNumHandJoints> joints = Joints();
  for (Eigen::Vector3d& j : joints) j.z() += 0.0003;
  const FingerSeparation s = CompareFingerSeparation(rec, gt, joints, 20);
  EXPECT_EQ(s.gap_samples[1], 20);
  EXPECT_EQ(s.wide_gap_samples[1], 0);
  EXPECT_DOUBLE_EQ(s.separated[1], 0.0);
  EXPECT_TRUE(std::isnan(s.separated_wide[1]));
  for (int pair : {0, 2, 3}) EXPECT_EQ(s.wide_gap_samples[pair], 20) << pair;
  EXPECT_NEAR(s.separated_wide[2], 0.5, 0.05 + 1e-9);
  EXPECT_DOUBLE_EQ(s.min_separated, 0.0);
  EXPECT_NEAR(s.min_separated_wide, 0.5, 0.05 + 1e-9);
  EXPECT_TRUE(ToJson(s)["pairs"][1]["separated_wide"].is_null());
  EXPECT_DOUBLE_EQ(ToJson(s)["min_gap_width"].get<double>(), 0.002);
}

TEST(FingerSeparation, NoGapInTheGroundTruthIsUnknownNotPerfect) {
  const TriangleMesh gt =
      Box({-kHalfWidth, 0, -kHalfWidth}, {4 * kPitch + kHalfWidth, kLength, kHalfWidth});
  const FingerSeparation s = CompareFingerSeparation(gt, gt, Joints(), 10);
  EXPECT_EQ(s.gap_samples[1], 0);
  EXPECT_TRUE(std::isnan(s.separated[1]));
  EXPECT_TRUE(ToJson(s)["min_separated"].is_null());
  EXPECT_TRUE(ToJson(s)["min_separated_wide"].is_null());
}

}  // namespace
}  // namespace handrig
