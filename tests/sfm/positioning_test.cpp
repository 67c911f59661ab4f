#include "handrig/sfm/positioning.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "handrig/geometry/camera.h"
#include "handrig/geometry/sim3.h"

namespace handrig {
namespace {

TEST(GlobalPositioning, RecoversSceneUpToSimilarity) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uniform(-1, 1);
  // 30 cameras on a hemisphere of radius 0.4 m looking at a 0.2 m cloud of 400 points.
  std::map<uint32_t, Rigid3d> cameras;
  for (int i = 0; i < 30; ++i) {
    const double azimuth = 2 * M_PI * i / 30, elevation = 0.4 + 0.6 * (i % 3) / 3.0;
    const Eigen::Vector3d eye =
        0.4 * Eigen::Vector3d(std::cos(azimuth) * std::cos(elevation),
                              std::sin(azimuth) * std::cos(elevation), std::sin(elevation));
    cameras[i + 1] = LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  }
  std::vector<Eigen::Vector3d> points;
  std::vector<BearingTrack> tracks;
  for (int k = 0; k < 400; ++k) {
    const Eigen::Vector3d x = 0.1 * Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng));
    BearingTrack t;
    for (const auto& [id, pose] : cameras) {
      if (uniform(rng) > -0.3) continue;  // each point seen by about a third of the cameras
      Eigen::Vector3d ray = (pose * x).normalized();
      ray += 0.0005 * Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng));  // ~0.03 deg noise
      t.views.emplace_back(id, ray.normalized());
    }
    points.push_back(x);
    tracks.push_back(t);
  }
  std::map<uint32_t, Eigen::Matrix3d> rotations;
  for (const auto& [id, pose] : cameras) rotations[id] = pose.rotation.toRotationMatrix();

  const GlobalPositioningResult result = SolveGlobalPositions(rotations, tracks, {});
  ASSERT_TRUE(result.usable);
  ASSERT_EQ(result.centres.size(), cameras.size());
  std::vector<Eigen::Vector3d> est, truth;
  for (const auto& [id, pose] : cameras) {
    est.push_back(result.centres.at(id));
    truth.push_back(CameraCenter(pose));
  }
  const auto sim3 = EstimateSim3Umeyama(est, truth);
  ASSERT_TRUE(sim3.has_value());
  double worst_centre = 0, worst_point = 0;
  for (size_t i = 0; i < est.size(); ++i)
    worst_centre = std::max(worst_centre, (sim3->Apply(est[i]) - truth[i]).norm());
  for (size_t k = 0; k < points.size(); ++k)
    worst_point = std::max(worst_point, (sim3->Apply(result.points[k]) - points[k]).norm());
  // Scene radius 0.4 m; the noise alone moves centres by well under a millimetre.
  EXPECT_LT(worst_centre, 0.002);
  EXPECT_LT(worst_point, 0.002);
  // The rotation of the alignment must be (near) the identity: the rotations were given.
  EXPECT_LT(Eigen::AngleAxisd(sim3->rotation).angle(), 0.01);
}

TEST(GlobalPositioning, NoTracksIsNotUsable) {
  const GlobalPositioningResult result =
      SolveGlobalPositions({{1, Eigen::Matrix3d::Identity()}}, {}, {});
  EXPECT_FALSE(result.usable);
}

}  // namespace
}  // namespace handrig
