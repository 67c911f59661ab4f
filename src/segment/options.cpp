#include "handrig/segment/segment.h"

namespace handrig {

void SegmentOptions::Describe(Fields& f) {
  f("max_planes", max_planes, "dominant planes (table, backdrop) removed at most");
  f("plane_distance_mm", plane_distance_mm,
    "RANSAC inlier distance; closer points are removed, mm");
  f("plane_min_fraction", plane_min_fraction, "a plane needs this share of the remaining points");
  f("ransac_iterations", ransac_iterations, "RANSAC hypotheses per plane");
  f("seed_radius_mm", seed_radius_mm, "seed capsule radius around each 3D bone, mm");
  f("cluster_radius_mm", cluster_radius_mm, "neighbour distance of the connected components, mm");
  f("max_grow_mm", max_grow_mm, "components grow at most this far from the bones, mm");
  f("wrist_grow_mm", wrist_grow_mm,
    "components grow at most this far from the wrist -> wrist cut axis, mm");
  f("colour_max_sigma", colour_max_sigma, "skin colour outlier limit (Mahalanobis, chroma)");
  f("wrist_cut_mm", wrist_cut_mm, "forearm cut plane this far proximal to the wrist joint, mm");
  f("min_joint_confidence", min_joint_confidence, "3D joints below this confidence are ignored");
  f("min_hand_points", min_hand_points, "fewer hand points than this is a failure");
  f("mask_point_distance_mm", mask_point_distance_mm,
    "mask: a depth pixel is hand when this close to a hand point, mm");
  f("mask_close_px", mask_close_px, "mask: morphological closing radius, px");
  f("grabcut", grabcut, "mask: when GrabCut refines the border");
  f("grabcut_iterations", grabcut_iterations, "mask: GrabCut iterations");
  f("grabcut_band_px", grabcut_band_px, "mask: GrabCut decides within this band of the border, px");
  f("grabcut_unseen_band_px", grabcut_unseen_band_px,
    "mask: ... and where there is no depth, within this band of it, px");
}

void SegmentOptions::Check() const {
  Require(max_planes >= 0 && max_planes <= 10, "segment.max_planes", "in [0, 10]");
  Require(plane_distance_mm > 0, "segment.plane_distance_mm", "> 0");
  Require(plane_min_fraction > 0 && plane_min_fraction < 1, "segment.plane_min_fraction",
          "in (0, 1)");
  Require(ransac_iterations >= 10, "segment.ransac_iterations", ">= 10");
  Require(seed_radius_mm > 0, "segment.seed_radius_mm", "> 0");
  Require(cluster_radius_mm > 0, "segment.cluster_radius_mm", "> 0");
  Require(max_grow_mm >= seed_radius_mm, "segment.max_grow_mm", ">= seed_radius_mm");
  Require(wrist_grow_mm >= seed_radius_mm, "segment.wrist_grow_mm", ">= seed_radius_mm");
  Require(colour_max_sigma > 0, "segment.colour_max_sigma", "> 0");
  Require(wrist_cut_mm >= 0, "segment.wrist_cut_mm", ">= 0");
  Require(min_joint_confidence >= 0 && min_joint_confidence <= 1, "segment.min_joint_confidence",
          "in [0, 1]");
  Require(min_hand_points >= 10, "segment.min_hand_points", ">= 10");
  Require(mask_point_distance_mm > 0, "segment.mask_point_distance_mm", "> 0");
  Require(mask_close_px >= 0 && mask_close_px <= 50, "segment.mask_close_px", "in [0, 50]");
  Require(grabcut_iterations >= 1 && grabcut_iterations <= 20, "segment.grabcut_iterations",
          "in [1, 20]");
  Require(grabcut_band_px >= 1 && grabcut_band_px <= 50, "segment.grabcut_band_px", "in [1, 50]");
  Require(grabcut_unseen_band_px >= 0 && grabcut_unseen_band_px <= 50,
          "segment.grabcut_unseen_band_px", "in [0, 50]");
}

}  // namespace handrig
