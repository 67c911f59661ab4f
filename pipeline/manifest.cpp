#include "pipeline/manifest.h"

#include "handrig/core/error.h"
#include "handrig/core/files.h"

namespace handrig {

namespace {

constexpr int kManifestVersion = 1;

StageStatus StatusFromName(const std::string& name) {
  if (name == "done") return StageStatus::kDone;
  if (name == "failed") return StageStatus::kFailed;
  return StageStatus::kRunning;
}

nlohmann::json ToJson(const StageRecord& r) {
  return {{"status", StatusName(r.status)},
          {"fingerprint", r.fingerprint},
          {"outputs", r.outputs},
          {"started", r.started},
          {"duration_s", r.duration_s},
          {"cpu_s", r.cpu_s},
          {"peak_rss_mb", r.peak_rss_mb},
          {"summary", r.summary},
          {"error", r.error},
          {"run_id", r.run_id},
          {"input_runs", r.input_runs}};
}

StageRecord RecordFromJson(const nlohmann::json& j) {
  StageRecord r;
  r.status = StatusFromName(j.value("status", "running"));
  r.fingerprint = j.value("fingerprint", "");
  r.outputs = j.value("outputs", std::vector<std::string>{});
  r.started = j.value("started", "");
  r.duration_s = j.value("duration_s", 0.0);
  r.cpu_s = j.value("cpu_s", 0.0);
  r.peak_rss_mb = j.value("peak_rss_mb", 0.0);
  r.summary = j.value("summary", nlohmann::json::object());
  r.error = j.value("error", "");
  r.run_id = j.value("run_id", "");
  r.input_runs = j.value("input_runs", std::map<std::string, std::string>{});
  return r;
}

}  // namespace

std::string StatusName(StageStatus status) {
  switch (status) {
    case StageStatus::kDone:
      return "done";
    case StageStatus::kFailed:
      return "failed";
    case StageStatus::kRunning:
      return "running";
  }
  return "running";
}

Manifest Manifest::Load(const std::filesystem::path& workspace) {
  Manifest m;
  const auto path = workspace / "manifest.json";
  if (!std::filesystem::exists(path)) return m;
  const nlohmann::json j = ReadJson(path);
  try {
    m.photos_dir = j.value("photos_dir", "");
    m.photos_listing = j.value("photos_listing", "");
    for (const auto& [name, record] : j.at("stages").items())
      m.stages[name] = RecordFromJson(record);
  } catch (const nlohmann::json::exception& e) {
    throw InputError("the workspace manifest " + path.string() + " is damaged", e.what(),
                     "delete it to start the workspace afresh");
  }
  return m;
}

void Manifest::Save(const std::filesystem::path& workspace) const {
  nlohmann::json stages_json = nlohmann::json::object();
  for (const auto& [name, record] : stages) stages_json[name] = ToJson(record);
  WriteJson(workspace / "manifest.json", {{"version", kManifestVersion},
                                          {"photos_dir", photos_dir.string()},
                                          {"photos_listing", photos_listing},
                                          {"stages", stages_json}});
}

const StageRecord* Manifest::Find(const std::string& stage) const {
  const auto it = stages.find(stage);
  return it == stages.end() ? nullptr : &it->second;
}

}  // namespace handrig
