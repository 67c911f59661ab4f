// Where the texture loses dB on a real workspace (on demand; needs a workspace whose mesh stage
// is done):
//   HANDRIG_TEXTURE_WS=/path/to/ws [HANDRIG_TEXTURE_SET="smoothness=2 holdout_every=4"]
//   [HANDRIG_TEXTURE_PROBE_OUT=/tmp/probe]
//   ./test_texture --gtest_also_run_disabled_tests --gtest_filter=*WorkspaceProbe*
// With HANDRIG_TEXTURE_GT=samples/hand24 instead, the same from the capture's ground truth (GT
// hand mesh, cameras and masks, the photos): what the texture loses with perfect geometry.
// Textures the workspace's mesh from dense/ (reconstructed cameras, undistorted photos) and the
// segment masks, re-renders it from every camera and compares with that camera's photo on the
// mask pixels the mesh covers, split by what textured each pixel: the camera's own photo, another
// photo, or diffusion (a face no photo sees). Also: the PSNR after a Gaussian blur of both images
// (misalignment shows as a large gain) and after removing the mean colour offset (exposure), the
// error near chart borders, the charts and the glb vertex count (vertices split at chart borders).
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "../../src/texture/internal.h"
#include "handrig/geometry/raycast.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/exif.h"
#include "handrig/io/image.h"
#include "handrig/texture/texture.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;
using namespace texture_internal;

struct Sums {
  double se = 0;
  long n = 0;
  void Add(const cv::Vec3f& d) {
    se += d.dot(d);
    n += 3;
  }
  double Psnr() const { return n ? 10 * std::log10(255.0 * 255.0 / (se / n)) : NAN; }
};

double MaskedPsnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask, cv::Vec3f offset = {}) {
  Sums s;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x)
      if (mask.at<uint8_t>(y, x))
        s.Add(cv::Vec3f(a.at<cv::Vec3b>(y, x)) - cv::Vec3f(b.at<cv::Vec3b>(y, x)) - offset);
  return s.Psnr();
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Gaussian blur (sigma 2 px) of the region's pixels only (normalised convolution).
cv::Mat MaskedBlur(const cv::Mat& image, const cv::Mat& region) {
  cv::Mat f, m, out;
  image.convertTo(f, CV_32FC3);
  region.convertTo(m, CV_32FC1, 1.0 / 255);
  cv::Mat m3;
  cv::merge(std::vector<cv::Mat>{m, m, m}, m3);
  cv::GaussianBlur(f.mul(m3), f, {0, 0}, 2.0);
  cv::GaussianBlur(m3, m3, {0, 0}, 2.0);
  cv::divide(f, m3 + cv::Scalar::all(1e-6), f);
  f.convertTo(out, CV_8UC3);
  return out;
}

TEST(WorkspaceProbe, DISABLED_WhereTheTextureLosesDb) {
  const char* ws_env = std::getenv("HANDRIG_TEXTURE_WS");
  const char* gt_env = std::getenv("HANDRIG_TEXTURE_GT");
  if (!ws_env && !gt_env) GTEST_SKIP() << "set HANDRIG_TEXTURE_WS or HANDRIG_TEXTURE_GT";
  TextureOptions options;
  if (const char* set = std::getenv("HANDRIG_TEXTURE_SET")) {
    std::istringstream in(set);
    std::string kv;
    std::vector<Field> fields = FieldsOf(options);
    while (in >> kv) {
      const size_t eq = kv.find('=');
      ASSERT_NE(eq, std::string::npos) << kv;
      bool found = false;
      for (const Field& f : fields)
        if (f.name == kv.substr(0, eq)) {
          f.set(kv.substr(eq + 1));
          found = true;
        }
      ASSERT_TRUE(found) << kv;
    }
  }
  spdlog::set_level(spdlog::level::debug);
  const char* out_env = std::getenv("HANDRIG_TEXTURE_PROBE_OUT");
  if (out_env) fs::create_directories(out_env);

  const fs::path root = ws_env ? ws_env : gt_env;
  // HANDRIG_TEXTURE_MESH: another mesh in the same frame (e.g. the GT mesh moved into the
  // workspace's frame: pose error without mesh error).
  const char* mesh_env = std::getenv("HANDRIG_TEXTURE_MESH");
  const TriangleMesh mesh = ReadPlyMesh(
      mesh_env ? fs::path(mesh_env) : root / (ws_env ? "mesh/hand.ply" : "gt/hand_mesh.ply"));
  const SparseModel model = ReadSparseModel(root / (ws_env ? "dense/sparse" : "gt"));
  const fs::path photos = root / (ws_env ? "dense/images" : "images");
  const fs::path masks = root / (ws_env ? "segment/masks" : "gt/masks");
  std::vector<const Image*> images;
  for (const auto& [id, image] : model.images) images.push_back(&image);
  std::sort(images.begin(), images.end(),
            [](const Image* a, const Image* b) { return a->name < b->name; });
  std::vector<TextureView> all, used;
  std::vector<bool> held_out;
  for (size_t i = 0; i < images.size(); ++i) {
    TextureView v;
    v.name = images[i]->name;
    v.camera = model.cameras.at(images[i]->camera_id);
    v.cam_from_world = {images[i]->cam_from_world_rotation, images[i]->cam_from_world_translation};
    v.image = ReadImage(photos / v.name);
    if (!ws_env)  // display orientation, as the GT poses
      v.image = ApplyExifOrientation(v.image, ReadExif(photos / v.name).orientation);
    const fs::path mask = masks / fs::path(v.name).replace_extension(".png");
    if (fs::exists(mask)) v.mask = cv::imread(mask.string(), cv::IMREAD_GRAYSCALE);
    all.push_back(v);
    held_out.push_back(IsHeldOutView(static_cast<int>(i), options.holdout_every));
    if (!held_out.back()) used.push_back(v);
  }
  std::vector<int> used_index(all.size(), -1);  // all -> used
  for (size_t i = 0, u = 0; i < all.size(); ++i)
    if (!held_out[i]) used_index[i] = static_cast<int>(u++);

  // The stage's steps, keeping the labels.
  const MeshAdjacency adjacency = BuildAdjacency(mesh);
  std::vector<std::vector<Eigen::Vector2f>> projections;
  Candidates candidates = CollectCandidates(mesh, used, options, &projections);
  PreferInteriorViews(&candidates);
  RejectOutliers(options, &candidates);
  int changes = 0;
  const std::vector<int> labels =
      SelectViews(mesh, used, projections, candidates, adjacency, options, &changes);
  const TextureResult tex =
      BuildAtlas(mesh, used, labels, candidates, adjacency, projections, options);
  std::set<std::tuple<int, float, float>> split;
  for (size_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k)
      split.emplace(mesh.faces[f][k], tex.corner_uvs[3 * f + k].x(), tex.corner_uvs[3 * f + k].y());
  std::cout << "faces " << mesh.faces.size() << ", vertices " << mesh.vertices.size() << ", charts "
            << tex.summary.num_charts << " (" << tex.summary.num_unseen_charts
            << " of unseen faces), unseen faces " << tex.summary.num_unseen_faces
            << ", split vertices " << split.size() << " ("
            << double(split.size()) / mesh.vertices.size() << "x), atlas " << tex.summary.atlas_size
            << " at " << tex.summary.texel_scale << " texels/px, label changes " << changes << "\n";
  if (out_env) cv::imwrite((fs::path(out_env) / "atlas.png").string(), tex.atlas);

  // Render from every camera.
  const RayCaster caster(mesh.vertices, mesh.faces);
  std::vector<double> psnr_used, psnr_held, blur_used, blur_held, offset_used;
  Sums own, other, unseen, near_seam, far_seam;
  long pixels_total = 0;
  for (size_t i = 0; i < all.size(); ++i) {
    const TextureView& v = all[i];
    const int w = v.camera.width, h = v.camera.height;
    const Eigen::Matrix3d world_from_cam = v.cam_from_world.rotation.toRotationMatrix().transpose();
    const Eigen::Vector3f centre = CameraCenter(v.cam_from_world).cast<float>();
    std::vector<Ray> rays(size_t(w) * h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        rays[size_t(y) * w + x].origin = centre;
        rays[size_t(y) * w + x].direction =
            (world_from_cam * CameraRayFromImage(v.camera, {x + 0.5, y + 0.5})).cast<float>();
      }
    std::vector<RayHit> hits(rays.size());
    caster.IntersectBatch(rays, hits);
    cv::Mat rendered(h, w, CV_8UC3, cv::Scalar::all(0)), covered(h, w, CV_8UC1, cv::Scalar(0));
    cv::Mat chart_id(h, w, CV_32SC1, cv::Scalar(-2));
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const RayHit& hit = hits[size_t(y) * w + x];
        if (!hit.hit()) continue;
        const size_t f = hit.triangle;
        const Eigen::Vector2f uv =
            (1 - hit.barycentric.x() - hit.barycentric.y()) * tex.corner_uvs[3 * f] +
            hit.barycentric.x() * tex.corner_uvs[3 * f + 1] +
            hit.barycentric.y() * tex.corner_uvs[3 * f + 2];
        const cv::Vec3f c =
            SampleBilinear(tex.atlas, uv.x() * tex.atlas.cols, uv.y() * tex.atlas.rows);
        rendered.at<cv::Vec3b>(y, x) =
            cv::Vec3b(cv::saturate_cast<uint8_t>(c[0]), cv::saturate_cast<uint8_t>(c[1]),
                      cv::saturate_cast<uint8_t>(c[2]));
        covered.at<uint8_t>(y, x) = 255;
        chart_id.at<int>(y, x) = labels[f];
      }
    cv::Mat region = covered.clone();
    if (!v.mask.empty()) region &= v.mask;
    cv::erode(region, region, cv::Mat::ones(3, 3, CV_8UC1));
    // Seam pixels: a different label within 2 px.
    cv::Mat seam(h, w, CV_8UC1, cv::Scalar(0));
    for (int y = 2; y < h - 2; ++y)
      for (int x = 2; x < w - 2; ++x) {
        const int l = chart_id.at<int>(y, x);
        for (int dy = -2; dy <= 2 && !seam.at<uint8_t>(y, x); ++dy)
          for (int dx = -2; dx <= 2; ++dx) {
            const int m = chart_id.at<int>(y + dy, x + dx);
            if (m != -2 && m != l) {
              seam.at<uint8_t>(y, x) = 1;
              break;
            }
          }
      }
    cv::Vec3d offset(0, 0, 0);
    long n = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (!region.at<uint8_t>(y, x)) continue;
        const cv::Vec3f d =
            cv::Vec3f(rendered.at<cv::Vec3b>(y, x)) - cv::Vec3f(v.image.at<cv::Vec3b>(y, x));
        offset += cv::Vec3d(d);
        ++n;
        const int l = chart_id.at<int>(y, x);
        if (!held_out[i]) (l < 0 ? unseen : l == used_index[i] ? own : other).Add(d);
        if (!held_out[i] && l >= 0 && l != used_index[i])
          (seam.at<uint8_t>(y, x) ? near_seam : far_seam).Add(d);
      }
    pixels_total += n;
    if (n == 0) continue;
    offset /= double(n);
    const cv::Mat rb = MaskedBlur(rendered, region), pb = MaskedBlur(v.image, region);
    const double p = MaskedPsnr(rendered, v.image, region);
    const double pblur = MaskedPsnr(rb, pb, region);
    (held_out[i] ? psnr_held : psnr_used).push_back(p);
    (held_out[i] ? blur_held : blur_used).push_back(pblur);
    if (!held_out[i])
      offset_used.push_back(MaskedPsnr(rendered, v.image, region, cv::Vec3f(offset)));
    std::cout << v.name << (held_out[i] ? " (held out)" : "") << ": " << p << " dB, blurred "
              << pblur << " dB, offset " << offset << "\n";
    if (out_env) {
      cv::Mat side;
      cv::Mat masked_photo = cv::Mat::zeros(v.image.size(), CV_8UC3),
              masked_render = masked_photo.clone();
      v.image.copyTo(masked_photo, region);
      rendered.copyTo(masked_render, region);
      cv::hconcat(masked_photo, masked_render, side);
      cv::imwrite((fs::path(out_env) / fs::path(v.name).replace_extension(".png")).string(), side);
    }
  }
  std::cout << "median PSNR (used views) " << Median(psnr_used) << " dB, blurred "
            << Median(blur_used) << ", mean offset removed " << Median(offset_used) << "\n";
  if (!psnr_held.empty())
    std::cout << "median PSNR (held out) " << Median(psnr_held) << " dB, blurred "
              << Median(blur_held) << "\n";
  auto share = [&](const Sums& s) {
    return double(s.n / 3) / std::max(1L, own.n / 3 + other.n / 3 + unseen.n / 3);
  };
  std::cout << "used views, pixels textured by: own photo " << share(own) << " (" << own.Psnr()
            << " dB), another photo " << share(other) << " (" << other.Psnr() << " dB), diffusion "
            << share(unseen) << " (" << unseen.Psnr() << " dB)\n";
  std::cout << "another photo: near a chart border (2 px) " << near_seam.Psnr() << " dB ("
            << double(near_seam.n) / std::max(1L, near_seam.n + far_seam.n) << "), elsewhere "
            << far_seam.Psnr() << " dB\n";
}

}  // namespace
}  // namespace handrig
