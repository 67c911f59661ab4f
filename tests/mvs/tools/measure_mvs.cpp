// Measuring tool for the mvs module (not built by CMake, not run in CI; see build_measure.sh):
// RunMvs on a dense workspace, then the depth accuracy on the GT hand pixels (eval's metric).
//
//   measure_mvs DENSE_DIR STEREO_OUT GT_DIR [mvs_option=value ...]
//
// Environment: MVS_VIEWS=a:b   process views [a, b) of the model only (sources among them too)
//              MVS_GTROI=m     per-view DenseView::roi = box of the GT hand mask (projected with
//                              the GT depth into the dense camera), a stand-in for the detector's
//                              2D hand boxes; m = 1 uses it, and set roi=hand
//              MVS_SCALE=s     upsample images and cameras by s (speed measurements at 1600 px)
//              MVS_THREADS=n   threads (default 2)
#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "handrig/core/threads.h"
#include "handrig/eval/alignment.h"
#include "handrig/eval/depth_metrics.h"
#include "handrig/eval/surface_metrics.h"
#include "handrig/geometry/mesh_distance.h"
#include "handrig/io/ply.h"
#include "handrig/mvs/dense_io.h"
#include "handrig/mvs/patch_match.h"

using namespace handrig;
namespace fs = std::filesystem;

namespace {

// Box of the GT hand pixels projected into the reconstructed (dense) camera.
std::optional<cv::Rect> GtHandBox(const SparseModel& gt, const Image& gi, const Camera& rec_cam,
                                  const Rigid3d& rec_pose, const Sim3& gt_from_rec,
                                  const fs::path& gt_dir) {
  const std::string stem = ImageStem(gi.name);
  const fs::path dp = gt_dir / "depth" / (stem + ".bin"), mp = gt_dir / "masks" / (stem + ".png");
  if (!fs::exists(dp) || !fs::exists(mp)) return std::nullopt;
  const FloatMap depth = ReadColmapMap(dp);
  const cv::Mat mask = cv::imread(mp.string(), cv::IMREAD_GRAYSCALE);
  const Camera& gc = gt.cameras.at(gi.camera_id);
  const Rigid3d gpose = CamFromWorld(gi);
  const Sim3 rec_from_gt = gt_from_rec.Inverse();
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (int r = 0; r < mask.rows; r += 2)
    for (int c = 0; c < mask.cols; c += 2) {
      if (mask.at<uint8_t>(r, c) < 128) continue;
      const Eigen::Vector3d ray = CameraRayFromImage(gc, {c + 0.5, r + 0.5});
      const Eigen::Vector3d xw = gpose.Inverse() * (depth.at(r, c) * ray / ray.z());
      Eigen::Vector2d px;
      if (!ProjectWorldPoint(rec_cam, rec_pose, rec_from_gt.Apply(xw), &px)) continue;
      x0 = std::min(x0, px.x()), x1 = std::max(x1, px.x());
      y0 = std::min(y0, px.y()), y1 = std::max(y1, px.y());
    }
  if (x1 < x0) return std::nullopt;
  return cv::Rect(static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1 - x0 + 1),
                  static_cast<int>(y1 - y0 + 1));
}

void ScaleScene(DenseScene* scene, double s) {
  for (auto& [id, cam] : scene->sparse.cameras) {
    cam.width = static_cast<int>(std::lround(cam.width * s));
    cam.height = static_cast<int>(std::lround(cam.height * s));
    for (double& p : cam.params) p *= s;
  }
  for (DenseView& v : scene->views) {
    const Camera& cam = scene->sparse.cameras.at(scene->sparse.images.at(v.image_id).camera_id);
    if (!v.grey.empty()) cv::resize(v.grey, v.grey, cv::Size(cam.width, cam.height));
    for (auto& xy : scene->sparse.images.at(v.image_id).points2d) xy *= s;
    if (v.roi)
      *v.roi = cv::Rect(static_cast<int>(v.roi->x * s), static_cast<int>(v.roi->y * s),
                        static_cast<int>(v.roi->width * s), static_cast<int>(v.roi->height * s));
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: measure_mvs DENSE STEREO_OUT GT [opt=value ...]\n");
    return 2;
  }
  SetNumThreads(getenv("MVS_THREADS") ? atoi(getenv("MVS_THREADS")) : 2);
  spdlog::set_level(spdlog::level::info);
  const fs::path dense = argv[1], stereo = argv[2], gt_dir = argv[3];
  MvsOptions options;
  for (int i = 4; i < argc; ++i) {
    const std::string kv = argv[i];
    const auto eq = kv.find('=');
    bool found = false;
    for (Field& f : FieldsOf(options))
      if (f.name == kv.substr(0, eq)) f.set(kv.substr(eq + 1)), found = true;
    if (!found) {
      std::fprintf(stderr, "unknown option %s\n", kv.c_str());
      return 2;
    }
  }
  DenseScene scene = LoadDenseScene(dense);
  const SparseModel gt = ReadSparseModel(gt_dir);
  const Alignment al = AlignToGroundTruth(scene.sparse, gt);
  if (getenv("MVS_FUSED")) {  // MVS_FUSED=fused.ply: eval's fused metric, hand regions 5, 10 mm
    const PointCloud cloud = ReadPlyPointCloud(getenv("MVS_FUSED"));
    std::vector<Eigen::Vector3d> points;
    for (const auto& p : cloud.positions) points.push_back(al.gt_from_rec.Apply(p.cast<double>()));
    const TriangleMesh mesh = ReadPlyMesh(gt_dir / "hand_mesh.ply");
    const MeshDistance surface(mesh.vertices, mesh.faces);
    for (double near : {0.005, 0.010}) {
      const CloudComparison c = CompareCloudToMesh(points, surface, near);
      std::printf(
          "fused: %zu points, %zu within %.0f mm of the GT hand: mean %.3f mm median %.3f mm "
          "p95 %.2f mm, within 1 mm %.3f, farther than 2 mm %.4f\n",
          c.num_points, c.num_near, near * 1e3, c.distance_m.mean * 1e3,
          c.distance_m.median * 1e3, c.distance_m.p95 * 1e3, c.within_1mm, 1 - c.within_2mm);
    }
    return 0;
  }
  std::map<std::string, uint32_t> gt_of;
  for (const ImagePair& p : MatchImagesByStem(scene.sparse, gt))
    gt_of[scene.sparse.images.at(p.rec_image_id).name] = p.gt_image_id;
  if (getenv("MVS_GTROI"))
    for (DenseView& v : scene.views) {
      const Image& ri = scene.sparse.images.at(v.image_id);
      if (gt_of.count(v.name))
        v.roi = GtHandBox(gt, gt.images.at(gt_of[v.name]), scene.sparse.cameras.at(ri.camera_id),
                          CamFromWorld(ri), al.gt_from_rec, gt_dir);
    }
  if (getenv("MVS_VIEWS")) {
    int a = 0, b = 0;
    std::sscanf(getenv("MVS_VIEWS"), "%d:%d", &a, &b);
    scene.views = std::vector<DenseView>(scene.views.begin() + a, scene.views.begin() + b);
  }
  const double scale = getenv("MVS_SCALE") ? atof(getenv("MVS_SCALE")) : 1.0;
  if (scale != 1.0) ScaleScene(&scene, scale);
  MvsSummary summary;
  if (!getenv("MVS_EVAL_ONLY")) {  // MVS_EVAL_ONLY=1: evaluate the maps already in STEREO_OUT
    fs::remove_all(stereo);
    summary = RunMvs(scene, options, [&](const MvsViewResult& r) { WriteViewMaps(stereo, r); });
  }
  if (!getenv("MVS_EVAL_ONLY")) WriteStereoConfigs(stereo, summary);
  double total = 0;
  long roi_px = 0;
  for (const auto& v : summary.views) {
    total += v.seconds;
    roi_px += v.roi_pixels;
    std::printf("%s roi %d range %.3f..%.3f photo %d geo %d %.1fs\n", v.name.c_str(), v.roi_pixels,
                v.depth_min, v.depth_max, v.valid_photometric, v.valid_geometric, v.seconds);
  }
  if (!summary.views.empty()) {
    std::printf("views %zu, total %.1f s, %.2f s/view, mean roi %.0f px\n", summary.views.size(),
                summary.seconds, total / summary.views.size(),
                static_cast<double>(roi_px) / summary.views.size());
    double coarse = 0, fine = 0, pfilter = 0, geo = 0, gfilter = 0;
    long scored = 0;
    for (const auto& v : summary.views) {
      coarse += v.seconds_coarse, fine += v.seconds_fine, pfilter += v.seconds_photometric_filter;
      geo += v.seconds_geometric, gfilter += v.seconds_geometric_filter;
      scored += v.hypotheses_scored;
    }
    std::printf(
        "phases (s): coarse %.1f fine %.1f photometric_filter %.1f geometric %.1f "
        "geometric_filter %.1f; hypotheses scored %.1f per roi px\n",
        coarse, fine, pfilter, geo, gfilter,
        roi_px ? static_cast<double>(scored) / roi_px : 0.0);
  }
  if (scale != 1.0) return 0;
  for (const char* kind : {"photometric", "geometric"}) {
    DepthErrors errors;
    for (const DenseView& v : scene.views) {
      if (!gt_of.count(v.name)) continue;
      const Image& gi = gt.images.at(gt_of[v.name]);
      const Image& ri = scene.sparse.images.at(v.image_id);
      const std::string stem = ImageStem(gi.name);
      const fs::path dp = gt_dir / "depth" / (stem + ".bin"),
                     mp = gt_dir / "masks" / (stem + ".png");
      const fs::path rp = stereo / "depth_maps" / (ri.name + "." + kind + ".bin");
      if (!fs::exists(dp) || !fs::exists(mp) || !fs::exists(rp)) continue;
      FloatMap rec_depth = ReadColmapMap(rp);
      if (getenv("MVS_POSTFILTER")) {  // the edge and speckle filters on the maps read
        RemoveOcclusionRims({options.filter_edge_far_radius_px, options.filter_edge_near_radius_px,
                             options.filter_edge_max_rel_jump},
                            &rec_depth, nullptr);
        if (options.filter_min_segment_px > 0)
          RemoveSmallSegments(options.filter_min_segment_px, options.filter_segment_max_rel_diff,
                              &rec_depth, nullptr);
      }
      if (getenv("MVS_DUMP")) {  // error picture: grey image, hand pixels coloured by |error|
        const FloatMap& rd = rec_depth;
        const FloatMap gd = ReadColmapMap(dp);
        const cv::Mat mask = cv::imread(mp.string(), cv::IMREAD_GRAYSCALE);
        cv::Mat out(gd.height, gd.width, CV_8UC3);
        for (int r = 0; r < gd.height; ++r)
          for (int c = 0; c < gd.width; ++c) {
            const int rr = r * rd.height / gd.height, cc = c * rd.width / gd.width;
            const float d = rd.at(rr, cc) * static_cast<float>(al.gt_from_rec.scale);
            const uint8_t g = static_cast<uint8_t>(std::clamp(
                v.grey.at<float>(std::min(r, v.grey.rows - 1), std::min(c, v.grey.cols - 1)) *
                    255.0f,
                0.0f, 255.0f));
            cv::Vec3b px(g, g, g);
            if (mask.at<uint8_t>(r, c) > 128) {
              const float e = std::abs(d - gd.at(r, c));
              px = rd.at(rr, cc) <= 0 ? cv::Vec3b(255, 0, 0)
                   : e < 0.001f       ? cv::Vec3b(0, 200, 0)
                   : e < 0.005f       ? cv::Vec3b(0, 220, 255)
                                      : cv::Vec3b(0, 0, 255);
            }
            out.at<cv::Vec3b>(r, c) = px;
          }
        cv::imwrite(std::string(getenv("MVS_DUMP")) + "/" + stem + "." + kind + ".png", out);
      }
      AccumulateDepthErrors(
          rec_depth, {scene.sparse.cameras.at(ri.camera_id), CamFromWorld(ri)},
          ReadColmapMap(dp), cv::imread(mp.string(), cv::IMREAD_GRAYSCALE),
          {gt.cameras.at(gi.camera_id), CamFromWorld(gi)}, al.gt_from_rec, &errors);
    }
    const DepthMetrics m = SummariseDepthErrors(errors);
    size_t over5 = 0, over5_far = 0;
    for (double e : errors.errors_m) over5 += std::abs(e) > 0.005, over5_far += e > 0.005;
    std::printf(
        "%s: images %d hand_px %zu completeness %.3f within1mm %.3f within2mm %.3f median %.3f "
        "mm mean %.3f mm p95 %.2f mm >5mm %.4f of valid %.4f of hand (%.0f %% too far)\n",
        kind, m.num_images, m.hand_pixels, m.completeness, m.within_1mm, m.within_2mm,
        m.abs_error_m.median * 1e3, m.abs_error_m.mean * 1e3, m.abs_error_m.p95 * 1e3,
        errors.errors_m.empty() ? 0.0 : static_cast<double>(over5) / errors.errors_m.size(),
        m.hand_pixels ? static_cast<double>(over5) / m.hand_pixels : 0.0,
        over5 ? 100.0 * over5_far / over5 : 0.0);
  }
}
