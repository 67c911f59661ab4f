// Speed of BuildTexture on a standard capture (on demand, needs bench/tmp/captures from
// scripts/bench.sh, or HANDRIG_TEXTURE_BENCH_CAPTURE=DIR from
// `handrig synth DIR --views 50 --size 1600x1200 --pose spread --seed 1`):
//   ./test_texture --gtest_also_run_disabled_tests --gtest_filter=*Bench*
// The GT hand mesh is clustered down to about 40 000 faces and textured from the capture's 50
// photos (GT cameras and masks), i.e. issue 8's speed case: <= 60 s for 40 000 faces, N = 50.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <spdlog/spdlog.h>

#include "handrig/core/threads.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/exif.h"
#include "handrig/io/image.h"
#include "handrig/texture/texture.h"

namespace handrig {
namespace {

// Vertex clustering on a grid of `cell` (mesh units); faces that collapse are dropped.
TriangleMesh Cluster(const TriangleMesh& in, float cell) {
  std::map<std::array<int, 3>, int> index;
  std::vector<Eigen::Vector3f> sum;
  std::vector<int> count, remap(in.vertices.size());
  for (size_t i = 0; i < in.vertices.size(); ++i) {
    const Eigen::Vector3f& p = in.vertices[i];
    const std::array<int, 3> key = {int(std::floor(p.x() / cell)), int(std::floor(p.y() / cell)),
                                    int(std::floor(p.z() / cell))};
    auto [it, inserted] = index.emplace(key, static_cast<int>(sum.size()));
    if (inserted) {
      sum.push_back(Eigen::Vector3f::Zero());
      count.push_back(0);
    }
    sum[it->second] += p;
    ++count[it->second];
    remap[i] = it->second;
  }
  TriangleMesh out;
  for (size_t i = 0; i < sum.size(); ++i) out.vertices.push_back(sum[i] / count[i]);
  std::set<std::array<int, 3>> seen;
  for (const Eigen::Vector3i& f : in.faces) {
    const Eigen::Vector3i g(remap[f[0]], remap[f[1]], remap[f[2]]);
    if (g[0] == g[1] || g[1] == g[2] || g[0] == g[2]) continue;
    std::array<int, 3> key = {g[0], g[1], g[2]};
    std::sort(key.begin(), key.end());
    if (seen.insert(key).second) out.faces.push_back(g);
  }
  return out;
}

TEST(TextureBench, DISABLED_FortyThousandFacesFiftyViews) {
  const char* capture_env = std::getenv("HANDRIG_TEXTURE_BENCH_CAPTURE");  // another capture
  const std::filesystem::path capture =
      capture_env ? std::filesystem::path(capture_env)
                  : std::filesystem::path(HANDRIG_SOURCE_DIR) / "bench/tmp/captures/spread50";
  if (!std::filesystem::exists(capture / "gt/hand_mesh.ply")) GTEST_SKIP() << "no " << capture;
  const TriangleMesh full = ReadPlyMesh(capture / "gt/hand_mesh.ply");
  TriangleMesh mesh = full;
  for (float cell = 0.0008f; mesh.faces.size() > 42000; cell *= 1.1f) mesh = Cluster(full, cell);
  const SparseModel gt = ReadSparseModel(capture / "gt");
  std::vector<TextureView> views;
  for (const auto& [id, image] : gt.images) {
    const auto path = capture / "images" / image.name;
    TextureView v;
    v.name = image.name;
    v.camera = gt.cameras.at(image.camera_id);
    v.cam_from_world = {image.cam_from_world_rotation, image.cam_from_world_translation};
    views.push_back(v);
  }
  const auto t_load = std::chrono::steady_clock::now();
  ParallelFor(0, static_cast<int>(views.size()), [&](int i) {
    const auto path = capture / "images" / views[i].name;
    views[i].image = ApplyExifOrientation(ReadImage(path), ReadExif(path).orientation);
    views[i].mask = cv::imread(
        (capture / "gt/masks" / std::filesystem::path(views[i].name).replace_extension(".png"))
            .string(),
        cv::IMREAD_GRAYSCALE);
  });
  const double load_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_load).count();
  if (std::getenv("HANDRIG_TEXTURE_BENCH_DEBUG")) spdlog::set_level(spdlog::level::debug);
  const auto start = std::chrono::steady_clock::now();
  const TextureResult r = BuildTexture(mesh, views, {});
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "texture bench: %zu faces (GT mesh %zu clustered), %zu views %dx%d: %.1f s wall on %d "
      "threads (+ %.1f s loading the photos); atlas %d^2, %d charts, %d unseen, seam RMS %.1f -> "
      "%.1f\n",
      mesh.faces.size(), full.faces.size(), views.size(), views[0].camera.width,
      views[0].camera.height, seconds, NumThreads(), load_s, r.summary.atlas_size,
      r.summary.num_charts, r.summary.num_unseen_faces, r.summary.seam_rms_before,
      r.summary.seam_rms_after);
  EXPECT_EQ(r.corner_uvs.size(), 3 * mesh.faces.size());
}

}  // namespace
}  // namespace handrig
