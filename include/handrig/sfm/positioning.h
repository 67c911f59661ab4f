#pragma once
// Global positioning (GLOMAP, Pan et al. 2024): camera centres and 3D points at once from the
// known global rotations and the viewing rays of the track observations, starting from random
// positions. Each observation of point X in camera i (centre c_i, rotation R_i = cam_from_world)
// gives the world-frame unit ray v = R_i^T b (b the unit ray in the camera frame) and the residual
//   v - s * (X - c_i),   s >= 1e-5 a free per-observation scale,
// under a Huber loss; the problem is solved with Ceres (Schur complement over scales and points).
// The result is up to a similarity (translation and scale are free).
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

namespace handrig {

struct BearingTrack {
  // (image id, unit viewing ray in that camera's frame: x right, y down, z forward)
  std::vector<std::pair<uint32_t, Eigen::Vector3d>> views;
};

struct GlobalPositioningOptions {
  double huber_threshold = 0.1;  // on the ray residual (unitless: rays have length 1)
  int max_iterations = 200;      // Levenberg-Marquardt iterations
  double init_extent = 100;      // random initial positions are uniform in [-extent, extent]^3
  unsigned seed = 1;             // of the random initialisation
};

struct GlobalPositioningResult {
  bool usable = false;                          // Ceres reached a usable solution
  std::map<uint32_t, Eigen::Vector3d> centres;  // image id -> camera centre, world frame
  std::vector<Eigen::Vector3d> points;          // one per input track, world frame
  double initial_cost = 0, final_cost = 0;
  int iterations = 0;
};

// `rotations`: cam_from_world of the images; views of images absent from it are ignored.
GlobalPositioningResult SolveGlobalPositions(const std::map<uint32_t, Eigen::Matrix3d>& rotations,
                                             const std::vector<BearingTrack>& tracks,
                                             const GlobalPositioningOptions& options);

}  // namespace handrig
