#pragma once
// The effective configuration: one options section per stage, named after the stage.
// Precedence, lowest first: built-in defaults, WS/config.yaml (the last run's effective config),
// `-c FILE`, `--set section.key=value`. The result is dumped back to WS/config.yaml.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "handrig/colmap/colmap.h"
#include "handrig/core/options.h"
#include "handrig/gltf/export.h"
#include "handrig/ingest/ingest.h"
#include "handrig/keypoints/hand_detector.h"
#include "handrig/keypoints/joints3d.h"
#include "handrig/mesh/mesh.h"
#include "handrig/mvs/mvs.h"
#include "handrig/rig/skeleton.h"
#include "handrig/rig/skin.h"
#include "handrig/segment/segment.h"
#include "handrig/sfm/global_mapper.h"
#include "handrig/texture/texture.h"

namespace handrig {

// The sfm section: colmap mapper's options and handrig's global mapper's (keys global_*).
struct SfmStageOptions : SfmOptions {
  GlobalMapperOptions global;

  void Describe(Fields& f) {
    SfmOptions::Describe(f);
    global.Describe(f);
  }
  void Check() const {
    SfmOptions::Check();
    global.Check();
  }
};

struct Config {
  IngestOptions ingest;
  FeaturesOptions features;
  MatchingOptions matching;
  SfmStageOptions sfm;
  UndistortOptions undistort;
  HandDetectorOptions keypoints2d;
  MvsOptions mvs;
  Joints3dOptions keypoints3d;
  SegmentOptions segment;
  MeshOptions mesh;
  SkeletonOptions skeleton;
  SkinOptions skin;
  TextureOptions texture;
  ExportOptions export_;  // section "export" (a C++ keyword)
  FusionOptions fusion;

  // The fields of a stage's section; empty for a stage without options.
  std::vector<Field> SectionFields(std::string_view section);
  void Check() const;
};

// Names of the sections that have options, in pipeline order.
const std::vector<std::string>& ConfigSections();

// Reads a YAML file of `section: {key: value}` maps into `config`. Malformed values throw
// InputError naming the file and the key; so do unknown sections or keys, unless `unknown` is
// kWarn (for WS/config.yaml, which another handrig version may have written).
enum class UnknownKeys { kReject, kWarn };
void LoadConfigFile(const std::filesystem::path& path, Config* config,
                    UnknownKeys unknown = UnknownKeys::kReject);
// Applies one `section.key=value` assignment.
void ApplyAssignment(std::string_view assignment, Config* config);
// The whole config as commented YAML.
std::string DumpConfig(Config& config);

}  // namespace handrig
