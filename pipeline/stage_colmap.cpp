// The stages that run COLMAP: features, matching, sfm, undistort.
#include <algorithm>
#include <cmath>
#include <set>

#include "handrig/colmap/colmap.h"
#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/log.h"
#include "handrig/core/median.h"
#include "handrig/core/progress.h"
#include "handrig/core/threads.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/ply.h"
#include "handrig/sfm/database.h"
#include "handrig/sfm/feature_matching.h"
#include "handrig/sfm/global_mapper.h"
#include "pipeline/stages.h"

namespace handrig {

namespace {

// The used images of ingest, in images.json order, with COLMAP ids 1..N.
struct IngestedSet {
  std::vector<CameraPrior> cameras;
  std::vector<ImageEntry> images;
  std::map<std::string, std::string> source_of;  // output name → the user's file
};

IngestedSet LoadIngested(const StageContext& ctx) {
  const IngestSummary ingest = IngestSummaryFromJson(ReadJson(ctx.In("images.json")));
  IngestedSet set;
  std::map<uint32_t, CameraPrior> cameras;
  for (const IngestRecord& r : ingest.records) {
    if (r.fate != ImageFate::kUsed) continue;
    const auto camera_id = static_cast<uint32_t>(r.camera_id);
    cameras[camera_id] = {camera_id, r.width, r.height, r.focal_px};
    set.images.push_back({static_cast<uint32_t>(set.images.size() + 1), camera_id, r.output_name});
    set.source_of[r.output_name] = r.source.filename().string();
  }
  for (const auto& [id, camera] : cameras) set.cameras.push_back(camera);
  return set;
}

// Largest relative change of a camera's focal length from its EXIF prior.
double FocalChangeFromPrior(const SparseModel& model, const std::vector<CameraPrior>& priors) {
  double worst = 0;
  for (const CameraPrior& prior : priors) {
    const auto it = model.cameras.find(prior.camera_id);
    if (it == model.cameras.end() || it->second.params.empty()) continue;
    worst = std::max(worst, std::abs(it->second.params[0] / prior.focal_px - 1));
  }
  return worst;
}

// Exact SIFT matches (sfm/feature_matching.h) of the pairs that COLMAP's exhaustive or sequential
// matcher would match, images in name order; pairs with too few matches to verify are left out.
std::vector<PairMatches> MatchAllPairs(const std::filesystem::path& database,
                                       const MatchingOptions& options) {
  const std::map<uint32_t, SiftDescriptors> descriptors = ReadSiftDescriptors(database);
  std::vector<DbImage> images;
  for (auto& [id, image] : ReadMatchDatabase(database).images) images.push_back(std::move(image));
  std::sort(images.begin(), images.end(),
            [](const DbImage& a, const DbImage& b) { return a.name < b.name; });
  const int n = static_cast<int>(images.size());
  const bool sequential = UsesSequentialMatching(options, n);
  const std::vector<std::pair<int, int>> pairs =
      sequential ? SequentialPairs(n, options.sequential_overlap, /*quadratic=*/true)
                 : ExhaustivePairs(n);
  spdlog::info("matching: {} matching of {} images, {} pairs",
               sequential ? "sequential" : "exhaustive", n, pairs.size());
  SiftMatchOptions match_options;
  match_options.max_ratio = options.max_ratio;
  match_options.Check();
  const SiftDescriptors none;
  const auto descriptors_of = [&](const DbImage& image) -> const SiftDescriptors& {
    const auto it = descriptors.find(image.image_id);
    return it == descriptors.end() ? none : it->second;
  };
  std::vector<PairMatches> matched(pairs.size());
  Progress progress("matching", static_cast<long>(pairs.size()));
  ParallelFor(0, static_cast<int>(pairs.size()), [&](int k) {
    const DbImage& a = images[pairs[k].first];
    const DbImage& b = images[pairs[k].second];
    matched[k] = {a.name, b.name,
                  MatchSiftDescriptors(descriptors_of(a), descriptors_of(b), match_options)};
    progress.Tick();
  });
  std::erase_if(matched, [&](const PairMatches& p) {
    return static_cast<int>(p.matches.size()) < options.min_num_inliers;
  });
  return matched;
}

}  // namespace

StageResult RunFeaturesStage(StageContext& ctx) {
  const IngestedSet set = LoadIngested(ctx);
  const auto database = ctx.Out("colmap/features.db");
  CreateDatabase(database, set.cameras, set.images, ctx.log_file);
  ExtractFeatures(database, ctx.In("images"), ctx.config->features, ctx.threads, ctx.log_file);

  const DatabaseStats stats = ReadDatabaseStats(database);
  std::vector<int> counts;
  std::vector<std::string> weak;
  for (const auto& [name, n] : stats.keypoints_per_image) {
    counts.push_back(n);
    if (n < 300) weak.push_back(set.source_of.at(name));
  }
  if (!weak.empty())
    spdlog::warn("features: {} photos have fewer than 300 features (blurred or textureless?): {}",
                 weak.size(), fmt::join(weak, ", "));
  const int median = UpperMedian(counts, 0);
  const int lowest = counts.empty() ? 0 : *std::min_element(counts.begin(), counts.end());
  StageResult result;
  result.summary = {{"images", stats.images},
                    {"median_features", median},
                    {"min_features", lowest},
                    {"weak_images", weak}};
  result.line = fmt::format("{} images, median {} features (min {})", stats.images, median, lowest);
  return result;
}

StageResult RunMatchingStage(StageContext& ctx) {
  const auto database = ctx.Out("colmap/database.db");
  std::filesystem::copy_file(ctx.In("colmap/features.db"), database,
                             std::filesystem::copy_options::overwrite_existing);
  const IngestedSet set = LoadIngested(ctx);
  const MatchingOptions& options = ctx.config->matching;
  if (options.guided_matching)
    MatchFeatures(database, static_cast<int>(set.images.size()), options, ctx.threads,
                  ctx.log_file);
  else
    VerifyMatches(database, MatchAllPairs(database, options), options, ctx.tmp / "raw_matches.txt",
                  ctx.log_file);
  const DatabaseStats stats = ReadDatabaseStats(database);
  std::vector<std::string> unmatched;
  for (const auto& [name, pairs] : stats.verified_pairs_per_image)
    if (pairs == 0) unmatched.push_back(set.source_of.at(name));
  if (stats.verified_pairs == 0)
    throw InputError("no two photos show the same scene",
                     fmt::format("none of the {} photos shares enough matching features with "
                                 "another one",
                                 set.images.size()),
                     "photograph one hand from all around, with overlap between neighbouring "
                     "photos, on a patterned surface (newspaper, printed cloth)");
  if (!unmatched.empty())
    spdlog::warn("matching: {} photos match no other photo and cannot be placed: {}",
                 unmatched.size(), fmt::join(unmatched, ", "));
  StageResult result;
  result.summary = {{"matched_pairs", stats.matched_pairs},
                    {"unmatched_images", unmatched},
                    {"verified_pairs", stats.verified_pairs},
                    {"mean_inliers", stats.mean_inliers}};
  result.line = fmt::format("{} verified pairs of {} matched, {:.0f} inliers on average",
                            stats.verified_pairs, stats.matched_pairs, stats.mean_inliers);
  return result;
}

// handrig's global mapper on the matches database. Returns an empty model when its result failed
// the self-checks and fallback is allowed (the reason goes to *fallback_reason).
SparseModel RunGlobalSfm(const StageContext& ctx, nlohmann::json* summary,
                         std::string* fallback_reason) {
  const SfmStageOptions& options = ctx.config->sfm;
  GlobalMapperResult result;
  try {
    const MatchDatabase database = ReadMatchDatabase(ctx.In("colmap/database.db"));
    result = RunGlobalMapper(database, options.global, options.refine_principal_point, ctx.threads);
  } catch (const Error& e) {
    if (!options.global.fallback_to_colmap) throw;
    *fallback_reason = std::string(e.what()) + (e.why().empty() ? "" : ": " + e.why());
    return {};
  }
  const GlobalMapperSummary& s = result.summary;
  *summary = {{"database_pairs", s.database_pairs},
              {"view_graph_pairs", s.view_graph_pairs},
              {"ambiguous_pairs", s.ambiguous_pairs},
              {"switched_pairs", s.switched_pairs},
              {"loop_rejected_pairs", s.loop_rejected_pairs},
              {"rotation_rejected_pairs", s.rotation_rejected_pairs},
              {"component_images", s.component_images},
              {"tracks", s.tracks},
              {"inconsistent_tracks", s.inconsistent_tracks},
              {"positioning_tracks", s.positioning_tracks},
              {"drifted_images", s.drifted_images},
              {"weak_images", s.weak_images},
              {"relocalised_images", s.relocalised_images},
              {"registered", s.registered},
              {"points", s.points},
              {"mean_reprojection_error_px", s.mean_reprojection_error_px},
              {"seconds",
               {{"view_graph", s.seconds_view_graph},
                {"rotations", s.seconds_rotations},
                {"tracks", s.seconds_tracks},
                {"positioning", s.seconds_positioning},
                {"refinement", s.seconds_refinement}}},
              {"checks_passed", s.checks_passed},
              {"check_failure", s.check_failure}};
  spdlog::info("sfm: global mapper: {}/{} images, {} points, {:.2f} px ({} of {} pairs kept)",
               s.registered, s.images, s.points, s.mean_reprojection_error_px,
               s.view_graph_pairs - s.loop_rejected_pairs - s.rotation_rejected_pairs,
               s.database_pairs);
  if (s.checks_passed) return std::move(result.model);
  if (!options.global.fallback_to_colmap)
    throw Error("the global mapper's reconstruction failed its self-check", s.check_failure,
                "use --set sfm.mapper=incremental, or sfm.global_fallback_to_colmap=true");
  *fallback_reason = "self-check failed: " + s.check_failure;
  return {};
}

StageResult RunSfmStage(StageContext& ctx) {
  const SfmStageOptions& options = ctx.config->sfm;
  const IngestedSet set = LoadIngested(ctx);
  SparseModel model;
  nlohmann::json global_summary = nlohmann::json::object();
  std::string fallback_reason;
  if (options.mapper == MapperKind::kGlobal) {
    model = RunGlobalSfm(ctx, &global_summary, &fallback_reason);
    if (!fallback_reason.empty())
      spdlog::warn("sfm: the global mapper's result is not usable ({}): falling back to colmap "
                   "mapper",
                   fallback_reason);
  }
  const bool used_colmap = model.images.empty();
  if (used_colmap)
    model = RunIncrementalMapper(ctx.In("colmap/database.db"), ctx.In("images"), ctx.tmp / "mapper",
                                 options, ctx.threads, ctx.log_file);

  std::vector<std::string> unregistered;
  std::set<std::string> registered_names;
  for (const auto& [id, image] : model.images) registered_names.insert(image.name);
  for (const ImageEntry& i : set.images)
    if (!registered_names.count(i.name)) unregistered.push_back(set.source_of.at(i.name));
  const int total = static_cast<int>(set.images.size());
  const int registered = static_cast<int>(model.images.size());
  const double fraction = total > 0 ? double(registered) / total : 0;
  if (fraction < options.min_registered_fraction)
    throw InputError(fmt::format("only {} of {} photos could be placed ({:.0f} %, need {:.0f} %)",
                            registered, total, 100 * fraction,
                            100 * options.min_registered_fraction),
                "not placed: " + fmt::format("{}", fmt::join(unregistered, ", ")) +
                    ". The usual causes: too little overlap between neighbouring photos, a "
                    "textureless background, blur, or a hand that moved between photos",
                "put a newspaper or patterned cloth under the hand, keep the hand still, and take "
                "a photo every 10-15 degrees all around it");
  if (!unregistered.empty())
    spdlog::warn("sfm: {} photos not placed: {}", unregistered.size(), fmt::join(unregistered, ", "));

  const double focal_change = FocalChangeFromPrior(model, set.cameras);
  if (focal_change > 0.15)
    spdlog::warn("sfm: the refined focal length is {:.0f} % away from the EXIF prior: the "
                 "reconstruction may be distorted (wrong EXIF, or a weak initial pair)",
                 100 * focal_change);
  WriteSparseModelBinary(ctx.Out("sparse/cameras.bin").parent_path(), model);
  StageResult result;
  result.summary = {{"registered", registered},
                    {"total", total},
                    {"registered_fraction", fraction},
                    {"points", model.points.size()},
                    {"mean_reprojection_error_px", model.MeanReprojectionError()},
                    {"mean_track_length", model.MeanTrackLength()},
                    {"unregistered", unregistered},
                    {"focal_change_from_prior", focal_change},
                    {"mapper", EnumToString(options.mapper)},
                    {"mapper_used", used_colmap ? "colmap mapper" : "global"},
                    {"fallback_reason", fallback_reason},
                    {"global", global_summary}};
  result.line = fmt::format("{}/{} images registered, {} points, {:.2f} px mean reprojection error{}",
                            registered, total, model.points.size(), model.MeanReprojectionError(),
                            fallback_reason.empty() ? ""
                                                    : " (colmap mapper: the global mapper's "
                                                      "result was not usable)");
  return result;
}

StageResult RunUndistortStage(StageContext& ctx) {
  const auto dense = ctx.tmp / "dense";
  UndistortImages(ctx.In("images"), ctx.In("sparse"), dense, ctx.config->undistort, ctx.log_file);
  const SparseModel model = ReadSparseModel(dense / "sparse");
  int max_side = 0;
  for (const auto& [id, camera] : model.cameras) max_side = std::max({max_side, camera.width, camera.height});
  StageResult result;
  result.summary = {{"images", model.images.size()}, {"max_side_px", max_side}};
  result.line = fmt::format("{} undistorted images, up to {} px", model.images.size(), max_side);
  return result;
}

// True when the mvs stage wrote maps of this kind ("geometric" or "photometric").
bool HasDepthMaps(const std::filesystem::path& stereo_dir, const std::string& kind) {
  const auto dir = stereo_dir / "depth_maps";
  if (!std::filesystem::is_directory(dir)) return false;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().filename().string().find("." + kind + ".bin") != std::string::npos) return true;
  return false;
}

StageResult RunFusionStage(StageContext& ctx) {
  FusionOptions options = ctx.config->fusion;
  if (options.input_type == DepthMapKind::kGeometric &&
      !HasDepthMaps(ctx.In("dense/stereo"), "geometric")) {
    spdlog::warn("fusion: no geometric depth maps (mvs.geom_consistency is off): fusing the "
                 "photometric ones");
    options.input_type = DepthMapKind::kPhotometric;
  }
  const auto fused = ctx.Out("dense/fused.ply");
  FuseDepthMaps(ctx.In("dense"), fused, options, ctx.log_file);
  const PointCloud cloud = ReadPlyPointCloud(fused);
  if (cloud.size() == 0)
    throw Error("fusion produced no points", "no depth was consistent across enough views",
                "check the mvs stage's summary; try --set fusion.min_num_pixels=2");
  StageResult result;
  result.summary = {{"points", cloud.size()},
                    {"input_type", EnumToString(options.input_type)}};
  result.line = fmt::format("{} fused points", cloud.size());
  return result;
}

}  // namespace handrig
