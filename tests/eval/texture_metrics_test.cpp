#include "handrig/eval/texture_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"

namespace handrig {
namespace {

// A quad at depth 2 filling exactly the view of a pinhole camera, its UVs the image corners: the
// re-rendering must reproduce the atlas texel for texel.
struct Quad {
  Camera camera = MakeCamera(CameraModel::kPinhole, 64, 48, 40, {32, 24});
  TexturedMesh mesh;
  Quad() {
    const float z = 2, hx = z * 32 / 40.0f, hy = z * 24 / 40.0f;
    mesh.vertices = {{-hx, -hy, z}, {hx, -hy, z}, {hx, hy, z}, {-hx, hy, z}};
    mesh.faces = {{0, 2, 1}, {0, 3, 2}};
    const Eigen::Vector2f uv[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (const auto& f : mesh.faces)
      for (int k = 0; k < 3; ++k) mesh.corner_uvs.push_back(uv[f[k]]);
    mesh.atlas = cv::Mat(48, 64, CV_8UC3);
    cv::randu(mesh.atlas, 0, 255);
  }
};

TEST(RenderTexturedMesh, AFullViewQuadReproducesItsAtlas) {
  const Quad q;
  const RayCaster caster(q.mesh.vertices, q.mesh.faces);
  cv::Mat covered;
  const cv::Mat image = RenderTexturedMesh(q.mesh, caster, q.camera, Rigid3d{}, {}, &covered);
  EXPECT_EQ(cv::countNonZero(covered), 64 * 48);
  cv::Mat diff;
  cv::absdiff(image, q.mesh.atlas, diff);
  double worst = 0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
  EXPECT_LE(worst, 1);
  const ViewTextureScore s = ScoreView(q.mesh.atlas, image, covered, covered);
  EXPECT_GT(s.psnr_db, 45);
  EXPECT_NEAR(s.coverage, 1, 1e-12);
}

TEST(RenderTexturedMesh, RegionLimitsTheRaysAndCoverageCountsHandPixels) {
  const Quad q;
  const RayCaster caster(q.mesh.vertices, q.mesh.faces);
  cv::Mat region(48, 64, CV_8UC1, cv::Scalar(0));
  region(cv::Rect(0, 0, 32, 48)).setTo(255);
  cv::Mat covered;
  const cv::Mat image = RenderTexturedMesh(q.mesh, caster, q.camera, Rigid3d{}, region, &covered);
  EXPECT_EQ(cv::countNonZero(covered), 32 * 48);
  cv::Mat hand(48, 64, CV_8UC1, cv::Scalar(255));
  const ViewTextureScore s = ScoreView(q.mesh.atlas, image, covered, hand);
  EXPECT_NEAR(s.coverage, 0.5, 1e-12);
  // A wrong texture scores low.
  cv::Mat other(48, 64, CV_8UC3);
  cv::randu(other, 0, 255);
  EXPECT_LT(ScoreView(other, image, covered, hand).psnr_db, 15);
}

TEST(ScoreView, SilhouettePixelsAreNotScored) {
  const Quad q;
  cv::Mat hand(48, 64, CV_8UC1, cv::Scalar(0));
  const cv::Rect box(10, 8, 30, 20);
  hand(box).setTo(255);
  cv::Mat rendered = q.mesh.atlas.clone(), covered = hand.clone();
  // The rim of the hand region is wrong (as a mixed hand/background pixel of a photo would be).
  cv::rectangle(rendered, box, cv::Scalar(0, 0, 255), 1);
  const ViewTextureScore s = ScoreView(q.mesh.atlas, rendered, covered, hand);
  EXPECT_EQ(s.hand_pixels, 28 * 18);
  EXPECT_TRUE(std::isinf(s.psnr_db)) << s.psnr_db;
  EXPECT_NEAR(s.coverage, 1, 1e-12);
  // One pixel farther in counts.
  cv::rectangle(rendered, cv::Rect(11, 9, 28, 18), cv::Scalar(0, 0, 255), 1);
  EXPECT_LT(ScoreView(q.mesh.atlas, rendered, covered, hand).psnr_db, 25);
}

TEST(TextureScoresToJson, HeldOutViewsSeparately) {
  std::vector<ViewTextureScore> scores = {{"a", false, 30, 0.9, 1, 10},
                                          {"b", false, 34, 0.8, 0.5, 10},
                                          {"c", false, 32, 0.7, 1, 10},
                                          {"d", true, 28, 0.6, 1, 10}};
  const nlohmann::json j = TextureScoresToJson(scores);
  EXPECT_EQ(j["views_evaluated"], 3);
  EXPECT_DOUBLE_EQ(j["psnr_db_median"].get<double>(), 32);
  EXPECT_DOUBLE_EQ(j["psnr_db_min"].get<double>(), 30);
  EXPECT_NEAR(j["ssim_mean"].get<double>(), 0.8, 1e-12);
  EXPECT_EQ(j["held_out"]["views"], 1);
  EXPECT_DOUBLE_EQ(j["held_out"]["psnr_db_median"].get<double>(), 28);
  EXPECT_EQ(j["per_view"].size(), 4u);
}

TEST(ReadCornerUvsFile, ReadsTheFormatAndRejectsOthers) {
  const auto dir = std::filesystem::temp_directory_path() / "handrig_uv_test";
  std::filesystem::create_directories(dir);
  std::string bytes = "HRUV";
  const uint32_t version = 1;
  const uint64_t faces = 1;
  bytes.append(reinterpret_cast<const char*>(&version), 4);
  bytes.append(reinterpret_cast<const char*>(&faces), 8);
  const float uv[6] = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f};
  bytes.append(reinterpret_cast<const char*>(uv), sizeof(uv));
  WriteFileAtomic(dir / "uv.bin", bytes);
  const auto uvs = ReadCornerUvsFile(dir / "uv.bin");
  ASSERT_EQ(uvs.size(), 3u);
  EXPECT_EQ(uvs[2], Eigen::Vector2f(0.5f, 0.6f));
  WriteFileAtomic(dir / "bad.bin", bytes.substr(0, bytes.size() - 1));
  EXPECT_THROW(ReadCornerUvsFile(dir / "bad.bin"), Error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace handrig
