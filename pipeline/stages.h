#pragma once
// The stage table (DESIGN.md §2). A stage reads files that earlier stages wrote under WS and
// writes its own outputs under ctx.tmp; the driver moves them into WS only when the stage succeeds.
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "handrig/io/depth_map.h"
#include "pipeline/config.h"

namespace handrig {

struct StageContext {
  std::filesystem::path workspace;   // WS: read inputs here
  std::filesystem::path tmp;         // WS/.tmp/<stage>: write outputs here, same relative paths
  std::filesystem::path log_file;    // WS/logs/<stage>.log: COLMAP output goes here too
  std::filesystem::path photos_dir;  // the user's photos (ingest only)
  const Config* config = nullptr;
  int threads = 1;
  std::string fingerprint;  // of this stage run (options + inputs), recorded in the manifest

  std::filesystem::path In(const std::string& relative) const { return workspace / relative; }
  std::filesystem::path Out(const std::string& relative) const;  // creates parent folders
};

struct StageResult {
  nlohmann::json summary = nlohmann::json::object();  // counts and metrics, kept in the manifest
  std::string line;                                   // one human line: "24 images, 1 camera"
};

struct StageDef {
  std::string name;
  int version = 1;                   // bump when the stage's code changes what it writes
  std::vector<std::string> inputs;   // stages whose outputs it reads
  std::vector<std::string> outputs;  // relative to WS
  std::function<StageResult(StageContext&)> run;  // empty: not implemented yet
  bool reads_photos =
      false;  // reads the user's photos folder: its listing is part of the fingerprint
};

// Stages in run order: every stage comes after the stages it reads.
class StageTable {
 public:
  explicit StageTable(std::vector<StageDef> stages);
  const std::vector<StageDef>& all() const { return stages_; }
  const StageDef* Find(const std::string& name) const;  // nullptr when unknown
  int Index(const std::string& name) const;             // -1 when unknown
  std::string Names() const;                            // "ingest, features, ..."
  // True when `stage` reads the outputs of `other`, directly or through other stages.
  bool DependsOn(const StageDef& stage, const StageDef& other) const;

 private:
  std::vector<StageDef> stages_;
};

// The depth map of an image (WS/dense/stereo/depth_maps): the geometric one when the mvs stage
// wrote it, else the photometric one, else none (width 0). It may be smaller than the image.
FloatMap ReadDepthMap(const StageContext& ctx, const std::string& image_name);

// handrig's pipeline (DESIGN.md §2).
const StageTable& PipelineStages();

// Stage functions (pipeline/stage_*.cpp).
StageResult RunIngestStage(StageContext& ctx);
StageResult RunFeaturesStage(StageContext& ctx);
StageResult RunMatchingStage(StageContext& ctx);
StageResult RunSfmStage(StageContext& ctx);
StageResult RunUndistortStage(StageContext& ctx);
StageResult RunKeypoints2dStage(StageContext& ctx);
StageResult RunMvsStage(StageContext& ctx);
StageResult RunKeypoints3dStage(StageContext& ctx);
StageResult RunSegmentStage(StageContext& ctx);
StageResult RunMeshStage(StageContext& ctx);
StageResult RunSkeletonStage(StageContext& ctx);
StageResult RunSkinStage(StageContext& ctx);
StageResult RunTextureStage(StageContext& ctx);
StageResult RunExportStage(StageContext& ctx);
StageResult RunFusionStage(StageContext& ctx);

}  // namespace handrig
