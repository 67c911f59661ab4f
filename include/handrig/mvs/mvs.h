#pragma once
// Multi-view PatchMatch stereo on the CPU (ACMH / COLMAP style) for the undistorted workspace
// WS/dense, writing COLMAP-compatible depth and normal maps.
//
// How the stage wrapper calls it (pipeline/stage_mvs.cpp):
//
//   MvsOptions options = ...;  options.Check();
//   DenseScene scene = LoadDenseScene(WS / "dense", ImageLoading::kOnDemand, options);
//                         // mvs/dense_io.h: dense/sparse/ (COLMAP model, PINHOLE cameras) and
//                         // dense/images/* as grey, less their highlights
//   const fs::path stereo = tmp / "stereo";            // moved to WS/dense/stereo on success
//   MvsSummary summary = RunMvs(scene, options, [&](const MvsViewResult& r) {
//     WriteViewMaps(stereo, r);  // depth_maps/<image>.<photometric|geometric>.bin and the same
//   }, read_back);               // names in normal_maps/; read_back: an MvsMapLoader
//   FilterFreeSpaceViolations(scene, options, MapKind::kGeometric, read_back, on_view);
//                                         // the final maps again, less the depths behind surfaces
//                                         // that other views saw (specular highlights)
//   WriteStereoConfigs(stereo, summary);  // stereo/patch-match.cfg and stereo/fusion.cfg
//
// Then `colmap stereo_fusion --workspace_path WS/dense --input_type geometric` (or photometric
// when geom_consistency is false, see MvsSummary::fusion_input_type) reads the maps.
//
// Order of callbacks: one photometric result per view (in the order of scene.views), then, when
// options.geom_consistency is set, per geometric pass one result per view (the first pass in the
// reverse order, the next forward, and so on): of kind kGeometricUnfiltered in every pass but the
// last (the stage keeps these out of WS/dense/stereo), and of kind kGeometric, the final maps, in
// the last pass. A view that cannot be processed (no sparse points, no depth range, no source view,
// no valid depth) still gets all-zero maps of its size (COLMAP's "no depth"), and a warning in
// MvsSummary::warnings; a view whose image is missing gets no maps and is left out of fusion.cfg.
//
// Frames and units: depth is z-depth in the sparse model's units (the workspace frame), 0 =
// invalid. Normals are unit vectors in the camera frame (x right, y down, z forward) pointing
// toward the camera (n · X < 0 for the surface point X), COLMAP's convention; 0 where invalid.
// Map (row, col) belongs to the ray through pixel centre (col + 0.5, row + 0.5) of the camera
// (geometry/camera.h), scaled down with the image when it exceeds max_image_size.
//
// Region of interest: with options.roi = hand, only DenseView::roi (widened by roi_margin) is
// processed, and the depth range comes from the sparse points projecting into it or into the box
// of the hand points (HandPointsFromBoxes); pixels outside get depth 0. Fill DenseView::roi from
// the 2D hand boxes (undistorted pixels of the full-size image); a view without a box gets the box
// of the sparse points seen inside the boxes of two other views (HandPointsFromBoxes,
// HandBoxFromPoints), else ComputeHandRoi.
//
// Speed: the window sampling runs in an AVX2 + FMA kernel when the CPU has them (runtime check,
// scalar fallback), parallel over the rows of each checkerboard colour (core/threads.h).
//
// Memory: bounded by options.max_cached_views when the scene's images are loaded on demand
// (DenseView::load_grey, as LoadDenseScene does) and RunMvs gets a map loader: an LRU cache holds
// the image pyramids (about 5 bytes per pixel) and the photometric maps (16 bytes per pixel) of
// that many views, and as many of the latest geometric pass's unfiltered maps (16 bytes per pixel)
// when there are several passes; filtering a view also holds the depth maps (4 bytes per pixel)
// of the filter_num_source_views views it checks. Otherwise all images and all these maps stay in
// memory.
#include <functional>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "handrig/core/options.h"
#include "handrig/geometry/camera.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/depth_map.h"

namespace handrig {

enum class MvsRoi { kFull, kHand };
template <>
struct EnumNames<MvsRoi> {
  static constexpr std::array<std::pair<MvsRoi, const char*>, 2> kNames{
      {{MvsRoi::kFull, "full"}, {MvsRoi::kHand, "hand"}}};
};

struct MvsOptions {
  int max_image_size = 1600;      // longest side processed, px (larger images are downscaled)
  int window_radius = 5;          // NCC window half size, px (window is 2r+1 square)
  int window_step = 2;            // sample every window_step-th pixel of the window (1 or 2)
  int num_iterations = 3;         // propagation + refinement sweeps at the coarsest scale
  int num_refine_iterations = 2;  // sweeps at each finer scale (from the upsampled result)
  int num_geom_iterations = 1;    // sweeps of each geometric-consistency pass (0: its filter only)
  // Geometric passes (ACMM's multi-geometric consistency): the first matches against the
  // sources' photometric maps, each later one against the latest unfiltered geometric maps,
  // which agree with each other more; only the last one filters (against the photometric maps).
  // Measured with the same number of sweeps (1 pass of 2 -> 2 passes of 1; the mvs and fusion
  // stages again on the same workspaces), spread25 / flat25L / spread50 / curl50: hand pixels
  // within 1 mm 0.883 -> 0.907 / 0.905 -> 0.927 / 0.847 -> 0.871 / 0.889 -> 0.908, with a depth
  // 0.798 -> 0.786 / 0.824 -> 0.815 / 0.840 -> 0.861 / 0.755 -> 0.763, off by > 5 mm 0.98 ->
  // 0.87 / 0.60 -> 0.46 / 1.17 -> 1.09 / 1.55 -> 1.47 %, fused points > 2 mm off 0.83 -> 0.84 /
  // 1.00 -> 1.03 / 1.16 -> 1.29 / 0.64 -> 0.43 %. A third pass: spread25 0.912, 0.788. Matching
  // against the first pass's maps in the filter too kept more (0.874) but worse (0.868) depths.
  // Cost: the spread25 mvs stage 142 -> 151 s (with 1.25 px below).
  int num_geom_passes = 2;
  int num_scales = 2;             // coarse-to-fine levels, each half the size of the next
  int num_source_views = 5;       // source views selected per reference view
  // Multi-view cost = mean of the best K source costs. A finger's side is often seen well by only
  // two of the sources (the finger itself or its neighbour hides it from the others, or shows it
  // at a grazing angle), and a third cost then pulls its depth off. Measured, 3 -> 2: hand pixels
  // within 1 mm spread25 0.844 -> 0.863, spread50 0.804 -> 0.803, curl50 0.868 -> 0.870; fused
  // points > 2 mm off 6.1 / 3.7 / 0.9 % -> 4.1 / 3.5 / 0.7 %; mesh mean 1.45 -> 1.35 mm on
  // spread25.
  int num_best_views = 2;
  double min_triangulation_angle_deg = 2;   // sources whose median angle is smaller are dropped
  double max_triangulation_angle_deg = 60;  // ... and larger
  // Source selection (patch_match.h, SelectSourceViews): a shared point's rays from two views
  // count fully from this angle on, less below ((angle / this)^2), so that the sources are
  // neither the reference's nearest neighbours nor each other's. 0: rank by shared points only.
  double source_optimal_angle_deg = 10;
  // Bilateral weight: grey difference scale (grey in [0, 1]). Beside a finger the window holds
  // the table too, and NCC is variance-normalised, so a textured table outweighs faint skin
  // unless its samples' weights vanish: 0.03 (8 levels of 255) keeps the noise of a phone photo
  // (pixel differences of ~5 levels) and drops a skin/print edge (50 levels: e^-21). Measured
  // (synthetic spread, 25 views): 0.1 -> 0.03 lifts hand pixels within 1 mm from 80 % to 84 %
  // (81 -> 85 % at 3.5 levels of noise); 0.015 gains a point more but costs completeness under
  // noise (0.83 -> 0.79).
  double ncc_sigma_colour = 0.03;
  // Highlights (dense_io.h, SpecularLayer): the images are matched less their estimated
  // specular layer, which on skin's convex parts (nails, knuckles, the backs of the fingers) is
  // the light's mirror image a few mm inside the skin, seen consistently by every view within its
  // lobe. Where the min(B, G, R) of a chromatic pixel exceeds its grey opening (disc of
  // highlight_radius_px, in the dense images' pixels) by more than highlight_margin_levels
  // (8-bit), the excess is taken from all three channels. 0 levels: off. Measured (the images
  // suppressed, then the mvs and fusion stages again on the same workspace): spread25 hand pixels
  // within 1 mm 0.898 -> 0.897, completeness 0.740 -> 0.742, fused points > 2 mm off 2.06 ->
  // 0.88 %; a dark-skinned hand (synth seed 5, where the highlights outshine the skin's texture)
  // 0.771 -> 0.788, 0.622 -> 0.611, 12.3 -> 5.7 %. With the code itself: spread25 0.897, 0.741,
  // 0.74 %; flat25L 0.921 -> 0.916, 0.802 -> 0.789, 1.67 -> 0.92 %; curl50 0.911 -> 0.907, 0.706
  // -> 0.709, 0.39 -> 0.43 %. A margin of 4 levels flattened the skin's own texture (within 1 mm
  // 0.845 and 0.747).
  double highlight_margin_levels = 10;
  int highlight_radius_px = 12;
  double highlight_min_chroma = 0.15;  // (max - min) / max of a pixel: below, grey (paper) is left
  double depth_range_margin = 0.2;  // depth range = sparse depth percentiles 1..99 widened by this
  bool geom_consistency = true;     // second pass with forward-backward reprojection error
  double geom_consistency_weight = 0.3;      // cost per pixel of reprojection error (COLMAP's 0.3)
  double geom_consistency_max_error_px = 3;  // reprojection error is clamped here in the cost
  double filter_min_ncc = 0.1;          // a source is consistent only when its NCC is at least this
  int filter_min_consistent_views = 2;  // pixels with fewer consistent sources are zeroed
  // Geometric filter: forward-backward reprojection error limit. With two geometric passes the
  // depths are closer to the truth, and a wider limit keeps the grazing sides that a 1 px limit
  // lost. Measured 1 -> 1.25 px with 2 passes (the stages from mvs on again on the same
  // workspaces), spread25 / flat25L / spread50 / curl50: hand pixels with a depth 0.786 -> 0.813 /
  // 0.815 -> 0.835 / 0.861 -> 0.876 / 0.763 -> 0.776, within 1 mm 0.907 -> 0.896 / 0.927 -> 0.920 /
  // 0.871 -> 0.864 / 0.908 -> 0.901, fused points > 2 mm off 0.84 -> 0.98 / 1.03 -> 1.05 / 1.29 ->
  // 1.36 / 0.43 -> 0.54 %; mesh mean 1.31 -> 1.29 / 1.18 -> 1.21 / - / - mm. Against one pass and 1
  // px (before): masks IoU median 0.951 -> 0.955 / 0.976 -> 0.978 / 0.954 -> 0.957 / 0.968 ->
  // 0.970, mesh mean 1.30 -> 1.29 / 1.20 -> 1.21 / 1.19 -> 1.20 / 2.57 -> 2.61 mm, skeleton MPJPE
  // 2.35 -> 2.38 / 3.64 -> 3.18 / 2.34 -> 2.44 / 5.63 -> 5.42 mm. 1.5 px: spread25 0.829, 0.887,
  // 1.07 %.
  double filter_max_reprojection_error_px = 1.25;
  double filter_max_depth_rel_diff = 0.01;        // geometric: |d_src_map - d_projected| / d limit
  double filter_min_triangulation_angle_deg = 3;  // a source counts as consistent only when the
                                                  // angle at the point reaches this (COLMAP's 3)
  // The geometric filter checks each depth against the photometric maps of this many views (the
  // matching sources, then the next by the same selection; never fewer than the sources). Their
  // depth maps (4 bytes per pixel each) are held while a view is filtered. Beside a finger's
  // silhouette, and on its sides, the surface is often hidden from, or grazing in, one or more
  // of the few matching sources while other views see it well; with the sources alone (5) such
  // pixels lack the second consistent view. Measured 5 -> 15 (the stages from mvs on again on the
  // same workspaces), spread25 / flat25L / curl50: hand pixels with a depth 0.741 -> 0.796 /
  // 0.789 -> 0.824 / 0.709 -> 0.755; within 1 mm 0.897 -> 0.882 / 0.916 -> 0.905 / 0.907 ->
  // 0.889; off by > 5 mm 0.80 -> 0.98 / 0.48 -> 0.60 / 1.17 -> 1.55 %; fused points > 2 mm off
  // 0.74 -> 0.78 / 0.92 -> 0.996 / 0.43 -> 0.64 %; mesh mean 1.25 -> 1.27 / 1.21 -> 1.20 / 2.68
  // -> 2.57 mm. 10 views gave 0.788 on spread25, 24 (all) 0.797. With
  // filter_max_reprojection_error_px 1.5 as well, 0.828 / 0.847 / -, but the masks took in more
  // of the table beside the fingers (spread25 precision 0.973 -> 0.961) and the spread25 mesh lost
  // accuracy (1.25 -> 1.32 mm).
  int filter_num_source_views = 15;
  // Occlusion edges (patch_match.h, RemoveOcclusionRims), on the final maps (geometric, or
  // photometric without geom_consistency): pixels within far_radius px of a nearer surface, or
  // near_radius px of a farther one, are zeroed when the depth step exceeds
  // filter_edge_max_rel_jump. 0 disables a side. Measured on the 24-view synthetic capture (hand
  // ROI): far radius 1 cuts the hand pixels off by > 5 mm from 6.1 to 4.2 % for a completeness of
  // 0.826 -> 0.806; radius 2, or speckle removal, cut more (3.0 %, 2.6 %) but drop it below 0.8.
  int filter_edge_far_radius_px = 1;
  int filter_edge_near_radius_px = 0;
  double filter_edge_max_rel_jump = 0.02;
  // Speckles (RemoveSmallSegments): connected segments (neighbour depths within
  // filter_segment_max_rel_diff) of fewer pixels than this are zeroed; 0 disables.
  int filter_min_segment_px = 0;
  double filter_segment_max_rel_diff = 0.005;
  // Free space (patch_match.h, RemoveFreeSpaceViolations; FilterFreeSpaceViolations runs it on
  // the final maps): a depth is zeroed when at least filter_free_space_min_views other views saw a
  // surface point on its ray, nearer by more than filter_free_space_rel_gap of it, and when these
  // are more than filter_free_space_min_share of the views that agree with it. 0 views disables.
  // It removes the highlights' mirror images (nails, the backs of the fingers). Measured on the
  // synthetic spread hand, 25 / 50 views, and the curled one (50): hand pixels within 1 mm
  // 0.862 -> 0.898 / 0.805 -> 0.861 / 0.882 -> 0.911, off by > 5 mm 1.9 -> 0.9 / 2.5 -> 1.0 /
  // 2.2 -> 1.2 %, fused points > 2 mm off 4.1 -> 2.1 / 3.6 -> 1.7 / 0.6 -> 0.4 %, for a
  // completeness of 0.773 -> 0.740 / 0.857 -> 0.797 / 0.733 -> 0.706. Without the share (2
  // views suffice) fused > 2 mm comes to 1.5 / 0.7 / 0.4 %, but completeness falls more the more
  // views there are (0.724 / 0.731 / 0.678) and the curled hand's mesh lost a finger tube
  // (mean 2.28 -> 2.52 mm; with the share 2.15).
  int filter_free_space_min_views = 2;
  double filter_free_space_rel_gap = 0.005;
  double filter_free_space_min_share = 0.5;
  // hand: each view's DenseView::roi (the 2D hand box, e.g. from the keypoints stage) widened by
  // roi_margin; a view without one gets the box of the hand's sparse points (those inside the
  // boxes of two other views), else the box around the sparse points above the table plane
  // (ComputeHandRoi), which on skin (few SIFT points) often misses the hand or is the whole image.
  // The cost per view is proportional to the ROI's area. full: the whole image. The mvs stage
  // fills DenseView::roi from keypoints/2d.json (the landmarks and the forearm stub beyond the
  // wrist, keypoints/hand_detector.h HandAndWristBox), so hand is the default.
  MvsRoi roi = MvsRoi::kHand;
  double roi_margin = 0.15;  // hand ROI: box widened by this fraction of its size per side
  // Memory bound: image pyramids (and, with a map loader, photometric maps) of at most this many
  // views are in memory at once; the others are reloaded when needed (LRU).
  int max_cached_views = 16;

  void Describe(Fields& f);
  void Check() const;
};

// One view of the undistorted workspace.
struct DenseView {
  uint32_t image_id = 0;  // id in DenseScene::sparse
  std::string name;       // image name as in the model (dense/images/<name>)
  cv::Mat grey;           // CV_32FC1 in [0, 1], the camera's size; empty when the image is missing
                          // or when load_grey is set
  // Loads the grey image (as `grey`) on demand, for scenes too large to hold in memory; returns
  // an empty Mat when the image cannot be read. Used only when grey is empty.
  std::function<cv::Mat()> load_grey = nullptr;
  // The hand's box in this view, undistorted pixels of the camera (the full-size image, before
  // max_image_size), e.g. from the keypoints stage's 2D hand boxes. Used with roi = hand, widened
  // by roi_margin of its size per side and clipped to the image; when absent (or empty after
  // clipping), roi = hand falls back to the hand points of the other views' boxes, then to
  // ComputeHandRoi on the sparse points.
  std::optional<cv::Rect> roi = std::nullopt;
};

struct DenseScene {
  SparseModel sparse;            // cameras must be PINHOLE or SIMPLE_PINHOLE (undistorted)
  std::vector<DenseView> views;  // one per registered image, in the order of sparse.images
};

// kGeometricUnfiltered: a geometric pass's maps before its filters, which the next pass reads
// (only with num_geom_passes > 1; not for fusion).
enum class MapKind { kPhotometric, kGeometric, kGeometricUnfiltered };
template <>
struct EnumNames<MapKind> {
  static constexpr std::array<std::pair<MapKind, const char*>, 3> kNames{
      {{MapKind::kPhotometric, "photometric"},
       {MapKind::kGeometric, "geometric"},
       {MapKind::kGeometricUnfiltered, "geometric_unfiltered"}}};
};
// "photometric" | "geometric" | "geometric_unfiltered" (the file name infix)
inline std::string MapKindName(MapKind kind) { return EnumToString(kind); }

struct MvsViewResult {
  MapKind kind = MapKind::kPhotometric;
  std::string name;                       // image name
  std::vector<std::string> source_names;  // selected source views
  FloatMap depth;                         // 1 channel, see the header comment
  FloatMap normal;                        // 3 channels
  int num_valid = 0;                      // pixels with depth > 0
};

struct MvsViewStats {
  std::string name;
  std::vector<std::string> source_names;  // empty when the view was not processed
  bool has_maps = false;                  // false only when the image is missing
  double depth_min = 0, depth_max = 0;    // depth range searched, model units
  int roi_pixels = 0;                     // pixels processed at the finest scale
  int valid_photometric = 0, valid_geometric = 0;
  double seconds = 0;
  // Where the time went, seconds: initialisation and sweeps at the coarser levels and at the
  // finest level, the photometric filter, the geometric pass (initialisation and sweeps), its
  // filters.
  double seconds_coarse = 0, seconds_fine = 0, seconds_photometric_filter = 0;
  double seconds_geometric = 0, seconds_geometric_filter = 0;
  long hypotheses_scored = 0;  // multi-view costs computed in the sweeps (all passes)
};

struct MvsSummary {
  std::vector<MvsViewStats> views;    // in the order of scene.views
  std::vector<std::string> warnings;  // one line per problem view
  std::string fusion_input_type;      // "geometric" or "photometric"
  double seconds = 0;
  long image_loads = 0;  // images loaded and prepared (more than the views: the cache was small)
};

using MvsViewCallback = std::function<void(const MvsViewResult&)>;
// Reads back the maps of `kind` that on_view received for the named view (e.g. from the files
// WriteViewMaps wrote); false when they cannot be read. normal is null when only the depth is
// wanted (a source view in the geometric pass: its normals, 3/4 of the bytes, are not used).
using MvsMapLoader =
    std::function<bool(const std::string& name, MapKind kind, FloatMap* depth, FloatMap* normal)>;

// The visibility filter over the final maps of every view (those fusion reads, of `kind`):
// `load` reads a view's maps back (false: the view has none and is skipped), `on_view` receives
// each view's filtered maps. Memory: the valid depths of all views as world points (12 bytes per
// valid pixel), and one view's maps.
struct FreeSpaceSummary {
  long pixels_zeroed = 0;
  long pixels_valid = 0;  // before the filter
  double seconds = 0;
};
FreeSpaceSummary FilterFreeSpaceViolations(const DenseScene& scene, const MvsOptions& options,
                                           MapKind kind, const MvsMapLoader& load,
                                           const MvsViewCallback& on_view);

// Throws InputError for bad options, Error when the scene has no usable view at all.
// Without load_maps every view's photometric maps (and, with more than one geometric pass, its
// unfiltered geometric maps) stay in memory (16 bytes per pixel per view each); with it, at most
// options.max_cached_views of each kind do.
MvsSummary RunMvs(const DenseScene& scene, const MvsOptions& options,
                  const MvsViewCallback& on_view, const MvsMapLoader& load_maps = {});

}  // namespace handrig
