// The evaluation of a real synthetic capture (synth/capture.h) whose own ground truth is fed back
// as the reconstruction: every metric must be ~zero.
#include <gtest/gtest.h>

#include "handrig/core/files.h"
#include "handrig/eval/evaluate.h"
#include "handrig/io/colmap_model.h"
#include "handrig/synth/capture.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;

TEST(EvaluateWorkspace, SyntheticCaptureAgainstItsOwnGroundTruth) {
  const fs::path root = fs::path(HANDRIG_BINARY_DIR) / "test_tmp" / "eval_synth";
  fs::remove_all(root);
  SynthOptions options;
  options.views = 8;
  options.width = 160;
  options.height = 120;
  options.antialias = 1;
  options.shadows = false;
  options.mesh_voxel_mm = 1.5;
  GenerateCapture(options, root / "capture");
  const fs::path gt = root / "capture" / "gt";
  const fs::path ws = root / "ws";

  const SparseModel model = ReadSparseModel(gt);
  WriteSparseModelBinary(ws / "sparse", model);
  WriteSparseModelBinary(ws / "dense" / "sparse", model);
  fs::create_directories(ws / "dense" / "stereo" / "depth_maps");
  for (const auto& [id, image] : model.images) {
    fs::copy_file(gt / "depth" / (fs::path(image.name).stem().string() + ".bin"),
                  ws / "dense" / "stereo" / "depth_maps" / (image.name + ".geometric.bin"));
  }
  fs::create_directories(ws / "mesh");
  fs::copy_file(gt / "hand_mesh.ply", ws / "mesh" / "hand.ply");
  fs::create_directories(ws / "keypoints");
  fs::copy_file(gt / "joints.json", ws / "keypoints" / "joints3d.json");
  nlohmann::json stages;
  for (const char* name : {"ingest", "sfm", "undistort", "mvs", "mesh", "keypoints3d"}) {
    stages[name] = {{"status", "done"}, {"duration_s", 1.0}, {"peak_rss_mb", 50.0}};
  }
  WriteJson(ws / "manifest.json", {{"stages", stages}});

  const nlohmann::json report = EvaluateWorkspace(ws, gt);
  EXPECT_NEAR(report["alignment"]["scale"].get<double>(), 1, 1e-9);
  EXPECT_EQ(report["sfm"]["registered_fraction"].get<double>(), 1.0);
  EXPECT_LT(report["sfm"]["centre_error_mm"]["max_mm"].get<double>(), 1e-3);
  EXPECT_LT(report["sfm"]["rotation_error_deg"]["max_deg"].get<double>(), 1e-3);
  EXPECT_EQ(report["depth"]["num_images"], 8);
  EXPECT_GT(report["depth"]["hand_pixels"].get<int>(), 100);
  EXPECT_GT(report["depth"]["completeness"].get<double>(), 0.999);
  EXPECT_LT(report["depth"]["abs_error_mm"]["max_mm"].get<double>(), 1e-2);
  EXPECT_LT(report["mesh"]["hausdorff_mm"].get<double>(), 1e-3);
  EXPECT_EQ(report["mesh"]["fscore_1mm"]["fscore"].get<double>(), 1.0);
  EXPECT_EQ(report["mesh"]["topology"]["watertight"], true);
  EXPECT_EQ(report["joints"]["num_reconstructed"], 21);
  EXPECT_LT(report["joints"]["mpjpe_mm"].get<double>(), 1e-6);
  EXPECT_TRUE(report["fused"].contains("missing"));
  std::printf("%s", FormatEvalReport(report).c_str());
}

}  // namespace
}  // namespace handrig
