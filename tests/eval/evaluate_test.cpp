#include "handrig/eval/evaluate.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/geometry/camera.h"
#include "handrig/geometry/mesh_distance.h"
#include "handrig/geometry/raycast.h"
#include "handrig/geometry/sim3.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/depth_map.h"
#include "handrig/io/ply.h"
#include "test_meshes.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The known similarity from the GT frame to the reconstruction's.
Sim3 RecFromGt() {
  Sim3 sim3;
  sim3.scale = 0.37;
  sim3.rotation =
      Eigen::AngleAxisd(2.0, Eigen::Vector3d(-0.2, 0.5, 1).normalized()).toRotationMatrix();
  sim3.translation = {0.4, 1.1, -0.6};
  return sim3;
}

Rigid3d PoseOf(const Image& image) {
  return {image.cam_from_world_rotation, image.cam_from_world_translation};
}

// A ground truth like `handrig synth` writes: a 4 cm ball as the "hand", 12 cameras, depth maps,
// masks and 21 joints inside the ball.
struct Fixture {
  fs::path root, gt, ws;
  SparseModel gt_model;
  TriangleMesh hand;
  std::vector<Eigen::Vector3d> joints;

  explicit Fixture(const std::string& name) {
    root = fs::path(HANDRIG_BINARY_DIR) / "test_tmp" / name;
    fs::remove_all(root);
    gt = root / "gt";
    ws = root / "ws";
    fs::create_directories(gt / "depth");
    fs::create_directories(gt / "masks");
    hand = testing::Icosphere(4, 0.04, {0, 0, 0.05});
    WriteGroundTruth();
  }

  void WriteGroundTruth() {
    gt_model.cameras[1] = Camera{1, CameraModel::kPinhole, 96, 72, {110, 110, 48, 36}};
    for (int i = 0; i < 12; ++i) {
      const double angle = 2 * M_PI * i / 12;
      const Eigen::Vector3d eye(0.35 * std::cos(angle), 0.35 * std::sin(angle), i % 2 ? 0.3 : 0.2);
      const Rigid3d pose = LookAt(eye, {0, 0, 0.05}, {0, 0, 1});
      Image image;
      image.id = i + 1;
      image.camera_id = 1;
      image.name = "view_" + std::to_string(100 + i) + ".png";
      image.cam_from_world_rotation = pose.rotation;
      image.cam_from_world_translation = pose.translation;
      gt_model.images[image.id] = image;
    }
    AddPoints(&gt_model);
    WriteSparseModelText(gt, gt_model);
    WritePlyMesh(gt / "hand_mesh.ply", hand);
    RenderDepthAndMasks();
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-0.02, 0.02);
    json list = json::array();
    for (int j = 0; j < 21; ++j) {
      joints.push_back(Eigen::Vector3d(u(rng), u(rng), 0.05 + u(rng)));
      list.push_back({{"index", j},
                      {"name", "J" + std::to_string(j)},
                      {"position", {joints[j].x(), joints[j].y(), joints[j].z()}}});
    }
    WriteJson(gt / "joints.json", {{"joints", list}});
  }

  // Five 3D points on the ball seen by images 1..3, with a known error.
  static void AddPoints(SparseModel* model) {
    for (uint64_t p = 1; p <= 5; ++p) {
      Point3D point;
      point.id = p;
      point.xyz = Eigen::Vector3d(0.01 * p, 0, 0.05);
      point.error = 0.5;
      for (uint32_t id = 1; id <= 3; ++id) {
        Image& image = model->images.at(id);
        Eigen::Vector2d pixel;
        ProjectWorldPoint(model->cameras.at(1), PoseOf(image), point.xyz, &pixel);
        point.track.push_back({id, static_cast<uint32_t>(image.points2d.size())});
        image.points2d.push_back(pixel);
        image.point3d_ids.push_back(p);
      }
      model->points[p] = point;
    }
  }

  void RenderDepthAndMasks() {
    const RayCaster caster(hand.vertices, hand.faces);
    const Camera& camera = gt_model.cameras.at(1);
    for (const auto& [id, image] : gt_model.images) {
      const Rigid3d world_from_cam = PoseOf(image).Inverse();
      FloatMap depth = FloatMap::Filled(camera.width, camera.height, 1, 0);
      cv::Mat mask(camera.height, camera.width, CV_8UC1, cv::Scalar(0));
      for (int row = 0; row < camera.height; ++row) {
        for (int col = 0; col < camera.width; ++col) {
          Ray ray;  // direction (x, y, 1) in the camera: the hit distance is the z-depth
          ray.origin = world_from_cam.translation.cast<float>();
          ray.direction =
              (world_from_cam.rotation * CameraRayFromImage(camera, {col + 0.5, row + 0.5}))
                  .cast<float>();
          const RayHit hit = caster.Intersect(ray);
          if (!hit.hit()) continue;
          depth.at(row, col) = hit.distance;
          mask.at<uint8_t>(row, col) = 255;
        }
      }
      const std::string stem = fs::path(image.name).stem().string();
      WriteColmapMap(gt / "depth" / (stem + ".bin"), depth);
      cv::imwrite((gt / "masks" / (stem + ".png")).string(), mask);
    }
  }

  // The GT written back as a finished workspace in the frame RecFromGt().
  void WritePerfectWorkspace() {
    const Sim3 rec_from_gt = RecFromGt();
    SparseModel rec = gt_model;
    for (auto& [id, image] : rec.images) {
      const Rigid3d pose = TransformCamFromWorld(rec_from_gt, PoseOf(image));
      image.cam_from_world_rotation = pose.rotation;
      image.cam_from_world_translation = pose.translation;
      image.name = fs::path(image.name).stem().string() + ".jpg";
    }
    for (auto& [id, point] : rec.points) point.xyz = rec_from_gt.Apply(point.xyz);
    WriteSparseModelBinary(ws / "sparse", rec);
    WriteSparseModelBinary(ws / "dense" / "sparse", rec);
    for (const auto& [id, image] : gt_model.images) {
      const std::string stem = fs::path(image.name).stem().string();
      FloatMap depth = ReadColmapMap(gt / "depth" / (stem + ".bin"));
      for (float& d : depth.data) d *= static_cast<float>(rec_from_gt.scale);
      WriteColmapMap(ws / "dense" / "stereo" / "depth_maps" / (stem + ".jpg.geometric.bin"), depth);
    }
    PointCloud cloud;
    for (const auto& p : SampleSurface(hand.vertices, hand.faces, 5000, 9).points) {
      cloud.positions.push_back(rec_from_gt.Apply(p).cast<float>());
    }
    for (int i = 0; i < 1000; ++i) {  // the table, 5 cm below the ball
      cloud.positions.push_back(
          rec_from_gt.Apply({0.0002 * i - 0.1, 0.0001 * i, 0.0}).cast<float>());
    }
    WritePlyPointCloud(ws / "dense" / "fused.ply", cloud);
    TriangleMesh mesh = hand;
    for (auto& v : mesh.vertices) v = rec_from_gt.Apply(v.cast<double>()).cast<float>();
    fs::create_directories(ws / "mesh");
    WritePlyMesh(ws / "mesh" / "hand.ply", mesh);
    json list = json::array();
    for (int j = 0; j < 21; ++j) {
      const Eigen::Vector3d p = rec_from_gt.Apply(joints[j]);
      list.push_back({{"index", j}, {"name", "J"}, {"position", {p.x(), p.y(), p.z()}}});
    }
    fs::create_directories(ws / "keypoints");
    WriteJson(ws / "keypoints" / "joints3d.json", {{"joints", list}});
  }

  void WriteManifest(const std::vector<std::string>& done) {
    json stages = json::object();
    double t = 1;
    for (const std::string& name : done) {
      stages[name] = {{"status", "done"}, {"duration_s", t}, {"peak_rss_mb", 100 * t}};
      t += 1;
    }
    stages["texture"] = {{"status", "failed"}, {"duration_s", 0.5}, {"peak_rss_mb", 10}};
    fs::create_directories(ws);
    WriteJson(ws / "manifest.json", {{"version", 1}, {"stages", stages}});
  }
};

const std::vector<std::string> kAllDone = {"ingest", "sfm",         "undistort", "mvs",
                                           "fusion", "keypoints3d", "mesh"};

TEST(EvaluateWorkspace, PerfectReconstructionUnderASimilarityHasZeroError) {
  Fixture f("eval_perfect");
  f.WritePerfectWorkspace();
  f.WriteManifest(kAllDone);
  const json report = EvaluateWorkspace(f.ws, f.gt);

  EXPECT_NEAR(report["alignment"]["scale"].get<double>(), 1 / 0.37, 1e-6);
  EXPECT_EQ(report["alignment"]["num_inliers"], 12);
  const json& sfm = report["sfm"];
  EXPECT_EQ(sfm["registered_fraction"].get<double>(), 1.0);
  EXPECT_LT(sfm["rotation_error_deg"]["max_deg"].get<double>(), 1e-4);
  EXPECT_LT(sfm["centre_error_mm"]["max_mm"].get<double>(), 1e-4);
  EXPECT_NEAR(sfm["mean_reprojection_error_px"].get<double>(), 0.5, 1e-9);
  EXPECT_NEAR(sfm["mean_track_length"].get<double>(), 3, 1e-9);

  const json& depth = report["depth"];
  EXPECT_EQ(depth["num_images"], 12);
  EXPECT_GT(depth["hand_pixels"].get<int>(), 12 * 300);
  EXPECT_GT(depth["completeness"].get<double>(), 0.999);
  EXPECT_EQ(depth["within_1mm"].get<double>(), 1.0);
  EXPECT_LT(depth["abs_error_mm"]["max_mm"].get<double>(), 1e-3);
  EXPECT_EQ(depth["depth_maps"]["geometric"], 12);

  const json& fused = report["fused"];
  EXPECT_EQ(fused["num_points"], 6000);
  EXPECT_EQ(fused["num_near_hand"], 5000);
  EXPECT_LT(fused["max_mm"].get<double>(), 1e-3);

  const json& mesh = report["mesh"];
  EXPECT_LT(mesh["accuracy_mm"]["max_mm"].get<double>(), 1e-3);
  EXPECT_LT(mesh["hausdorff_mm"].get<double>(), 1e-3);
  EXPECT_EQ(mesh["fscore_1mm"]["fscore"].get<double>(), 1.0);
  EXPECT_EQ(mesh["completeness_2mm"].get<double>(), 1.0);
  EXPECT_EQ(mesh["topology"]["watertight"], true);
  EXPECT_EQ(mesh["topology"]["num_components"], 1);
  // The cameras stand 23-35 degrees above the ball's centre: its bottom is in no view.
  const json& sight = mesh["by_sight"];
  EXPECT_EQ(sight["views"], 12);
  EXPECT_GT(sight["seen_gt_fraction"].get<double>(), 0.3);
  EXPECT_LT(sight["seen_gt_fraction"].get<double>(), 0.9);
  EXPECT_LT(sight["seen"]["accuracy_mm"]["max_mm"].get<double>(), 1e-3);
  EXPECT_EQ(
      sight["seen"]["rec_samples"].get<size_t>() + sight["unseen"]["rec_samples"].get<size_t>(),
      mesh["num_samples"].get<size_t>());

  const json& joints = report["joints"];
  EXPECT_LT(joints["mpjpe_mm"].get<double>(), 1e-4);
  EXPECT_EQ(joints["pck_5mm"].get<double>(), 1.0);
  EXPECT_LT(joints["bone_length_error_mm"].get<double>(), 1e-4);

  EXPECT_EQ(report["skeleton"]["missing"], "skeleton stage not done");
  EXPECT_EQ(report["texture"]["missing"], "texture stage not done");
  EXPECT_EQ(report["stages"]["mesh"]["duration_s"].get<double>(), 7.0);
  EXPECT_EQ(report["stages"]["mesh"]["peak_rss_mb"].get<double>(), 700.0);

  const std::string table = FormatEvalReport(report);
  EXPECT_NE(table.find("rotation_error_deg.max_deg"), std::string::npos) << table;
  EXPECT_NE(table.find("missing: skeleton stage not done"), std::string::npos) << table;
  EXPECT_NE(table.find("texture"), std::string::npos);
}

TEST(EvaluateWorkspace, MissingStagesAreReportedAsMissingNotZero) {
  Fixture f("eval_partial");
  f.WritePerfectWorkspace();
  f.WriteManifest({"ingest", "sfm"});
  const json report = EvaluateWorkspace(f.ws, f.gt);
  EXPECT_TRUE(report["sfm"].contains("registered_fraction"));
  EXPECT_EQ(report["depth"], json({{"missing", "undistort stage not done"}}));
  EXPECT_EQ(report["fused"], json({{"missing", "fusion stage not done"}}));
  EXPECT_EQ(report["mesh"], json({{"missing", "mesh stage not done"}}));
  EXPECT_EQ(report["joints"], json({{"missing", "keypoints3d stage not done"}}));

  f.WriteManifest({"ingest"});
  const json none = EvaluateWorkspace(f.ws, f.gt);
  EXPECT_EQ(none["sfm"], json({{"missing", "sfm stage not done"}}));
  EXPECT_EQ(none["mesh"], json({{"missing", "sfm stage not done"}}));
}

TEST(EvaluateWorkspace, WithoutGtDepthMapsTheMeshIsNotSplitBySight) {
  Fixture f("eval_no_gt_depth");
  f.WritePerfectWorkspace();
  f.WriteManifest(kAllDone);
  fs::remove_all(f.gt / "depth");
  const json mesh = EvaluateWorkspace(f.ws, f.gt, {}, {"mesh"})["mesh"];
  EXPECT_LT(mesh["accuracy_mm"]["max_mm"].get<double>(), 1e-3);
  EXPECT_TRUE(mesh["by_sight"].contains("missing")) << mesh["by_sight"];
}

TEST(EvaluateWorkspace, OnlyTheNamedSectionsAreEvaluated) {
  Fixture f("eval_only");
  f.WritePerfectWorkspace();
  f.WriteManifest(kAllDone);
  const json report = EvaluateWorkspace(f.ws, f.gt, {}, {"depth", "joints"});
  EXPECT_TRUE(report["sfm"].contains("registered_fraction"));
  EXPECT_EQ(report["depth"]["within_1mm"].get<double>(), 1.0);
  EXPECT_LT(report["joints"]["mpjpe_mm"].get<double>(), 1e-4);
  for (const char* left_out : {"fused", "mesh", "skeleton", "masks", "texture"})
    EXPECT_FALSE(report.contains(left_out)) << left_out;
  EXPECT_NE(FormatEvalReport(report).find("(not in the report)"), std::string::npos);
}

TEST(EvaluateWorkspace, UnusableInputsAreInputErrors) {
  Fixture f("eval_errors");
  EXPECT_THROW(EvaluateWorkspace(f.ws, f.gt), InputError);  // no manifest
  f.WriteManifest({});
  EXPECT_THROW(EvaluateWorkspace(f.ws, f.root / "nowhere"), InputError);
}

}  // namespace
}  // namespace handrig
