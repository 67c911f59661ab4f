#include "handrig/eval/depth_metrics.h"

#include <cmath>

#include "handrig/core/error.h"

namespace handrig {

namespace {

// The reconstructed depth (model units) at `pixel` of the camera, nearest map pixel; <= 0 when
// outside the map or invalid.
float LookUpDepth(const FloatMap& depth, const Camera& camera, const Eigen::Vector2d& pixel) {
  const double sx = static_cast<double>(depth.width) / camera.width;
  const double sy = static_cast<double>(depth.height) / camera.height;
  const int col = static_cast<int>(std::floor(pixel.x() * sx));
  const int row = static_cast<int>(std::floor(pixel.y() * sy));
  return depth.Contains(row, col) ? depth.at(row, col) : 0.0f;
}

}  // namespace

void AccumulateDepthErrors(const FloatMap& rec_depth, const PosedCamera& rec,
                           const FloatMap& gt_depth, const cv::Mat& gt_mask, const PosedCamera& gt,
                           const Sim3& gt_from_rec, DepthErrors* errors) {
  HR_CHECK(gt_depth.width == gt.camera.width && gt_depth.height == gt.camera.height,
           "GT depth map size differs from its camera");
  HR_CHECK(gt_mask.type() == CV_8UC1 && gt_mask.cols == gt_depth.width &&
               gt_mask.rows == gt_depth.height,
           "GT mask must be CV_8UC1 of the depth map's size");
  // The reconstructed camera in the GT world, its frame scaled to metres.
  const Rigid3d rec_from_gt_world = TransformCamFromWorld(gt_from_rec, rec.cam_from_world);
  const Rigid3d gt_world_from_cam = gt.cam_from_world.Inverse();
  ++errors->num_images;
  for (int row = 0; row < gt_depth.height; ++row) {
    const uint8_t* mask_row = gt_mask.ptr<uint8_t>(row);
    for (int col = 0; col < gt_depth.width; ++col) {
      const float z_gt = gt_depth.at(row, col);
      if (mask_row[col] != 255 || !(z_gt > 0)) continue;
      ++errors->hand_pixels;
      const Eigen::Vector3d ray = CameraRayFromImage(gt.camera, {col + 0.5, row + 0.5});
      const Eigen::Vector3d in_rec = rec_from_gt_world * (gt_world_from_cam * (z_gt * ray));
      if (!(in_rec.z() > 0)) continue;
      const float d_rec = LookUpDepth(rec_depth, rec.camera, ImageFromCamera(rec.camera, in_rec));
      if (!(d_rec > 0)) continue;
      errors->errors_m.push_back(gt_from_rec.scale * d_rec - in_rec.z());
    }
  }
}

DepthMetrics SummariseDepthErrors(const DepthErrors& errors) {
  DepthMetrics metrics;
  metrics.num_images = errors.num_images;
  metrics.hand_pixels = errors.hand_pixels;
  std::vector<double> abs_errors;
  abs_errors.reserve(errors.errors_m.size());
  for (double e : errors.errors_m) abs_errors.push_back(std::abs(e));
  metrics.completeness =
      errors.hand_pixels == 0 ? 0 : static_cast<double>(abs_errors.size()) / errors.hand_pixels;
  metrics.within_1mm = FractionWithin(abs_errors, 0.001);
  metrics.within_2mm = FractionWithin(abs_errors, 0.002);
  metrics.off_by_more_than_5mm = abs_errors.empty() ? 0 : 1 - FractionWithin(abs_errors, 0.005);
  metrics.abs_error_m = ComputeErrorStats(std::move(abs_errors));
  return metrics;
}

nlohmann::json ToJson(const DepthMetrics& m) {
  return {{"num_images", m.num_images},
          {"hand_pixels", m.hand_pixels},
          {"completeness", m.completeness},
          {"within_1mm", m.within_1mm},
          {"within_2mm", m.within_2mm},
          {"off_by_more_than_5mm", m.off_by_more_than_5mm},
          {"abs_error_mm", StatsToJson(m.abs_error_m, 1e3, "_mm")}};
}

}  // namespace handrig
