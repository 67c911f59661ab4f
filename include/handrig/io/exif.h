#pragma once
// EXIF metadata of photos (exiv2 0.27; HEIC through libheif when exiv2 cannot read it).
//
// Only the tags the pipeline needs are read. An absent tag is an empty optional (or the default
// below); a photo without any EXIF is not an error.
#include <filesystem>
#include <optional>
#include <string>

namespace handrig {

struct ExifInfo {
  std::string make;     // Exif.Image.Make, trimmed ("" when absent)
  std::string model;    // Exif.Image.Model, trimmed
  int orientation = 1;  // Exif.Image.Orientation 1..8 (1 when absent or out of range)
  std::optional<double> focal_length_mm;    // Exif.Photo.FocalLength, true focal length, mm
  std::optional<double> focal_length_35mm;  // Exif.Photo.FocalLengthIn35mmFilm, mm equivalent
  // Exif.Photo.FocalPlaneXResolution: image pixels along the stored image's x axis (its width) per
  // focal_plane_resolution_unit on the sensor.
  std::optional<double> focal_plane_x_resolution;
  std::optional<int> focal_plane_resolution_unit;  // 2 = inch (EXIF default), 3 = cm, 4 = mm
  std::optional<int>
      pixel_x_dimension;  // Exif.Photo.PixelXDimension: stored width the camera wrote
  std::optional<int> pixel_y_dimension;  // Exif.Photo.PixelYDimension: stored height

  bool operator==(const ExifInfo&) const = default;
};

// Reads the EXIF of a JPEG, PNG, TIFF or HEIC/HEIF file. Throws handrig::Error when the file does
// not exist; returns defaults when it has no EXIF or exiv2 cannot parse it (the reason is logged at
// debug level; a broken image is reported by ReadImage, not here). Thread-safe.
ExifInfo ReadExif(const std::filesystem::path& path);

// Sets Make, Model, Orientation and, when present in `info`, FocalLength, FocalLengthIn35mmFilm,
// FocalPlaneXResolution/ResolutionUnit and PixelX/YDimension in an existing image file (JPEG is
// the tested case), keeping its other metadata and pixels. The file is replaced atomically.
// Throws Error when the file cannot be read or exiv2 cannot write that format.
void WriteExif(const std::filesystem::path& path, const ExifInfo& info);

}  // namespace handrig
