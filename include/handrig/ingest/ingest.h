#pragma once
// Stage 1, ingest: a folder of phone photos -> images/*.jpg + images.json.
//
// Every input photo gets one IngestRecord saying what happened to it. Usable photos are decoded,
// turned to display orientation (EXIF orientation applied; HEIF transformations applied by
// libheif), downscaled so the longest side is at most max_image_size (never upscaled), and
// written as JPEG without EXIF. Their focal length in pixels, of the *written* image, goes into
// images.json together with a camera id shared by images of the same camera and size.
//
// Focal lengths: f_px is the pinhole focal length in pixels (square pixels assumed); it is
// invariant to 90° rotations of the image and scales with downscaling.
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "handrig/core/options.h"
#include "handrig/io/exif.h"

namespace handrig {

// Where a focal length came from, best first.
enum class FocalSource {
  kExif35mm,        // EXIF FocalLengthIn35mmFilm
  kExifFocalPlane,  // EXIF FocalLength and FocalPlaneXResolution
  kSensorTable,     // EXIF FocalLength and the nominal sensor width of the make/model
  kPrior,           // nothing usable in EXIF: IngestOptions::default_focal_35mm
};

template <>
struct EnumNames<FocalSource> {
  static constexpr std::array<std::pair<FocalSource, const char*>, 4> kNames = {{
      {FocalSource::kExif35mm, "exif_35mm"},
      {FocalSource::kExifFocalPlane, "exif_focal_plane"},
      {FocalSource::kSensorTable, "sensor_table"},
      {FocalSource::kPrior, "prior"},
  }};
};

// What ingest did with one input file.
enum class ImageFate {
  kUsed,        // written to images/
  kUnreadable,  // cannot be decoded (damaged, truncated, unsupported)
  kTooSmall,    // shorter side below min_image_size
  kDuplicate,   // same bytes as an earlier file (sorted order), which is kept
  kNotAnImage,  // extension is not an accepted image extension
};

template <>
struct EnumNames<ImageFate> {
  static constexpr std::array<std::pair<ImageFate, const char*>, 5> kNames = {{
      {ImageFate::kUsed, "used"},
      {ImageFate::kUnreadable, "unreadable"},
      {ImageFate::kTooSmall, "too_small"},
      {ImageFate::kDuplicate, "duplicate"},
      {ImageFate::kNotAnImage, "not_an_image"},
  }};
};

// Diagonal of the 36×24 mm full frame. Phone makers state the "35 mm equivalent" focal length for
// the same diagonal field of view (the usual convention; the image aspect is 4:3, not 3:2, so the
// width convention f35 / 36 * max(w, h) would differ by 4 %): f_px = f35 * diag_px / 43.27.
inline constexpr double kFullFrameDiagonalMm = 43.266615305567875;

struct IngestOptions {
  int max_image_size = 1600;  // longest side of the written images, px (smaller ones are kept)
  int min_images = 8;         // fewer usable photos than this is an error
  int min_image_size = 320;   // photos whose shorter side is below this are skipped, px
  int jpeg_quality = 95;      // JPEG quality of the written images, 1..100
  // Focal prior when EXIF gives nothing, mm 35-mm-equivalent (diagonal convention). 26 mm is the
  // main (wide) camera of most phones since ~2018 (iPhone XS..15: 26 mm, Galaxy S: 24-26 mm,
  // Pixel: 25-27 mm). For comparison COLMAP's prior 1.2 × max(w, h) is ~41 mm on a 4:3 image.
  double default_focal_35mm = 26.0;

  void Describe(Fields& f);
  void Check() const;  // throws InputError naming the bad option
};

struct FocalEstimate {
  double focal_px = 0;  // px, in the image of the given width × height
  FocalSource source = FocalSource::kPrior;
};

// Focal length in pixels of an image of `width` × `height` px (as decoded, before orientation is
// applied or any downscaling; since f_px is rotation-invariant a rotated copy gives the same).
// Sources in order, each used only when present and plausible (0.2..20 × the longest side):
//   kExif35mm:       f35 * hypot(w, h) / 43.27
//   kExifFocalPlane: FocalLength * FocalPlaneXResolution / unit (2 inch = 25.4 mm, 3 cm, 4 mm),
//                    scaled by max(w, h) / max(PixelXDimension, PixelYDimension) when those are
//                    given (the resolution refers to the image the camera wrote; comparing longest
//                    sides keeps this right when the file was rotated or resized since)
//   kSensorTable:    FocalLength * max(w, h) / NominalSensorWidthMm(make, model)
//   kPrior:          default_focal_35mm * hypot(w, h) / 43.27
FocalEstimate FocalPixels(const ExifInfo& exif, int width, int height,
                          double default_focal_35mm = IngestOptions{}.default_focal_35mm);

// Width (long side) of the sensor in mm for a few common cameras and phones: nominal sensor sizes
// from the makers' specifications (cameras) or pixel pitch × pixel count (phones), good to a few
// percent. Make/model are matched ignoring case, spaces and punctuation, and a model that repeats
// the make ("Canon EOS 6D") matches too. nullopt when unknown.
std::optional<double> NominalSensorWidthMm(std::string_view make, std::string_view model);

// Factor in (0, 1] that brings the longest side down to at most max_image_size.
double DownscaleFactor(int width, int height, int max_image_size);

struct PreparedImage {
  cv::Mat image;       // CV_8UC3 BGR, display orientation, longest side <= max_image_size
  double scale = 1.0;  // written longest side / stored longest side: multiply focal_px by this
};

// Applies `orientation` (EXIF 1..8) to a stored image, then downscales it (area interpolation).
PreparedImage OrientAndDownscale(const cv::Mat& stored, int orientation, int max_image_size);

// For each content hash, the index of the first earlier entry with the same hash, or -1 (also -1
// for empty hashes, which mean "not hashed").
std::vector<int> FindDuplicates(const std::vector<std::string>& hashes);

// A distinct output file name "<stem>.jpg" per source, in order. Characters other than
// [A-Za-z0-9._-] become '_'; a stem already taken (ignoring case) gets "_2", "_3", ...:
// {"a.jpg", "a.png"} -> {"a.jpg", "a_2.jpg"}.
std::vector<std::string> UniqueOutputNames(const std::vector<std::filesystem::path>& sources);

struct IngestRecord {
  std::filesystem::path source;  // the input file as given
  ImageFate fate = ImageFate::kUsed;
  std::string reason;       // why it was skipped, for the user ("" when used)
  std::string output_name;  // file name of the written image, e.g. "IMG_0001.jpg" ("" unless used)
  int width = 0;            // written image, display orientation after downscaling, px
  int height = 0;
  int source_width = 0;  // as decoded from the file (stored orientation), px; 0 when not decoded
  int source_height = 0;
  double focal_px = 0;  // focal length of the written image, px (0 unless used)
  FocalSource focal_source = FocalSource::kPrior;
  int camera_id = 0;         // 1-based id shared by images of one camera; 0 unless used
  int exif_orientation = 1;  // EXIF orientation as read (HEIF: already applied by libheif)
  std::string make;          // EXIF make/model ("" when absent)
  std::string model;
  std::string content_hash;  // HashFileHex of the source ("" when not hashed)

  bool operator==(const IngestRecord&) const = default;
};

struct IngestSummary {
  std::vector<IngestRecord> records;  // one per input, sorted by source path

  int NumUsed() const;
  int NumCameras() const;  // distinct camera ids among used records
};

// Sets camera_id of the used records: images with equal (make, model, width, height, focal_px to
// 1e-3 px) share an id; ids are 1, 2, ... in record order. Others get 0.
void AssignCameraIds(std::vector<IngestRecord>& records);

// Runs the stage: writes the usable photos to `images_out_dir` (created; give it an empty stage
// temp dir) and returns what happened to every input, sorted by path. Logs a warning per skipped
// file. Throws InputError when `photos` is empty or fewer than options.min_images are usable; the
// message counts the reasons and names the files ("3 usable of 8 photos: 5 unreadable (a.jpg,
// ...)"). Photos are processed on NumThreads() threads; the result does not depend on the count.
IngestSummary IngestPhotos(const std::vector<std::filesystem::path>& photos,
                           const IngestOptions& options,
                           const std::filesystem::path& images_out_dir);

// The image files directly in `dir` (not recursive), by IsImageExtension, sorted by path. Hidden
// files (".name", e.g. macOS "._IMG_1.JPG" resource forks) are left out. Throws InputError when
// `dir` is not a folder or holds no image files (listing the accepted extensions).
std::vector<std::filesystem::path> ListPhotos(const std::filesystem::path& dir);

// images.json: {"version": 1, "num_used", "num_cameras", "images": [record, ...]}, enums as
// their EnumNames strings. IngestSummaryFromJson throws Error when the document is malformed.
nlohmann::json ToJson(const IngestSummary& summary);
IngestSummary IngestSummaryFromJson(const nlohmann::json& json);

}  // namespace handrig
