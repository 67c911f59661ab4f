#include <map>

#include "handrig/core/log.h"
#include "handrig/core/files.h"
#include "handrig/ingest/ingest.h"
#include "pipeline/stages.h"

namespace handrig {

StageResult RunIngestStage(StageContext& ctx) {
  const auto photos = ListPhotos(ctx.photos_dir);
  const auto images_dir = ctx.tmp / "images";
  const IngestSummary ingest = IngestPhotos(photos, ctx.config->ingest, images_dir);
  WriteJson(ctx.Out("images.json"), ToJson(ingest));

  std::map<std::string, int> fates;
  std::map<std::string, int> focal_sources;
  for (const IngestRecord& r : ingest.records) {
    ++fates[EnumToString(r.fate)];
    if (r.fate == ImageFate::kUsed) ++focal_sources[EnumToString(r.focal_source)];
  }
  StageResult result;
  result.summary = {{"photos", ingest.records.size()},
                    {"used", ingest.NumUsed()},
                    {"skipped", ingest.records.size() - ingest.NumUsed()},
                    {"cameras", ingest.NumCameras()},
                    {"fates", fates},
                    {"focal_sources", focal_sources}};
  result.line = fmt::format("{} of {} photos used, {} camera{}", ingest.NumUsed(),
                            ingest.records.size(), ingest.NumCameras(),
                            ingest.NumCameras() == 1 ? "" : "s");
  return result;
}

}  // namespace handrig
