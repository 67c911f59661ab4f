#include "handrig/eval/sfm_metrics.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "handrig/core/error.h"

namespace handrig {
namespace {

Sim3 RecFromGt() {
  Sim3 sim3;
  sim3.scale = 0.37;
  sim3.rotation =
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, 1, -0.4).normalized()).toRotationMatrix();
  sim3.translation = {1.5, -0.2, 0.7};
  return sim3;
}

// n cameras on a shell of radius 0.3-0.5 m around the origin, looking at it.
SparseModel GtModel(int n, uint64_t seed) {
  SparseModel model;
  model.cameras[1] = Camera{1, CameraModel::kPinhole, 640, 480, {500, 500, 320, 240}};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), radius(0.3, 0.5);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d dir(u(rng), u(rng), std::abs(u(rng)) + 0.3);
    const Rigid3d pose = LookAt(radius(rng) * dir.normalized(), Eigen::Vector3d::Zero(), {0, 0, 1});
    Image image;
    image.id = i + 1;
    image.camera_id = 1;
    image.name = "view_" + std::to_string(i) + ".png";
    image.cam_from_world_rotation = pose.rotation;
    image.cam_from_world_translation = pose.translation;
    model.images[image.id] = image;
  }
  return model;
}

// The GT model seen in another frame (rec_from_gt), the images renamed to .jpg and renumbered.
SparseModel Reconstruction(const SparseModel& gt, const Sim3& rec_from_gt) {
  SparseModel rec;
  rec.cameras = gt.cameras;
  for (const auto& [id, image] : gt.images) {
    Image r = image;
    r.id = id + 100;
    r.name = "sub/" + image.name.substr(0, image.name.size() - 4) + ".jpg";
    const Rigid3d pose = TransformCamFromWorld(
        rec_from_gt, {image.cam_from_world_rotation, image.cam_from_world_translation});
    r.cam_from_world_rotation = pose.rotation;
    r.cam_from_world_translation = pose.translation;
    rec.images[r.id] = r;
  }
  return rec;
}

void MoveCentre(Image* image, const Eigen::Vector3d& centre) {
  image->cam_from_world_translation = -(image->cam_from_world_rotation * centre);
}

TEST(MatchImagesByStem, MatchesByStemAndSkipsAmbiguousNames) {
  SparseModel gt = GtModel(4, 1);
  SparseModel rec = Reconstruction(gt, RecFromGt());
  rec.images.erase(103);                 // view_2 not registered
  rec.images[200] = rec.images.at(104);  // view_3 twice: ambiguous
  rec.images[200].id = 200;
  const std::vector<ImagePair> pairs = MatchImagesByStem(rec, gt);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].gt_image_id, 1u);
  EXPECT_EQ(pairs[0].rec_image_id, 101u);
  EXPECT_EQ(pairs[1].gt_image_id, 2u);
  EXPECT_EQ(ImageStem("dense/images/IMG_1.jpg"), "IMG_1");
}

TEST(SfmMetrics, PerfectReconstructionUnderASimilarityHasZeroError) {
  const SparseModel gt = GtModel(20, 2);
  const SparseModel rec = Reconstruction(gt, RecFromGt());
  const Alignment alignment = AlignToGroundTruth(rec, gt);
  EXPECT_EQ(alignment.num_inliers, 20);
  EXPECT_NEAR(alignment.gt_from_rec.scale, 1 / 0.37, 1e-9);
  const SfmMetrics m = ComputeSfmMetrics(rec, gt, alignment);
  EXPECT_EQ(m.registered_images, 20);
  EXPECT_EQ(m.registered_fraction, 1);
  EXPECT_LT(m.rotation_error_deg.max, 1e-6);
  EXPECT_LT(m.centre_error_m.max, 1e-9);
}

// Gaussian noise of sigma per coordinate on the centres: the error norm follows a Maxwell
// distribution with median 1.5382 sigma, shrunk by the 7 parameters the alignment absorbs
// (sqrt(1 - 7 / 3n)).
TEST(SfmMetrics, KnownCentreNoiseGivesTheExpectedCentreError) {
  const int n = 80;
  const double sigma = 0.001;
  const SparseModel gt = GtModel(n, 3);
  SparseModel noisy_gt = gt;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0, sigma);
  for (auto& [id, image] : noisy_gt.images) {
    MoveCentre(&image, image.CameraCenter() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  const SparseModel rec = Reconstruction(noisy_gt, RecFromGt());
  const Alignment alignment = AlignToGroundTruth(rec, gt);
  EXPECT_EQ(alignment.num_inliers, n);
  const SfmMetrics m = ComputeSfmMetrics(rec, gt, alignment);
  const double expected_median = 1.5382 * sigma * std::sqrt(1 - 7.0 / (3 * n));
  EXPECT_NEAR(m.centre_error_m.median, expected_median, 0.15 * expected_median);
  EXPECT_LT(m.centre_error_m.max, 5 * sigma);
  EXPECT_LT(m.rotation_error_deg.max, 0.1);  // only the alignment's rotation error
  const nlohmann::json json = ToJson(m);
  EXPECT_NEAR(json["centre_error_mm"]["median_mm"].get<double>(), m.centre_error_m.median * 1e3,
              1e-12);
}

TEST(SfmMetrics, MisplacedCamerasAreAlignmentOutliersButCountInTheErrors) {
  const SparseModel gt = GtModel(30, 5);
  SparseModel moved = gt;
  for (uint32_t id : {1u, 4u, 9u})
    MoveCentre(&moved.images[id], moved.images[id].CameraCenter() + Eigen::Vector3d(0.1, 0, 0));
  const SparseModel rec = Reconstruction(moved, RecFromGt());
  const Alignment alignment = AlignToGroundTruth(rec, gt);
  EXPECT_EQ(alignment.num_inliers, 27);
  EXPECT_NEAR(alignment.gt_from_rec.scale, 1 / 0.37, 1e-9);
  const SfmMetrics m = ComputeSfmMetrics(rec, gt, alignment);
  EXPECT_NEAR(m.centre_error_m.max, 0.1, 1e-9);
  EXPECT_LT(m.centre_error_m.median, 1e-9);
}

// Views on rings as handrig synth places them: ring after ring, each in azimuth order from a
// random start with jittered spacing and elevation, looking at a point near the origin. `arc_deg`
// < 360 makes a ring an arc.
SparseModel RingModel(const std::vector<std::pair<int, double>>& rings, double arc_deg,
                      uint64_t seed) {
  SparseModel model;
  model.cameras[1] = Camera{1, CameraModel::kPinhole, 640, 480, {500, 500, 320, 240}};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  int index = 0;
  for (const auto& [views, elevation_deg] : rings) {
    const double start = 180 * u(rng);
    for (int k = 0; k < views; ++k, ++index) {
      const double azimuth = (start + arc_deg / views * (k + 0.3 * u(rng))) * M_PI / 180;
      const double elevation = (elevation_deg + 4 * u(rng)) * M_PI / 180;
      const double distance = 0.35 + 0.05 * u(rng);
      const Eigen::Vector3d eye =
          distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                     std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
      const Eigen::Vector3d aim(0.015 * u(rng), 0.015 * u(rng), 0.02);
      const Rigid3d pose = LookAt(eye, aim, {0, 0, 1});
      Image image;
      image.id = index + 1;
      image.camera_id = 1;
      char name[32];
      std::snprintf(name, sizeof(name), "view_%03d.jpg", index);
      image.name = name;
      image.cam_from_world_rotation = pose.rotation;
      image.cam_from_world_translation = pose.translation;
      model.images[image.id] = image;
    }
  }
  return model;
}

TEST(FindCameraRings, FindsSynthsRingsInCaptureOrder) {
  const SparseModel gt = RingModel({{11, 30}, {8, 50}, {5, 70}}, 360, 7);
  const std::vector<CameraRing> rings = FindCameraRings(gt);
  ASSERT_EQ(rings.size(), 3u);
  EXPECT_EQ(rings[0].gt_image_ids.size(), 11u);
  EXPECT_EQ(rings[1].gt_image_ids.size(), 8u);
  EXPECT_EQ(rings[2].gt_image_ids.size(), 5u);
  EXPECT_EQ(rings[1].gt_image_ids.front(), 12u);
  EXPECT_EQ(rings[1].gt_image_ids.back(), 19u);
}

TEST(FindCameraRings, AnArcIsNoRing) {
  EXPECT_TRUE(FindCameraRings(RingModel({{12, 35}, {8, 60}}, 250, 8)).empty());
  EXPECT_EQ(FindCameraRings(RingModel({{12, 35}, {8, 60}}, 360, 8)).size(), 2u);
}

// The last view of the first ring placed 3 mm off: its ring's closure error is 3 mm, the other
// ring's stays near zero (the alignment, which keeps the moved view as an inlier, spreads a
// little of the offset over every view).
TEST(SfmMetrics, RingClosureReportsTheFirstAndLastViewsOfEachRing) {
  const SparseModel gt = RingModel({{15, 35}, {9, 60}}, 360, 9);
  SparseModel moved = gt;
  MoveCentre(&moved.images[15], moved.images[15].CameraCenter() + Eigen::Vector3d(0, 0.003, 0));
  const SparseModel rec = Reconstruction(moved, RecFromGt());
  const Alignment alignment = AlignToGroundTruth(rec, gt);
  const SfmMetrics m = ComputeSfmMetrics(rec, gt, alignment);
  ASSERT_EQ(m.rings.size(), 2u);
  EXPECT_EQ(m.rings[0].first_image, "view_000.jpg");
  EXPECT_EQ(m.rings[0].last_image, "view_014.jpg");
  EXPECT_EQ(m.rings[0].views, 15);
  EXPECT_NEAR(m.rings[0].last_centre_error_m.value(), 0.003, 5e-4);
  EXPECT_LT(m.rings[0].first_centre_error_m.value(), 5e-4);
  EXPECT_LT(m.rings[1].last_centre_error_m.value(), 5e-4);
  ASSERT_TRUE(m.max_ring_closure_error_m);
  EXPECT_NEAR(*m.max_ring_closure_error_m, 0.003, 5e-4);
  const nlohmann::json json = ToJson(m)["ring_closure"];
  EXPECT_NEAR(json["max_centre_error_mm"].get<double>(), 3, 0.5);
  EXPECT_EQ(json["rings"][1]["first_image"], "view_015.jpg");
  EXPECT_EQ(json["unregistered_views"], 0);
}

TEST(SfmMetrics, AnUnregisteredRingEndLeavesNoClosureError) {
  const SparseModel gt = RingModel({{15, 35}, {9, 60}}, 360, 10);
  SparseModel rec = Reconstruction(gt, RecFromGt());
  rec.images.erase(100 + 24);  // view_023, the second ring's last view
  const SfmMetrics m = ComputeSfmMetrics(rec, gt, AlignToGroundTruth(rec, gt));
  ASSERT_EQ(m.rings.size(), 2u);
  EXPECT_FALSE(m.rings[1].last_centre_error_m);
  EXPECT_EQ(m.closure_unregistered_views, 1);
  EXPECT_FALSE(m.max_ring_closure_error_m);
  EXPECT_TRUE(ToJson(m)["ring_closure"]["max_centre_error_mm"].is_null());
}

TEST(AlignToGroundTruth, FewerThanThreeMatchesIsAnError) {
  const SparseModel gt = GtModel(5, 6);
  SparseModel rec = Reconstruction(gt, RecFromGt());
  rec.images.erase(101);
  rec.images.erase(102);
  rec.images.erase(103);
  EXPECT_THROW(AlignToGroundTruth(rec, gt), Error);
}

}  // namespace
}  // namespace handrig
