#pragma once
// Similarity transforms (scale, rotation, translation) and their robust estimation from point
// pairs: Umeyama's closed-form least squares and RANSAC over minimal 3-point samples.
//
// A Sim3 maps frame a to frame b: p_b = scale * rotation * p_a + translation. In evaluation, a is
// the reconstruction's frame (model units) and b the ground truth's (metres).
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "handrig/geometry/camera.h"

namespace handrig {

struct Sim3 {
  double scale = 1;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const {
    return scale * (rotation * p) + translation;
  }
  Sim3 Inverse() const;  // p_a = Inverse().Apply(p_b); HR_CHECKs scale > 0
};

// The cam_from_world pose of a camera after its world is mapped by b_from_a, given its pose
// cam_from_a: the rotation becomes R R_ba^T and the camera centre moves to b_from_a(centre), i.e.
// the camera frame is rescaled with the world so that depths are multiplied by the scale.
Rigid3d TransformCamFromWorld(const Sim3& b_from_a, const Rigid3d& cam_from_a);

// Least-squares similarity (Umeyama 1991) minimising sum |dst_i - (s R src_i + t)|^2. Returns
// nullopt when there are fewer than 3 pairs, the sizes differ, or the source points are degenerate
// (collinear or coincident: the scale is undetermined).
std::optional<Sim3> EstimateSim3Umeyama(const std::vector<Eigen::Vector3d>& src,
                                        const std::vector<Eigen::Vector3d>& dst);

struct Sim3RansacOptions {
  // Inlier threshold as a fraction of the destination scene's size (the RMS distance of the
  // destination points from their centroid): a pair is an inlier when |dst - T(src)| is below it.
  double inlier_threshold_fraction = 0.02;
  int max_iterations = 2000;   // minimal samples tried
  double confidence = 0.9999;  // stop early once an outlier-free sample is this likely
  uint64_t seed = 1;           // the same seed and data give the same result
};

struct Sim3RansacResult {
  Sim3 sim3;                  // Umeyama refit on the inliers
  std::vector<bool> inliers;  // per pair, w.r.t. the refit transform
  int num_inliers = 0;
  double inlier_threshold = 0;  // destination units
  double rms_inlier_error = 0;  // destination units
};

// RANSAC over 3-point samples scored by inlier count, then Umeyama on the inliers (iterated while
// the inlier set grows). Returns nullopt when fewer than 3 pairs or no non-degenerate sample.
std::optional<Sim3RansacResult> EstimateSim3Ransac(const std::vector<Eigen::Vector3d>& src,
                                                   const std::vector<Eigen::Vector3d>& dst,
                                                   const Sim3RansacOptions& options = {});

}  // namespace handrig
