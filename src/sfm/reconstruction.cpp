// Bundle adjustment, triangulation and filtering of the global mapper's model.
#include "handrig/sfm/reconstruction.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <random>

#include "handrig/core/error.h"
#include "handrig/core/log.h"

namespace handrig {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

// Pixel of a camera-frame point under COLMAP's model `M` (params in COLMAP's order).
template <CameraModel M, typename T>
void Project(const T* params, const T* x_cam, T* pixel) {
  const T u = x_cam[0] / x_cam[2], v = x_cam[1] / x_cam[2];
  if constexpr (M == CameraModel::kSimplePinhole) {
    pixel[0] = params[0] * u + params[1];
    pixel[1] = params[0] * v + params[2];
  } else if constexpr (M == CameraModel::kPinhole) {
    pixel[0] = params[0] * u + params[2];
    pixel[1] = params[1] * v + params[3];
  } else if constexpr (M == CameraModel::kSimpleRadial) {
    const T radial = T(1) + params[3] * (u * u + v * v);
    pixel[0] = params[0] * u * radial + params[1];
    pixel[1] = params[0] * v * radial + params[2];
  } else if constexpr (M == CameraModel::kRadial) {
    const T r2 = u * u + v * v;
    const T radial = T(1) + params[3] * r2 + params[4] * r2 * r2;
    pixel[0] = params[0] * u * radial + params[1];
    pixel[1] = params[0] * v * radial + params[2];
  } else {
    const T r2 = u * u + v * v, uv = u * v;
    const T radial = params[4] * r2 + params[5] * r2 * r2;
    const T du = u * radial + T(2) * params[6] * uv + params[7] * (r2 + T(2) * u * u);
    const T dv = v * radial + T(2) * params[7] * uv + params[6] * (r2 + T(2) * v * v);
    pixel[0] = params[0] * (u + du) + params[2];
    pixel[1] = params[1] * (v + dv) + params[3];
  }
}

template <CameraModel M>
struct ReprojectionCost {
  explicit ReprojectionCost(const Eigen::Vector2d& observed) : observed_(observed) {}
  template <typename T>
  bool operator()(const T* pose, const T* point, const T* params, T* residual) const {
    T x_cam[3];
    ceres::AngleAxisRotatePoint(pose, point, x_cam);
    for (int k = 0; k < 3; ++k) x_cam[k] += pose[3 + k];
    if (x_cam[2] <= T(1e-12)) x_cam[2] = T(1e-12);  // keeps the cost finite behind the camera
    T pixel[2];
    Project<M>(params, x_cam, pixel);
    residual[0] = pixel[0] - T(observed_.x());
    residual[1] = pixel[1] - T(observed_.y());
    return true;
  }
  Eigen::Vector2d observed_;
};

template <CameraModel M>
ceres::CostFunction* MakeCost(const Eigen::Vector2d& observed, int num_params) {
  constexpr int kN = M == CameraModel::kSimplePinhole  ? 3
                     : M == CameraModel::kPinhole      ? 4
                     : M == CameraModel::kSimpleRadial ? 4
                     : M == CameraModel::kRadial       ? 5
                                                       : 8;
  HR_CHECK(kN == num_params, "camera parameter count does not match its model");
  return new ceres::AutoDiffCostFunction<ReprojectionCost<M>, 2, 6, 3, kN>(
      new ReprojectionCost<M>(observed));
}

ceres::CostFunction* MakeReprojectionCost(const Camera& camera, const Eigen::Vector2d& observed) {
  const int n = static_cast<int>(camera.params.size());
  switch (camera.model) {
    case CameraModel::kSimplePinhole:
      return MakeCost<CameraModel::kSimplePinhole>(observed, n);
    case CameraModel::kPinhole:
      return MakeCost<CameraModel::kPinhole>(observed, n);
    case CameraModel::kSimpleRadial:
      return MakeCost<CameraModel::kSimpleRadial>(observed, n);
    case CameraModel::kRadial:
      return MakeCost<CameraModel::kRadial>(observed, n);
    case CameraModel::kOpenCV:
      return MakeCost<CameraModel::kOpenCV>(observed, n);
  }
  HR_CHECK(false, "unknown camera model");
}

// Parameter indices held constant in BA for a model, given what is refined.
std::vector<int> ConstantParams(CameraModel model, const BundleAdjustmentOptions& o) {
  std::vector<int> focal, principal, distortion;
  switch (model) {
    case CameraModel::kSimplePinhole:
      focal = {0}, principal = {1, 2};
      break;
    case CameraModel::kPinhole:
      focal = {0, 1}, principal = {2, 3};
      break;
    case CameraModel::kSimpleRadial:
      focal = {0}, principal = {1, 2}, distortion = {3};
      break;
    case CameraModel::kRadial:
      focal = {0}, principal = {1, 2}, distortion = {3, 4};
      break;
    case CameraModel::kOpenCV:
      focal = {0, 1}, principal = {2, 3}, distortion = {4, 5, 6, 7};
      break;
  }
  std::vector<int> constant;
  if (!o.refine_focal) constant.insert(constant.end(), focal.begin(), focal.end());
  if (!o.refine_principal_point)
    constant.insert(constant.end(), principal.begin(), principal.end());
  if (!o.refine_distortion) constant.insert(constant.end(), distortion.begin(), distortion.end());
  std::sort(constant.begin(), constant.end());
  return constant;
}

using Pose6 = std::array<double, 6>;  // angle-axis, translation

Pose6 ToPose6(const Rigid3d& pose) {
  Pose6 p;
  const Eigen::Matrix3d r = pose.rotation.toRotationMatrix();
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(r.data()), p.data());
  for (int k = 0; k < 3; ++k) p[3 + k] = pose.translation[k];
  return p;
}

Rigid3d FromPose6(const Pose6& p) {
  Eigen::Matrix3d r;
  ceres::AngleAxisToRotationMatrix(p.data(), ceres::ColumnMajorAdapter3x3(r.data()));
  Rigid3d pose;
  pose.rotation = Eigen::Quaterniond(r).normalized();
  pose.translation = Eigen::Vector3d(p[3], p[4], p[5]);
  return pose;
}

// Linear triangulation from normalised rays and poses; false when degenerate.
bool TriangulateDlt(const std::vector<Eigen::Matrix<double, 3, 4>>& projections,
                    const std::vector<Eigen::Vector2d>& normalized, Eigen::Vector3d* xyz) {
  const int n = static_cast<int>(projections.size());
  if (n < 2) return false;
  Eigen::MatrixXd a(2 * n, 4);
  for (int i = 0; i < n; ++i) {
    a.row(2 * i) = normalized[i].x() * projections[i].row(2) - projections[i].row(0);
    a.row(2 * i + 1) = normalized[i].y() * projections[i].row(2) - projections[i].row(1);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h[3]) < 1e-12) return false;
  *xyz = h.head<3>() / h[3];
  return xyz->allFinite();
}

double LargestAngleDeg(const Reconstruction& recon, const Eigen::Vector3d& xyz, const Track& track,
                       double enough_deg) {
  std::vector<Eigen::Vector3d> rays;
  for (const TrackObservation& o : track)
    rays.push_back((xyz - CameraCenter(recon.poses.at(o.image_id))).normalized());
  double best = 0;
  for (size_t i = 0; i < rays.size(); ++i)
    for (size_t j = i + 1; j < rays.size(); ++j) {
      best = std::max(best, std::acos(std::clamp(rays[i].dot(rays[j]), -1.0, 1.0)) * kRadToDeg);
      if (best >= enough_deg) return best;
    }
  return best;
}

// Linear triangulation of a point from the given observations.
bool TriangulateObservations(const Reconstruction& recon, const Track& views, SfmPoint* point) {
  std::vector<Eigen::Matrix<double, 3, 4>> projections;
  std::vector<Eigen::Vector2d> normalized;
  for (const TrackObservation& o : views) {
    projections.push_back(recon.poses.at(o.image_id).ToMatrix());
    normalized.push_back(NormalizedFromImage(recon.CameraOf(o.image_id), recon.Keypoint(o)));
  }
  return TriangulateDlt(projections, normalized, &point->xyz);
}

Track InliersOf(const Reconstruction& recon, const Eigen::Vector3d& xyz, const Track& views,
                double max_px) {
  Track inliers;
  for (const TrackObservation& o : views)
    if (ReprojectionErrorPx(recon, xyz, o) <= max_px) inliers.push_back(o);
  return inliers;
}

// Best point of a track: all views first; when that leaves outliers, the best two-view seed.
bool TriangulateTrack(const Reconstruction& recon, const Track& views,
                      const TriangulationOptions& options, SfmPoint* point) {
  SfmPoint best;
  if (TriangulateObservations(recon, views, &best))
    best.track = InliersOf(recon, best.xyz, views, options.max_reprojection_px);
  if (best.track.size() < views.size()) {
    const size_t n = std::min<size_t>(views.size(), 8);
    for (size_t i = 0; i < n; ++i)
      for (size_t j = i + 1; j < n; ++j) {
        SfmPoint seed;
        if (!TriangulateObservations(recon, {views[i], views[j]}, &seed)) continue;
        seed.track = InliersOf(recon, seed.xyz, views, options.max_reprojection_px);
        if (seed.track.size() > best.track.size()) best = seed;
      }
  }
  for (int round = 0; round < 3 && best.track.size() >= 2; ++round) {
    SfmPoint refined;
    if (!TriangulateObservations(recon, best.track, &refined)) break;
    refined.track = InliersOf(recon, refined.xyz, views, options.max_reprojection_px);
    if (refined.track.size() < best.track.size()) break;
    const bool same = refined.track.size() == best.track.size();
    best = refined;
    if (same) break;
  }
  if (static_cast<int>(best.track.size()) < options.min_observations) return false;
  if (LargestAngleDeg(recon, best.xyz, best.track, options.min_angle_deg) < options.min_angle_deg)
    return false;
  *point = std::move(best);
  return true;
}

}  // namespace

const Camera& Reconstruction::CameraOf(uint32_t image_id) const {
  return cameras.at(images->at(image_id).camera_id);
}

const Eigen::Vector2d& Reconstruction::Keypoint(const TrackObservation& o) const {
  return images->at(o.image_id).keypoints.at(o.keypoint);
}

double ReprojectionErrorPx(const Reconstruction& recon, const Eigen::Vector3d& xyz,
                           const TrackObservation& o) {
  Eigen::Vector2d pixel;
  if (!ProjectWorldPoint(recon.CameraOf(o.image_id), recon.poses.at(o.image_id), xyz, &pixel))
    return std::numeric_limits<double>::infinity();
  return (pixel - recon.Keypoint(o)).norm();
}

BundleAdjustmentReport BundleAdjust(const BundleAdjustmentOptions& options, Reconstruction* recon) {
  BundleAdjustmentReport report;
  // All pose and camera blocks in one buffer, in id order: Ceres orders the blocks of a group by
  // their addresses, so blocks in separate heap allocations would be solved in an order (and
  // with rounding) that changes from run to run.
  std::vector<double> blocks;
  std::map<uint32_t, size_t> pose_at, params_at;  // id -> offset in blocks
  for (const auto& [id, pose] : recon->poses) {
    pose_at[id] = blocks.size();
    const Pose6 p = ToPose6(pose);
    blocks.insert(blocks.end(), p.begin(), p.end());
  }
  for (const auto& [id, camera] : recon->cameras) {
    params_at[id] = blocks.size();
    blocks.insert(blocks.end(), camera.params.begin(), camera.params.end());
  }
  const auto pose_block = [&](uint32_t id) { return blocks.data() + pose_at.at(id); };
  const auto params_block = [&](uint32_t id) { return blocks.data() + params_at.at(id); };
  const std::map<uint32_t, int> counts = ObservationsPerImage(*recon);
  if (counts.empty()) return report;
  const uint32_t gauge = std::max_element(counts.begin(), counts.end(), [](auto& a, auto& b) {
                           return a.second < b.second;
                         })->first;

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss loss(options.huber_px);
  std::map<uint32_t, bool> used_cameras;
  for (SfmPoint& p : recon->points)
    for (const TrackObservation& o : p.track) {
      const uint32_t camera_id = recon->images->at(o.image_id).camera_id;
      problem.AddResidualBlock(
          MakeReprojectionCost(recon->cameras.at(camera_id), recon->Keypoint(o)), &loss,
          pose_block(o.image_id), p.xyz.data(), params_block(camera_id));
      used_cameras[camera_id] = true;
    }
  if (problem.NumResidualBlocks() == 0) return report;
  problem.SetParameterBlockConstant(pose_block(gauge));
  for (const auto& [camera_id, unused] : used_cameras) {
    const Camera& camera = recon->cameras.at(camera_id);
    const std::vector<int> constant = ConstantParams(camera.model, options);
    double* block = params_block(camera_id);
    if (constant.size() == camera.params.size()) {
      problem.SetParameterBlockConstant(block);
    } else if (!constant.empty()) {
      problem.SetManifold(
          block, new ceres::SubsetManifold(static_cast<int>(camera.params.size()), constant));
    }
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::SPARSE_SCHUR;
  solver.max_num_iterations = options.max_iterations;
  // Ceres sums its threads' costs and gradients in whatever order they finish, so on more than one
  // thread the solution changes in its last bits from run to run, and every later stage with it.
  // On one thread (and with the blocks in arrays, above) it does not, and on problems of this size
  // it is even faster (spread25, whole sfm stage: 17.8 -> 14.9 s).
  solver.num_threads = 1;
  solver.function_tolerance = 1e-6;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  spdlog::debug("bundle adjustment: {}", summary.BriefReport());
  report.usable = summary.IsSolutionUsable();
  const double n = static_cast<double>(summary.num_residuals);
  report.initial_rms_px = std::sqrt(2 * summary.initial_cost / n);
  report.final_rms_px = std::sqrt(2 * summary.final_cost / n);
  report.iterations = static_cast<int>(summary.iterations.size());
  if (!report.usable) return report;
  for (auto& [id, pose] : recon->poses) {
    Pose6 p;
    std::copy_n(pose_block(id), p.size(), p.begin());
    pose = FromPose6(p);
  }
  for (auto& [id, camera] : recon->cameras)
    std::copy_n(params_block(id), camera.params.size(), camera.params.begin());
  return report;
}

int TriangulateTracks(const std::vector<Track>& tracks, const TriangulationOptions& options,
                      Reconstruction* recon) {
  std::vector<SfmPoint> points;
  for (const Track& track : tracks) {
    Track views;
    for (const TrackObservation& o : track)
      if (recon->poses.count(o.image_id)) views.push_back(o);
    if (static_cast<int>(views.size()) < options.min_observations) continue;
    SfmPoint point;
    if (TriangulateTrack(*recon, views, options, &point)) points.push_back(std::move(point));
  }
  recon->points = std::move(points);
  return static_cast<int>(recon->points.size());
}

int FilterPoints(const TriangulationOptions& options, Reconstruction* recon) {
  int removed = 0;
  std::vector<SfmPoint> kept;
  for (SfmPoint& p : recon->points) {
    Track track;
    for (const TrackObservation& o : p.track)
      if (recon->poses.count(o.image_id) &&
          ReprojectionErrorPx(*recon, p.xyz, o) <= options.max_reprojection_px)
        track.push_back(o);
    removed += static_cast<int>(p.track.size() - track.size());
    if (static_cast<int>(track.size()) < options.min_observations) {
      removed += static_cast<int>(track.size());
      continue;
    }
    if (LargestAngleDeg(*recon, p.xyz, track, options.min_angle_deg) < options.min_angle_deg) {
      removed += static_cast<int>(track.size());
      continue;
    }
    p.track = std::move(track);
    kept.push_back(std::move(p));
  }
  recon->points = std::move(kept);
  return removed;
}

namespace {

struct RayConstraint {
  Eigen::Matrix3d projector;  // I - d d^T, d the keypoint's unit ray in the world frame
  Eigen::Vector3d xyz;        // the point
  TrackObservation observation;
};

// The 2D-3D correspondences of an unregistered image: for each point, its track's keypoint in the
// image (if any).
std::vector<RayConstraint> RayConstraints(const std::vector<Track>& tracks, uint32_t image_id,
                                          const Eigen::Matrix3d& rotation,
                                          const Reconstruction& recon) {
  std::map<std::pair<uint32_t, uint32_t>, size_t> track_of;  // (image, keypoint) -> track
  for (size_t t = 0; t < tracks.size(); ++t)
    for (const TrackObservation& o : tracks[t]) track_of[{o.image_id, o.keypoint}] = t;
  const Camera& camera = recon.CameraOf(image_id);
  std::vector<RayConstraint> constraints;
  for (const SfmPoint& p : recon.points) {
    if (p.track.empty()) continue;
    const auto t = track_of.find({p.track.front().image_id, p.track.front().keypoint});
    if (t == track_of.end()) continue;
    for (const TrackObservation& o : tracks[t->second]) {
      if (o.image_id != image_id) continue;
      const Eigen::Vector3d d =
          rotation.transpose() * CameraRayFromImage(camera, recon.Keypoint(o)).normalized();
      constraints.push_back({Eigen::Matrix3d::Identity() - d * d.transpose(), p.xyz, o});
    }
  }
  return constraints;
}

bool SolveCentre(const std::vector<RayConstraint>& constraints, const std::vector<int>& use,
                 Eigen::Vector3d* centre) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int i : use) {
    a += constraints[i].projector;
    b += constraints[i].projector * constraints[i].xyz;
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(a);
  if (lu.rank() < 3) return false;
  *centre = lu.solve(b);
  return true;
}

std::vector<int> CentreInliers(const std::vector<RayConstraint>& constraints,
                               const Eigen::Vector3d& centre, uint32_t image_id,
                               const Eigen::Matrix3d& rotation, double max_px,
                               Reconstruction* recon) {
  Rigid3d& pose = recon->poses[image_id];
  pose.rotation = Eigen::Quaterniond(rotation).normalized();
  pose.translation = -(rotation * centre);
  std::vector<int> inliers;
  for (int i = 0; i < static_cast<int>(constraints.size()); ++i)
    if (ReprojectionErrorPx(*recon, constraints[i].xyz, constraints[i].observation) <= max_px)
      inliers.push_back(i);
  recon->poses.erase(image_id);
  return inliers;
}

}  // namespace

int LocaliseWithKnownRotation(const std::vector<Track>& tracks, uint32_t image_id,
                              const Eigen::Matrix3d& rotation, const LocalisationOptions& options,
                              Reconstruction* recon) {
  recon->poses.erase(image_id);
  const std::vector<RayConstraint> constraints = RayConstraints(tracks, image_id, rotation, *recon);
  const int n = static_cast<int>(constraints.size());
  if (n < std::max(2, options.min_inliers)) return 0;
  std::mt19937 rng(options.seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<int> best;
  for (int it = 0; it < options.ransac_iterations; ++it) {
    const int i = pick(rng), j = pick(rng);
    Eigen::Vector3d centre;
    if (i == j || !SolveCentre(constraints, {i, j}, &centre)) continue;
    std::vector<int> inliers =
        CentreInliers(constraints, centre, image_id, rotation, options.max_reprojection_px, recon);
    if (inliers.size() > best.size()) best = std::move(inliers);
  }
  Eigen::Vector3d centre;
  for (int round = 0; round < 3 && static_cast<int>(best.size()) >= options.min_inliers; ++round) {
    if (!SolveCentre(constraints, best, &centre)) return 0;
    best =
        CentreInliers(constraints, centre, image_id, rotation, options.max_reprojection_px, recon);
  }
  if (static_cast<int>(best.size()) < options.min_inliers) return static_cast<int>(best.size());
  if (!SolveCentre(constraints, best, &centre)) return 0;
  Rigid3d& pose = recon->poses[image_id];
  pose.rotation = Eigen::Quaterniond(rotation).normalized();
  pose.translation = -(rotation * centre);
  return static_cast<int>(best.size());
}

double MeanReprojectionErrorPx(const Reconstruction& recon) {
  double sum = 0;
  size_t n = 0;
  for (const SfmPoint& p : recon.points)
    for (const TrackObservation& o : p.track) {
      sum += ReprojectionErrorPx(recon, p.xyz, o);
      ++n;
    }
  return n ? sum / n : 0;
}

std::map<uint32_t, int> ObservationsPerImage(const Reconstruction& recon) {
  std::map<uint32_t, int> counts;
  for (const auto& [id, pose] : recon.poses) counts[id] = 0;
  for (const SfmPoint& p : recon.points)
    for (const TrackObservation& o : p.track) ++counts[o.image_id];
  return counts;
}

SparseModel ToSparseModel(const Reconstruction& recon) {
  SparseModel model;
  for (const auto& [id, pose] : recon.poses) {
    const DbImage& db_image = recon.images->at(id);
    Image image;
    image.id = id;
    image.camera_id = db_image.camera_id;
    image.name = db_image.name;
    image.cam_from_world_rotation = pose.rotation;
    image.cam_from_world_translation = pose.translation;
    image.points2d = db_image.keypoints;
    image.point3d_ids.assign(db_image.keypoints.size(), kNoPoint3D);
    model.images[id] = std::move(image);
    if (!model.cameras.count(db_image.camera_id))
      model.cameras[db_image.camera_id] = recon.cameras.at(db_image.camera_id);
  }
  uint64_t next_id = 1;
  for (const SfmPoint& p : recon.points) {
    Point3D point;
    point.id = next_id++;
    point.xyz = p.xyz;
    double error = 0;
    for (const TrackObservation& o : p.track) {
      point.track.push_back({o.image_id, o.keypoint});
      model.images.at(o.image_id).point3d_ids.at(o.keypoint) = point.id;
      error += ReprojectionErrorPx(recon, p.xyz, o);
    }
    point.error = p.track.empty() ? -1 : error / p.track.size();
    model.points[point.id] = std::move(point);
  }
  return model;
}

}  // namespace handrig
