#include "handrig/geometry/sim3.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace handrig {
namespace {

Sim3 KnownSim3() {
  Sim3 sim3;
  sim3.scale = 0.37;
  sim3.rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  sim3.translation = {0.3, -1.2, 2.5};
  return sim3;
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle() * 180 / M_PI;
}

// n points in a 1 m cube (source frame).
std::vector<Eigen::Vector3d> RandomPoints(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) points.emplace_back(u(rng), u(rng), u(rng));
  return points;
}

TEST(Sim3, InverseAndApplyRoundTrip) {
  const Sim3 sim3 = KnownSim3();
  const Eigen::Vector3d p(0.1, 0.2, -0.3);
  EXPECT_NEAR((sim3.Inverse().Apply(sim3.Apply(p)) - p).norm(), 0, 1e-12);
  EXPECT_NEAR(sim3.Inverse().scale, 1 / 0.37, 1e-12);
}

TEST(Sim3, TransformCamFromWorldKeepsProjectionsAndScalesDepth) {
  const Sim3 b_from_a = KnownSim3();
  const Rigid3d cam_from_a = LookAt({1, 2, 3}, {0, 0, 0}, {0, 0, 1});
  const Rigid3d cam_from_b = TransformCamFromWorld(b_from_a, cam_from_a);
  const Eigen::Vector3d x_a(0.2, -0.1, 0.4);
  const Eigen::Vector3d in_cam_a = cam_from_a * x_a;
  const Eigen::Vector3d in_cam_b = cam_from_b * b_from_a.Apply(x_a);
  EXPECT_NEAR((in_cam_b - b_from_a.scale * in_cam_a).norm(), 0, 1e-12);
  EXPECT_NEAR((CameraCenter(cam_from_b) - b_from_a.Apply(CameraCenter(cam_from_a))).norm(), 0,
              1e-12);
}

TEST(Sim3, UmeyamaRecoversAnExactSimilarity) {
  const Sim3 truth = KnownSim3();
  const auto src = RandomPoints(10, 3);
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back(truth.Apply(p));
  const auto sim3 = EstimateSim3Umeyama(src, dst);
  ASSERT_TRUE(sim3);
  EXPECT_NEAR(sim3->scale, truth.scale, 1e-12);
  EXPECT_LT(RotationAngleDeg(sim3->rotation, truth.rotation), 1e-9);
  EXPECT_NEAR((sim3->translation - truth.translation).norm(), 0, 1e-12);
}

TEST(Sim3, UmeyamaRejectsDegenerateInput) {
  EXPECT_FALSE(EstimateSim3Umeyama({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {1, 0, 0}}));
  const std::vector<Eigen::Vector3d> collinear = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}};
  EXPECT_FALSE(EstimateSim3Umeyama(collinear, collinear));
  const std::vector<Eigen::Vector3d> same = {{1, 1, 1}, {1, 1, 1}, {1, 1, 1}};
  EXPECT_FALSE(EstimateSim3Umeyama(same, same));
}

// With isotropic Gaussian noise sigma per coordinate on n destination points spread with RMS
// radius r, the scale's standard error is about sigma / (r sqrt(n)) relative.
TEST(Sim3, UmeyamaWithNoiseIsWithinTheExpectedTolerance) {
  const Sim3 truth = KnownSim3();
  const auto src = RandomPoints(200, 5);
  std::mt19937_64 rng(9);
  const double sigma = 0.001;  // destination units
  std::normal_distribution<double> noise(0, sigma);
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src)
    dst.push_back(truth.Apply(p) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  const auto sim3 = EstimateSim3Umeyama(src, dst);
  ASSERT_TRUE(sim3);
  const double rms_radius = truth.scale * 0.5;  // sqrt(3 / 12) m * scale
  const double relative_se = sigma / (rms_radius * std::sqrt(200.0));
  EXPECT_NEAR(sim3->scale / truth.scale, 1, 4 * relative_se);
  EXPECT_LT(RotationAngleDeg(sim3->rotation, truth.rotation), 4 * relative_se * 180 / M_PI * 2);
  EXPECT_LT((sim3->translation - truth.translation).norm(), 4 * sigma * std::sqrt(3.0 / 200));
}

TEST(Sim3, RansacRejectsThirtyPercentOutliers) {
  const Sim3 truth = KnownSim3();
  const auto src = RandomPoints(100, 11);
  std::mt19937_64 rng(12);
  std::normal_distribution<double> noise(0, 0.0002);
  std::uniform_real_distribution<double> wild(-1, 1);
  std::vector<Eigen::Vector3d> dst;
  std::vector<bool> is_outlier;
  for (size_t i = 0; i < src.size(); ++i) {
    const bool outlier = i % 10 < 3;
    is_outlier.push_back(outlier);
    const Eigen::Vector3d noisy =
        truth.Apply(src[i]) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    dst.push_back(outlier ? noisy + Eigen::Vector3d(wild(rng), wild(rng), 0.5) : noisy);
  }
  const auto result = EstimateSim3Ransac(src, dst);
  ASSERT_TRUE(result);
  EXPECT_EQ(result->num_inliers, 70);
  for (size_t i = 0; i < src.size(); ++i) EXPECT_EQ(result->inliers[i], !is_outlier[i]) << i;
  EXPECT_NEAR(result->sim3.scale, truth.scale, 1e-3 * truth.scale);
  EXPECT_LT(RotationAngleDeg(result->sim3.rotation, truth.rotation), 0.1);
  EXPECT_LT((result->sim3.translation - truth.translation).norm(), 2e-4);
  EXPECT_LT(result->rms_inlier_error, 0.0005);

  // Umeyama on everything is pulled away by the outliers.
  const auto naive = EstimateSim3Umeyama(src, dst);
  ASSERT_TRUE(naive);
  EXPECT_GT((naive->translation - truth.translation).norm(), 0.05);
}

TEST(Sim3, RansacIsDeterministicForASeed) {
  const Sim3 truth = KnownSim3();
  const auto src = RandomPoints(50, 21);
  std::vector<Eigen::Vector3d> dst;
  for (size_t i = 0; i < src.size(); ++i) {
    dst.push_back(truth.Apply(src[i]) +
                  (i % 3 == 0 ? Eigen::Vector3d(0.3, 0, 0) : Eigen::Vector3d(0, 0, 0)));
  }
  const auto a = EstimateSim3Ransac(src, dst);
  const auto b = EstimateSim3Ransac(src, dst);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->inliers, b->inliers);
  EXPECT_EQ(a->sim3.scale, b->sim3.scale);
  EXPECT_EQ(a->sim3.translation, b->sim3.translation);
}

TEST(Sim3, RansacNeedsThreePairs) {
  EXPECT_FALSE(EstimateSim3Ransac({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {1, 0, 0}}));
}

}  // namespace
}  // namespace handrig
