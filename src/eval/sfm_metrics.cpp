#include "handrig/eval/sfm_metrics.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>

namespace handrig {

namespace {

Rigid3d PoseOf(const Image& image) {
  return {image.cam_from_world_rotation, image.cam_from_world_translation};
}

double AngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b) * 180 / M_PI;
}

constexpr double kDegree = M_PI / 180;

// The point nearest (least squares) to the optical axes of the images.
Eigen::Vector3d NearestToAxes(const SparseModel& model) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& [id, image] : model.images) {
    const Eigen::Vector3d d = image.cam_from_world_rotation.conjugate() * Eigen::Vector3d::UnitZ();
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - d * d.transpose();
    a += p;
    b += p * image.CameraCenter();
  }
  return a.ldlt().solve(b);
}

// Signed azimuth step from a to b, radians in (-pi, pi].
double AzimuthStep(double a, double b) { return std::remainder(b - a, 2 * M_PI); }

bool IsFullRing(const std::vector<double>& azimuths) {
  if (azimuths.size() < 4) return false;
  double turn = 0;
  int positive = 0;
  const size_t n = azimuths.size();
  for (size_t k = 0; k < n; ++k) {
    const double step = AzimuthStep(azimuths[k], azimuths[(k + 1) % n]);
    if (std::abs(step) > 120 * kDegree) return false;
    turn += step;
    positive += step > 0;
  }
  const bool one_way = positive == 0 || positive == static_cast<int>(n);
  return one_way && std::abs(std::abs(turn) - 2 * M_PI) < 1e-6;
}

std::vector<RingClosure> RingClosures(const SparseModel& gt,
                                      const std::map<uint32_t, double>& centre_error_of) {
  std::vector<RingClosure> closures;
  for (const CameraRing& ring : FindCameraRings(gt)) {
    RingClosure c;
    c.views = static_cast<int>(ring.gt_image_ids.size());
    c.first_image = gt.images.at(ring.gt_image_ids.front()).name;
    c.last_image = gt.images.at(ring.gt_image_ids.back()).name;
    if (auto e = centre_error_of.find(ring.gt_image_ids.front()); e != centre_error_of.end())
      c.first_centre_error_m = e->second;
    if (auto e = centre_error_of.find(ring.gt_image_ids.back()); e != centre_error_of.end())
      c.last_centre_error_m = e->second;
    closures.push_back(c);
  }
  return closures;
}

nlohmann::json OptionalMm(const std::optional<double>& metres) {
  return metres ? nlohmann::json(*metres * 1e3) : nlohmann::json(nullptr);
}

}  // namespace

std::vector<CameraRing> FindCameraRings(const SparseModel& gt, double max_elevation_step_deg) {
  if (gt.images.size() < 4) return {};
  std::vector<const Image*> order;
  for (const auto& [id, image] : gt.images) order.push_back(&image);
  std::stable_sort(order.begin(), order.end(),
                   [](const Image* a, const Image* b) { return a->name < b->name; });
  const Eigen::Vector3d centre = NearestToAxes(gt);
  std::vector<double> azimuth, elevation;
  for (const Image* image : order) {
    const Eigen::Vector3d d = image->CameraCenter() - centre;
    azimuth.push_back(std::atan2(d.y(), d.x()));
    elevation.push_back(std::atan2(d.z(), d.head<2>().norm()));
  }
  std::vector<CameraRing> rings;
  size_t begin = 0;
  for (size_t k = 1; k <= order.size(); ++k) {
    if (k < order.size() &&
        std::abs(elevation[k] - elevation[k - 1]) <= max_elevation_step_deg * kDegree)
      continue;
    const std::vector<double> run(azimuth.begin() + begin, azimuth.begin() + k);
    if (IsFullRing(run)) {
      CameraRing ring;
      for (size_t i = begin; i < k; ++i) ring.gt_image_ids.push_back(order[i]->id);
      rings.push_back(std::move(ring));
    }
    begin = k;
  }
  return rings;
}

SfmMetrics ComputeSfmMetrics(const SparseModel& rec, const SparseModel& gt,
                             const Alignment& alignment) {
  SfmMetrics metrics;
  metrics.gt_images = static_cast<int>(gt.images.size());
  metrics.registered_images = static_cast<int>(alignment.pairs.size());
  metrics.registered_fraction =
      gt.images.empty() ? 0 : static_cast<double>(alignment.pairs.size()) / gt.images.size();
  std::vector<double> rotation_errors, centre_errors;
  std::map<uint32_t, double> centre_error_of;  // GT image id -> metres
  for (const ImagePair& pair : alignment.pairs) {
    const Image& gt_image = gt.images.at(pair.gt_image_id);
    const Rigid3d aligned =
        TransformCamFromWorld(alignment.gt_from_rec, PoseOf(rec.images.at(pair.rec_image_id)));
    rotation_errors.push_back(AngleDeg(gt_image.cam_from_world_rotation, aligned.rotation));
    centre_errors.push_back((CameraCenter(aligned) - gt_image.CameraCenter()).norm());
    centre_error_of[pair.gt_image_id] = centre_errors.back();
  }
  metrics.rotation_error_deg = ComputeErrorStats(rotation_errors);
  metrics.centre_error_m = ComputeErrorStats(centre_errors);
  metrics.mean_reprojection_error_px = rec.MeanReprojectionError();
  metrics.mean_track_length = rec.MeanTrackLength();
  metrics.num_points = rec.points.size();
  metrics.rings = RingClosures(gt, centre_error_of);
  for (const RingClosure& ring : metrics.rings)
    for (const auto& error : {ring.first_centre_error_m, ring.last_centre_error_m}) {
      if (!error) {
        ++metrics.closure_unregistered_views;
        continue;
      }
      metrics.max_ring_closure_error_m =
          std::max(metrics.max_ring_closure_error_m.value_or(0), *error);
    }
  if (metrics.closure_unregistered_views > 0) metrics.max_ring_closure_error_m.reset();
  return metrics;
}

namespace {

nlohmann::json RingClosureJson(const SfmMetrics& m) {
  nlohmann::json rings = nlohmann::json::array();
  for (const RingClosure& r : m.rings)
    rings.push_back({{"first_image", r.first_image},
                     {"last_image", r.last_image},
                     {"views", r.views},
                     {"first_centre_error_mm", OptionalMm(r.first_centre_error_m)},
                     {"last_centre_error_mm", OptionalMm(r.last_centre_error_m)}});
  return {{"rings", rings},
          {"max_centre_error_mm", OptionalMm(m.max_ring_closure_error_m)},
          {"unregistered_views", m.closure_unregistered_views}};
}

}  // namespace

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
      {"num_points3d", m.num_points},
      {"ring_closure", RingClosureJson(m)}};
}

}  // namespace handrig
