#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <unordered_map>

#include "handrig/core/error.h"
#include "handrig/core/median.h"
#include "handrig/core/threads.h"
#include "handrig/mvs/patch_match.h"

namespace handrig {

float BilateralWeight(float grey_difference, float squared_distance, float sigma_colour,
                      float sigma_spatial) {
  return std::exp(-grey_difference * grey_difference / (2 * sigma_colour * sigma_colour) -
                  squared_distance / (2 * sigma_spatial * sigma_spatial));
}

float WeightedNcc(const float* a, const float* b, const float* weights, int n) {
  double sw = 0, sa = 0, sb = 0;
  for (int i = 0; i < n; ++i) {
    sw += weights[i];
    sa += weights[i] * a[i];
    sb += weights[i] * b[i];
  }
  if (sw <= 0) return -1;
  const double ma = sa / sw, mb = sb / sw;
  double cov = 0, va = 0, vb = 0;
  for (int i = 0; i < n; ++i) {
    const double da = a[i] - ma, db = b[i] - mb;
    cov += weights[i] * da * db;
    va += weights[i] * da * da;
    vb += weights[i] * db * db;
  }
  va /= sw;
  vb /= sw;
  if (va < kMinNccVariance || vb < kMinNccVariance) return -1;
  return static_cast<float>(std::clamp(cov / sw / std::sqrt(va * vb), -1.0, 1.0));
}

Eigen::Matrix3d PlaneHomography(const Eigen::Matrix3d& k_ref, const Eigen::Matrix3d& k_src,
                                const Rigid3d& src_from_ref, const Eigen::Vector3d& normal,
                                double plane_distance) {
  HR_CHECK(plane_distance != 0, "plane through the camera centre");
  const Eigen::Matrix3d r = src_from_ref.rotation.toRotationMatrix();
  return k_src * (r - src_from_ref.translation * normal.transpose() / plane_distance) *
         k_ref.inverse();
}

Eigen::Matrix3d CalibrationMatrix(const Camera& camera) {
  HR_CHECK(camera.model == CameraModel::kPinhole || camera.model == CameraModel::kSimplePinhole,
           "MVS needs undistorted PINHOLE cameras");
  const Eigen::Vector2d pp = PrincipalPoint(camera);
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  k(0, 0) = FocalLengthX(camera);
  k(1, 1) = FocalLengthY(camera);
  k(0, 2) = pp.x();
  k(1, 2) = pp.y();
  return k;
}

Rigid3d CamFromWorld(const Image& image) {
  return Rigid3d{image.cam_from_world_rotation, image.cam_from_world_translation};
}

namespace {

double Percentile(std::vector<double>& v, double q) {
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// The 3D points an image sees (each once).
std::vector<uint64_t> PointsOf(const Image& image) {
  std::vector<uint64_t> ids;
  for (uint64_t id : image.point3d_ids)
    if (id != kNoPoint3D) ids.push_back(id);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  return ids;
}

// Goesele et al. (2007), "Multi-View Stereo for Community Photo Collections": a pair of rays
// meeting at angle a constrains depth in proportion to a, so the pair counts min(1, (a / a_opt)^2).
double AngleWeight(const Eigen::Vector3d& ray_a, const Eigen::Vector3d& ray_b, double optimal_rad) {
  if (optimal_rad <= 0) return 1;
  const double angle = std::acos(std::clamp(ray_a.dot(ray_b), -1.0, 1.0));
  return std::min(1.0, std::pow(angle / optimal_rad, 2));
}

// One sighting of a shared point by a candidate source.
struct Sighting {
  size_t candidate;
  Eigen::Vector3d ray;  // unit, camera centre -> point
  double weight;        // product of the angle weights with the reference and chosen sources
};

}  // namespace

std::vector<SourceView> SelectSourceViews(const SparseModel& model, uint32_t ref_image_id,
                                          const SourceSelection& selection,
                                          const std::function<bool(uint32_t)>& usable) {
  const auto ref_it = model.images.find(ref_image_id);
  HR_CHECK(ref_it != model.images.end(), "unknown reference image");
  const Eigen::Vector3d ref_centre = ref_it->second.CameraCenter();
  const double optimal_rad = selection.optimal_angle_deg * std::numbers::pi / 180;
  std::vector<uint32_t> candidate_ids;
  std::unordered_map<uint32_t, size_t> candidate_of;
  std::vector<std::vector<double>> angles;       // per candidate, degrees
  std::vector<std::vector<Sighting>> sightings;  // per shared point
  for (uint64_t pid : PointsOf(ref_it->second)) {
    const auto p = model.points.find(pid);
    if (p == model.points.end()) continue;
    const Eigen::Vector3d ray_ref = (p->second.xyz - ref_centre).normalized();
    std::vector<Sighting> point;
    for (const TrackElement& t : p->second.track) {
      if (t.image_id == ref_image_id) continue;
      const auto s = model.images.find(t.image_id);
      if (s == model.images.end()) continue;
      auto [it, added] = candidate_of.try_emplace(t.image_id, candidate_ids.size());
      if (added) {
        candidate_ids.push_back(t.image_id);
        angles.emplace_back();
      }
      const size_t c = it->second;
      if (std::any_of(point.begin(), point.end(),
                      [&](const Sighting& x) { return x.candidate == c; }))
        continue;
      const Eigen::Vector3d ray = (p->second.xyz - s->second.CameraCenter()).normalized();
      angles[c].push_back(std::acos(std::clamp(ray_ref.dot(ray), -1.0, 1.0)) * 180 /
                          std::numbers::pi);
      point.push_back({c, ray, AngleWeight(ray_ref, ray, optimal_rad)});
    }
    sightings.push_back(std::move(point));
  }
  std::vector<SourceView> views(candidate_ids.size());
  std::vector<bool> open(candidate_ids.size());
  for (size_t c = 0; c < candidate_ids.size(); ++c) {
    views[c] = {candidate_ids[c], static_cast<int>(angles[c].size()), UpperMedian(angles[c], 0.0)};
    open[c] = views[c].median_angle_deg >= selection.min_angle_deg &&
              views[c].median_angle_deg <= selection.max_angle_deg &&
              (!usable || usable(candidate_ids[c]));
  }
  // Greedy: each pick is the candidate whose rays add the most angle to the reference's and to
  // those of the sources already picked, so the sources spread around the reference instead of
  // bunching on its nearest neighbours.
  std::vector<SourceView> out;
  while (static_cast<int>(out.size()) < selection.max_views) {
    std::vector<double> score(candidate_ids.size(), 0);
    for (const auto& point : sightings)
      for (const Sighting& s : point) score[s.candidate] += s.weight;
    std::optional<size_t> best;
    for (size_t c = 0; c < candidate_ids.size(); ++c)
      if (open[c] && score[c] > 0 &&
          (!best || score[c] > score[*best] ||
           (score[c] == score[*best] && candidate_ids[c] < candidate_ids[*best])))
        best = c;
    if (!best) break;
    open[*best] = false;
    out.push_back(views[*best]);
    for (auto& point : sightings) {
      const auto chosen = std::find_if(point.begin(), point.end(),
                                       [&](const Sighting& s) { return s.candidate == *best; });
      if (chosen == point.end()) continue;
      for (Sighting& s : point) s.weight *= AngleWeight(s.ray, chosen->ray, optimal_rad);
    }
  }
  return out;
}

DepthRange ComputeDepthRange(const SparseModel& model, uint32_t image_id, double margin,
                             const PixelBox& within) {
  const Image& image = model.images.at(image_id);
  const Camera& camera = model.cameras.at(image.camera_id);
  const Rigid3d pose = CamFromWorld(image);
  std::vector<double> depths, inside;
  for (uint64_t pid : PointsOf(image)) {
    const auto p = model.points.find(pid);
    if (p == model.points.end()) continue;
    const Eigen::Vector3d x = pose * p->second.xyz;
    if (x.z() <= 0) continue;
    depths.push_back(x.z());
    if (within.empty()) continue;
    const Eigen::Vector2d px = ImageFromCamera(camera, x);
    if (px.x() >= within.x0 && px.x() < within.x1 && px.y() >= within.y0 && px.y() < within.y1)
      inside.push_back(x.z());
  }
  if (inside.size() >= kMinDepthRangePointsInBox) depths.swap(inside);
  DepthRange range;
  range.num_points = static_cast<int>(depths.size());
  if (depths.size() < 3) return range;
  range.min = Percentile(depths, 0.01) * (1 - margin);
  range.max = Percentile(depths, 0.99) * (1 + margin);
  if (range.min <= 0) range.min = range.max * 1e-3;
  return range;
}

PixelBox ComputeHandRoi(const SparseModel& model, uint32_t image_id, double margin) {
  const Image& image = model.images.at(image_id);
  const Camera& camera = model.cameras.at(image.camera_id);
  const PixelBox whole{0, 0, camera.width, camera.height};
  const Rigid3d pose = CamFromWorld(image);
  std::vector<Eigen::Vector3d> xs;  // camera frame
  std::vector<Eigen::Vector2d> pxs;
  for (uint64_t pid : PointsOf(image)) {
    const auto p = model.points.find(pid);
    if (p == model.points.end()) continue;
    Eigen::Vector2d px;
    if (!ProjectWorldPoint(camera, pose, p->second.xyz, &px)) continue;
    xs.push_back(pose * p->second.xyz);
    pxs.push_back(px);
  }
  if (xs.size() < 30) return whole;
  std::vector<double> z;
  for (const auto& x : xs) z.push_back(x.z());
  const double z_med = UpperMedian(z, 0.0);
  // The support (table) is the dominant plane: RANSAC with a deterministic sampler.
  const double tol = 0.01 * z_med;
  uint64_t state = 12345;
  auto next = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<size_t>(state >> 33) % xs.size();
  };
  Eigen::Vector3d best_n = Eigen::Vector3d::Zero();
  double best_d = 0;
  size_t best_inliers = 0;
  for (int it = 0; it < 300; ++it) {
    const Eigen::Vector3d a = xs[next()], b = xs[next()], c = xs[next()];
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-12) continue;
    n.normalize();
    const double d = -n.dot(a);
    size_t inliers = 0;
    for (const auto& x : xs) inliers += std::abs(n.dot(x) + d) < tol;
    if (inliers > best_inliers) best_inliers = inliers, best_n = n, best_d = d;
  }
  if (best_inliers < xs.size() / 4) return whole;
  if (best_d < 0) best_n = -best_n, best_d = -best_d;  // n·x + d > 0 on the camera's side
  // The hand: off the plane on the camera's side, lower than 0.3 median depths (a backdrop rises
  // higher), projecting into the central 80 % of the image.
  std::vector<double> bx, by;
  for (size_t i = 0; i < xs.size(); ++i) {
    const double h = best_n.dot(xs[i]) + best_d;
    if (h < 3 * tol || h > 0.3 * z_med) continue;
    if (std::abs(pxs[i].x() - camera.width / 2.0) > 0.4 * camera.width ||
        std::abs(pxs[i].y() - camera.height / 2.0) > 0.4 * camera.height)
      continue;
    bx.push_back(pxs[i].x());
    by.push_back(pxs[i].y());
  }
  if (bx.size() < 10) return whole;
  const double x0 = Percentile(bx, 0.02), x1 = Percentile(bx, 0.98);
  const double y0 = Percentile(by, 0.02), y1 = Percentile(by, 0.98);
  const double mx = margin * (x1 - x0), my = margin * (y1 - y0);
  PixelBox box{std::max(0, static_cast<int>(std::floor(x0 - mx))),
               std::max(0, static_cast<int>(std::floor(y0 - my))),
               std::min(camera.width, static_cast<int>(std::ceil(x1 + mx))),
               std::min(camera.height, static_cast<int>(std::ceil(y1 + my)))};
  return box.empty() ? whole : box;
}

std::vector<uint64_t> HandPointsFromBoxes(const SparseModel& model,
                                          const std::map<uint32_t, PixelBox>& boxes) {
  std::unordered_map<uint64_t, int> inside;  // point id -> boxes it is observed in
  for (const auto& [image_id, box] : boxes) {
    const auto it = model.images.find(image_id);
    if (it == model.images.end() || box.empty()) continue;
    const Image& image = it->second;
    for (size_t k = 0; k < image.points2d.size() && k < image.point3d_ids.size(); ++k) {
      const Eigen::Vector2d& p = image.points2d[k];
      if (image.point3d_ids[k] != kNoPoint3D && p.x() >= box.x0 && p.x() < box.x1 &&
          p.y() >= box.y0 && p.y() < box.y1)
        ++inside[image.point3d_ids[k]];
    }
  }
  std::vector<uint64_t> out;
  for (const auto& [id, n] : inside)
    if (n >= 2 && model.points.count(id)) out.push_back(id);
  std::sort(out.begin(), out.end());
  return out;
}

PixelBox HandBoxFromPoints(const SparseModel& model, uint32_t image_id,
                           const std::vector<uint64_t>& hand_points) {
  const Image& image = model.images.at(image_id);
  const Camera& camera = model.cameras.at(image.camera_id);
  const Rigid3d pose = CamFromWorld(image);
  std::vector<double> xs, ys;
  for (uint64_t id : hand_points) {
    Eigen::Vector2d px;
    if (!ProjectWorldPoint(camera, pose, model.points.at(id).xyz, &px)) continue;
    if (px.x() < 0 || px.y() < 0 || px.x() >= camera.width || px.y() >= camera.height) continue;
    xs.push_back(px.x());
    ys.push_back(px.y());
  }
  if (xs.size() < kMinHandBoxPoints) return {};
  return {static_cast<int>(std::floor(Percentile(xs, 0.02))),
          static_cast<int>(std::floor(Percentile(ys, 0.02))),
          static_cast<int>(std::ceil(Percentile(xs, 0.98))),
          static_cast<int>(std::ceil(Percentile(ys, 0.98)))};
}

double ForwardBackwardError(const PosedView& ref, const PosedView& src, const FloatMap& src_depth,
                            int col, int row, double depth, double* src_rel_depth_diff) {
  const Eigen::Vector3d ray = CameraRayFromImage(ref.camera, {col + 0.5, row + 0.5});
  const Eigen::Vector3d world = ref.cam_from_world.Inverse() * (depth * ray);
  const Eigen::Vector3d in_src = src.cam_from_world * world;
  if (in_src.z() <= 0) return -1;
  const Eigen::Vector2d q = ImageFromCamera(src.camera, in_src);
  const int qc = static_cast<int>(std::floor(q.x())), qr = static_cast<int>(std::floor(q.y()));
  if (!src_depth.Contains(qr, qc)) return -1;
  const double ds = src_depth.at(qr, qc);
  if (ds <= 0) return -1;
  if (src_rel_depth_diff) *src_rel_depth_diff = std::abs(ds - in_src.z()) / in_src.z();
  const Eigen::Vector3d back = ds * CameraRayFromImage(src.camera, q);
  const Eigen::Vector3d in_ref = ref.cam_from_world * (src.cam_from_world.Inverse() * back);
  if (in_ref.z() <= 0) return -1;
  return (ImageFromCamera(ref.camera, in_ref) - Eigen::Vector2d(col + 0.5, row + 0.5)).norm();
}

int FilterByGeometricConsistency(const PosedView& ref, const std::vector<PosedView>& sources,
                                 const std::vector<const FloatMap*>& source_depths,
                                 const GeometricFilterOptions& options, FloatMap* depth,
                                 FloatMap* normal) {
  HR_CHECK(sources.size() == source_depths.size());
  std::vector<int> zeroed(depth->height, 0);
  const double cos_min_angle =
      std::cos(options.min_triangulation_angle_deg * std::numbers::pi / 180);
  const Eigen::Vector3d ref_centre = CameraCenter(ref.cam_from_world);
  std::vector<Eigen::Vector3d> centres;
  for (const PosedView& s : sources) centres.push_back(CameraCenter(s.cam_from_world));
  ParallelFor(0, depth->height, [&](int row) {
    for (int col = 0; col < depth->width; ++col) {
      float& d = depth->at(row, col);
      if (d <= 0) continue;
      const Eigen::Vector3d world =
          ref.cam_from_world.Inverse() *
          (static_cast<double>(d) * CameraRayFromImage(ref.camera, {col + 0.5, row + 0.5}));
      int consistent = 0;
      for (size_t s = 0; s < sources.size(); ++s) {
        double rel = 0;
        const double err =
            ForwardBackwardError(ref, sources[s], *source_depths[s], col, row, d, &rel);
        if (err < 0 || err > options.max_error_px || rel > options.max_rel_diff) continue;
        const Eigen::Vector3d a = world - ref_centre, b = world - centres[s];
        if (a.dot(b) / (a.norm() * b.norm()) > cos_min_angle) continue;
        ++consistent;
      }
      if (consistent >= options.min_consistent_views) continue;
      d = 0;
      if (normal)
        for (int ch = 0; ch < 3; ++ch) normal->at(row, col, ch) = 0;
      ++zeroed[row];
    }
  });
  int total = 0;
  for (int z : zeroed) total += z;
  return total;
}

std::vector<Eigen::Vector3f> WorldPoints(const PosedView& view, const FloatMap& depth) {
  const Rigid3d world_from_cam = view.cam_from_world.Inverse();
  std::vector<Eigen::Vector3f> points;
  for (int row = 0; row < depth.height; ++row)
    for (int col = 0; col < depth.width; ++col)
      if (const float d = depth.at(row, col); d > 0)
        points.push_back(
            (world_from_cam * (d * CameraRayFromImage(view.camera, {col + 0.5, row + 0.5})))
                .cast<float>());
  return points;
}

int RemoveFreeSpaceViolations(const PosedView& ref,
                              const std::vector<const std::vector<Eigen::Vector3f>*>& others,
                              const FreeSpaceOptions& options, FloatMap* depth, FloatMap* normal) {
  HR_CHECK(depth->width == ref.camera.width && depth->height == ref.camera.height,
           "RemoveFreeSpaceViolations: the depth map is not the camera's size");
  const Eigen::Matrix3f k = CalibrationMatrix(ref.camera).cast<float>();
  const Eigen::Matrix3f r = ref.cam_from_world.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t = ref.cam_from_world.translation.cast<float>();
  const float keep = static_cast<float>(1 - options.min_rel_gap);
  const size_t num_pixels = static_cast<size_t>(depth->width) * depth->height;
  // Per pixel, the views that contradict it and those that agree with it (a point within the gap
  // of its depth); the flags of the current view.
  std::vector<uint16_t> violations(num_pixels, 0), agreements(num_pixels, 0);
  std::vector<uint8_t> violated(num_pixels), agreed(num_pixels);
  constexpr int kChunk = 1 << 14;
  for (const std::vector<Eigen::Vector3f>* other : others) {
    const std::vector<Eigen::Vector3f>& points = *other;
    std::fill(violated.begin(), violated.end(), 0);
    std::fill(agreed.begin(), agreed.end(), 0);
    const int num_chunks = static_cast<int>((points.size() + kChunk - 1) / kChunk);
    ParallelFor(0, num_chunks, [&](int chunk) {
      const size_t end = std::min(points.size(), static_cast<size_t>(chunk + 1) * kChunk);
      for (size_t i = static_cast<size_t>(chunk) * kChunk; i < end; ++i) {
        const Eigen::Vector3f x = r * points[i] + t;
        if (x.z() <= 0) continue;
        const Eigen::Vector3f p = k * x;
        const int col = static_cast<int>(std::floor(p.x() / p.z()));
        const int row = static_cast<int>(std::floor(p.y() / p.z()));
        if (!depth->Contains(row, col)) continue;
        const float d = depth->at(row, col);
        if (!(d > 0)) continue;
        const size_t j = depth->Index(row, col);
        if (x.z() < keep * d)
          std::atomic_ref<uint8_t>(violated[j]).store(1, std::memory_order_relaxed);
        else if (x.z() * keep <= d)
          std::atomic_ref<uint8_t>(agreed[j]).store(1, std::memory_order_relaxed);
      }
    });
    for (size_t i = 0; i < num_pixels; ++i) {
      violations[i] += violated[i];
      agreements[i] += agreed[i];
    }
  }
  int zeroed = 0;
  for (int row = 0; row < depth->height; ++row) {
    for (int col = 0; col < depth->width; ++col) {
      const size_t i = depth->Index(row, col);
      if (violations[i] < options.min_violations ||
          violations[i] <= options.min_share * agreements[i] || !(depth->at(row, col) > 0))
        continue;
      depth->at(row, col) = 0;
      if (normal)
        for (int ch = 0; ch < 3; ++ch) normal->at(row, col, ch) = 0;
      ++zeroed;
    }
  }
  return zeroed;
}

namespace {

void ZeroPixel(int row, int col, FloatMap* depth, FloatMap* normal) {
  depth->at(row, col) = 0;
  if (normal)
    for (int ch = 0; ch < 3; ++ch) normal->at(row, col, ch) = 0;
}

// Min (erode) or max (dilate) of the valid depths over a (2 radius + 1)² square; invalid pixels
// are +inf for the min and 0 for the max.
cv::Mat SquareExtremum(const FloatMap& depth, int radius, bool nearest) {
  cv::Mat d(depth.height, depth.width, CV_32FC1);
  for (int r = 0; r < depth.height; ++r)
    for (int c = 0; c < depth.width; ++c) {
      const float v = depth.data[depth.Index(r, c)];
      d.at<float>(r, c) = v > 0 ? v : (nearest ? std::numeric_limits<float>::infinity() : 0.0f);
    }
  const cv::Mat kernel =
      cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * radius + 1, 2 * radius + 1));
  cv::Mat out;
  if (nearest)
    cv::erode(d, out, kernel, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT,
              cv::Scalar(std::numeric_limits<float>::infinity()));
  else
    cv::dilate(d, out, kernel, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

}  // namespace

int RemoveOcclusionRims(const EdgeFilterOptions& options, FloatMap* depth, FloatMap* normal) {
  HR_CHECK(depth->channels == 1, "depth map must have one channel");
  HR_CHECK(options.far_radius >= 0 && options.near_radius >= 0 && options.max_rel_jump > 0);
  if (options.far_radius == 0 && options.near_radius == 0) return 0;
  const float jump = 1 + static_cast<float>(options.max_rel_jump);
  cv::Mat nearest, farthest;
  if (options.far_radius > 0) nearest = SquareExtremum(*depth, options.far_radius, true);
  if (options.near_radius > 0) farthest = SquareExtremum(*depth, options.near_radius, false);
  int zeroed = 0;
  for (int r = 0; r < depth->height; ++r)
    for (int c = 0; c < depth->width; ++c) {
      const float d = depth->data[depth->Index(r, c)];
      if (d <= 0) continue;
      const bool far_side = !nearest.empty() && nearest.at<float>(r, c) * jump < d;
      const bool near_side = !farthest.empty() && farthest.at<float>(r, c) > d * jump;
      if (!far_side && !near_side) continue;
      ZeroPixel(r, c, depth, normal);
      ++zeroed;
    }
  return zeroed;
}

int RemoveSmallSegments(int min_pixels, double max_rel_diff, FloatMap* depth, FloatMap* normal) {
  HR_CHECK(depth->channels == 1, "depth map must have one channel");
  const int w = depth->width, h = depth->height;
  std::vector<int> label(static_cast<size_t>(w) * h, -1);
  std::vector<int> segment, stack;
  const float rel = static_cast<float>(max_rel_diff);
  int zeroed = 0;
  for (int start = 0; start < w * h; ++start) {
    if (label[start] >= 0 || depth->data[start] <= 0) continue;
    segment.clear();
    stack.assign(1, start);
    label[start] = start;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      segment.push_back(i);
      const int r = i / w, c = i % w;
      const float d = depth->data[i];
      const int neighbours[4][2] = {{r - 1, c}, {r + 1, c}, {r, c - 1}, {r, c + 1}};
      for (const auto& [nr, nc] : neighbours) {
        if (nr < 0 || nc < 0 || nr >= h || nc >= w) continue;
        const int j = nr * w + nc;
        const float dj = depth->data[j];
        if (label[j] >= 0 || dj <= 0 || std::abs(dj - d) > rel * std::min(d, dj)) continue;
        label[j] = start;
        stack.push_back(j);
      }
    }
    if (static_cast<int>(segment.size()) >= min_pixels) continue;
    for (int i : segment) ZeroPixel(i / w, i % w, depth, normal);
    zeroed += static_cast<int>(segment.size());
  }
  return zeroed;
}

}  // namespace handrig
