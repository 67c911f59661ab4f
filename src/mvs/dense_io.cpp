#include "handrig/mvs/dense_io.h"

#include <spdlog/spdlog.h>

#include <fstream>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/io/image.h"

namespace handrig {
namespace fs = std::filesystem;

cv::Mat SpecularLayer(const cv::Mat& bgr, double margin_levels, int radius_px, double min_chroma) {
  HR_CHECK(bgr.type() == CV_8UC3, "SpecularLayer needs BGR CV_8UC3");
  std::vector<cv::Mat> channels;
  cv::split(bgr, channels);
  cv::Mat lowest = cv::min(cv::min(channels[0], channels[1]), channels[2]);
  cv::Mat highest = cv::max(cv::max(channels[0], channels[1]), channels[2]);
  cv::Mat baseline;  // an opening is exact on 8-bit levels
  cv::morphologyEx(
      lowest, baseline, cv::MORPH_OPEN,
      cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * radius_px + 1, 2 * radius_px + 1}));
  lowest.convertTo(lowest, CV_32F);
  highest.convertTo(highest, CV_32F);
  baseline.convertTo(baseline, CV_32F);
  cv::Mat specular = cv::max(lowest - baseline - margin_levels, 0.0);
  specular.setTo(0, (highest - lowest) < min_chroma * cv::max(highest, 1.0));
  return specular;
}

cv::Mat ToGreyFloat(const cv::Mat& bgr, const MvsOptions& options) {
  cv::Mat grey, out;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(out, CV_32FC1);
  // The grey is a convex combination of the channels, so a layer taken from all three is taken
  // from the grey.
  if (options.highlight_margin_levels > 0)
    out -= SpecularLayer(bgr, options.highlight_margin_levels, options.highlight_radius_px,
                         options.highlight_min_chroma);
  return out / 255;
}

namespace {

// The grey image of `image` at `path`, or an empty Mat (with a warning) when it cannot be read or
// its size is not its camera's.
cv::Mat ReadGrey(const fs::path& path, const Camera& camera, const MvsOptions& options) {
  try {
    cv::Mat grey = ToGreyFloat(ReadImage(path), options);
    if (grey.cols == camera.width && grey.rows == camera.height) return grey;
    spdlog::warn("mvs: {} is {}x{}, its camera {}x{}; skipped", path.string(), grey.cols, grey.rows,
                 camera.width, camera.height);
  } catch (const Error& e) {
    spdlog::warn("mvs: cannot read {}: {}; skipped", path.string(), e.what());
  }
  return {};
}

}  // namespace

DenseScene LoadDenseScene(const fs::path& dense_dir, ImageLoading loading,
                          const MvsOptions& options) {
  DenseScene scene;
  scene.sparse = ReadSparseModel(dense_dir / "sparse");
  for (const auto& [id, camera] : scene.sparse.cameras)
    if (camera.model != CameraModel::kPinhole && camera.model != CameraModel::kSimplePinhole)
      throw Error("mvs: camera " + std::to_string(id) + " in " + (dense_dir / "sparse").string() +
                      " is " + CameraModelName(camera.model),
                  "dense stereo needs undistorted PINHOLE cameras", "re-run the undistort stage");
  for (const auto& [id, image] : scene.sparse.images) {
    DenseView view;
    view.image_id = id;
    view.name = image.name;
    const fs::path path = dense_dir / "images" / image.name;
    const Camera camera = scene.sparse.cameras.at(image.camera_id);
    if (loading == ImageLoading::kEager) {
      view.grey = ReadGrey(path, camera, options);
    } else if (!fs::exists(path)) {
      spdlog::warn("mvs: {} is missing; skipped", path.string());
    } else {
      view.load_grey = [path, camera, options] { return ReadGrey(path, camera, options); };
    }
    scene.views.push_back(std::move(view));
  }
  return scene;
}

void WriteViewMaps(const fs::path& stereo_dir, const MvsViewResult& result) {
  const std::string file = result.name + "." + MapKindName(result.kind) + ".bin";
  fs::create_directories((stereo_dir / "depth_maps" / file).parent_path());
  fs::create_directories((stereo_dir / "normal_maps" / file).parent_path());
  WriteColmapMap(stereo_dir / "depth_maps" / file, result.depth);
  WriteColmapMap(stereo_dir / "normal_maps" / file, result.normal);
}

bool ReadViewMaps(const fs::path& stereo_dir, const std::string& name, MapKind kind,
                  FloatMap* depth, FloatMap* normal) {
  const std::string file = name + "." + MapKindName(kind) + ".bin";
  try {
    *depth = ReadColmapMap(stereo_dir / "depth_maps" / file);
    if (normal) *normal = ReadColmapMap(stereo_dir / "normal_maps" / file);
  } catch (const Error& e) {
    spdlog::warn("mvs: cannot read back the maps of {}: {}", name, e.what());
    return false;
  }
  return true;
}

namespace {
void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out) throw Error("mvs: cannot write " + tmp.string(), "", "check free disk space");
  }
  fs::rename(tmp, path);
}
}  // namespace

void WriteStereoConfigs(const fs::path& stereo_dir, const MvsSummary& summary) {
  std::string patch_match, fusion;
  for (const MvsViewStats& v : summary.views) {
    patch_match += v.name + "\n";
    if (v.source_names.empty()) {
      patch_match += "__auto__, 20\n";
    } else {
      for (size_t i = 0; i < v.source_names.size(); ++i)
        patch_match += (i ? ", " : "") + v.source_names[i];
      patch_match += "\n";
    }
    if (v.has_maps) fusion += v.name + "\n";
  }
  WriteText(stereo_dir / "patch-match.cfg", patch_match);
  WriteText(stereo_dir / "fusion.cfg", fusion);
}

}  // namespace handrig
