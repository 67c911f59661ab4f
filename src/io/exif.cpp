#include "handrig/io/exif.h"

#include <libheif/heif.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <vector>

// exiv2 0.27's API hands out std::auto_ptr, deprecated since C++11.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
#include <exiv2/exiv2.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/io/image.h"

namespace handrig {

namespace {

void ExivLogToSpdlog(int level, const char* message) {
  std::string text(message ? message : "");
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  spdlog::debug("exiv2 ({}): {}", level, text);
}

// Global exiv2 set-up, once: quiet logging, HEIF (BMFF) support, XMP toolkit initialised before
// any thread parses XMP (exiv2's documented requirement for multi-threaded use).
void InitExiv2() {
  static std::once_flag once;
  std::call_once(once, [] {
    Exiv2::LogMsg::setHandler(ExivLogToSpdlog);
    Exiv2::XmpParser::initialize();
    Exiv2::enableBMFF(true);
  });
}

std::string Trim(std::string text) {
  const char* space = " \t\r\n";
  while (!text.empty() && (text.back() == '\0' || std::strchr(space, text.back()))) text.pop_back();
  const size_t first = text.find_first_not_of(space);
  return first == std::string::npos ? std::string() : text.substr(first);
}

const Exiv2::Exifdatum* Find(const Exiv2::ExifData& exif, const char* key) {
  const auto it = exif.findKey(Exiv2::ExifKey(key));
  if (it == exif.end() || it->count() == 0) return nullptr;
  return &*it;
}

std::optional<double> PositiveDouble(const Exiv2::ExifData& exif, const char* key) {
  const auto* datum = Find(exif, key);
  if (!datum) return std::nullopt;
  // toFloat() is single precision; rationals are divided in double instead.
  const bool rational =
      datum->typeId() == Exiv2::unsignedRational || datum->typeId() == Exiv2::signedRational;
  const Exiv2::Rational r = rational ? datum->toRational(0) : Exiv2::Rational(0, 0);
  const double value = rational ? static_cast<double>(r.first) / r.second : datum->toFloat(0);
  if (!std::isfinite(value) || value <= 0) return std::nullopt;
  return value;
}

std::optional<int> PositiveInt(const Exiv2::ExifData& exif, const char* key) {
  const auto* datum = Find(exif, key);
  if (!datum) return std::nullopt;
  const long value = datum->toLong(0);
  if (value <= 0 || value > 1'000'000'000) return std::nullopt;
  return static_cast<int>(value);
}

ExifInfo FromExifData(const Exiv2::ExifData& exif) {
  ExifInfo info;
  if (const auto* make = Find(exif, "Exif.Image.Make")) info.make = Trim(make->toString());
  if (const auto* model = Find(exif, "Exif.Image.Model")) info.model = Trim(model->toString());
  const int orientation = PositiveInt(exif, "Exif.Image.Orientation").value_or(1);
  info.orientation = orientation >= 1 && orientation <= 8 ? orientation : 1;
  info.focal_length_mm = PositiveDouble(exif, "Exif.Photo.FocalLength");
  info.focal_length_35mm = PositiveDouble(exif, "Exif.Photo.FocalLengthIn35mmFilm");
  info.focal_plane_x_resolution = PositiveDouble(exif, "Exif.Photo.FocalPlaneXResolution");
  info.focal_plane_resolution_unit = PositiveInt(exif, "Exif.Photo.FocalPlaneResolutionUnit");
  info.pixel_x_dimension = PositiveInt(exif, "Exif.Photo.PixelXDimension");
  info.pixel_y_dimension = PositiveInt(exif, "Exif.Photo.PixelYDimension");
  return info;
}

// The raw Exif block of a HEIF's primary image via libheif: a 4-byte big-endian offset to the
// TIFF header, then the TIFF-structured EXIF. Empty when there is none.
std::vector<uint8_t> HeifExifTiff(const std::filesystem::path& path) {
  std::unique_ptr<heif_context, void (*)(heif_context*)> ctx(heif_context_alloc(),
                                                             heif_context_free);
  if (heif_context_read_from_file(ctx.get(), path.c_str(), nullptr).code != heif_error_Ok)
    return {};
  heif_image_handle* raw = nullptr;
  if (heif_context_get_primary_image_handle(ctx.get(), &raw).code != heif_error_Ok) return {};
  std::unique_ptr<heif_image_handle, void (*)(const heif_image_handle*)> handle(
      raw, heif_image_handle_release);
  heif_item_id id = 0;
  if (heif_image_handle_get_list_of_metadata_block_IDs(handle.get(), "Exif", &id, 1) < 1) return {};
  std::vector<uint8_t> block(heif_image_handle_get_metadata_size(handle.get(), id));
  if (block.size() < 4) return {};
  if (heif_image_handle_get_metadata(handle.get(), id, block.data()).code != heif_error_Ok)
    return {};
  const size_t offset = 4 + ((size_t{block[0]} << 24) | (size_t{block[1]} << 16) |
                             (size_t{block[2]} << 8) | block[3]);
  if (offset >= block.size()) return {};
  return {block.begin() + static_cast<long>(offset), block.end()};
}

ExifInfo ReadHeifExifWithLibheif(const std::filesystem::path& path) {
  const std::vector<uint8_t> tiff = HeifExifTiff(path);
  if (tiff.empty()) return {};
  Exiv2::ExifData exif;
  Exiv2::ExifParser::decode(exif, tiff.data(), static_cast<uint32_t>(tiff.size()));
  return FromExifData(exif);
}

Exiv2::ExifData ReadExifData(const std::filesystem::path& path) {
  auto image = Exiv2::ImageFactory::open(path.string());
  image->readMetadata();
  return image->exifData();
}

}  // namespace

ExifInfo ReadExif(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw Error("cannot read EXIF of " + path.string(), "the file does not exist");
  }
  InitExiv2();
  Exiv2::ExifData exif;
  try {
    exif = ReadExifData(path);
  } catch (const Exiv2::AnyError& e) {
    spdlog::debug("exiv2 cannot read {}: {}", path.string(), e.what());
  }
  if (!exif.empty()) return FromExifData(exif);
  if (!ReadImageAppliesOrientation(path)) return {};
  try {
    return ReadHeifExifWithLibheif(path);
  } catch (const Exiv2::AnyError& e) {
    spdlog::debug("cannot parse the HEIF Exif block of {}: {}", path.string(), e.what());
    return {};
  }
}

namespace {

// Exact for focal lengths given to 1/1000 mm.
Exiv2::URational ToRational(double value) {
  return {static_cast<uint32_t>(std::lround(value * 1000.0)), 1000};
}

void SetTags(Exiv2::ExifData& exif, const ExifInfo& info) {
  exif["Exif.Image.Make"] = info.make;
  exif["Exif.Image.Model"] = info.model;
  exif["Exif.Image.Orientation"] = static_cast<uint16_t>(info.orientation);
  if (info.focal_length_mm) exif["Exif.Photo.FocalLength"] = ToRational(*info.focal_length_mm);
  if (info.focal_length_35mm) {
    exif["Exif.Photo.FocalLengthIn35mmFilm"] =
        static_cast<uint16_t>(std::lround(*info.focal_length_35mm));
  }
  if (info.focal_plane_x_resolution) {
    exif["Exif.Photo.FocalPlaneXResolution"] = ToRational(*info.focal_plane_x_resolution);
  }
  if (info.focal_plane_resolution_unit) {
    exif["Exif.Photo.FocalPlaneResolutionUnit"] =
        static_cast<uint16_t>(*info.focal_plane_resolution_unit);
  }
  if (info.pixel_x_dimension) {
    exif["Exif.Photo.PixelXDimension"] = static_cast<uint32_t>(*info.pixel_x_dimension);
  }
  if (info.pixel_y_dimension) {
    exif["Exif.Photo.PixelYDimension"] = static_cast<uint32_t>(*info.pixel_y_dimension);
  }
}

std::string ReadAll(Exiv2::BasicIo& io) {
  if (io.open() != 0) throw Error("exiv2 cannot reopen its in-memory image");
  std::string bytes(io.size(), '\0');
  const long read =
      io.read(reinterpret_cast<Exiv2::byte*>(bytes.data()), static_cast<long>(bytes.size()));
  io.close();
  if (read != static_cast<long>(bytes.size()))
    throw Error("exiv2 returned a short in-memory image");
  return bytes;
}

}  // namespace

void WriteExif(const std::filesystem::path& path, const ExifInfo& info) {
  HR_CHECK(info.orientation >= 1 && info.orientation <= 8, "EXIF orientation must be 1..8");
  InitExiv2();
  const std::string original = ReadFile(path);
  std::string updated;
  try {
    auto image = Exiv2::ImageFactory::open(reinterpret_cast<const Exiv2::byte*>(original.data()),
                                           static_cast<long>(original.size()));
    image->readMetadata();
    Exiv2::ExifData exif = image->exifData();
    SetTags(exif, info);
    image->setExifData(exif);
    image->writeMetadata();
    updated = ReadAll(image->io());
  } catch (const Exiv2::AnyError& e) {
    throw Error("cannot write EXIF to " + path.string(), std::string("exiv2: ") + e.what(),
                "EXIF can be written to JPEG files");
  }
  WriteFileAtomic(path, updated);
}

}  // namespace handrig

#pragma GCC diagnostic pop
