#pragma once
// WS/manifest.json: one record per stage (DESIGN.md §3). Saved atomically after every change.
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace handrig {

enum class StageStatus { kDone, kFailed, kRunning };

struct StageRecord {
  StageStatus status = StageStatus::kRunning;
  std::string fingerprint;
  std::vector<std::string> outputs;  // paths relative to WS
  std::string started;               // ISO 8601, UTC
  double duration_s = 0;             // wall time
  double cpu_s = 0;                  // CPU time (user + system) of handrig's threads and of the
                                     // programs it ran: unlike duration_s, other work on the
                                     // machine barely changes it
  double peak_rss_mb = 0;            // peak of handrig and of the programs it ran, so far
  nlohmann::json summary = nlohmann::json::object();  // the stage's counts, metrics, warnings
  std::string error;                                  // failed: the message shown to the user
  std::string run_id;                                 // unique per run of the stage
  std::map<std::string, std::string> input_runs;  // input stage → its run_id when this one ran
};

struct Manifest {
  std::filesystem::path photos_dir;  // absolute; the input of ingest
  std::string photos_listing;        // hash of the photos' names, sizes and times at ingest
  std::map<std::string, StageRecord> stages;

  static Manifest Load(const std::filesystem::path& workspace);  // empty when missing
  void Save(const std::filesystem::path& workspace) const;       // atomic
  const StageRecord* Find(const std::string& stage) const;
};

std::string StatusName(StageStatus status);

}  // namespace handrig
