#include "pipeline/tools.h"

#include <cstdio>

#include "handrig/core/error.h"
#include "handrig/core/log.h"
#include "handrig/core/files.h"
#include "handrig/eval/evaluate.h"
#include "handrig/synth/capture.h"

namespace handrig {

namespace {

void SetSynthField(SynthOptions* options, const std::string& key, const std::string& value) {
  for (Field& f : FieldsOf(*options)) {
    if (f.name != key) continue;
    f.set(value);
    return;
  }
  std::string known;
  for (const Field& f : FieldsOf(*options)) known += (known.empty() ? "" : ", ") + f.name;
  throw InputError("synth: unknown option '" + key + "'", "options: " + known);
}

void ParseSize(const std::string& size, SynthOptions* options) {
  const auto x = size.find('x');
  if (x == std::string::npos || !ParseInt(size.substr(0, x), &options->width) ||
      !ParseInt(size.substr(x + 1), &options->height))
    throw InputError("--size " + size + ": expected WIDTHxHEIGHT", "", "for example --size 1600x1200");
}

}  // namespace

int RunSynth(const SynthCommand& command) {
  SynthOptions options;
  for (const std::string& a : command.assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos) throw InputError("--set " + a + ": expected key=value");
    SetSynthField(&options, a.substr(0, eq), a.substr(eq + 1));
  }
  if (!command.size.empty()) ParseSize(command.size, &options);
  if (command.views > 0) options.views = command.views;
  if (command.seed >= 0) options.seed = command.seed;
  if (!command.pose.empty()) SetSynthField(&options, "pose", command.pose);
  if (!command.hand.empty()) SetSynthField(&options, "hand", command.hand);
  options.Check();
  const SynthSummary s = GenerateCapture(options, command.out_dir);
  spdlog::info("synth: {} views of {}x{} px ({} stored rotated), f = {:.1f} px, hand mesh {} "
               "triangles, hand covers {:.0f} % of a view on average; {:.1f} s",
               s.views, s.width, s.height, s.rotated_views, s.focal_px, s.hand_triangles,
               100 * s.mean_hand_coverage, s.total_seconds);
  if (s.views_without_hand > 0)
    spdlog::info("synth: {} views are panned away from the hand (no hand in frame)",
                 s.views_without_hand);
  if (s.views_with_second_hand > 0)
    spdlog::info("synth: {} views show part of the second hand", s.views_with_second_hand);
  spdlog::info("synth: photos in {}, ground truth in {}", (command.out_dir / "images").string(),
               (command.out_dir / "gt").string());
  return 0;
}

int RunEval(const std::filesystem::path& workspace, const std::filesystem::path& gt_dir,
            const std::filesystem::path& json_file, const std::filesystem::path& mesh_file,
            const std::vector<std::string>& only) {
  if (!mesh_file.empty() && !std::filesystem::is_regular_file(mesh_file))
    throw InputError("no mesh at " + mesh_file.string(), "--mesh names a PLY file to evaluate",
                     "give the path of an existing .ply mesh");
  const nlohmann::json report = EvaluateWorkspace(workspace, gt_dir, mesh_file, only);
  std::printf("%s", FormatEvalReport(report).c_str());
  if (!json_file.empty()) WriteJson(json_file, report);
  return 0;
}

}  // namespace handrig
