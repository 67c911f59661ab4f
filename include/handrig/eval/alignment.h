#pragma once
// Aligning a reconstruction to the ground truth: images are matched by name, and the similarity
// gt_from_rec (p_gt = s R p_rec + t, metres) is estimated from the matched camera centres by
// RANSAC + Umeyama (geometry/sim3.h).
#include <cstdint>
#include <string>
#include <vector>

#include "handrig/geometry/sim3.h"
#include "handrig/io/colmap_model.h"

namespace handrig {

// The file name without directories and extension: "dense/IMG_0001.jpg" -> "IMG_0001". Ingest
// renames photos to <GT name stem>.jpg, so stems identify the same view in both models.
std::string ImageStem(const std::string& name);

struct ImagePair {
  uint32_t rec_image_id = 0;
  uint32_t gt_image_id = 0;
};

// Pairs of images with equal stems, in the order of the GT image ids. Stems that occur more than
// once in either model are ambiguous and skipped.
std::vector<ImagePair> MatchImagesByStem(const SparseModel& rec, const SparseModel& gt);

struct Alignment {
  Sim3 gt_from_rec;
  std::vector<ImagePair> pairs;  // every matched image
  std::vector<bool> inliers;     // per pair: its centre agreed with the fitted transform
  int num_inliers = 0;
  double inlier_threshold_m = 0;
  double rms_inlier_error_m = 0;
};

// RANSAC inlier threshold for camera centres: 5 % of the RMS spread of the GT centres (2 cm for a
// 40 cm camera ring); generous on purpose, since outliers still count in the reported errors.
Sim3RansacOptions DefaultAlignmentOptions();

// Throws Error when fewer than 3 images match or their centres are degenerate (collinear).
Alignment AlignToGroundTruth(const SparseModel& rec, const SparseModel& gt,
                             const Sim3RansacOptions& options = DefaultAlignmentOptions());

}  // namespace handrig
