// Focal length in pixels from EXIF, with a small sensor-width table and a prior as fallbacks.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>

#include "handrig/ingest/ingest.h"

namespace handrig {

namespace {

struct SensorSpec {
  const char* make;   // normalised: first word of the EXIF make, lowercase alphanumerics
  const char* model;  // normalised EXIF model without the make
  double width_mm;    // long side of the active sensor area
};

// Cameras: the makers' stated sensor sizes. Phones (main camera): pixel pitch × 4032 px.
constexpr SensorSpec kSensors[] = {
    {"canon", "eos5dmarkii", 36.0},   // full frame 36.0 × 24.0
    {"canon", "eos5dmarkiii", 36.0},  // full frame 36.0 × 24.0
    {"canon", "eos6d", 35.8},         // full frame 35.8 × 23.9
    {"canon", "eos7d", 22.3},         // APS-C 22.3 × 14.9
    {"canon", "eos600d", 22.3},       // APS-C 22.3 × 14.9
    {"nikon", "d750", 35.9},          // FX 35.9 × 24.0
    {"nikon", "d3300", 23.5},         // DX 23.5 × 15.6
    {"nikon", "d7500", 23.5},         // DX 23.5 × 15.7
    {"sony", "ilce7m3", 35.6},        // α7 III, full frame 35.6 × 23.8
    {"sony", "dscrx100", 13.2},       // 1" type 13.2 × 8.8
    {"apple", "iphone8", 4.92},       // 1.22 µm × 4032
    {"apple", "iphonex", 4.92},       // 1.22 µm × 4032
    {"apple", "iphone11", 5.64},      // 1.4 µm × 4032
    {"google", "pixel3", 5.64},       // 1.4 µm × 4032
    {"samsung", "smg960f", 5.64},     // Galaxy S9, 1.4 µm × 4032
};

std::string Normalise(std::string_view text) {
  std::string out;
  for (const unsigned char c : text)
    if (std::isalnum(c)) out += static_cast<char>(std::tolower(c));
  return out;
}

std::string FirstWord(std::string_view text) {
  const size_t start = text.find_first_not_of(' ');
  if (start == std::string_view::npos) return {};
  const size_t end = text.find(' ', start);
  return std::string(text.substr(start, end == std::string_view::npos ? end : end - start));
}

bool Plausible(double focal_px, int width, int height) {
  const double longest = std::max(width, height);
  return std::isfinite(focal_px) && focal_px >= 0.2 * longest && focal_px <= 20.0 * longest;
}

std::optional<double> MillimetresPerUnit(int unit) {
  switch (unit) {
    case 2:
      return 25.4;
    case 3:
      return 10.0;
    case 4:
      return 1.0;
    default:
      return std::nullopt;
  }
}

std::optional<double> FromFocalPlane(const ExifInfo& exif, int width, int height) {
  if (!exif.focal_length_mm || !exif.focal_plane_x_resolution) return std::nullopt;
  // EXIF's default FocalPlaneResolutionUnit is 2 (inch).
  const auto mm_per_unit = MillimetresPerUnit(exif.focal_plane_resolution_unit.value_or(2));
  if (!mm_per_unit) return std::nullopt;
  double focal_px = *exif.focal_length_mm * *exif.focal_plane_x_resolution / *mm_per_unit;
  if (exif.pixel_x_dimension && exif.pixel_y_dimension) {
    const int written_longest = std::max(*exif.pixel_x_dimension, *exif.pixel_y_dimension);
    focal_px *= static_cast<double>(std::max(width, height)) / written_longest;
  }
  return focal_px;
}

std::optional<double> FromSensorTable(const ExifInfo& exif, int width, int height) {
  if (!exif.focal_length_mm) return std::nullopt;
  const auto sensor_width = NominalSensorWidthMm(exif.make, exif.model);
  if (!sensor_width) return std::nullopt;
  return *exif.focal_length_mm * std::max(width, height) / *sensor_width;
}

}  // namespace

std::optional<double> NominalSensorWidthMm(std::string_view make, std::string_view model) {
  const std::string make_key = Normalise(FirstWord(make));
  std::string model_key = Normalise(model);
  if (!make_key.empty() && model_key.starts_with(make_key)) model_key.erase(0, make_key.size());
  for (const auto& spec : kSensors)
    if (make_key == spec.make && model_key == spec.model) return spec.width_mm;
  return std::nullopt;
}

FocalEstimate FocalPixels(const ExifInfo& exif, int width, int height, double default_focal_35mm) {
  HR_CHECK(width > 0 && height > 0, "FocalPixels needs a non-empty image");
  const double diagonal = std::hypot(width, height);
  const auto accept = [&](std::optional<double> focal_px, FocalSource source) {
    if (focal_px && !Plausible(*focal_px, width, height)) {
      spdlog::debug("ignoring implausible focal {:.1f} px from {} for a {}x{} image", *focal_px,
                    EnumToString(source), width, height);
      return false;
    }
    return focal_px.has_value();
  };
  if (exif.focal_length_35mm) {
    const double focal_px = *exif.focal_length_35mm * diagonal / kFullFrameDiagonalMm;
    if (accept(focal_px, FocalSource::kExif35mm)) return {focal_px, FocalSource::kExif35mm};
  }
  if (const auto f = FromFocalPlane(exif, width, height); accept(f, FocalSource::kExifFocalPlane)) {
    return {*f, FocalSource::kExifFocalPlane};
  }
  if (const auto f = FromSensorTable(exif, width, height); accept(f, FocalSource::kSensorTable)) {
    return {*f, FocalSource::kSensorTable};
  }
  return {default_focal_35mm * diagonal / kFullFrameDiagonalMm, FocalSource::kPrior};
}

}  // namespace handrig
