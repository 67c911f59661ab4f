#include "handrig/sfm/database.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "handrig/core/error.h"

namespace handrig {
namespace {

std::filesystem::path TempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("handrig_sfm_" + name);
}

TEST(MatchDatabase, RoundTrip) {
  MatchDatabase data;
  Camera camera;
  camera.id = 1;
  camera.model = CameraModel::kSimpleRadial;
  camera.width = 1600;
  camera.height = 1200;
  camera.params = {1200.5, 800, 600, 0.01};
  data.cameras[1] = camera;
  data.prior_focal[1] = true;
  data.images[1] = {1, 1, "a.jpg", {{10.5, 20.25}, {30, 40}, {50, 60}}};
  data.images[2] = {2, 1, "b.jpg", {{11.5, 21.25}, {31, 41}}};
  data.images[7] = {7, 1, "c.jpg", {}};
  DbTwoViewGeometry g;
  g.image_id1 = 1;
  g.image_id2 = 2;
  g.config = TwoViewConfig::kUncalibrated;
  g.F << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  g.E << 0, -1, 0, 1, 0, 0, 0, 0, 0;
  g.H = Eigen::Matrix3d::Identity();
  g.inliers = {{0, 1}, {2, 0}};
  data.pairs.push_back(g);

  SiftDescriptors descriptors(2, 128);
  for (int k = 0; k < 128; ++k)
    descriptors(0, k) = static_cast<uint8_t>(k), descriptors(1, k) = static_cast<uint8_t>(255 - k);

  const auto path = TempPath("roundtrip.db");
  WriteMatchDatabase(path, data);
  WriteSiftDescriptors(path, {{2, descriptors}});
  const MatchDatabase read = ReadMatchDatabase(path);
  const std::map<uint32_t, SiftDescriptors> read_descriptors = ReadSiftDescriptors(path);
  std::filesystem::remove(path);

  ASSERT_EQ(read.cameras.size(), 1u);
  EXPECT_EQ(read.cameras.at(1).model, CameraModel::kSimpleRadial);
  EXPECT_EQ(read.cameras.at(1).width, 1600);
  EXPECT_EQ(read.cameras.at(1).params, camera.params);
  EXPECT_TRUE(read.prior_focal.at(1));
  ASSERT_EQ(read.images.size(), 3u);
  EXPECT_EQ(read.images.at(2).name, "b.jpg");
  ASSERT_EQ(read.images.at(1).keypoints.size(), 3u);
  EXPECT_DOUBLE_EQ(read.images.at(1).keypoints[0].x(), 10.5);
  EXPECT_DOUBLE_EQ(read.images.at(1).keypoints[0].y(), 20.25);
  EXPECT_TRUE(read.images.at(7).keypoints.empty());
  ASSERT_EQ(read.pairs.size(), 1u);
  const DbTwoViewGeometry& r = read.pairs[0];
  EXPECT_EQ(r.image_id1, 1u);
  EXPECT_EQ(r.image_id2, 2u);
  EXPECT_EQ(r.config, TwoViewConfig::kUncalibrated);
  EXPECT_EQ(r.F, g.F);
  EXPECT_EQ(r.E, g.E);
  EXPECT_EQ(r.inliers, g.inliers);
  ASSERT_EQ(read_descriptors.size(), 1u);  // images without descriptors have none
  EXPECT_EQ(read_descriptors.at(2), descriptors);
}

TEST(MatchDatabase, PairIdIsColmaps) {
  EXPECT_EQ(PairId(1, 2), 2147483647LL + 2);
  EXPECT_EQ(PairId(2, 1), PairId(1, 2));
  EXPECT_EQ(ImageIdsOfPair(PairId(5, 3)), std::make_pair(3u, 5u));
}

TEST(MatchDatabase, MissingFileIsAnError) {
  EXPECT_THROW(ReadMatchDatabase(TempPath("does_not_exist.db")), Error);
}

TEST(MatchDatabase, MatchToMissingKeypointIsAnError) {
  MatchDatabase data;
  data.cameras[1] = {1, CameraModel::kSimplePinhole, 100, 100, {100, 50, 50}};
  data.images[1] = {1, 1, "a.jpg", {{1, 1}}};
  data.images[2] = {2, 1, "b.jpg", {{1, 1}}};
  DbTwoViewGeometry g;
  g.image_id1 = 1;
  g.image_id2 = 2;
  g.inliers = {{0, 5}};
  data.pairs.push_back(g);
  const auto path = TempPath("bad.db");
  WriteMatchDatabase(path, data);
  EXPECT_THROW(ReadMatchDatabase(path), Error);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace handrig
