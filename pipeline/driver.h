#pragma once
// The driver behind `run-pipeline`, `run-stage` and `status`: decides which stages are up to date
// (DESIGN.md §3), runs the others with atomic outputs, and keeps the manifest. Returns exit codes:
// 0 ok, 2 unusable input or options, 3 a stage failed.
#include <filesystem>
#include <string>
#include <vector>

namespace handrig {

struct DriverOptions {
  std::filesystem::path workspace;
  std::filesystem::path photos_dir;        // empty: the one recorded in the manifest
  std::filesystem::path config_file;       // empty: none
  std::vector<std::string> assignments;    // --set section.key=value
  std::string from;                        // run-pipeline: force this stage and all after it
  std::string to;                          // run-pipeline: stop after this stage
  int threads = 0;                         // <= 0: all cores
};

class StageTable;

int RunPipeline(const StageTable& stages, const DriverOptions& options);
int RunSingleStage(const StageTable& stages, const std::string& stage, const DriverOptions& options);
int PrintStatus(const StageTable& stages, const std::filesystem::path& workspace);

}  // namespace handrig
