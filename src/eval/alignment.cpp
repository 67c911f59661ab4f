#include "handrig/eval/alignment.h"

#include <filesystem>
#include <map>

#include "handrig/core/error.h"

namespace handrig {

std::string ImageStem(const std::string& name) {
  return std::filesystem::path(name).stem().string();
}

namespace {

// Stem -> image id, leaving out stems that occur more than once.
std::map<std::string, uint32_t> UniqueStems(const SparseModel& model) {
  std::map<std::string, uint32_t> ids;
  std::map<std::string, int> counts;
  for (const auto& [id, image] : model.images) {
    const std::string stem = ImageStem(image.name);
    ids[stem] = id;
    ++counts[stem];
  }
  for (const auto& [stem, count] : counts) {
    if (count > 1) ids.erase(stem);
  }
  return ids;
}

}  // namespace

std::vector<ImagePair> MatchImagesByStem(const SparseModel& rec, const SparseModel& gt) {
  const std::map<std::string, uint32_t> rec_ids = UniqueStems(rec);
  const std::map<std::string, uint32_t> gt_ids = UniqueStems(gt);
  std::vector<ImagePair> pairs;
  for (const auto& [gt_id, image] : gt.images) {
    const auto gt_it = gt_ids.find(ImageStem(image.name));
    if (gt_it == gt_ids.end() || gt_it->second != gt_id) continue;
    const auto rec_it = rec_ids.find(gt_it->first);
    if (rec_it != rec_ids.end()) pairs.push_back({rec_it->second, gt_id});
  }
  return pairs;
}

Sim3RansacOptions DefaultAlignmentOptions() {
  Sim3RansacOptions options;
  options.inlier_threshold_fraction = 0.05;
  return options;
}

Alignment AlignToGroundTruth(const SparseModel& rec, const SparseModel& gt,
                             const Sim3RansacOptions& options) {
  Alignment alignment;
  alignment.pairs = MatchImagesByStem(rec, gt);
  if (alignment.pairs.size() < 3) {
    throw Error("cannot align the reconstruction to the ground truth",
                std::to_string(alignment.pairs.size()) +
                    " reconstructed images match a GT image by name; at least 3 are needed",
                "evaluate a workspace made from this ground truth's photos");
  }
  std::vector<Eigen::Vector3d> rec_centres, gt_centres;
  for (const ImagePair& pair : alignment.pairs) {
    rec_centres.push_back(rec.images.at(pair.rec_image_id).CameraCenter());
    gt_centres.push_back(gt.images.at(pair.gt_image_id).CameraCenter());
  }
  const auto result = EstimateSim3Ransac(rec_centres, gt_centres, options);
  if (!result) {
    throw Error("cannot align the reconstruction to the ground truth",
                "the matched camera centres are degenerate (coincident or collinear)",
                "the sfm result is probably broken; check its log");
  }
  alignment.gt_from_rec = result->sim3;
  alignment.inliers = result->inliers;
  alignment.num_inliers = result->num_inliers;
  alignment.inlier_threshold_m = result->inlier_threshold;
  alignment.rms_inlier_error_m = result->rms_inlier_error;
  return alignment;
}

}  // namespace handrig
