#include <algorithm>
#include <cctype>
#include <fstream>

#include "handrig/colmap/colmap.h"
#include "handrig/core/error.h"
#include "handrig/core/log.h"
#include "handrig/core/subprocess.h"

namespace handrig {

namespace {

std::string Num(double v) { return FormatDouble(v); }
std::string Flag(bool v) { return v ? "1" : "0"; }

void RunColmap(const std::vector<std::string>& args, const std::string& hint,
               const std::filesystem::path& log_file) {
  std::vector<std::string> argv = {"colmap"};
  argv.insert(argv.end(), args.begin(), args.end());
  // glog would otherwise leave a log file per run in /tmp; the stage log gets it all instead.
  argv.insert(argv.end(), {"--log_to_stderr", "1"});
  RequireSuccess(RunProcess(argv, log_file), "colmap " + args.front(), hint, log_file);
}

}  // namespace

void ExtractFeatures(const std::filesystem::path& database, const std::filesystem::path& image_dir,
                     const FeaturesOptions& o, int threads, const std::filesystem::path& log_file) {
  RunColmap({"feature_extractor", "--database_path", database.string(), "--image_path",
             image_dir.string(), "--SiftExtraction.use_gpu", "0", "--SiftExtraction.num_threads",
             std::to_string(threads), "--SiftExtraction.max_num_features",
             std::to_string(o.max_num_features), "--SiftExtraction.peak_threshold",
             Num(o.peak_threshold), "--SiftExtraction.first_octave", std::to_string(o.first_octave),
             "--SiftExtraction.domain_size_pooling", Flag(o.domain_size_pooling),
             "--SiftExtraction.estimate_affine_shape", Flag(o.estimate_affine_shape)},
            "see the log; a damaged image or too little memory are the usual causes", log_file);
  const int dropped = DropBorderFeatures(database, 1.0);
  spdlog::debug("features: {} features on the image borders removed", dropped);
}

bool UsesSequentialMatching(const MatchingOptions& o, int num_images) {
  return o.method == MatchingMethod::kSequential ||
         (o.method == MatchingMethod::kAuto && num_images > o.exhaustive_max_images);
}

void MatchFeatures(const std::filesystem::path& database, int num_images, const MatchingOptions& o,
                   int threads, const std::filesystem::path& log_file) {
  const bool sequential = UsesSequentialMatching(o, num_images);
  std::vector<std::string> args = {
      sequential ? "sequential_matcher" : "exhaustive_matcher",
      "--database_path", database.string(), "--SiftMatching.use_gpu", "0",
      "--SiftMatching.num_threads", std::to_string(threads), "--SiftMatching.guided_matching",
      Flag(o.guided_matching), "--SiftMatching.max_ratio", Num(o.max_ratio),
      "--SiftMatching.min_num_inliers", std::to_string(o.min_num_inliers)};
  if (sequential) {
    // No vocabulary tree offline, so no loop detection: a wide overlap closes the loop instead.
    args.insert(args.end(), {"--SequentialMatching.overlap", std::to_string(o.sequential_overlap),
                             "--SequentialMatching.quadratic_overlap", "1",
                             "--SequentialMatching.loop_detection", "0"});
  }
  spdlog::info("matching: {} matching of {} images", sequential ? "sequential" : "exhaustive",
               num_images);
  RunColmap(args, "see the log", log_file);
}

void VerifyMatches(const std::filesystem::path& database, const std::vector<PairMatches>& pairs,
                   const MatchingOptions& o, const std::filesystem::path& match_list,
                   const std::filesystem::path& log_file) {
  {
    std::ofstream out(match_list);
    for (const PairMatches& p : pairs) {
      for (const std::string* name : {&p.name1, &p.name2})
        HR_CHECK(std::none_of(name->begin(), name->end(),
                              [](unsigned char c) { return std::isspace(c); }),
                 "image name with whitespace in a COLMAP match list: " + *name);
      out << p.name1 << ' ' << p.name2 << '\n';
      for (const auto& [i1, i2] : p.matches) out << i1 << ' ' << i2 << '\n';
      out << '\n';
    }
    if (!out)
      throw Error("cannot write the match list " + match_list.string(), "", "check the disk space");
  }
  RunColmap({"matches_importer", "--database_path", database.string(), "--match_list_path",
             match_list.string(), "--match_type", "raw", "--SiftMatching.use_gpu", "0",
             "--SiftMatching.num_threads", "1", "--SiftMatching.min_num_inliers",
             std::to_string(o.min_num_inliers)},
            "see the log", log_file);
}

SparseModel RunIncrementalMapper(const std::filesystem::path& database,
                                 const std::filesystem::path& image_dir,
                                 const std::filesystem::path& scratch_dir, const SfmOptions& o,
                                 int threads, const std::filesystem::path& log_file) {
  const auto models_dir = scratch_dir / "models";
  std::filesystem::create_directories(models_dir);
  const std::string refine_while_mapping = Flag(!o.fix_intrinsics_while_mapping);
  RunColmap({"mapper", "--database_path", database.string(), "--image_path", image_dir.string(),
             "--output_path", models_dir.string(), "--Mapper.num_threads", std::to_string(threads),
             "--Mapper.ba_refine_focal_length", refine_while_mapping,
             "--Mapper.ba_refine_extra_params", refine_while_mapping,
             "--Mapper.init_min_num_inliers", std::to_string(o.init_min_num_inliers),
             "--Mapper.init_min_tri_angle", Num(o.init_min_tri_angle),
             "--Mapper.abs_pose_min_num_inliers", std::to_string(o.abs_pose_min_num_inliers),
             "--Mapper.ba_refine_principal_point", Flag(o.refine_principal_point),
             "--Mapper.min_model_size", "3", "--Mapper.multiple_models", "1"},
            "see the log", log_file);
  // COLMAP writes one numbered folder per model it found; keep the largest.
  std::filesystem::path best_dir;
  size_t best_images = 0;
  for (const auto& entry : std::filesystem::directory_iterator(models_dir)) {
    if (!entry.is_directory()) continue;
    const size_t images = ReadSparseModel(entry.path()).images.size();
    spdlog::debug("mapper model {}: {} images", entry.path().filename().string(), images);
    if (images > best_images) best_dir = entry.path(), best_images = images;
  }
  if (best_images == 0)
    throw InputError("colmap mapper reconstructed nothing",
                "no pair of photos had enough matches to start a reconstruction",
                "take more photos with more overlap (about 10 degrees between neighbours) and put "
                "a patterned cloth or newspaper under the hand");
  if (!o.fix_intrinsics_while_mapping) return ReadSparseModel(best_dir);
  const auto refined_dir = scratch_dir / "refined";
  std::filesystem::create_directories(refined_dir);
  RunColmap({"bundle_adjuster", "--input_path", best_dir.string(), "--output_path",
             refined_dir.string(), "--BundleAdjustment.refine_focal_length", "1",
             "--BundleAdjustment.refine_extra_params", "1",
             "--BundleAdjustment.refine_principal_point", Flag(o.refine_principal_point)},
            "see the log", log_file);
  return ReadSparseModel(refined_dir);
}

void UndistortImages(const std::filesystem::path& image_dir, const std::filesystem::path& sparse_dir,
                     const std::filesystem::path& out_dir, const UndistortOptions& o,
                     const std::filesystem::path& log_file) {
  RunColmap({"image_undistorter", "--image_path", image_dir.string(), "--input_path",
             sparse_dir.string(), "--output_path", out_dir.string(), "--output_type", "COLMAP",
             "--max_image_size", std::to_string(o.max_image_size)},
            "see the log", log_file);
}

void FuseDepthMaps(const std::filesystem::path& dense_dir, const std::filesystem::path& output_ply,
                   const FusionOptions& o, const std::filesystem::path& log_file) {
  RunColmap({"stereo_fusion",
             "--workspace_path",
             dense_dir.string(),
             "--workspace_format",
             "COLMAP",
             "--input_type",
             EnumToString(o.input_type),
             "--output_type",
             "PLY",
             "--output_path",
             output_ply.string(),
             "--StereoFusion.num_threads",
             "1",
             "--StereoFusion.min_num_pixels",
             std::to_string(o.min_num_pixels),
             "--StereoFusion.max_reproj_error",
             Num(o.max_reproj_error),
             "--StereoFusion.max_depth_error",
             Num(o.max_depth_error),
             "--StereoFusion.max_normal_error",
             Num(o.max_normal_error)},
            "see the log; the depth maps may be empty (too little texture on the hand?)", log_file);
}

}  // namespace handrig
