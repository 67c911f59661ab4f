// handrig: photos of a hand → a textured, rigged, skinned glTF hand. The command-line front end.
#include <CLI/CLI.hpp>
#include <cstdlib>

#include "handrig/core/error.h"
#include "handrig/core/log.h"
#include "handrig/eval/evaluate.h"
#include "pipeline/driver.h"
#include "pipeline/glog_route.h"
#include "pipeline/stages.h"
#include "pipeline/tools.h"

namespace {

using handrig::DriverOptions;

void AddRunFlags(CLI::App* cmd, DriverOptions* o) {
  cmd->add_option("-w,--workspace", o->workspace, "workspace folder (created when missing)")
      ->required();
  cmd->add_option("-c,--config", o->config_file, "YAML config file (see configs/)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--set", o->assignments, "override one option: section.key=value (repeatable)");
  cmd->add_option("--threads", o->threads, "worker threads (default: all cores)");
}

int Fail(const handrig::Error& e, int code) {
  spdlog::error("{}", e.what());
  if (!e.why().empty()) spdlog::error("  why: {}", e.why());
  if (!e.hint().empty()) spdlog::error("  what to do: {}", e.hint());
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  // OpenMP programs we start (COLMAP) spin-wait by default, which stalls them badly when the
  // cores are shared; passive waiting costs nothing when they are not.
  setenv("OMP_WAIT_POLICY", "PASSIVE", /*overwrite=*/0);
  CLI::App app{"handrig: photos of a hand -> a textured, rigged, skinned glTF hand"};
  app.require_subcommand(1);
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "debug output on the terminal");

  DriverOptions run;
  auto* pipeline = app.add_subcommand("run-pipeline", "run every stage that is not up to date");
  pipeline->add_option("photos", run.photos_dir, "folder of photos (default: the workspace's)");
  AddRunFlags(pipeline, &run);
  pipeline->add_option("--from", run.from, "re-run this stage and everything after it");
  pipeline->add_option("--to", run.to, "stop after this stage");

  std::string stage_name;
  auto* stage = app.add_subcommand("run-stage", "run one stage from the cached outputs before it");
  stage->add_option("stage", stage_name, "stage name: " + handrig::PipelineStages().Names())
      ->required();
  AddRunFlags(stage, &run);

  std::filesystem::path status_ws;
  auto* status = app.add_subcommand("status", "which stages are done, stale or failed");
  status->add_option("-w,--workspace", status_ws, "workspace folder")->required();

  handrig::SynthCommand synth;
  auto* synth_cmd =
      app.add_subcommand("synth", "render a synthetic hand capture with ground truth");
  synth_cmd->add_option("out", synth.out_dir, "output folder (images/ and gt/)")->required();
  synth_cmd->add_option("--views", synth.views, "number of photos (default 40)");
  synth_cmd->add_option("--size", synth.size,
                        "WIDTHxHEIGHT in display orientation (default 1600x1200)");
  synth_cmd->add_option("--pose", synth.pose, "hand pose: flat|spread|curl|fist|point");
  synth_cmd->add_option("--seed", synth.seed, "random seed (default 1)");
  synth_cmd->add_option("--hand", synth.hand, "left|right");
  synth_cmd->add_option("--set", synth.assignments, "any synth option: key=value (repeatable)");

  std::filesystem::path eval_ws, eval_gt, eval_json, eval_mesh;
  auto* eval_cmd = app.add_subcommand("eval", "accuracy of a workspace against ground truth");
  eval_cmd->add_option("-w,--workspace", eval_ws, "workspace folder")->required();
  eval_cmd->add_option("--gt", eval_gt, "ground-truth folder (the gt/ of a synth capture)")
      ->required();
  eval_cmd->add_option("--json", eval_json, "also write the report as JSON here");
  eval_cmd->add_option("--mesh", eval_mesh,
                       "evaluate this PLY (workspace frame) instead of WS/mesh/hand.ply");
  std::vector<std::string> eval_only;
  eval_cmd
      ->add_option("--only", eval_only,
                   "evaluate only these sections (comma-separated; alignment and sfm always)")
      ->delimiter(',')
      ->check(CLI::IsMember(
          std::vector<std::string>(handrig::kEvalSections.begin(), handrig::kEvalSections.end())));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  handrig::InitLogging(verbose);
  handrig::RouteGlogToSpdlog(argv[0]);
  try {
    const handrig::StageTable& stages = handrig::PipelineStages();
    if (*pipeline) return handrig::RunPipeline(stages, run);
    if (*stage) return handrig::RunSingleStage(stages, stage_name, run);
    if (*status) return handrig::PrintStatus(stages, status_ws);
    if (*synth_cmd) return handrig::RunSynth(synth);
    if (*eval_cmd) return handrig::RunEval(eval_ws, eval_gt, eval_json, eval_mesh, eval_only);
  } catch (const handrig::InputError& e) {
    return Fail(e, 2);
  } catch (const handrig::Error& e) {
    return Fail(e, 3);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 3;
  }
  return 0;
}
