#pragma once
// Putative SIFT matches between two images by exact nearest neighbours, as COLMAP's brute-force
// matcher does them (sift.cc, FindBestMatchesBruteForce): the distance of two descriptors is the
// angle between them, a match passes Lowe's ratio test on those angles and a largest angle, and
// with cross_check it must be the best match both ways.
//
// Deterministic: COLMAP 3.8's CPU matcher (FLANN trees built from rand(), which its worker
// threads reseed at unpredictable moments) gives a slightly different set of matches on every
// run, even on one thread. Here the dot products of the uint8 descriptors are computed exactly in
// integers (an AVX2 kernel when the CPU has it, else plain loops, with the same result), so the
// same descriptors always give the same matches.
#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

namespace handrig {

// One image's SIFT descriptors as COLMAP stores them: one row per keypoint (row i belongs to
// keypoint i), 128 bytes, each row scaled to an L2 norm of about 512.
using SiftDescriptors = Eigen::Matrix<uint8_t, Eigen::Dynamic, 128, Eigen::RowMajor>;

struct SiftMatchOptions {
  double max_ratio = 0.8;     // best angle < max_ratio * second-best angle (COLMAP's 0.8)
  double max_distance = 0.7;  // largest angle of a match, radians (COLMAP's 0.7)
  bool cross_check = true;    // keep a match only if each is the other's best

  void Check() const;  // throws InputError
};

// (row in a, row in b) of every match, ascending in the row of a. An image without descriptors
// matches nothing.
std::vector<std::pair<uint32_t, uint32_t>> MatchSiftDescriptors(const SiftDescriptors& a,
                                                                const SiftDescriptors& b,
                                                                const SiftMatchOptions& options);

// The image pairs to match, as indices into a list of n images sorted by name, each pair (i, j)
// with i < j, in COLMAP's order.
std::vector<std::pair<int, int>> ExhaustivePairs(int n);
// COLMAP's sequential_matcher without loop detection: each image with the next `overlap` ones
// and, with quadratic, also with the images 2^k ahead for k < overlap.
std::vector<std::pair<int, int>> SequentialPairs(int n, int overlap, bool quadratic);

}  // namespace handrig
