// The ingest stage: classify every input, write the usable photos, explain the rest.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <map>

#include "handrig/core/error.h"
#include "handrig/core/hash.h"
#include "handrig/core/progress.h"
#include "handrig/core/threads.h"
#include "handrig/ingest/ingest.h"
#include "handrig/io/image.h"

namespace handrig {

namespace {

void Skip(IngestRecord& record, ImageFate fate, std::string reason) {
  record.fate = fate;
  record.reason = std::move(reason);
  record.output_name.clear();
}

std::string ErrorText(const Error& e) {
  return e.why().empty() ? std::string(e.what()) : std::string(e.what()) + ": " + e.why();
}

// Hashes every image file in parallel; files that cannot be read become kUnreadable.
void HashImages(std::vector<IngestRecord>& records) {
  ParallelFor(0, static_cast<int>(records.size()), [&](int i) {
    IngestRecord& r = records[i];
    if (r.fate != ImageFate::kUsed) return;
    try {
      r.content_hash = HashFileHex(r.source);
    } catch (const Error& e) {
      Skip(r, ImageFate::kUnreadable, ErrorText(e));
    }
  });
}

void MarkDuplicates(std::vector<IngestRecord>& records) {
  std::vector<std::string> hashes;
  for (const auto& r : records) hashes.push_back(r.fate == ImageFate::kUsed ? r.content_hash : "");
  const std::vector<int> first_of = FindDuplicates(hashes);
  for (size_t i = 0; i < records.size(); ++i) {
    if (first_of[i] < 0) continue;
    Skip(records[i], ImageFate::kDuplicate,
         "same content as " + records[first_of[i]].source.filename().string());
  }
}

void AssignOutputNames(std::vector<IngestRecord>& records) {
  std::vector<std::filesystem::path> sources;
  std::vector<IngestRecord*> candidates;
  for (auto& r : records) {
    if (r.fate != ImageFate::kUsed) continue;
    sources.push_back(r.source);
    candidates.push_back(&r);
  }
  const std::vector<std::string> names = UniqueOutputNames(sources);
  for (size_t i = 0; i < names.size(); ++i) candidates[i]->output_name = names[i];
}

// Decodes one photo, applies orientation and downscaling, writes it. Fills the record; a photo
// that cannot be decoded becomes kUnreadable, a failure to write throws.
void ProcessPhoto(IngestRecord& r, const IngestOptions& options,
                  const std::filesystem::path& out_dir) {
  ExifInfo exif;
  cv::Mat stored;
  try {
    exif = ReadExif(r.source);
    stored = ReadImage(r.source);
  } catch (const Error& e) {
    Skip(r, ImageFate::kUnreadable, ErrorText(e));
    return;
  }
  r.exif_orientation = exif.orientation;
  r.make = exif.make;
  r.model = exif.model;
  r.source_width = stored.cols;
  r.source_height = stored.rows;
  if (std::min(stored.cols, stored.rows) < options.min_image_size) {
    Skip(r, ImageFate::kTooSmall,
         "too small: " + std::to_string(stored.cols) + "x" + std::to_string(stored.rows) +
             " px, the shorter side must be at least " + std::to_string(options.min_image_size));
    return;
  }
  // libheif already applied the HEIF transformations, which include the orientation.
  const int orientation = ReadImageAppliesOrientation(r.source) ? 1 : exif.orientation;
  const FocalEstimate focal =
      FocalPixels(exif, stored.cols, stored.rows, options.default_focal_35mm);
  const PreparedImage prepared = OrientAndDownscale(stored, orientation, options.max_image_size);
  r.width = prepared.image.cols;
  r.height = prepared.image.rows;
  r.focal_px = focal.focal_px * prepared.scale;
  r.focal_source = focal.source;
  WriteJpeg(out_dir / r.output_name, prepared.image, options.jpeg_quality);
}

void ProcessPhotos(std::vector<IngestRecord>& records, const IngestOptions& options,
                   const std::filesystem::path& out_dir) {
  std::vector<int> todo;
  for (int i = 0; i < static_cast<int>(records.size()); ++i)
    if (records[i].fate == ImageFate::kUsed) todo.push_back(i);
  Progress progress("ingest", static_cast<long>(todo.size()));
  ParallelFor(0, static_cast<int>(todo.size()), [&](int k) {
    ProcessPhoto(records[todo[k]], options, out_dir);
    progress.Tick();
  });
}

std::string FateWord(ImageFate fate) {
  switch (fate) {
    case ImageFate::kUsed:
      return "used";
    case ImageFate::kUnreadable:
      return "unreadable";
    case ImageFate::kTooSmall:
      return "too small";
    case ImageFate::kDuplicate:
      return "duplicate";
    case ImageFate::kNotAnImage:
      return "not an image";
  }
  return "?";
}

// "5 unreadable (a.jpg, b.jpg, ...), 1 too small (c.jpg)", skipped fates in enum order.
std::string SkipCounts(const std::vector<IngestRecord>& records) {
  constexpr size_t kMaxNames = 5;
  std::map<ImageFate, std::vector<std::string>> names;
  for (const auto& r : records)
    if (r.fate != ImageFate::kUsed) names[r.fate].push_back(r.source.filename().string());
  std::string out;
  for (const auto& [fate, files] : names) {
    std::string list;
    for (size_t i = 0; i < std::min(files.size(), kMaxNames); ++i)
      list += (i ? ", " : "") + files[i];
    if (files.size() > kMaxNames) list += ", ...";
    out += (out.empty() ? "" : ", ") + std::to_string(files.size()) + " " + FateWord(fate) + " (" +
           list + ")";
  }
  return out;
}

void RequireEnoughUsable(const IngestSummary& summary, const IngestOptions& options) {
  const int used = summary.NumUsed();
  if (used >= options.min_images) return;
  const bool all_images = std::none_of(summary.records.begin(), summary.records.end(),
                                       [](auto& r) { return r.fate == ImageFate::kNotAnImage; });
  std::string what = std::to_string(used) + " usable of " + std::to_string(summary.records.size()) +
                     (all_images ? " photos" : " files");
  const std::string counts = SkipCounts(summary.records);
  if (!counts.empty()) what += ": " + counts;
  throw InputError(what,
                   "ingest needs at least " + std::to_string(options.min_images) +
                       " usable photos (option min_images); accepted: " + AcceptedImageExtensions(),
                   "take at least " + std::to_string(options.min_images) +
                       " sharp photos all around the hand (20-40 work best)");
}

void WarnSkipped(const std::vector<IngestRecord>& records) {
  for (const auto& r : records)
    if (r.fate != ImageFate::kUsed) spdlog::warn("skipping {}: {}", r.source.string(), r.reason);
}

}  // namespace

IngestSummary IngestPhotos(const std::vector<std::filesystem::path>& photos,
                           const IngestOptions& options,
                           const std::filesystem::path& images_out_dir) {
  options.Check();
  if (photos.empty()) {
    throw InputError("no photos given", "the ingest stage got an empty list of photos",
                     "put the photos (" + AcceptedImageExtensions() + ") in one folder");
  }
  IngestSummary summary;
  std::vector<std::filesystem::path> sorted = photos;
  std::sort(sorted.begin(), sorted.end());
  for (const auto& path : sorted) {
    IngestRecord& r = summary.records.emplace_back();
    r.source = path;
    if (!IsImageExtension(path)) {
      Skip(r, ImageFate::kNotAnImage,
           "not an image file (accepted: " + AcceptedImageExtensions() + ")");
    }
  }
  std::filesystem::create_directories(images_out_dir);
  HashImages(summary.records);
  MarkDuplicates(summary.records);
  AssignOutputNames(summary.records);
  ProcessPhotos(summary.records, options, images_out_dir);
  AssignCameraIds(summary.records);
  WarnSkipped(summary.records);
  RequireEnoughUsable(summary, options);
  spdlog::info("ingest: {} of {} photos usable, {} camera(s)", summary.NumUsed(),
               summary.records.size(), summary.NumCameras());
  return summary;
}

std::vector<std::filesystem::path> ListPhotos(const std::filesystem::path& dir) {
  if (!std::filesystem::is_directory(dir)) {
    throw InputError("photo folder " + dir.string() + " not found",
                     std::filesystem::exists(dir) ? "it is not a folder" : "it does not exist",
                     "give the folder that holds the photos");
  }
  std::vector<std::filesystem::path> photos;
  int others = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    if (name.starts_with(".")) continue;
    if (IsImageExtension(entry.path())) {
      photos.push_back(entry.path());
    } else {
      ++others;
    }
  }
  std::sort(photos.begin(), photos.end());
  if (photos.empty()) {
    throw InputError("no photos in " + dir.string(),
                     others ? std::to_string(others) + " file(s), none with an image extension"
                            : "the folder is empty",
                     "accepted: " + AcceptedImageExtensions() + " (any letter case)");
  }
  return photos;
}

}  // namespace handrig
