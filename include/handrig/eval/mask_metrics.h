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
//
// The wrist: the segment stage cuts the hand off at a plane across the wrist, and the masks with
// it; the GT masks show the wrist and forearm up to the sleeve. Given the cut (in the GT frame),
// GT hand pixels whose point on the GT hand mesh lies proximal to it are left out of the score
// (neither hand nor background), as the mesh metrics leave out the GT's forearm.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "handrig/eval/depth_metrics.h"
#include "handrig/geometry/sim3.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/depth_map.h"
#include "handrig/io/ply.h"

namespace handrig {

struct MaskScore {
  std::string name;
  double iou = 0;
  // Over the scored GT pixels: in the GT mask, in the (resampled) reconstructed mask, both, either.
  long gt_pixels = 0, rec_pixels = 0, intersection = 0, union_pixels = 0;
};

// rec_mask: CV_8UC1 of rec.camera's size (> 127 hand); gt_mask and gt_depth (metres) of
// gt.camera's size (gt_depth may be empty); `ignore` empty or CV_8UC1 of gt.camera's size
// (nonzero: the pixel is not scored). HR_CHECKs the sizes.
MaskScore CompareMasks(const cv::Mat& rec_mask, const PosedCamera& rec, const cv::Mat& gt_mask,
                       const FloatMap& gt_depth, const PosedCamera& gt, const Sim3& gt_from_rec,
                       const cv::Mat& ignore = {});

// The segment stage's wrist cut in the GT frame: normal . x >= offset is the hand's side.
struct GtWristCut {
  const TriangleMesh* gt_hand = nullptr;  // the GT hand mesh (world, metres)
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 0;
};

// The GT mask's pixels whose ray hits the GT hand mesh proximal to the cut (CV_8UC1, 255 there).
cv::Mat ProximalHandPixels(const cv::Mat& gt_mask, const PosedCamera& gt, const GtWristCut& cut);

// All views of WS/dense/sparse with a mask in WS/segment/masks and a GT mask.
// Keys: num_views, iou_median, iou_mean, iou_min, precision_mean (of the rec pixels, on the GT
// hand), recall_mean (of the GT pixels, in the rec mask), worst_view, per_view {name: iou},
// wrist_cut (how the cut was applied), proximal_fraction_mean (of the GT hand pixels, left out);
// or {"missing": reason} when no view can be compared.
nlohmann::json EvaluateMasks(const std::filesystem::path& workspace,
                             const std::filesystem::path& gt_dir, const SparseModel& gt_model,
                             const Sim3& gt_from_rec, const std::optional<GtWristCut>& cut = {});

}  // namespace handrig
