#include "handrig/mesh/mesh.h"

namespace handrig {

void MeshOptions::Describe(Fields& f) {
  f("method", method, "surface reconstruction: poisson or visibility (Delaunay graph cut)");
  f("sample_spacing_mm", sample_spacing_mm,
    "points are averaged in voxels of this size, also the Poisson spacing, mm");
  f("grid_voxel_mm", grid_voxel_mm,
    "grid spacing of the meshed implicit function (marching cubes, handle cuts), mm");
  f("max_hole_edges", max_hole_edges, "holes with at most this many edges are filled");
  f("smooth_iterations", smooth_iterations, "Taubin smoothing: lambda/mu pairs (0: none)");
  f("smooth_lambda", smooth_lambda, "Taubin smoothing: shrink step");
  f("smooth_mu", smooth_mu, "Taubin smoothing: inflate step (negative, |mu| > lambda)");
  f("target_faces", target_faces, "decimate to this many faces");
  f("min_points", min_points, "fewer hand points than this is a failure");
  f("carve_min_views", carve_min_views,
    "space outside the hand masks of this many views is not hand (0: no carving)");
  f("carve_margin_mm", carve_margin_mm, "mask carving tolerance at the mask borders, mm");
  f("freespace_min_views", freespace_min_views,
    "space this many depth maps see through is not hand (0: no free-space carving)");
  f("freespace_margin_mm", freespace_margin_mm,
    "free-space carving: a point must be this far in front of a view's depth, mm");
  f("freespace_depth_downsample", freespace_depth_downsample,
    "depth maps are min-pooled by this factor when loaded for free-space carving (memory)");
  f("tube_prior", tube_prior,
    "unseen space under a finger outside its fitted tube is not hand (needs keypoints3d)");
  f("tube_margin_mm", tube_margin_mm, "tube prior: carve beyond the fitted radius plus this, mm");
  f("tube_cleft_width_mm", tube_cleft_width_mm,
    "tube prior: the cleft between neighbouring fingers closer than two margins, mm (0: none)");
  f("tube_max_rms_mm", tube_max_rms_mm,
    "tube prior: a bone whose circle-fit inliers (within 1.6 mm) have a larger RMS is skipped, "
    "mm (0.92: spread evenly over that band)");
  f("tube_min_arc_deg", tube_min_arc_deg,
    "tube prior: a bone whose samples cover less arc about its axis is skipped, degrees");
  f("palm_prior", palm_prior,
    "unseen space beyond the palm's plausible thickness from its seen side is not hand (needs "
    "keypoints3d)");
  f("palm_max_thickness", palm_max_thickness,
    "palm prior: the thickest palm at the knuckles, over the index-pinky MCP span (adults ~0.5; "
    "1.5 x at the wrist)");
  f("palm_thickness", palm_thickness,
    "palm prior, photos from one side only: the unseen underside is carved up to a slab this "
    "thick under the seen back, over the index-pinky MCP span (anthropometric mean ~0.5; 1.3 x "
    "at the wrist); 0: no estimate");
  f("visibility_quality_weight", visibility_quality_weight,
    "method visibility: the cost of cutting a badly shaped Delaunay facet, in lines of sight");
}

void MeshOptions::Check() const {
  Require(sample_spacing_mm > 0.05 && sample_spacing_mm <= 1.9, "mesh.sample_spacing_mm",
          "in (0.05, 1.9] (at least 8 samples across a 15 mm finger)");
  Require(grid_voxel_mm >= 0.1 && grid_voxel_mm <= sample_spacing_mm, "mesh.grid_voxel_mm",
          "in [0.1, mesh.sample_spacing_mm]");
  Require(max_hole_edges >= 0, "mesh.max_hole_edges", ">= 0");
  Require(smooth_iterations >= 0 && smooth_iterations <= 100, "mesh.smooth_iterations",
          "in [0, 100]");
  Require(smooth_lambda > 0 && smooth_lambda < 1, "mesh.smooth_lambda", "in (0, 1)");
  Require(smooth_mu < -smooth_lambda && smooth_mu > -1, "mesh.smooth_mu",
          "in (-1, -smooth_lambda)");
  Require(target_faces >= 1000, "mesh.target_faces", ">= 1000");
  Require(min_points >= 100, "mesh.min_points", ">= 100");
  Require(carve_min_views >= 0 && carve_min_views <= 16, "mesh.carve_min_views", "in [0, 16]");
  Require(carve_margin_mm >= 0 && carve_margin_mm <= 20, "mesh.carve_margin_mm", "in [0, 20]");
  Require(freespace_min_views >= 0 && freespace_min_views <= 16, "mesh.freespace_min_views",
          "in [0, 16]");
  Require(freespace_margin_mm >= 0 && freespace_margin_mm <= 20, "mesh.freespace_margin_mm",
          "in [0, 20]");
  Require(freespace_depth_downsample >= 1 && freespace_depth_downsample <= 8,
          "mesh.freespace_depth_downsample", "in [1, 8]");
  Require(tube_margin_mm >= 0 && tube_margin_mm <= 10, "mesh.tube_margin_mm", "in [0, 10]");
  Require(tube_cleft_width_mm >= 0 && tube_cleft_width_mm <= 5, "mesh.tube_cleft_width_mm",
          "in [0, 5]");
  Require(tube_max_rms_mm > 0 && tube_max_rms_mm < 1.6, "mesh.tube_max_rms_mm",
          "in (0, 1.6) (the fit's inlier distance)");
  Require(tube_min_arc_deg >= 30 && tube_min_arc_deg <= 360, "mesh.tube_min_arc_deg",
          "in [30, 360]");
  Require(palm_max_thickness >= 0.3 && palm_max_thickness <= 2, "mesh.palm_max_thickness",
          "in [0.3, 2]");
  Require(palm_thickness == 0 || (palm_thickness >= 0.3 && palm_thickness <= palm_max_thickness),
          "mesh.palm_thickness", "0 or in [0.3, mesh.palm_max_thickness]");
  Require(visibility_quality_weight >= 0 && visibility_quality_weight <= 1000,
          "mesh.visibility_quality_weight", "in [0, 1000]");
}

}  // namespace handrig
