#pragma once
// Robust rotation averaging: global rotations R_i (cam_from_world) from relative rotations
// R_ij = R_j R_i^T (cam_j_from_cam_i) on the edges of a view graph.
//
// Method (Chatterjee & Govindu, "Robust relative rotation averaging", PAMI 2018): initialise by
// propagating along a maximum spanning tree (edge weight = inlier count), then iteratively
// re-weighted least squares on the linearised residuals r_ij = log(R_j^T R_ij R_i) + w_i - w_j,
// first with L1 weights (1 / |r|), then with Geman-McClure weights. The first image (smallest id
// of the largest tree) keeps the identity rotation: the gauge.
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <vector>

namespace handrig {

struct RelativeRotation {
  uint32_t image_id1 = 0, image_id2 = 0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // cam2_from_cam1
  double weight = 1;  // for the spanning tree only (e.g. the inlier count)
};

struct RotationAveragingOptions {
  int l1_iterations = 30;              // IRLS iterations with L1 weights
  int robust_iterations = 50;          // then IRLS iterations with Geman-McClure weights
  double geman_mcclure_sigma_deg = 2;  // scale of the Geman-McClure loss, degrees
  double convergence_deg = 1e-5;       // stop a phase when the largest update is below this
};

// Global rotations of the images reachable from the first edge's component; images in other
// components are absent from the result. Returns an empty map when `edges` is empty.
std::map<uint32_t, Eigen::Matrix3d> AverageRotations(const std::vector<RelativeRotation>& edges,
                                                     const RotationAveragingOptions& options);

}  // namespace handrig
