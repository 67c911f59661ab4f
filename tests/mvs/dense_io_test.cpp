#include "handrig/mvs/dense_io.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "handrig/io/image.h"
#include "synthetic_scene.h"

namespace handrig {
namespace {
namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(DenseIo, WritesColmapLayoutAndConfigs) {
  const fs::path dir = fs::temp_directory_path() / "handrig_mvs_dense_io_test";
  fs::remove_all(dir);
  MvsViewResult r;
  r.kind = MapKind::kGeometric;
  r.name = "a.jpg";
  r.depth = FloatMap::Filled(4, 3, 1, 0);
  r.depth.at(1, 2) = 0.5f;
  r.normal = FloatMap::Filled(4, 3, 3, 0);
  r.normal.at(1, 2, 2) = -1;
  WriteViewMaps(dir, r);
  const FloatMap d = ReadColmapMap(dir / "depth_maps" / "a.jpg.geometric.bin");
  EXPECT_EQ(d.width, 4);
  EXPECT_EQ(d.at(1, 2), 0.5f);
  EXPECT_EQ(ReadColmapMap(dir / "normal_maps" / "a.jpg.geometric.bin").at(1, 2, 2), -1);

  MvsSummary summary;
  summary.views.push_back({"a.jpg", {"b.jpg", "c.jpg"}, true});
  summary.views.push_back({"b.jpg", {}, true});
  summary.views.push_back({"c.jpg", {"a.jpg"}, false});
  WriteStereoConfigs(dir, summary);
  EXPECT_EQ(Slurp(dir / "patch-match.cfg"),
            "a.jpg\nb.jpg, c.jpg\nb.jpg\n__auto__, 20\nc.jpg\na.jpg\n");
  EXPECT_EQ(Slurp(dir / "fusion.cfg"), "a.jpg\nb.jpg\n");
  fs::remove_all(dir);
}

TEST(DenseIo, LoadsAWorkspaceAndSkipsMissingImages) {
  const fs::path dir = fs::temp_directory_path() / "handrig_mvs_load_test";
  fs::remove_all(dir);
  SparseModel model;
  model.cameras[1] = Camera{1, CameraModel::kPinhole, 8, 6, {10, 10, 4, 3}};
  for (uint32_t id : {1u, 2u}) {
    Image im;
    im.id = id;
    im.camera_id = 1;
    im.name = "im" + std::to_string(id) + ".jpg";
    model.images[id] = im;
  }
  WriteSparseModelBinary(dir / "sparse", model);
  fs::create_directories(dir / "images");
  WriteJpeg(dir / "images" / "im1.jpg", cv::Mat(6, 8, CV_8UC3, cv::Scalar(255, 255, 255)), 95);
  const DenseScene scene = LoadDenseScene(dir);
  ASSERT_EQ(scene.views.size(), 2u);
  EXPECT_EQ(scene.views[0].grey.type(), CV_32FC1);
  EXPECT_NEAR(scene.views[0].grey.at<float>(2, 3), 1, 0.01);
  EXPECT_TRUE(scene.views[1].grey.empty());
  model.cameras[1].model = CameraModel::kSimpleRadial;
  model.cameras[1].params = {10, 4, 3, 0.1};
  WriteSparseModelBinary(dir / "sparse", model);
  EXPECT_THROW(LoadDenseScene(dir), Error);
  fs::remove_all(dir);
}

// The real client: stock `colmap stereo_fusion` reads our maps and configs.
TEST(DenseIo, ColmapStereoFusionAcceptsTheMaps) {
  if (std::system("colmap -h > /dev/null 2>&1") != 0) GTEST_SKIP() << "colmap not installed";
  const fs::path dir = fs::temp_directory_path() / "handrig_mvs_fusion_test";
  fs::remove_all(dir);
  test::Surface plane;
  plane.normal = Eigen::Vector3d(0.2, -0.1, -1).normalized();
  const auto s = test::MakeScene(plane, 3, 10);
  WriteSparseModelBinary(dir / "sparse", s.scene.sparse);
  fs::create_directories(dir / "images");
  for (const DenseView& v : s.scene.views) {
    cv::Mat grey8, bgr;
    v.grey.convertTo(grey8, CV_8UC1, 255);
    cv::cvtColor(grey8, bgr, cv::COLOR_GRAY2BGR);
    cv::imwrite((dir / "images" / v.name).string(), bgr);
  }
  MvsOptions options;
  options.num_source_views = 2;
  options.num_best_views = 2;
  const MvsSummary summary =
      RunMvs(s.scene, options, [&](const MvsViewResult& r) { WriteViewMaps(dir / "stereo", r); });
  WriteStereoConfigs(dir / "stereo", summary);
  const std::string cmd = "colmap stereo_fusion --workspace_path " + dir.string() +
                          " --input_type geometric --output_path " + (dir / "fused.ply").string() +
                          " > " + (dir / "fusion.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << Slurp(dir / "fusion.log");
  const std::string ply = Slurp(dir / "fused.ply");
  const size_t at = ply.find("element vertex ");
  ASSERT_NE(at, std::string::npos);
  EXPECT_GT(std::stoi(ply.substr(at + 15)), 1500);  // 3 x 160 x 120 px, >= 5 px per point
  fs::remove_all(dir);
}

// A skin-coloured patch with faint creases (fainter than the margin) and a white highlight,
// beside newspaper-like grey texture: the highlight goes, the creases beside it and the grey
// texture stay.
TEST(SpecularLayer, IsAWhiteHighlightOnSkinAndNotTheTexture) {
  const int size = 160;
  cv::Mat image(size, 2 * size, CV_8UC3);
  cv::Mat highlight = cv::Mat::zeros(size, size, CV_32F);
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) {
      const double crease = (r % 8 < 2) ? 8 : 0;  // a faint line every 8 rows
      const double dr = r - 80, dc = c - 80;
      highlight.at<float>(r, c) = static_cast<float>(60 * std::exp(-(dr * dr + dc * dc) / 50));
      const double s = highlight.at<float>(r, c);
      image.at<cv::Vec3b>(r, c) = cv::Vec3b(cv::saturate_cast<uint8_t>(60 - crease + s),
                                            cv::saturate_cast<uint8_t>(90 - crease + s),
                                            cv::saturate_cast<uint8_t>(150 - crease + s));
      const uint8_t paper = ((r / 3 + c / 5) % 4 == 0) ? 40 : 220;  // grey print on paper
      image.at<cv::Vec3b>(r, size + c) = cv::Vec3b(paper, paper, paper);
    }
  const cv::Mat layer = SpecularLayer(image, 10, 12, 0.15);
  ASSERT_EQ(layer.type(), CV_32FC1);
  double worst_residual = 0, worst_skin_change = 0, worst_paper_change = 0;
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) {
      const double red = image.at<cv::Vec3b>(r, c)[2] - layer.at<float>(r, c);
      const double s = highlight.at<float>(r, c);
      // What remains of the highlight: at most the margin over the skin's level (a crease
      // inside the highlight goes with it).
      if (s > 20) worst_residual = std::max(worst_residual, red - 150);
      if (s < 0.5)  // away from it the skin, creases included, is untouched
        worst_skin_change = std::max<double>(worst_skin_change, layer.at<float>(r, c));
      worst_paper_change = std::max<double>(worst_paper_change, layer.at<float>(r, size + c));
    }
  EXPECT_LE(worst_residual, 10.5);  // 60 levels at the peak
  EXPECT_LT(worst_skin_change, 0.5);
  EXPECT_EQ(worst_paper_change, 0);
}

TEST(SpecularLayer, ToGreyFloatTakesItUnlessOff) {
  cv::Mat image(64, 64, CV_8UC3, cv::Scalar(60, 90, 150));
  cv::circle(image, {32, 32}, 4, cv::Scalar(200, 230, 255), -1);
  MvsOptions on, off;
  on.highlight_margin_levels = 10;
  off.highlight_margin_levels = 0;
  const cv::Mat with = ToGreyFloat(image, on), without = ToGreyFloat(image, off);
  EXPECT_GT(without.at<float>(32, 32) - with.at<float>(32, 32), 0.3);
  EXPECT_NEAR(with.at<float>(2, 2), without.at<float>(2, 2), 0.5 / 255);  // 8-bit grey rounds
}

}  // namespace
}  // namespace handrig
