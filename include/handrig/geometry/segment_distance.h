#pragma once
// The nearest point of a segment, and the distance to it, in 2D or 3D (any one frame and unit).
#include <Eigen/Core>
#include <algorithm>

namespace handrig {

// The point q of the segment [a, b] nearest to p (a when a == b).
template <int N>
Eigen::Matrix<double, N, 1> ClosestPointOnSegment(const Eigen::Matrix<double, N, 1>& p,
                                                  const Eigen::Matrix<double, N, 1>& a,
                                                  const Eigen::Matrix<double, N, 1>& b) {
  const Eigen::Matrix<double, N, 1> ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return a + t * ab;
}

// |p - q| for that point q.
template <int N>
double SegmentDistance(const Eigen::Matrix<double, N, 1>& p, const Eigen::Matrix<double, N, 1>& a,
                       const Eigen::Matrix<double, N, 1>& b) {
  return (p - ClosestPointOnSegment(p, a, b)).norm();
}

}  // namespace handrig
