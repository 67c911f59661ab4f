#pragma once
// Hand-mask accuracy: the segment stage's masks (WS/segment/masks/<stem>.png, in the undistorted
// dense cameras) against the GT hand masks (GT_DIR/masks/<stem>.png, in the GT cameras).
//
// Resampling: every GT pixel is back-projected with the GT depth (GT_DIR/depth/<stem>.bin, every
// pixel hits something; without it, along the pixel's ray direction only: the same photo, so the
// camera centres agree up to the alignment error) to a GT world point, mapped into the aligned
// reconstructed dense camera
// (TransformCamFromWorld) and looked up in the reconstructed mask at the nearest pixel (outside
// the dense image: not hand). IoU = |GT ∩ rec| / |GT ∪ rec| over the GT pixels; a view whose GT
// mask and reconstructed mask are both empty is skipped.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "handrig/eval/depth_metrics.h"
#include "handrig/geometry/sim3.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/depth_map.h"

namespace handrig {

struct MaskScore {
  std::string name;
  double iou = 0;
  long gt_pixels = 0, rec_pixels = 0, intersection = 0, union_pixels = 0;
};

// rec_mask: CV_8UC1 of rec.camera's size (> 127 hand); gt_mask and gt_depth (metres) of
// gt.camera's size (gt_depth may be empty). HR_CHECKs the sizes.
MaskScore CompareMasks(const cv::Mat& rec_mask, const PosedCamera& rec, const cv::Mat& gt_mask,
                       const FloatMap& gt_depth, const PosedCamera& gt, const Sim3& gt_from_rec);

// All views of WS/dense/sparse with a mask in WS/segment/masks and a GT mask.
// Keys: num_views, iou_median, iou_mean, iou_min, precision_mean (of the rec pixels, on the GT
// hand), recall_mean (of the GT pixels, in the rec mask), worst_view, per_view {name: iou}; or
// {"missing": reason} when no view can be compared.
nlohmann::json EvaluateMasks(const std::filesystem::path& workspace,
                             const std::filesystem::path& gt_dir, const SparseModel& gt_model,
                             const Sim3& gt_from_rec);

}  // namespace handrig
