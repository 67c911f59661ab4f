#include "handrig/sfm/view_graph.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "handrig/geometry/camera.h"

namespace handrig {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

struct TwoViews {
  Camera camera;
  Rigid3d pose1, pose2;
  std::vector<Eigen::Vector2d> kp1, kp2;
  DbTwoViewGeometry geometry;
};

TwoViews MakeTwoViews(unsigned seed, bool planar) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1, 1);
  std::normal_distribution<double> noise(0, 0.1);  // px
  TwoViews v;
  v.camera = MakeCamera(CameraModel::kSimpleRadial, 1600, 1200, 1200, {800, 600});
  v.pose1 = LookAt({0.3, -0.2, 0.35}, {0, 0, 0}, Eigen::Vector3d::UnitZ());
  v.pose2 = LookAt({0.1, -0.35, 0.3}, {0.02, 0, 0}, Eigen::Vector3d::UnitZ());
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector3d x(0.1 * uniform(rng), 0.1 * uniform(rng),
                            planar && k % 5 != 0 ? 0.0 : 0.03 * (1 + uniform(rng)));
    Eigen::Vector2d p1, p2;
    if (!ProjectWorldPoint(v.camera, v.pose1, x, &p1) ||
        !ProjectWorldPoint(v.camera, v.pose2, x, &p2))
      continue;
    v.kp1.push_back(p1 + Eigen::Vector2d(noise(rng), noise(rng)));
    v.kp2.push_back(p2 + Eigen::Vector2d(noise(rng), noise(rng)));
    v.geometry.inliers.emplace_back(v.kp1.size() - 1, v.kp2.size() - 1);
  }
  const Rigid3d rel = v.pose2 * v.pose1.Inverse();
  v.geometry.image_id1 = 1;
  v.geometry.image_id2 = 2;
  v.geometry.E = Skew(rel.translation.normalized()) * rel.rotation.toRotationMatrix();
  return v;
}

void ExpectPose(const TwoViews& v, const ImagePair& pair) {
  const Rigid3d rel = v.pose2 * v.pose1.Inverse();
  // A 0.2 m baseline at 0.4 m with 0.1 px noise: single-pair rotations come out within ~0.1 deg.
  EXPECT_LT(RotationAngleDeg(pair.rotation.transpose() * rel.rotation.toRotationMatrix()), 0.2);
  EXPECT_GT(pair.direction.dot(rel.translation.normalized()), std::cos(M_PI / 180));
  EXPECT_GT(pair.inliers.size(), 0.95 * v.geometry.inliers.size());
}

TEST(RelativePose, FromEssentialMatrix) {
  const TwoViews v = MakeTwoViews(1, false);
  ImagePair pair;
  ASSERT_TRUE(EstimateRelativePose(v.geometry, v.camera, v.camera, v.kp1, v.kp2, {}, &pair));
  ExpectPose(v, pair);
}

TEST(RelativePose, FromFundamentalMatrixAndFocalPrior) {
  TwoViews v = MakeTwoViews(2, false);
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  k << 1200, 0, 800, 0, 1200, 600, 0, 0, 1;
  v.geometry.F = k.inverse().transpose() * v.geometry.E * k.inverse();
  v.geometry.E.setZero();
  ImagePair pair;
  ASSERT_TRUE(EstimateRelativePose(v.geometry, v.camera, v.camera, v.kp1, v.kp2, {}, &pair));
  ExpectPose(v, pair);
}

TEST(RelativePose, MostlyPlanarScene) {
  const TwoViews v = MakeTwoViews(3, true);
  ImagePair pair;
  ASSERT_TRUE(EstimateRelativePose(v.geometry, v.camera, v.camera, v.kp1, v.kp2, {}, &pair));
  ExpectPose(v, pair);
}

TEST(RelativePose, TooFewInliers) {
  TwoViews v = MakeTwoViews(4, false);
  v.geometry.inliers.resize(10);
  ImagePair pair;
  EXPECT_FALSE(EstimateRelativePose(v.geometry, v.camera, v.camera, v.kp1, v.kp2, {}, &pair));
}

}  // namespace
}  // namespace handrig
