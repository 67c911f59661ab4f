#pragma once
// Depth-map accuracy on the hand: reconstructed depth maps against GT z-depth maps on the pixels of
// the GT hand mask.
//
// Resampling: each GT hand pixel with a valid GT depth is back-projected to a GT world point,
// mapped into the reconstructed camera (aligned to the GT world and rescaled, see
// TransformCamFromWorld) and looked up in the reconstructed depth map at the nearest pixel (maps
// smaller than their camera, as with COLMAP's max_image_size, are indexed proportionally). The
// error is s * d_rec - z, where z is the point's depth in the aligned reconstructed camera, in
// metres: the depth error along that camera's own axis.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <vector>

#include "handrig/eval/stats.h"
#include "handrig/geometry/camera.h"
#include "handrig/geometry/sim3.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/depth_map.h"

namespace handrig {

struct PosedCamera {
  Camera camera;
  Rigid3d cam_from_world;
};

// Pooled over images by AccumulateDepthErrors.
struct DepthErrors {
  size_t hand_pixels = 0;  // GT hand-mask pixels with a valid GT depth
  std::vector<double>
      errors_m;  // signed errors of the hand pixels with a valid reconstructed depth
  int num_images = 0;
};

// rec_depth: model units of the reconstruction, for camera `rec` (pose in the reconstruction's
// frame). gt_depth: metres, the size of gt.camera; gt_mask: CV_8UC1 of the same size, hand = 255.
// HR_CHECKs the GT sizes.
void AccumulateDepthErrors(const FloatMap& rec_depth, const PosedCamera& rec,
                           const FloatMap& gt_depth, const cv::Mat& gt_mask, const PosedCamera& gt,
                           const Sim3& gt_from_rec, DepthErrors* errors);

struct DepthMetrics {
  int num_images = 0;
  size_t hand_pixels = 0;
  double completeness = 0;  // fraction of hand pixels with a valid reconstructed depth
  double within_1mm = 0;    // fraction of the valid hand pixels with |error| <= 1 mm
  double within_2mm = 0;
  double off_by_more_than_5mm = 0;  // fraction of the valid hand pixels with |error| > 5 mm
  ErrorStats abs_error_m;  // over the valid hand pixels
};

DepthMetrics SummariseDepthErrors(const DepthErrors& errors);

// Keys: num_images, hand_pixels, completeness, within_1mm, within_2mm, off_by_more_than_5mm,
// abs_error_mm {median_mm, mean_mm, p95_mm, max_mm}.
nlohmann::json ToJson(const DepthMetrics& metrics);

}  // namespace handrig
