#include "handrig/eval/sfm_metrics.h"

#include <Eigen/Geometry>
#include <cmath>

namespace handrig {

namespace {

Rigid3d PoseOf(const Image& image) {
  return {image.cam_from_world_rotation, image.cam_from_world_translation};
}

double AngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b) * 180 / M_PI;
}

}  // namespace

SfmMetrics ComputeSfmMetrics(const SparseModel& rec, const SparseModel& gt,
                             const Alignment& alignment) {
  SfmMetrics metrics;
  metrics.gt_images = static_cast<int>(gt.images.size());
  metrics.registered_images = static_cast<int>(alignment.pairs.size());
  metrics.registered_fraction =
      gt.images.empty() ? 0 : static_cast<double>(alignment.pairs.size()) / gt.images.size();
  std::vector<double> rotation_errors, centre_errors;
  for (const ImagePair& pair : alignment.pairs) {
    const Image& gt_image = gt.images.at(pair.gt_image_id);
    const Rigid3d aligned =
        TransformCamFromWorld(alignment.gt_from_rec, PoseOf(rec.images.at(pair.rec_image_id)));
    rotation_errors.push_back(AngleDeg(gt_image.cam_from_world_rotation, aligned.rotation));
    centre_errors.push_back((CameraCenter(aligned) - gt_image.CameraCenter()).norm());
  }
  metrics.rotation_error_deg = ComputeErrorStats(rotation_errors);
  metrics.centre_error_m = ComputeErrorStats(centre_errors);
  metrics.mean_reprojection_error_px = rec.MeanReprojectionError();
  metrics.mean_track_length = rec.MeanTrackLength();
  metrics.num_points = rec.points.size();
  return metrics;
}

nlohmann::json ToJson(const SfmMetrics& m) {
  const ErrorStats& r = m.rotation_error_deg;
  const ErrorStats& c = m.centre_error_m;
  return {
      {"gt_images", m.gt_images},
      {"registered_images", m.registered_images},
      {"registered_fraction", m.registered_fraction},
      {"rotation_error_deg", {{"median_deg", r.median}, {"max_deg", r.max}, {"mean_deg", r.mean}}},
      {"centre_error_mm",
       {{"median_mm", c.median * 1e3}, {"max_mm", c.max * 1e3}, {"mean_mm", c.mean * 1e3}}},
      {"mean_reprojection_error_px", m.mean_reprojection_error_px},
      {"mean_track_length", m.mean_track_length},
      {"num_points3d", m.num_points}};
}

}  // namespace handrig
