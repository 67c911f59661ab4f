#include "handrig/geometry/sim3.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "handrig/core/error.h"

namespace handrig {

Sim3 Sim3::Inverse() const {
  HR_CHECK(scale > 0, "Sim3::Inverse of a non-positive scale");
  Sim3 inverse;
  inverse.scale = 1 / scale;
  inverse.rotation = rotation.transpose();
  inverse.translation = -(inverse.scale * (inverse.rotation * translation));
  return inverse;
}

Rigid3d TransformCamFromWorld(const Sim3& b_from_a, const Rigid3d& cam_from_a) {
  // x_cam = R x_a + t and x_a = a_from_b(x_b) = (R_ba^T (x_b - t_ba)) / s; the camera frame is
  // rescaled by s with the world: x_cam' = s x_cam = R R_ba^T x_b + s t - R R_ba^T t_ba.
  const Eigen::Matrix3d rotation =
      cam_from_a.rotation.toRotationMatrix() * b_from_a.rotation.transpose();
  Rigid3d cam_from_b;
  cam_from_b.rotation = Eigen::Quaterniond(rotation).normalized();
  cam_from_b.translation =
      b_from_a.scale * cam_from_a.translation - rotation * b_from_a.translation;
  return cam_from_b;
}

namespace {

using Points = std::vector<Eigen::Vector3d>;

Eigen::Matrix3Xd ToMatrix(const Points& points, const std::vector<int>& indices) {
  Eigen::Matrix3Xd m(3, indices.size());
  for (size_t i = 0; i < indices.size(); ++i) m.col(i) = points[indices[i]];
  return m;
}

// Collinear or coincident points leave the rotation about their line (or everything) undetermined.
bool IsDegenerate(const Eigen::Matrix3Xd& points) {
  const Eigen::Matrix3Xd centred = points.colwise() - points.rowwise().mean();
  const Eigen::Vector3d singular = Eigen::JacobiSVD<Eigen::Matrix3Xd>(centred).singularValues();
  return !(singular(0) > 0) || singular(1) < 1e-9 * singular(0);
}

std::optional<Sim3> Umeyama(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst) {
  if (src.cols() < 3 || IsDegenerate(src)) return std::nullopt;
  const Eigen::Matrix4d m = Eigen::umeyama(src, dst, true);
  Sim3 sim3;
  sim3.scale = m.topLeftCorner<3, 3>().col(0).norm();
  if (!(sim3.scale > 0) || !std::isfinite(sim3.scale)) return std::nullopt;
  sim3.rotation = m.topLeftCorner<3, 3>() / sim3.scale;
  sim3.translation = m.topRightCorner<3, 1>();
  return sim3;
}

std::vector<int> AllIndices(size_t n) {
  std::vector<int> indices(n);
  for (size_t i = 0; i < n; ++i) indices[i] = static_cast<int>(i);
  return indices;
}

// RMS distance of the points from their centroid: the scene's size for the inlier threshold.
double SceneSize(const Points& points) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  double sum = 0;
  for (const auto& p : points) sum += (p - centroid).squaredNorm();
  return std::sqrt(sum / static_cast<double>(points.size()));
}

std::vector<int> Inliers(const Sim3& sim3, const Points& src, const Points& dst, double threshold) {
  std::vector<int> inliers;
  for (size_t i = 0; i < src.size(); ++i) {
    if ((dst[i] - sim3.Apply(src[i])).norm() < threshold) inliers.push_back(static_cast<int>(i));
  }
  return inliers;
}

// Iterations needed so that an all-inlier sample of 3 is drawn with probability `confidence`.
int RequiredIterations(double inlier_ratio, double confidence) {
  const double all_inlier = std::pow(inlier_ratio, 3);
  if (all_inlier >= 1) return 1;
  if (all_inlier <= 0) return std::numeric_limits<int>::max();
  const double n = std::log(1 - confidence) / std::log(1 - all_inlier);
  return n >= std::numeric_limits<int>::max() ? std::numeric_limits<int>::max()
                                              : static_cast<int>(std::ceil(n));
}

std::vector<int> RandomSample(int n, std::mt19937_64* rng) {
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<int> sample;
  while (sample.size() < 3) {
    const int i = pick(*rng);
    if (std::find(sample.begin(), sample.end(), i) == sample.end()) sample.push_back(i);
  }
  return sample;
}

// Best inlier set of the minimal-sample loop (empty when every sample was degenerate).
std::vector<int> BestSampleInliers(const Points& src, const Points& dst, double threshold,
                                   const Sim3RansacOptions& options) {
  std::mt19937_64 rng(options.seed);
  const int n = static_cast<int>(src.size());
  std::vector<int> best;
  int needed = options.max_iterations;
  for (int iteration = 0; iteration < std::min(needed, options.max_iterations); ++iteration) {
    const std::vector<int> sample = RandomSample(n, &rng);
    const auto sim3 = Umeyama(ToMatrix(src, sample), ToMatrix(dst, sample));
    if (!sim3) continue;
    std::vector<int> inliers = Inliers(*sim3, src, dst, threshold);
    if (inliers.size() > best.size()) {
      best = std::move(inliers);
      needed = RequiredIterations(static_cast<double>(best.size()) / n, options.confidence);
    }
  }
  return best;
}

}  // namespace

std::optional<Sim3> EstimateSim3Umeyama(const Points& src, const Points& dst) {
  if (src.size() != dst.size() || src.size() < 3) return std::nullopt;
  const std::vector<int> all = AllIndices(src.size());
  return Umeyama(ToMatrix(src, all), ToMatrix(dst, all));
}

std::optional<Sim3RansacResult> EstimateSim3Ransac(const Points& src, const Points& dst,
                                                   const Sim3RansacOptions& options) {
  if (src.size() != dst.size() || src.size() < 3) return std::nullopt;
  const double threshold = options.inlier_threshold_fraction * SceneSize(dst);
  std::vector<int> inliers = BestSampleInliers(src, dst, threshold, options);
  if (inliers.size() < 3) return std::nullopt;
  std::optional<Sim3> sim3;
  for (int refit = 0; refit < 10; ++refit) {  // refit until the inlier set stops growing
    const auto candidate = Umeyama(ToMatrix(src, inliers), ToMatrix(dst, inliers));
    if (!candidate) break;
    sim3 = candidate;
    std::vector<int> refit_inliers = Inliers(*sim3, src, dst, threshold);
    if (refit_inliers.size() <= inliers.size()) break;
    inliers = std::move(refit_inliers);
  }
  if (!sim3) return std::nullopt;
  Sim3RansacResult result;
  result.sim3 = *sim3;
  result.inlier_threshold = threshold;
  result.inliers.assign(src.size(), false);
  double sum_squared = 0;
  for (int i : Inliers(*sim3, src, dst, threshold)) {
    result.inliers[i] = true;
    ++result.num_inliers;
    sum_squared += (dst[i] - sim3->Apply(src[i])).squaredNorm();
  }
  result.rms_inlier_error =
      result.num_inliers > 0 ? std::sqrt(sum_squared / result.num_inliers) : 0;
  return result;
}

}  // namespace handrig
