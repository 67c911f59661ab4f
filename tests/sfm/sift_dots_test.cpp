#include "../../src/sfm/sift_dots.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace handrig::sfm_detail {
namespace {

std::vector<int16_t> RandomRows(int n, std::mt19937& rng) {
  std::uniform_int_distribution<int> value(0, 255);
  std::vector<int16_t> rows(static_cast<size_t>(n) * kSiftDims);
  for (int16_t& v : rows) v = static_cast<int16_t>(value(rng));
  return rows;
}

TEST(SiftDots, MatchAHandSumAtOddSizes) {
  std::mt19937 rng(11);
  // 7 x 5: leftover rows on both sides of the 4 x 2 steps.
  const int na = 7, nb = 5;
  const std::vector<int16_t> a = RandomRows(na, rng), b = RandomRows(nb, rng);
  std::vector<int32_t> dots(na * nb, -1);
  SiftDots(a.data(), na, b.data(), nb, dots.data());
  for (int j = 0; j < nb; ++j)
    for (int i = 0; i < na; ++i) {
      long expected = 0;
      for (int k = 0; k < kSiftDims; ++k) expected += a[i * kSiftDims + k] * b[j * kSiftDims + k];
      EXPECT_EQ(dots[j * na + i], expected) << i << " " << j;
    }
}

TEST(SiftDots, TheFastKernelEqualsThePlainLoops) {
  std::mt19937 rng(12);
  for (const auto& [na, nb] : {std::pair{64, 300}, std::pair{3, 1}, std::pair{13, 64}}) {
    const std::vector<int16_t> a = RandomRows(na, rng), b = RandomRows(nb, rng);
    std::vector<int32_t> fast(na * nb), plain(na * nb);
    SiftDots(a.data(), na, b.data(), nb, fast.data());
    SiftDotsScalar(a.data(), na, b.data(), nb, plain.data());
    EXPECT_EQ(fast, plain) << na << " x " << nb;
  }
  // Every value at 255: the largest sum, 128 * 255^2, still fits.
  const std::vector<int16_t> full(4 * kSiftDims, 255);
  std::vector<int32_t> dots(4 * 4);
  SiftDots(full.data(), 4, full.data(), 4, dots.data());
  EXPECT_EQ(dots[5], 128 * 255 * 255);
}

}  // namespace
}  // namespace handrig::sfm_detail
