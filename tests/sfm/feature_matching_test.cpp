#include "handrig/sfm/feature_matching.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "handrig/core/error.h"

namespace handrig {
namespace {

using Matches = std::vector<std::pair<uint32_t, uint32_t>>;

// A SIFT-like row: non-negative, L2 norm 512, rounded to bytes.
Eigen::Matrix<uint8_t, 1, 128> ToRow(Eigen::Matrix<float, 1, 128> v) {
  v = v.cwiseMax(0.0f);
  v *= 512.0f / v.norm();
  return v.cwiseMin(255.0f).array().round().cast<uint8_t>();
}

Eigen::Matrix<float, 1, 128> RandomVector(std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0, 1);
  Eigen::Matrix<float, 1, 128> v;
  for (int k = 0; k < 128; ++k) v(k) = u(rng);
  return v;
}

// The angle between two rows as the matcher measures it (rows of norm ~512).
double Angle(const Eigen::Matrix<uint8_t, 1, 128>& a, const Eigen::Matrix<uint8_t, 1, 128>& b) {
  const Eigen::VectorXd x = a.cast<double>().transpose(), y = b.cast<double>().transpose();
  return std::acos(std::min(1.0, 1 - (x - y).squaredNorm() / (2 * 512.0 * 512.0)));
}

TEST(MatchSiftDescriptors, KeepsDistinctiveMutualBestMatchesOnly) {
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0, 0.02f);
  SiftDescriptors b(5, 128);
  for (int j = 0; j < 5; ++j) b.row(j) = ToRow(RandomVector(rng));
  // b's rows 3 and 4 are near-twins: a query close to both fails the ratio test.
  b.row(4) = ToRow(b.row(3).cast<float>() + Eigen::Matrix<float, 1, 128>::Constant(0.5f));
  SiftDescriptors a(5, 128);
  const auto near = [&](int j) {
    Eigen::Matrix<float, 1, 128> v = b.row(j).cast<float>() / 512.0f;
    for (int k = 0; k < 128; ++k) v(k) += noise(rng);
    return ToRow(v);
  };
  a.row(0) = near(2);
  a.row(1) = near(0);
  a.row(2) = near(3);  // ambiguous between b3 and b4
  Eigen::Matrix<float, 1, 128> sparse = Eigen::Matrix<float, 1, 128>::Zero();
  sparse.head<16>() = RandomVector(rng).head<16>();
  a.row(3) = ToRow(sparse);  // unrelated to every row of b
  a.row(4) = near(1);
  ASSERT_LT(Angle(b.row(3), b.row(4)), 0.1);
  for (int j = 0; j < 5; ++j) ASSERT_GT(Angle(a.row(3), b.row(j)), 0.7) << j;

  const Matches m = MatchSiftDescriptors(a, b, {});
  EXPECT_EQ(m, (Matches{{0, 2}, {1, 0}, {4, 1}}));

  // Without the largest angle the unrelated row is still refused: it is about equally far from
  // every row of b, so it fails the ratio test.
  SiftMatchOptions loose;
  loose.max_distance = 3.0;
  EXPECT_EQ(MatchSiftDescriptors(a, b, loose), m);
}

TEST(MatchSiftDescriptors, CrossCheckRejectsAOneSidedBest) {
  std::mt19937 rng(5);
  SiftDescriptors b(2, 128), a(2, 128);
  b.row(0) = ToRow(RandomVector(rng));
  b.row(1) = ToRow(RandomVector(rng));
  // a0 sits between b0 and a1 so that its best is b0, while b0's best is a1 (much closer).
  a.row(1) = ToRow(b.row(0).cast<float>() / 512.0f + 0.01f * Eigen::Matrix<float, 1, 128>::Ones());
  Eigen::Matrix<float, 1, 128> mid = b.row(0).cast<float>() / 512.0f;
  for (int k = 0; k < 128; k += 8) mid(k) += 0.12f;
  a.row(0) = ToRow(mid);
  ASSERT_LT(Angle(a.row(1), b.row(0)), Angle(a.row(0), b.row(0)));

  SiftMatchOptions one_way;
  one_way.cross_check = false;
  one_way.max_ratio = 1.0;
  const Matches without = MatchSiftDescriptors(a, b, one_way);
  EXPECT_EQ(without, (Matches{{0, 0}, {1, 0}}));
  one_way.cross_check = true;
  EXPECT_EQ(MatchSiftDescriptors(a, b, one_way), (Matches{{1, 0}}));
}

TEST(MatchSiftDescriptors, FindsAPermutationAcrossRowBlocks) {
  // More rows than one block of the product (512), so that both directions' best matches are
  // gathered across blocks.
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0, 0.01f);
  const int n = 1300;
  SiftDescriptors a(n, 128), b(n, 128);
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  for (int j = 0; j < n; ++j) b.row(j) = ToRow(RandomVector(rng));
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix<float, 1, 128> v = b.row(perm[i]).cast<float>() / 512.0f;
    for (int k = 0; k < 128; ++k) v(k) += noise(rng);
    a.row(i) = ToRow(v);
  }
  const Matches m = MatchSiftDescriptors(a, b, {});
  ASSERT_EQ(m.size(), static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) EXPECT_EQ(m[i], (std::pair<uint32_t, uint32_t>(i, perm[i])));
  // Swapping the images gives the inverse permutation.
  const Matches back = MatchSiftDescriptors(b, a, {});
  ASSERT_EQ(back.size(), static_cast<size_t>(n));
  for (const auto& [j, i] : back) EXPECT_EQ(perm[i], static_cast<int>(j));
}

TEST(MatchSiftDescriptors, AnImageWithoutDescriptorsMatchesNothing) {
  SiftDescriptors a(3, 128), none(0, 128);
  a.setConstant(40);
  EXPECT_TRUE(MatchSiftDescriptors(a, none, {}).empty());
  EXPECT_TRUE(MatchSiftDescriptors(none, a, {}).empty());
}

TEST(SiftMatchOptions, RefusesARatioOutsideZeroOne) {
  SiftMatchOptions o;
  o.max_ratio = 1.5;
  EXPECT_THROW(o.Check(), InputError);
  o.max_ratio = 0.8;
  o.max_distance = 0;
  EXPECT_THROW(o.Check(), InputError);
}

// Image i paired with each image of ahead[i].
std::vector<std::pair<int, int>> PairsAhead(const std::vector<std::vector<int>>& ahead) {
  std::vector<std::pair<int, int>> pairs;
  for (size_t i = 0; i < ahead.size(); ++i)
    for (int j : ahead[i]) pairs.emplace_back(static_cast<int>(i), j);
  return pairs;
}

TEST(MatchingPairs, ExhaustiveAndSequentialAsColmap) {
  EXPECT_EQ(ExhaustivePairs(4), PairsAhead({{1, 2, 3}, {2, 3}, {3}}));
  EXPECT_TRUE(ExhaustivePairs(1).empty());
  // overlap 3: the next 3 images, and with quadratic also those 1, 2 and 4 ahead.
  EXPECT_EQ(SequentialPairs(6, 3, false),
            PairsAhead({{1, 2, 3}, {2, 3, 4}, {3, 4, 5}, {4, 5}, {5}}));
  EXPECT_EQ(SequentialPairs(6, 3, true),
            PairsAhead({{1, 2, 3, 4}, {2, 3, 4, 5}, {3, 4, 5}, {4, 5}, {5}}));
}

}  // namespace
}  // namespace handrig
