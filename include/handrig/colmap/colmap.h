#pragma once
// The COLMAP stages: SIFT features, matching, the incremental mapper and undistortion, run as
// COLMAP 3.8 subprocesses (CPU only). Command lines and COLMAP's full output go to the log file
// passed in; failures throw handrig::Error quoting the last lines of that log.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "handrig/core/options.h"
#include "handrig/io/colmap_model.h"

namespace handrig {

struct FeaturesOptions {
  int max_num_features = 4096;     // SIFT features per image; matching time grows with its square
  double peak_threshold = 0.004;   // SIFT DoG peak threshold; COLMAP's 0.0067 finds too few on skin
  int first_octave = 0;            // -1 upsamples once: more small features, much slower
  bool domain_size_pooling = false;  // DSP-SIFT: better matches, several times slower on the CPU
  bool estimate_affine_shape = false;  // affine-covariant SIFT: slower, helps at steep angles

  void Describe(Fields& f);
  void Check() const;
};

enum class MatchingMethod { kAuto, kExhaustive, kSequential };
template <>
struct EnumNames<MatchingMethod> {
  static constexpr std::array<std::pair<MatchingMethod, const char*>, 3> kNames{
      {{MatchingMethod::kAuto, "auto"},
       {MatchingMethod::kExhaustive, "exhaustive"},
       {MatchingMethod::kSequential, "sequential"}}};
};

struct MatchingOptions {
  MatchingMethod method = MatchingMethod::kAuto;  // auto: exhaustive up to exhaustive_max_images
  int exhaustive_max_images = 60;   // above this, auto switches to sequential matching
  int sequential_overlap = 20;      // sequential: each image is matched with this many next ones
  // Re-match guided by the two-view geometry: ~2x inliers, ~3x time. Runs COLMAP's own matcher,
  // whose matches differ a little from run to run; without it handrig matches exactly and
  // reproducibly (sfm/feature_matching.h) and COLMAP verifies.
  bool guided_matching = false;
  double max_ratio = 0.8;           // Lowe's ratio test
  int min_num_inliers = 15;         // two-view geometries with fewer inliers are dropped

  void Describe(Fields& f);
  void Check() const;
};

enum class MapperKind { kIncremental, kGlobal };
template <>
struct EnumNames<MapperKind> {
  static constexpr std::array<std::pair<MapperKind, const char*>, 2> kNames{
      {{MapperKind::kIncremental, "incremental"}, {MapperKind::kGlobal, "global"}}};
};

struct SfmOptions {
  MapperKind mapper = MapperKind::kGlobal;  // handrig's (sfm module); incremental: colmap mapper
  double min_registered_fraction = 0.6;  // fewer registered images than this fails the stage
  int init_min_num_inliers = 50;         // COLMAP default 100: too strict for hand captures
  double init_min_tri_angle = 8;         // degrees; COLMAP default 16
  int abs_pose_min_num_inliers = 15;     // COLMAP default 30
  bool refine_principal_point = false;   // phone principal points are near the centre
  // Map with the EXIF focal and zero distortion held fixed, then refine both in one final bundle
  // adjustment: a weak initial pair cannot drag the focal away while few images are registered.
  bool fix_intrinsics_while_mapping = true;

  void Describe(Fields& f);
  void Check() const;
};

struct UndistortOptions {
  int max_image_size = 1600;  // longest side of the undistorted images, px

  void Describe(Fields& f);
  void Check() const;
};

enum class DepthMapKind { kGeometric, kPhotometric };
template <>
struct EnumNames<DepthMapKind> {
  static constexpr std::array<std::pair<DepthMapKind, const char*>, 2> kNames{
      {{DepthMapKind::kGeometric, "geometric"}, {DepthMapKind::kPhotometric, "photometric"}}};
};

struct FusionOptions {
  DepthMapKind input_type = DepthMapKind::kGeometric;  // which depth maps to fuse
  int min_num_pixels = 3;          // views that must agree on a point (COLMAP default 5)
  double max_reproj_error = 2;     // px
  double max_depth_error = 0.01;   // relative
  // A pixel joins a fused point only when its normal is within this of the point's first pixel's
  // (COLMAP's default 10). Across a textureless patch (a nail) each view's PatchMatch spans a
  // plane between the patch's edges, a chord under the curved surface; the views' chords agree in
  // depth within max_depth_error but not in normal. Measured 10 -> 5 (fusion and what follows
  // again on the same maps), spread25 / flat25L / spread50 / curl50 / a noisier capture (spread,
  // seed 3, noise 2.5 levels, JPEG 80): fused points > 2 mm off the hand 0.95 -> 0.34 / 1.09 ->
  // 0.37 / 1.34 -> 0.52 / 0.55 -> 0.17 / 0.76 -> 0.31 %, their mean 0.27 -> 0.18 / 0.24 -> 0.16 /
  // 0.35 -> 0.25 / 0.25 -> 0.18 / 0.28 -> 0.20 mm, with more of them near the hand (each draws on
  // fewer pixels: 100 k -> 123 k / 88 -> 117 / 174 -> 250 / 116 -> 171 / 115 -> 130); mesh mean
  // 1.32 -> 1.29 / 1.21 -> 1.19 / 1.21 -> 1.16 / 2.59 -> 2.29 / 1.32 -> 1.33 mm, skeleton MPJPE
  // 2.33 -> 2.39 / 3.13 -> 3.12 / 2.52 -> 2.32 / 5.59 -> 5.75 / 2.37 -> 2.33 mm. 7: flat25L 0.67 %.
  double max_normal_error = 5;  // degrees

  void Describe(Fields& f);
  void Check() const;
};

// One camera as ingest grouped it: SIMPLE_RADIAL with the focal prior from EXIF.
struct CameraPrior {
  uint32_t camera_id = 0;
  int width = 0, height = 0;  // px
  double focal_px = 0;
};

struct ImageEntry {
  uint32_t image_id = 0;
  uint32_t camera_id = 0;
  std::string name;  // file name inside the image folder
};

// Creates a COLMAP database holding our cameras (focal marked as a trusted prior) and images, so
// that feature extraction keeps them instead of guessing focal lengths itself.
void CreateDatabase(const std::filesystem::path& database, const std::vector<CameraPrior>& cameras,
                    const std::vector<ImageEntry>& images, const std::filesystem::path& log_file);

struct DatabaseStats {
  int images = 0;
  std::map<std::string, int> keypoints_per_image;  // image name → SIFT keypoints
  int matched_pairs = 0;                           // pairs with raw matches
  int verified_pairs = 0;                          // pairs with a verified two-view geometry
  double mean_inliers = 0;                         // over verified pairs
  std::map<std::string, int> verified_pairs_per_image;  // image name → verified pairs it is in
};
DatabaseStats ReadDatabaseStats(const std::filesystem::path& database);

// `colmap feature_extractor`, then DropBorderFeatures(database, 1).
void ExtractFeatures(const std::filesystem::path& database, const std::filesystem::path& image_dir,
                     const FeaturesOptions& options, int threads, const std::filesystem::path& log_file);

// Removes the features (keypoint and descriptor rows together) whose centre is closer to an image
// border than `scales` times their scale. COLMAP 3.8's SIFT (VLFeat) builds the descriptor of a
// feature within about half its scale of the bottom border partly from memory past the image:
// those few descriptors (1-3 per image) change from run to run, and with them the matches and
// everything after. Features that close to the border are poor matches anyway: most of their
// window lies outside the photo. Returns the number removed.
int DropBorderFeatures(const std::filesystem::path& database, double scales);

// Whether `options` ask for sequential (else exhaustive) matching of num_images images.
bool UsesSequentialMatching(const MatchingOptions& options, int num_images);

// COLMAP's own matcher (exhaustive_matcher / sequential_matcher). Used only for guided matching:
// its FLANN matches differ a little from run to run (see sfm/feature_matching.h).
void MatchFeatures(const std::filesystem::path& database, int num_images,
                   const MatchingOptions& options, int threads, const std::filesystem::path& log_file);

// Putative matches of one image pair: (keypoint index in image 1, keypoint index in image 2).
struct PairMatches {
  std::string name1, name2;  // image names as in the database, without whitespace (ingest's are
                             // [A-Za-z0-9._-]: the match list is split at whitespace)
  std::vector<std::pair<uint32_t, uint32_t>> matches;
};

// COLMAP's two-view geometric verification of `pairs` (`colmap matches_importer --match_type
// raw`, through the scratch text file match_list): stores the matches and the verified two-view
// geometries in `database`. On one thread, in the order of `pairs`: COLMAP's RANSAC draws from a
// generator per thread, so more threads would verify differently from run to run (verification
// is a few percent of the time of matching).
void VerifyMatches(const std::filesystem::path& database, const std::vector<PairMatches>& pairs,
                   const MatchingOptions& options, const std::filesystem::path& match_list,
                   const std::filesystem::path& log_file);

// Runs `colmap mapper` and returns the model with the most registered images. Throws Error when
// COLMAP fails or reconstructs nothing.
SparseModel RunIncrementalMapper(const std::filesystem::path& database,
                                 const std::filesystem::path& image_dir,
                                 const std::filesystem::path& scratch_dir, const SfmOptions& options,
                                 int threads, const std::filesystem::path& log_file);

// Writes the COLMAP dense workspace (images/, sparse/) into out_dir.
void UndistortImages(const std::filesystem::path& image_dir, const std::filesystem::path& sparse_dir,
                     const std::filesystem::path& out_dir, const UndistortOptions& options,
                     const std::filesystem::path& log_file);

// Runs `colmap stereo_fusion` on a dense workspace (images/, sparse/, stereo/ with depth and
// normal maps and fusion.cfg) and writes the fused cloud to output_ply (+ output_ply.vis). On one
// thread: COLMAP's fusion threads share which pixels are taken, so on two the cloud changes from
// run to run (on one it is the same every time; the sample: 4.0 -> 5.6 s).
void FuseDepthMaps(const std::filesystem::path& dense_dir, const std::filesystem::path& output_ply,
                   const FusionOptions& options, const std::filesystem::path& log_file);

}  // namespace handrig
