#include "handrig/sfm/feature_matching.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "handrig/core/error.h"

namespace handrig {

namespace {

// Dynamic columns: with 128 fixed, GCC 12 warns about an impossible loop inside Eigen's product.
using FloatRows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The two largest (normalised) dot products of one descriptor with the other image's, and where
// the largest is.
struct BestTwo {
  float best = 0, second = 0;  // as COLMAP: a dot product <= 0 is never a match
  int index = -1;
  void Offer(float dot, int i) {
    if (dot > best) {
      second = best, best = dot, index = i;
    } else if (dot > second) {
      second = dot;
    }
  }
};

// Descriptors are ranked by their Euclidean distance, as FLANN ranks them in COLMAP's CPU matcher,
// through the dot product that two rows of norm 512 at that distance would have:
// 512^2 - |a - b|^2 / 2 = a.b - |a|^2 / 2 - |b|^2 / 2 + 512^2. (The rows' norms are not exactly
// 512: SIFT values are rounded and clamped at 255.) Every term is an integer or a half below
// 2^24, so float computes it exactly.
constexpr float kUnitDot = 512.0f * 512.0f;

// COLMAP's test on the angles between the unit descriptors.
int AcceptedIndex(const BestTwo& b, const SiftMatchOptions& o) {
  constexpr float kDotToCos = 1.0f / kUnitDot;
  if (b.index < 0) return -1;
  const double best = std::acos(std::min(b.best * kDotToCos, 1.0f));
  if (best > o.max_distance) return -1;
  const double second = std::acos(std::min(b.second * kDotToCos, 1.0f));
  // >= (not >) as COLMAP, so that two equally good candidates reject the match.
  if (best >= o.max_ratio * second) return -1;
  return b.index;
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
  const FloatRows fb = b.cast<float>();
  const Eigen::VectorXf half_norm_b = 0.5f * fb.rowwise().squaredNorm();
  std::vector<BestTwo> of_a(a.rows()), of_b(b.rows());
  // Rows of a in blocks, so that the dot products of 16 k x 16 k features never need 1 GB.
  constexpr int kBlock = 512;
  Eigen::MatrixXf dots;
  for (Eigen::Index r0 = 0; r0 < a.rows(); r0 += kBlock) {
    const Eigen::Index n = std::min<Eigen::Index>(kBlock, a.rows() - r0);
    const FloatRows fa = a.middleRows(r0, n).cast<float>();
    const Eigen::VectorXf half_norm_a = 0.5f * fa.rowwise().squaredNorm();
    dots.noalias() = fa * fb.transpose();  // n x b.rows(), column-major
    for (Eigen::Index j = 0; j < dots.cols(); ++j)
      for (Eigen::Index i = 0; i < n; ++i) {
        const float d = dots(i, j) - half_norm_a(i) - half_norm_b(j) + kUnitDot;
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
