// Speed and the colmap poisson_mesher comparison on a large cloud (on demand:
// ./test_mesh --gtest_also_run_disabled_tests --gtest_filter=*Bench*).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>

#include "../segment/hand_scene.h"
#include "handrig/core/files.h"
#include "handrig/geometry/mesh_distance.h"
#include "handrig/io/colmap_model.h"
#include "handrig/mesh/mesh.h"

namespace handrig {
namespace {

void Report(const char* name, const TriangleMesh& rec, const TriangleMesh& gt, const CutPlane& cut,
            double seconds) {
  if (rec.faces.empty()) {
    std::printf("%s: empty mesh, %.1f s\n", name, seconds);
    return;
  }
  const MeshDistance to_gt(gt.vertices, gt.faces), to_rec(rec.vertices, rec.faces);
  auto rs = SampleSurface(rec.vertices, rec.faces, 100000, 3);
  std::vector<Eigen::Vector3d> kept;  // the reconstruction's part distal to the cut
  for (const auto& p : rs.points)
    if (cut.normal.dot(p) - cut.offset >= 0) kept.push_back(p);
  std::vector<double> d = to_gt.Distances(kept);
  double mean = 0;
  for (double x : d) mean += x / d.size();
  std::sort(d.begin(), d.end());
  const auto gs = SampleSurface(gt.vertices, gt.faces, 100000, 4);
  const auto c = to_rec.Distances(gs.points);
  const double comp =
      static_cast<double>(std::count_if(c.begin(), c.end(), [](double x) { return x <= 0.001; })) /
      c.size();
  const MeshStats s = AnalyseMesh(rec);
  std::printf(
      "%s: %zu faces, %d components, %swatertight; accuracy mean %.3f mm, p95 %.3f mm, "
      "completeness@1mm %.3f; %.1f s\n",
      name, s.faces, s.components, s.watertight ? "" : "NOT ", mean * 1000,
      d[d.size() * 95 / 100] * 1000, comp, seconds);
}

TEST(MeshBench, DISABLED_LargeCloudAndColmapPoissonMesher) {
  test::SceneOptions o;
  o.hand_samples = 1000000;
  o.table_samples = 0;
  o.backdrop_samples = 0;
  o.outliers = 0;
  o.below_table = 0;
  const test::HandScene scene = test::MakeHandScene(o);
  const auto& j = scene.joints;
  const Eigen::Vector3d axis = (j[9] - j[0]).normalized();
  const CutPlane cut{axis, axis.dot(j[0]) - 0.030};
  PointCloud pts;
  std::vector<std::vector<uint32_t>> vis;
  for (size_t i = 0; i < scene.num_hand; ++i) {
    if (cut.normal.dot(scene.cloud.positions[i].cast<double>()) - cut.offset < 0) continue;
    pts.positions.push_back(scene.cloud.positions[i]);
    pts.normals.push_back(scene.cloud.normals[i]);
    pts.colors.push_back(scene.cloud.colors[i]);
    vis.push_back(scene.visibility[i]);
  }
  std::vector<Eigen::Vector3d> centres;
  for (const auto& c : scene.cameras) centres.push_back(CameraCenter(c.cam_from_world));
  TriangleMesh gt = scene.gt;
  ClipMeshWithPlane(&gt, cut);
  MeshSummary s;
  const TriangleMesh mesh =
      ReconstructHandMesh({pts, vis, centres, cut, 1, {{Eigen::Vector3d::UnitZ(), 0}}}, {}, &s);
  std::printf("handrig input: %zu points\n", pts.size());
  Report("handrig poisson", mesh, gt, cut, s.seconds_total);

  // COLMAP's mesher on the same points, normals toward the cameras as stereo_fusion writes them.
  for (size_t i = 0; i < pts.size(); ++i) {
    int vote = 0;
    for (uint32_t c : vis[i])
      vote += pts.normals[i].cast<double>().dot(centres[c] - pts.positions[i].cast<double>()) >= 0
                  ? 1
                  : -1;
    if (vote < 0) pts.normals[i] = -pts.normals[i];
  }
  const std::string dir = std::string(HANDRIG_BINARY_DIR) + "/mesh_bench";
  std::filesystem::create_directories(dir);
  WritePlyPointCloud(dir + "/fused.ply", pts);
  if (const char* existing = std::getenv("HANDRIG_COLMAP_OUTPUT")) {  // a mesh made earlier
    Report("colmap poisson_mesher (given)", ReadPlyMesh(existing), gt, cut, 0);
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::string cmd = "colmap poisson_mesher --input_path " + dir +
                          "/fused.ply --output_path " + dir + "/colmap.ply > " + dir +
                          "/colmap.log 2>&1";
  if (std::system(cmd.c_str()) != 0) GTEST_SKIP() << "colmap poisson_mesher failed: " << cmd;
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Report("colmap poisson_mesher", ReadPlyMesh(dir + "/colmap.ply"), gt, cut, seconds);
}

// Re-meshes an existing workspace's segment outputs like the mesh stage does (for measuring a
// mesh change when the workspace's upstream stages are stale for the current build):
//   HANDRIG_MESH_WS=/tmp/ws HANDRIG_MESH_SET=carve_min_views=0 ./test_mesh
//       --gtest_also_run_disabled_tests --gtest_filter=*Workspace*
// writes WS/mesh/hand.ply (then `handrig eval -w WS --gt GT`).
TEST(MeshBench, DISABLED_Workspace) {
  const char* ws_env = std::getenv("HANDRIG_MESH_WS");
  if (!ws_env) GTEST_SKIP() << "set HANDRIG_MESH_WS";
  const std::filesystem::path ws(ws_env);
  const SparseModel model = ReadSparseModel(ws / "dense/sparse");
  std::vector<Eigen::Vector3d> centres;
  std::vector<MeshView> views;
  for (uint32_t id : model.image_order) {
    const Image& image = model.images.at(id);
    centres.push_back(image.CameraCenter());
    const auto png =
        ws / "segment/masks" / std::filesystem::path(image.name).replace_extension(".png");
    cv::Mat mask = cv::imread(png.string(), cv::IMREAD_GRAYSCALE);
    // The depth map for free-space carving, as the stage wrapper loads it.
    const auto depth_path = ws / "dense/stereo/depth_maps" / (image.name + ".geometric.bin");
    FloatMap depth;
    if (std::filesystem::exists(depth_path))
      depth = MinPoolDepth(ReadColmapMap(depth_path), MeshOptions{}.freespace_depth_downsample);
    if (mask.empty() && depth.width == 0) continue;
    views.push_back({model.cameras.at(image.camera_id),
                     {image.cam_from_world_rotation, image.cam_from_world_translation},
                     mask, std::move(depth)});
  }
  const nlohmann::json segment = ReadJson(ws / "segment/segment.json");
  const PointCloud points = ReadPlyPointCloud(ws / "segment/hand_points.ply");
  const auto visibility = ReadPointVisibility(ws / "segment/hand_points.ply.vis");
  auto plane = [](const nlohmann::json& j) {
    return CutPlane{
        {j["normal"][0].get<double>(), j["normal"][1].get<double>(), j["normal"][2].get<double>()},
        j["offset"].get<double>()};
  };
  MeshInput input{points, visibility, centres, std::nullopt};
  if (!segment["wrist_cut"].is_null()) input.wrist_cut = plane(segment["wrist_cut"]);
  input.metres_per_unit = segment["metres_per_unit"].get<double>();
  for (const auto& p : segment["planes"]) input.support_planes.push_back(plane(p));
  input.views = views;
  MeshOptions options;
  if (const char* set = std::getenv("HANDRIG_MESH_SET")) {
    std::string all(set);
    for (size_t start = 0; start < all.size();) {
      size_t end = all.find(',', start);
      if (end == std::string::npos) end = all.size();
      const std::string kv = all.substr(start, end - start);
      const size_t eq = kv.find('=');
      for (auto& f : FieldsOf(options))
        if (f.name == kv.substr(0, eq)) f.set(kv.substr(eq + 1));
      start = end + 1;
    }
  }
  MeshSummary summary;
  const auto t0 = std::chrono::steady_clock::now();
  const TriangleMesh mesh = ReconstructHandMesh(input, options, &summary);
  std::printf("%s\n%.1f s\n", ToJson(summary).dump().c_str(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  WritePlyMesh(ws / "mesh/hand.ply", mesh);
}

}  // namespace
}  // namespace handrig
