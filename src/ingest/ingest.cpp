#include "handrig/ingest/ingest.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>
#include <tuple>

#include "handrig/io/image.h"

namespace handrig {

void IngestOptions::Describe(Fields& f) {
  f("max_image_size", max_image_size, "longest side of the written images, px");
  f("min_images", min_images, "fewer usable photos than this is an error");
  f("min_image_size", min_image_size, "photos whose shorter side is below this are skipped, px");
  f("jpeg_quality", jpeg_quality, "JPEG quality of the written images, 1..100");
  f("default_focal_35mm", default_focal_35mm,
    "focal prior when EXIF has none, mm 35-mm-equivalent (diagonal)");
}

void IngestOptions::Check() const {
  Require(max_image_size >= 64 && max_image_size <= 16384, "max_image_size", "in 64..16384");
  Require(min_images >= 2, "min_images", "at least 2");
  Require(min_image_size >= 16 && min_image_size <= max_image_size, "min_image_size",
          "in 16..max_image_size");
  Require(jpeg_quality >= 1 && jpeg_quality <= 100, "jpeg_quality", "in 1..100");
  Require(default_focal_35mm >= 8 && default_focal_35mm <= 800, "default_focal_35mm",
          "in 8..800 (mm, 35-mm-equivalent)");
}

double DownscaleFactor(int width, int height, int max_image_size) {
  HR_CHECK(width > 0 && height > 0 && max_image_size > 0, "DownscaleFactor: empty size");
  return std::min(1.0, static_cast<double>(max_image_size) / std::max(width, height));
}

PreparedImage OrientAndDownscale(const cv::Mat& stored, int orientation, int max_image_size) {
  cv::Mat oriented = ApplyExifOrientation(stored, orientation);
  const double factor = DownscaleFactor(oriented.cols, oriented.rows, max_image_size);
  if (factor >= 1.0) return {oriented, 1.0};
  const cv::Size size(std::max(1, static_cast<int>(std::lround(oriented.cols * factor))),
                      std::max(1, static_cast<int>(std::lround(oriented.rows * factor))));
  PreparedImage out;
  cv::resize(oriented, out.image, size, 0, 0, cv::INTER_AREA);
  out.scale = static_cast<double>(std::max(size.width, size.height)) /
              std::max(oriented.cols, oriented.rows);
  return out;
}

std::vector<int> FindDuplicates(const std::vector<std::string>& hashes) {
  std::vector<int> first_of(hashes.size(), -1);
  std::map<std::string, int> seen;
  for (int i = 0; i < static_cast<int>(hashes.size()); ++i) {
    if (hashes[i].empty()) continue;
    const auto [it, inserted] = seen.emplace(hashes[i], i);
    if (!inserted) first_of[i] = it->second;
  }
  return first_of;
}

namespace {

std::string SanitisedStem(const std::filesystem::path& source) {
  std::string stem = source.stem().string();
  for (char& c : stem) {
    const auto u = static_cast<unsigned char>(c);
    if (!(std::isalnum(u) || c == '.' || c == '_' || c == '-') || u >= 0x80) c = '_';
  }
  return stem.empty() ? "image" : stem;
}

std::string Lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

}  // namespace

std::vector<std::string> UniqueOutputNames(const std::vector<std::filesystem::path>& sources) {
  std::set<std::string> taken;  // lowercase names
  std::vector<std::string> names;
  for (const auto& source : sources) {
    const std::string stem = SanitisedStem(source);
    std::string name = stem + ".jpg";
    for (int n = 2; taken.count(Lower(name)); ++n) name = stem + "_" + std::to_string(n) + ".jpg";
    taken.insert(Lower(name));
    names.push_back(name);
  }
  return names;
}

void AssignCameraIds(std::vector<IngestRecord>& records) {
  using Key = std::tuple<std::string, std::string, int, int, long long>;
  std::map<Key, int> ids;
  for (auto& r : records) {
    r.camera_id = 0;
    if (r.fate != ImageFate::kUsed) continue;
    const Key key{r.make, r.model, r.width, r.height, std::llround(r.focal_px * 1000.0)};
    const auto [it, inserted] = ids.emplace(key, static_cast<int>(ids.size()) + 1);
    r.camera_id = it->second;
  }
}

int IngestSummary::NumUsed() const {
  return static_cast<int>(std::count_if(records.begin(), records.end(),
                                        [](const auto& r) { return r.fate == ImageFate::kUsed; }));
}

int IngestSummary::NumCameras() const {
  std::set<int> ids;
  for (const auto& r : records)
    if (r.fate == ImageFate::kUsed) ids.insert(r.camera_id);
  return static_cast<int>(ids.size());
}

}  // namespace handrig
