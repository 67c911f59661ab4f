// images.json: the ingest stage's record of every input, read by later stages.
#include "handrig/core/error.h"
#include "handrig/ingest/ingest.h"

namespace handrig {

namespace {

constexpr int kImagesJsonVersion = 1;

nlohmann::json RecordToJson(const IngestRecord& r) {
  return {
      {"source", r.source.string()},
      {"fate", EnumToString(r.fate)},
      {"reason", r.reason},
      {"name", r.output_name},
      {"width", r.width},
      {"height", r.height},
      {"source_width", r.source_width},
      {"source_height", r.source_height},
      {"focal_px", r.focal_px},
      {"focal_source", EnumToString(r.focal_source)},
      {"camera_id", r.camera_id},
      {"exif_orientation", r.exif_orientation},
      {"make", r.make},
      {"model", r.model},
      {"hash", r.content_hash},
  };
}

template <class E>
E EnumFromJson(const nlohmann::json& j, const char* key) {
  E value{};
  const std::string text = j.at(key).get<std::string>();
  if (!EnumFromString(text, &value)) {
    throw Error("images.json is malformed",
                std::string(key) + " '" + text + "' is not one of " + EnumChoices<E>(),
                "re-run the ingest stage");
  }
  return value;
}

IngestRecord RecordFromJson(const nlohmann::json& j) {
  IngestRecord r;
  r.source = j.at("source").get<std::string>();
  r.fate = EnumFromJson<ImageFate>(j, "fate");
  r.reason = j.at("reason").get<std::string>();
  r.output_name = j.at("name").get<std::string>();
  r.width = j.at("width").get<int>();
  r.height = j.at("height").get<int>();
  r.source_width = j.at("source_width").get<int>();
  r.source_height = j.at("source_height").get<int>();
  r.focal_px = j.at("focal_px").get<double>();
  r.focal_source = EnumFromJson<FocalSource>(j, "focal_source");
  r.camera_id = j.at("camera_id").get<int>();
  r.exif_orientation = j.at("exif_orientation").get<int>();
  r.make = j.at("make").get<std::string>();
  r.model = j.at("model").get<std::string>();
  r.content_hash = j.at("hash").get<std::string>();
  return r;
}

}  // namespace

nlohmann::json ToJson(const IngestSummary& summary) {
  nlohmann::json images = nlohmann::json::array();
  for (const auto& r : summary.records) images.push_back(RecordToJson(r));
  return {{"version", kImagesJsonVersion},
          {"num_used", summary.NumUsed()},
          {"num_cameras", summary.NumCameras()},
          {"images", std::move(images)}};
}

IngestSummary IngestSummaryFromJson(const nlohmann::json& json) {
  IngestSummary summary;
  try {
    const int version = json.at("version").get<int>();
    if (version != kImagesJsonVersion) {
      throw Error("images.json has version " + std::to_string(version),
                  "this build reads version " + std::to_string(kImagesJsonVersion),
                  "re-run the ingest stage");
    }
    for (const auto& image : json.at("images")) summary.records.push_back(RecordFromJson(image));
  } catch (const nlohmann::json::exception& e) {
    throw Error("images.json is malformed", e.what(), "re-run the ingest stage");
  }
  return summary;
}

}  // namespace handrig
