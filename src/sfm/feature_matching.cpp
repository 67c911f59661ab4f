#include "handrig/sfm/feature_matching.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "handrig/core/error.h"
#include "sift_dots.h"

namespace handrig {

namespace {

using sfm_detail::kSiftDims;

// Descriptors are ranked by their Euclidean distance, as FLANN ranks them in COLMAP's CPU matcher,
// through the dot product that two rows of norm 512 at that distance would have, doubled to stay
// an integer: 2 (512^2 - |a - b|^2 / 2) = 2 a.b - |a|^2 - |b|^2 + 2 * 512^2. (The rows' norms are
// not exactly 512: SIFT values are rounded and clamped at 255.)
constexpr int32_t kTwiceUnitDot = 2 * 512 * 512;

// The two largest such products of one descriptor with the other image's, and where the largest
// is.
struct BestTwo {
  int32_t best = 0, second = 0;  // as COLMAP: a product <= 0 is never a match
  int index = -1;
  void Offer(int32_t twice_dot, int i) {
    if (twice_dot > best) {
      second = best, best = twice_dot, index = i;
    } else if (twice_dot > second) {
      second = twice_dot;
    }
  }
};

// COLMAP's test on the angles between the unit descriptors.
int AcceptedIndex(const BestTwo& b, const SiftMatchOptions& o) {
  if (b.index < 0) return -1;
  const double best = std::acos(std::min(1.0, static_cast<double>(b.best) / kTwiceUnitDot));
  if (best > o.max_distance) return -1;
  const double second = std::acos(std::min(1.0, static_cast<double>(b.second) / kTwiceUnitDot));
  // >= (not >) as COLMAP, so that two equally good candidates reject the match.
  if (best >= o.max_ratio * second) return -1;
  return b.index;
}

// Rows [r0, r0 + n) of d widened to int16 (the dot-product kernel's input) and their squared norms.
void Widen(const SiftDescriptors& d, Eigen::Index r0, Eigen::Index n, std::vector<int16_t>* rows,
           std::vector<int32_t>* squared_norms) {
  rows->resize(static_cast<size_t>(n) * kSiftDims);
  squared_norms->assign(n, 0);
  for (Eigen::Index r = 0; r < n; ++r)
    for (int k = 0; k < kSiftDims; ++k) {
      const int16_t v = d(r0 + r, k);
      (*rows)[r * kSiftDims + k] = v;
      (*squared_norms)[r] += v * v;
    }
}

}  // namespace

void SiftMatchOptions::Check() const {
  if (!(max_ratio > 0 && max_ratio <= 1))
    throw InputError("matching.max_ratio must be in (0, 1]", std::to_string(max_ratio));
  if (!(max_distance > 0 && max_distance <= std::acos(-1.0)))
    throw InputError("the SIFT match distance must be in (0, pi] radians",
                     std::to_string(max_distance));
}

std::vector<std::pair<uint32_t, uint32_t>> MatchSiftDescriptors(const SiftDescriptors& a,
                                                                const SiftDescriptors& b,
                                                                const SiftMatchOptions& options) {
  std::vector<std::pair<uint32_t, uint32_t>> matches;
  if (a.rows() == 0 || b.rows() == 0) return matches;
  std::vector<int16_t> rows_a, rows_b;
  std::vector<int32_t> norms_a, norms_b;
  Widen(b, 0, b.rows(), &rows_b, &norms_b);
  std::vector<BestTwo> of_a(a.rows()), of_b(b.rows());
  // Rows of a in blocks that stay in the L1 cache while all of b streams past them.
  constexpr int kBlock = 64;
  std::vector<int32_t> dots;
  for (Eigen::Index r0 = 0; r0 < a.rows(); r0 += kBlock) {
    const int n = static_cast<int>(std::min<Eigen::Index>(kBlock, a.rows() - r0));
    Widen(a, r0, n, &rows_a, &norms_a);
    dots.resize(static_cast<size_t>(n) * b.rows());
    sfm_detail::SiftDots(rows_a.data(), n, rows_b.data(), static_cast<int>(b.rows()), dots.data());
    for (Eigen::Index j = 0; j < b.rows(); ++j)
      for (int i = 0; i < n; ++i) {
        const int32_t d = 2 * dots[j * n + i] - norms_a[i] - norms_b[j] + kTwiceUnitDot;
        of_a[r0 + i].Offer(d, static_cast<int>(j));
        of_b[j].Offer(d, static_cast<int>(r0 + i));
      }
  }
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    const int j = AcceptedIndex(of_a[i], options);
    if (j < 0) continue;
    if (options.cross_check && AcceptedIndex(of_b[j], options) != i) continue;
    matches.emplace_back(static_cast<uint32_t>(i), static_cast<uint32_t>(j));
  }
  return matches;
}

std::vector<std::pair<int, int>> ExhaustivePairs(int n) {
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) pairs.emplace_back(i, j);
  return pairs;
}

std::vector<std::pair<int, int>> SequentialPairs(int n, int overlap, bool quadratic) {
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < n; ++i) {
    std::set<int> ahead;
    for (int k = 1; k <= overlap && i + k < n; ++k) ahead.insert(i + k);
    for (int k = 0; quadratic && k < overlap && k < 31 && i + (1 << k) < n; ++k)
      ahead.insert(i + (1 << k));
    for (int j : ahead) pairs.emplace_back(i, j);
  }
  return pairs;
}

}  // namespace handrig
