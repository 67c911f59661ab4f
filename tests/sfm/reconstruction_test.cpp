#include "handrig/sfm/reconstruction.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "handrig/sfm/global_mapper.h"

namespace handrig {
namespace {

// Eight cameras on a ring around 300 points; image 8 is left out of the reconstruction. Its
// keypoints are the true projections, except `decoy_fraction` of them, which are where a camera
// moved by `decoy_offset` would see the points (a repeated texture's copy), and
// `outlier_fraction`, which are anywhere.
struct Scene {
  std::map<uint32_t, DbImage> images;
  std::vector<Track> tracks;
  Reconstruction recon;
  Rigid3d truth8;
};

Scene MakeScene(double decoy_fraction, double outlier_fraction, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1, 1), unit(0, 1);
  std::normal_distribution<double> noise(0, 0.3);
  Scene s;
  Camera camera = MakeCamera(CameraModel::kSimpleRadial, 1200, 900, 1000, {600, 450});
  camera.id = 1;
  s.recon.cameras[1] = camera;
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 300; ++k)
    points.emplace_back(0.08 * uniform(rng), 0.08 * uniform(rng), 0.03 * uniform(rng));
  std::map<uint32_t, Rigid3d> poses;
  for (uint32_t id = 1; id <= 8; ++id) {
    const double a = 2 * M_PI * id / 8;
    const Eigen::Vector3d eye(0.3 * std::cos(a), 0.3 * std::sin(a), 0.2);
    poses[id] = LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  }
  s.truth8 = poses[8];
  Rigid3d decoy = poses[8];
  decoy.translation -= decoy.rotation * Eigen::Vector3d(0.03, -0.02, 0);  // centre moved
  for (uint32_t id = 1; id <= 8; ++id) {
    DbImage& image = s.images[id];
    image.image_id = id;
    image.camera_id = 1;
    for (const Eigen::Vector3d& x : points) {
      Eigen::Vector2d p;
      const double r = unit(rng);
      if (id == 8 && r < outlier_fraction) {
        p = {1200 * unit(rng), 900 * unit(rng)};
      } else {
        const Rigid3d& pose = id == 8 && r < outlier_fraction + decoy_fraction ? decoy : poses[id];
        EXPECT_TRUE(ProjectWorldPoint(camera, pose, x, &p));
        p += Eigen::Vector2d(noise(rng), noise(rng));
      }
      image.keypoints.push_back(p);
    }
  }
  s.recon.images = &s.images;
  for (uint32_t k = 0; k < points.size(); ++k) {
    Track track;
    for (uint32_t id = 1; id <= 8; ++id) track.push_back({id, k});
    s.tracks.push_back(track);
    SfmPoint point;
    point.xyz = points[k];
    point.track.assign(track.begin(), track.end() - 1);  // image 8 is not registered
    s.recon.points.push_back(point);
  }
  for (uint32_t id = 1; id <= 7; ++id) s.recon.poses[id] = poses[id];
  return s;
}

TEST(LocaliseWithKnownRotation, FindsTheCentreDespiteOutliersAndARepeatedTexturesDecoy) {
  Scene s = MakeScene(0.3, 0.2, 1);
  const Eigen::Matrix3d rotation = s.truth8.rotation.toRotationMatrix();
  const int inliers = LocaliseWithKnownRotation(s.tracks, 8, rotation, {}, &s.recon);
  ASSERT_TRUE(s.recon.poses.count(8));
  EXPECT_GT(inliers, 0.4 * 300);
  EXPECT_LT(inliers, 0.6 * 300);  // neither the decoy's nor the outliers
  EXPECT_LT((CameraCenter(s.recon.poses.at(8)) - CameraCenter(s.truth8)).norm(), 2e-4);
  EXPECT_LT(s.recon.poses.at(8).rotation.angularDistance(s.truth8.rotation), 1e-12);
}

TEST(LocaliseWithKnownRotation, TooFewAgreeingPointsLeavesTheImageUnregistered) {
  Scene s = MakeScene(0, 0.97, 2);
  LocalisationOptions options;
  options.min_inliers = 20;
  LocaliseWithKnownRotation(s.tracks, 8, s.truth8.rotation.toRotationMatrix(), options, &s.recon);
  EXPECT_FALSE(s.recon.poses.count(8));
}

// An image the positioning put on the far side of the scene, looking away from it (a 20-view
// 4032 x 3024 spread capture, seed 5: the adjustment started at a cost of 5e17): the 100 points
// it observes are behind it, the adjustment filters all its observations and drops it; it is
// placed again with its averaged rotation, where its correspondences with the other images'
// points agree.
TEST(RefineReconstruction, AnImageLeftWithTooFewPointsIsPlacedAgain) {
  Scene s = MakeScene(0, 0, 3);
  for (int k = 0; k < 100; ++k) s.recon.points[k].track = s.tracks[k];
  Rigid3d far_off = s.truth8;
  far_off.translation = far_off.rotation * CameraCenter(s.truth8);  // centre at minus the true one
  s.recon.poses[8] = far_off;
  std::map<uint32_t, Eigen::Matrix3d> rotations;
  for (const auto& [id, pose] : s.recon.poses) rotations[id] = pose.rotation.toRotationMatrix();
  GlobalMapperSummary summary;
  RefineReconstruction(s.tracks, rotations, {}, false, &s.recon, &summary);
  EXPECT_EQ(summary.weak_images, 1);
  EXPECT_EQ(summary.relocalised_images, 1);
  ASSERT_TRUE(s.recon.poses.count(8));
  EXPECT_LT((CameraCenter(s.recon.poses.at(8)) - CameraCenter(s.truth8)).norm(), 1e-3);
}

}  // namespace
}  // namespace handrig
