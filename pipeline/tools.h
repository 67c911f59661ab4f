#pragma once
// The commands beside the pipeline: `synth` (a capture with ground truth) and `eval`.
#include <filesystem>
#include <string>
#include <vector>

namespace handrig {

struct SynthCommand {
  std::filesystem::path out_dir;
  std::string size;                      // "WxH", empty: the default
  std::vector<std::string> assignments;  // key=value for any SynthOptions field
  // The named flags, applied after the assignments when given.
  int views = 0;
  std::string pose, hand;
  int seed = -1;
};

int RunSynth(const SynthCommand& command);

// Prints the accuracy report of `workspace` against the ground truth in `gt_dir` (synth's gt/);
// also writes it as JSON to `json_file` when given. `mesh_file` replaces WS/mesh/hand.ply in the
// mesh section when given. `only`, when not empty, names the sections to evaluate.
int RunEval(const std::filesystem::path& workspace, const std::filesystem::path& gt_dir,
            const std::filesystem::path& json_file, const std::filesystem::path& mesh_file,
            const std::vector<std::string>& only);

}  // namespace handrig
