#pragma once
// The view graph of global SfM: images are nodes, verified image pairs with a relative pose are
// edges. Relative poses come from COLMAP's essential matrix or, when COLMAP judged the pair
// uncalibrated or planar, from its fundamental matrix and the focal priors (E = K2^T F K1); the
// decomposition is chosen by cheirality over the inlier matches and refined on their Sampson error.
//
// Repeated texture (a newspaper's text blocks, a tiled cloth) makes COLMAP match many features
// to the wrong copy of the pattern. Those matches move like a second, shifted plane; the true
// plane's matches and the shifted ones share one fundamental matrix, so COLMAP's verification keeps
// both groups, and the pose with the most inliers (table + shifted copy) can be a wrong one that
// beats the true pose (table + the few non-planar matches). Each pair therefore keeps its other
// well-supported poses as alternatives, and the loops of the graph choose among them
// (ChooseAlternativesByLoops).
//
// Frames: cam2_from_cam1 maps camera-1 coordinates to camera-2 coordinates, x2 = R x1 + t, with
// |t| = 1 (the scale of a pair is unknown). Global rotations are cam_from_world (as COLMAP).
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <vector>

#include "handrig/sfm/database.h"

namespace handrig {

struct RelativePose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // cam2_from_cam1
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();    // cam2_from_cam1 translation, unit
  // Inlier matches (keypoint in image 1, keypoint in image 2) that are in front of both cameras.
  std::vector<std::pair<uint32_t, uint32_t>> inliers;
};

struct ImagePair {
  uint32_t image_id1 = 0, image_id2 = 0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // cam2_from_cam1
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();    // cam2_from_cam1 translation, unit
  // Inlier matches (keypoint in image 1, keypoint in image 2) that are in front of both cameras.
  std::vector<std::pair<uint32_t, uint32_t>> inliers;
  bool valid = true;  // false once a filter rejected the pair
  // Other poses with at least min_inliers inliers whose rotation differs from `rotation` by more
  // than RelativePoseOptions::min_alternative_deg (at most max_alternatives, most inliers first).
  std::vector<RelativePose> alternatives;
};

struct ViewGraph {
  std::vector<ImagePair> pairs;
  int NumValid() const;
};

struct RelativePoseOptions {
  int min_inliers = 30;             // pairs with fewer cheirality-consistent inliers are dropped
  double max_sampson_error_px = 1;  // inlier threshold on the Sampson distance, pixels
  bool refine = true;               // refine (R, t) on the inliers' Sampson error (Ceres)
  int max_alternatives = 2;         // other poses kept per pair (0: only the best)
  // An alternative's rotation differs at least this much from the other poses: more than twice
  // the loop tolerance, so that a pose and its alternative never both close a triangle.
  double min_alternative_deg = 10;
  // An alternative needs at least this fraction of the best pose's inliers.
  double min_alternative_support = 0.3;
};

// Relative pose of one database pair from E or F; false when no decomposition has min_inliers
// inliers in front of both cameras. `camera1/2` are the pair's cameras with their current
// parameters (focal prior, distortion).
bool EstimateRelativePose(const DbTwoViewGeometry& geometry, const Camera& camera1,
                          const Camera& camera2, const std::vector<Eigen::Vector2d>& keypoints1,
                          const std::vector<Eigen::Vector2d>& keypoints2,
                          const RelativePoseOptions& options, ImagePair* pair);

// The view graph of every database pair whose relative pose could be estimated.
ViewGraph BuildViewGraph(const MatchDatabase& db, const RelativePoseOptions& options, int threads);

// Picks, for each pair with alternatives, the pose (best or alternative) that closes the most
// triangle loops (within max_loop_error_deg) with the poses currently chosen for the other two
// edges; repeated until no choice changes (at most `passes` times). The chosen pose becomes the
// pair's rotation, direction and inliers, the others its alternatives. Returns how many pairs
// ended with a different pose than their best one.
int ChooseAlternativesByLoops(ViewGraph* graph, double max_loop_error_deg, int passes = 5);

// Loop consistency on triangles: an edge that lies in at least one triangle of valid edges but in
// no triangle whose composed rotation R_ki R_jk R_ij is within max_loop_error_deg of the identity
// is marked invalid. Returns how many edges were invalidated.
int FilterByTriangleLoops(ViewGraph* graph, double max_loop_error_deg);

// Marks invalid the pairs whose relative rotation differs from the one implied by the global
// rotations (cam_from_world) by more than max_error_deg; pairs with an image missing from
// `rotations` are invalidated too. Returns how many were invalidated.
int FilterByGlobalRotations(ViewGraph* graph, const std::map<uint32_t, Eigen::Matrix3d>& rotations,
                            double max_error_deg);

// The image ids of the largest connected component of valid edges; edges leaving it become invalid.
std::vector<uint32_t> KeepLargestComponent(ViewGraph* graph);

// Angle of a rotation matrix, degrees.
double RotationAngleDeg(const Eigen::Matrix3d& rotation);

}  // namespace handrig
