#include "handrig/mvs/mvs.h"

namespace handrig {

void MvsOptions::Describe(Fields& f) {
  f("max_image_size", max_image_size, "longest side processed, px; larger images are downscaled");
  f("window_radius", window_radius, "NCC window half size, px");
  f("window_step", window_step, "sample every n-th pixel of the NCC window (1 or 2)");
  f("num_iterations", num_iterations, "propagation + refinement sweeps at the coarsest scale");
  f("num_refine_iterations", num_refine_iterations,
    "sweeps at each finer scale, starting from the upsampled coarser result");
  f("num_geom_iterations", num_geom_iterations,
    "sweeps of each geometric-consistency pass (0: only its filter on the photometric maps)");
  f("num_geom_passes", num_geom_passes,
    "geometric passes; later ones match against the previous pass's unfiltered maps");
  f("num_scales", num_scales, "coarse-to-fine levels (1 = full resolution only)");
  f("num_source_views", num_source_views, "source views selected per reference view");
  f("num_best_views", num_best_views, "multi-view cost: mean of the best K source costs");
  f("min_triangulation_angle_deg", min_triangulation_angle_deg,
    "sources with a smaller median triangulation angle are dropped");
  f("max_triangulation_angle_deg", max_triangulation_angle_deg,
    "sources with a larger median triangulation angle are dropped");
  f("source_optimal_angle_deg", source_optimal_angle_deg,
    "source selection: rays of two views count fully from this angle on, (angle / this)^2 below");
  f("ncc_sigma_colour", ncc_sigma_colour, "bilateral NCC weight: grey difference scale");
  f("highlight_margin_levels", highlight_margin_levels,
    "highlights: min(B, G, R) above its opening by more than this (8-bit) is removed (0 = off)");
  f("highlight_radius_px", highlight_radius_px, "highlights: opening disc radius, px");
  f("highlight_min_chroma", highlight_min_chroma,
    "highlights: only pixels with (max - min) / max of at least this (grey is left alone)");
  f("depth_range_margin", depth_range_margin, "sparse depth percentiles 1..99 widened by this");
  f("geom_consistency", geom_consistency, "run the geometric-consistency pass");
  f("geom_consistency_weight", geom_consistency_weight, "cost per px of reprojection error");
  f("geom_consistency_max_error_px", geom_consistency_max_error_px,
    "reprojection error clamp in the cost, px");
  f("filter_min_ncc", filter_min_ncc, "a source is photo-consistent when its NCC is at least this");
  f("filter_min_consistent_views", filter_min_consistent_views,
    "pixels with fewer consistent sources are zeroed");
  f("filter_num_source_views", filter_num_source_views,
    "geometric filter: views checked (the sources, then the next best; never fewer than them)");
  f("filter_max_reprojection_error_px", filter_max_reprojection_error_px,
    "geometric filter: forward-backward error limit, px");
  f("filter_max_depth_rel_diff", filter_max_depth_rel_diff,
    "geometric filter: relative depth difference limit");
  f("filter_min_triangulation_angle_deg", filter_min_triangulation_angle_deg,
    "photometric and geometric filters: a source counts only from this angle at the point, deg");
  f("filter_edge_far_radius_px", filter_edge_far_radius_px,
    "occlusion edges: zero pixels this close to a nearer surface, px (0 = off)");
  f("filter_edge_near_radius_px", filter_edge_near_radius_px,
    "occlusion edges: zero pixels this close to a farther surface, px (0 = off)");
  f("filter_edge_max_rel_jump", filter_edge_max_rel_jump,
    "occlusion edges: a relative depth step larger than this is an edge");
  f("filter_min_segment_px", filter_min_segment_px,
    "speckles: zero connected depth segments smaller than this, px (0 = off)");
  f("filter_segment_max_rel_diff", filter_segment_max_rel_diff,
    "speckles: neighbours whose depths differ by less than this fraction are connected");
  f("filter_free_space_min_views", filter_free_space_min_views,
    "free space: zero a depth when this many other views saw a surface in front of it (0 = off)");
  f("filter_free_space_rel_gap", filter_free_space_rel_gap,
    "free space: a surface counts as in front when nearer by this fraction of the depth");
  f("filter_free_space_min_share", filter_free_space_min_share,
    "free space: ... and when they are more than this fraction of the views agreeing with it");
  f("roi", roi, "full: whole image; hand: box around the foreground sparse points");
  f("roi_margin", roi_margin, "hand ROI margin, fraction of the box size per side");
  f("max_cached_views", max_cached_views,
    "views whose images and maps are kept in memory at once (LRU), >= num_source_views + 1");
}

void MvsOptions::Check() const {
  Require(max_image_size >= 64, "mvs.max_image_size", ">= 64");
  Require(window_radius >= 1 && window_radius <= 10, "mvs.window_radius", "in [1, 10]");
  Require(window_step == 1 || window_step == 2, "mvs.window_step", "1 or 2");
  Require(num_iterations >= 1 && num_iterations <= 20, "mvs.num_iterations", "in [1, 20]");
  Require(num_refine_iterations >= 1 && num_refine_iterations <= 20, "mvs.num_refine_iterations",
          "in [1, 20]");
  Require(num_geom_passes >= 1 && num_geom_passes <= 5, "mvs.num_geom_passes", "in [1, 5]");
  Require(num_geom_iterations >= 0 && num_geom_iterations <= 20, "mvs.num_geom_iterations",
          "in [0, 20]");
  Require(num_scales >= 1 && num_scales <= 4, "mvs.num_scales", "in [1, 4]");
  Require(num_source_views >= 1 && num_source_views <= 32, "mvs.num_source_views", "in [1, 32]");
  Require(num_best_views >= 1 && num_best_views <= num_source_views, "mvs.num_best_views",
          "in [1, num_source_views]");
  Require(min_triangulation_angle_deg >= 0 && min_triangulation_angle_deg < 90,
          "mvs.min_triangulation_angle_deg", "in [0, 90)");
  Require(max_triangulation_angle_deg > min_triangulation_angle_deg &&
              max_triangulation_angle_deg <= 180,
          "mvs.max_triangulation_angle_deg", "in (min_triangulation_angle_deg, 180]");
  Require(source_optimal_angle_deg >= 0 && source_optimal_angle_deg < 90,
          "mvs.source_optimal_angle_deg", "in [0, 90)");
  Require(ncc_sigma_colour > 0, "mvs.ncc_sigma_colour", "> 0");
  Require(highlight_margin_levels >= 0, "mvs.highlight_margin_levels", ">= 0");
  Require(highlight_radius_px >= 1 && highlight_radius_px <= 100, "mvs.highlight_radius_px",
          "in [1, 100]");
  Require(highlight_min_chroma >= 0 && highlight_min_chroma < 1, "mvs.highlight_min_chroma",
          "in [0, 1)");
  Require(depth_range_margin >= 0 && depth_range_margin < 1, "mvs.depth_range_margin", "in [0, 1)");
  Require(geom_consistency_weight >= 0, "mvs.geom_consistency_weight", ">= 0");
  Require(geom_consistency_max_error_px > 0, "mvs.geom_consistency_max_error_px", "> 0");
  Require(filter_min_ncc >= -1 && filter_min_ncc < 1, "mvs.filter_min_ncc", "in [-1, 1)");
  Require(filter_min_consistent_views >= 0 && filter_min_consistent_views <= num_source_views,
          "mvs.filter_min_consistent_views", "in [0, num_source_views]");
  Require(filter_num_source_views >= 1 && filter_num_source_views <= 32,
          "mvs.filter_num_source_views", "in [1, 32]");
  Require(filter_max_reprojection_error_px > 0, "mvs.filter_max_reprojection_error_px", "> 0");
  Require(filter_max_depth_rel_diff > 0, "mvs.filter_max_depth_rel_diff", "> 0");
  Require(filter_min_triangulation_angle_deg >= 0 && filter_min_triangulation_angle_deg < 90,
          "mvs.filter_min_triangulation_angle_deg", "in [0, 90)");
  Require(filter_edge_far_radius_px >= 0 && filter_edge_far_radius_px <= 20,
          "mvs.filter_edge_far_radius_px", "in [0, 20]");
  Require(filter_edge_near_radius_px >= 0 && filter_edge_near_radius_px <= 20,
          "mvs.filter_edge_near_radius_px", "in [0, 20]");
  Require(filter_edge_max_rel_jump > 0, "mvs.filter_edge_max_rel_jump", "> 0");
  Require(filter_min_segment_px >= 0, "mvs.filter_min_segment_px", ">= 0");
  Require(filter_segment_max_rel_diff > 0, "mvs.filter_segment_max_rel_diff", "> 0");
  Require(filter_free_space_min_views >= 0 && filter_free_space_min_views <= 1000,
          "mvs.filter_free_space_min_views", "in [0, 1000]");
  Require(filter_free_space_rel_gap > 0 && filter_free_space_rel_gap < 1,
          "mvs.filter_free_space_rel_gap", "in (0, 1)");
  Require(filter_free_space_min_share >= 0, "mvs.filter_free_space_min_share", ">= 0");
  Require(roi_margin >= 0 && roi_margin <= 1, "mvs.roi_margin", "in [0, 1]");
  Require(max_cached_views > num_source_views, "mvs.max_cached_views", "> num_source_views");
}

}  // namespace handrig
