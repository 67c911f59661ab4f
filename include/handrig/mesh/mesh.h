#pragma once
// The hand surface: one closed, 2-manifold, outward-oriented triangle mesh from the isolated hand
// points (segment/hand_points.ply + .vis).
//
// How the stage wrapper calls it (pipeline/, not part of this module):
//
//   MeshOptions options = ...;  options.Check();
//   PointCloud points = ReadPlyPointCloud(WS / "segment/hand_points.ply");     // needs normals
//   auto vis = ReadPointVisibility(WS / "segment/hand_points.ply.vis");        // or {}
//   std::vector<Eigen::Vector3d> centres = ...;  // camera centres, world, indexed like vis
//   std::vector<MeshView> views = ...;   // per view: hand mask and/or depth map (MinPoolDepth)
//   std::optional<CutPlane> cut = ...;           // segment's wrist cut (SegmentResult::wrist_cut)
//   MeshSummary summary;
//   TriangleMesh mesh = ReconstructHandMesh({points, vis, centres, cut, metres_per_unit},
//                                           options, &summary);
//   WritePlyMesh(tmp / "hand.ply", mesh);
//
// Frames and units: those of the points (world, model units); `metres_per_unit` converts the
// millimetre options (1 for a metric reconstruction). Output faces are counter-clockwise seen
// from outside (io/ply.h), with per-vertex normals pointing outward.
//
// Steps (method poisson):
//  1. normals re-oriented toward the cameras that saw each point (majority vote over the
//     visibility list; unchanged without visibility: MVS normals already face their camera);
//  2. points averaged in voxels of sample_spacing_mm (position and normal) — also the Poisson
//     spacing; ≥ 8 samples across a 15 mm finger needs sample_spacing_mm ≤ 1.9;
//  3. mask carving (with views and carve_min_views > 0): samples outside the mask hull go (MVS
//     outliers off the silhouettes); a view behind the wrist cut has no say in the forearm's
//     shadow (mesh/wrist_section.h: the forearm and sleeve, "not hand" in its mask, stand in front
//     of the unseen underside of the wrist);
//  4. with a wrist cut: a disc of points just proximal to the cut plane (the convex hull of the
//     points next to it) with normals pointing out of the hand, so that Poisson closes the wrist
//     there;
//  5. CGAL Poisson reconstruction (implicit function on a refined Delaunay triangulation),
//     divided by its median gradient along the sample normals (about a signed distance near the
//     surface), sampled with the bound on a grid of grid_voxel_mm as max(Poisson, bound): the
//     bound is > 0 below the support planes (the table), proximal to the wrist cut, and, where no
//     sample lies within 2 sample spacings (where points were seen, they decide), outside the
//     mask hull or in free space (mesh/free_space.h): in front of the depth map's surface (hand,
//     table or backdrop) by more than freespace_margin_mm in at least freespace_min_views views,
//     the hand's samples splatted into each map first so that no view carves behind them, or
//     (tube_prior, with joints) outside a finger's tube (mesh/tube_prior.h: per finger bone a
//     circle fitted to the samples around the bone's axis, the axis direction from the joints;
//     carved beyond the fitted radius + tube_margin_mm, in the bone's slab, where that finger is
//     the nearest part of the hand; only samples within their tube's radius + margin keep the
//     tube from carving near them; and between neighbouring fingers closer than two margins,
//     which that leaves joined, a cleft tube_cleft_width_mm wide halfway between their tubes,
//     distal of the web, held back only by a sample inside it), or (palm_prior, with joints)
//     beyond the palm's plausible thickness from its seen side (mesh/palm_prior.h:
//     palm_max_thickness x the index-pinky MCP span, 1.5 x that at the wrist, receding at the
//     palm's edges and toward digits folded under it; and, when 90 % of the cameras stand on
//     one side of the palm, below the underside of a slab palm_thickness x the span thick under the
//     seen back). The masks carve the unseen palm's bulge beside the hand; the free space the webs
//     between the fingers that the cameras saw the table through; the tubes the curtain under the
//     fingers that no camera saw, and the gaps between fingers that MVS bridged; the palm prior the
//     bulge under a raised or curled palm that no view sees past, and the fill under a palm lying
//     on the table;
//  6. topology on the grid (mesh/grid_topology.h): the largest inside component only, cavities
//     filled, then the inside grown from its deepest voxel by simple voxels only, deepest first:
//     what the growth cannot add without closing a loop is set outside, so every handle is cut
//     a voxel thick through its weakest (closest to the surface) cross-section. The solid is a
//     topological ball;
//  7. marching cubes (geometry/marching_cubes.h, the same 6/18 connectivity as step 6): one
//     closed 2-manifold of genus 0, flat on the cut planes, deterministic (no random seeds);
//  8. Taubin smoothing (smooth_iterations λ/μ pairs), vertices pushed back onto the cut planes,
//     CGAL edge-collapse decimation to target_faces (the link condition keeps the topology; the
//     undecimated mesh is kept, with a warning, if it changed anyway);
//  9. oriented outward (positive volume), vertex normals.
// Known limits (measured on samples/hand24, see tests/mesh): where no camera saw the hand (the
// palm facing the table) and the masks cannot bound it (between the palm and the table) the
// surface was Poisson's guess, flat on the table: ~1 mm mean / 5.4 mm p95 error with exact points
// (the palm's underside estimate, mesh/palm_prior.h, now decides it under the palm).
// Free space does not help there either: on the bench's spread25 capture (MVS cloud), of the
// mesh vertices more than 3 mm from the GT 89 % are seen in front of them by no view (the views'
// depth there is 10-60 mm nearer: the hand's own top) and ~60 % lie within 4 mm of the table:
// space no camera saw, under the fingers and the palm. Free-space carving removes the webs the
// views saw through (tests/mesh/free_space_test: two fingers 5 mm apart on a table), not that
// curtain; within freespace_margin_mm of the table a thin film of web is left (nothing proves it
// empty). Measured (k = 2, 1 mm): spread25 mean 2.047 -> 2.054 mm, F@1 0.531 -> 0.530, handles
// cut 39 -> 60, middle-ring apart (eval) 0.88 -> 0.93; hand24 mean 2.185 -> 2.177 mm, F@1 0.500 ->
// 0.497, ring-pinky apart 0.93 -> 0.95: no measurable accuracy change (on hand24 the free space
// carves 6 k grid points more than the masks alone, 323.6 k against 317.6 k). Tube prior
// (tube_prior, on by default; tests/mesh/tube_prior_test: two fingers and a palm on a table, seen
// from above: 317 mm^3 of the crevices under the fingers filled -> 0, error along the fingers mean
// 0.72 -> 0.39 mm, max 5.07 -> 1.84 mm). Measured with the defaults (mesh, then skeleton, against
// GT; all 14 bones fitted on both, inlier RMS <= 0.82 mm): spread25 mean 2.054
// -> 1.616 mm, p95 7.25 -> 6.34, completeness@1 0.573 -> 0.629, F@1 0.530 -> 0.604, finger
// separation min 0.86 -> 0.95, MPJPE 4.51 -> 4.05 mm; hand24 mean 2.177 -> 1.667, p95 7.56 ->
// 6.16, completeness@1 0.533 -> 0.595, F@1 0.497 -> 0.576, separation 0.80 -> 0.95, MPJPE 4.53 ->
// 3.94; spread50 mean 2.125 -> 1.613, F@1 0.514 -> 0.613. The Hausdorff distance does not move
// (spread25 21.68 both, hand24 21.51 -> 21.59): it is set under the wrist, which the prior does
// not touch (next paragraph). The palm's
// edge and the thumb's base (CMC-MCP) are left alone: under the MCP knuckles the curtain stays
// (extending the proximal bones' slabs 30 % toward the palm changed nothing: the palm is the
// nearer part there).
// Forearm shadow (step 3): the masks call the forearm beyond the cut "not hand", so the views
// behind the cut carved the unseen underside of a wrist lying on the table into a slope from the
// cap's top down to the table (up to 26 mm off). Measured on the bench's workspaces (mesh stage
// alone, eval against GT, before -> after): mean accuracy spread25 1.665 -> 1.560, spread50 1.607
// -> 1.443, spread100 1.576 -> 1.644, curl50 2.938 -> 3.043 mm; completeness mean 1.453 -> 1.263,
// 1.452 -> 1.136, 1.407 -> 1.058, 2.415 -> 2.287 mm; Hausdorff 21.4 -> 20.1, 27.0 -> 18.2, 26.4 ->
// 18.3, 26.6 -> 25.6 mm; F@1 0.585 -> 0.587, 0.618 -> 0.623, 0.677 -> 0.667, 0.533 -> 0.525. On
// spread100 and curl50 side views still carve part of it: the segment masks end short of the
// cut on the wrist's lower side (spread100: a point 3 mm above the GT wrist's bottom is inside the
// GT masks of views 074-077 and 013 and 2-48 px outside ours;
// bench/results/renders/spread100-view077-wrist-mask-s9.png).
// Handles are always cut, never filled: a pinhole through a thin sheet becomes a slit to the
// sheet's edge rather than a filled hole.
// Where fingers really touch (a loop in GT too) the loop is cut all the same, at its weakest
// cross-section, which need not be the contact.
// Method visibility replaces step 5's Poisson function by the solid of mesh/visibility.h (a
// Delaunay triangulation of the samples labelled by a minimum s-t cut over the lines of sight
// from each sample's cameras, Labatut et al. 2009); every other step is shared. Samples no
// camera saw (the wrist cap's) are seen along their normals. Where no line of sight passed (the
// palm on the table, a raised wrist's underside) the cut closes the hand with its cheapest lid,
// a few mm above the unseen skin, where Poisson bulges down to the table and is clipped there.
// Measured (tests: synthetic hand points, Poisson -> visibility): exact points all round, mean
// 0.118 -> 0.303 mm, p95 0.306 -> 0.742 mm; exact points seen from above, mean 1.11 -> 2.13 mm,
// p95 5.6 -> 8.7 mm. Bench (bench/results/2026-12-22-s10.md, mean / median accuracy, F@1):
// spread25 1.44 / 0.75 / 0.60 -> 2.54 / 0.88 / 0.52; spread50 1.25 / 0.70 / 0.63 -> 1.58 / 0.64 /
// 0.62; spread100 1.11 / 0.63 / 0.70 -> 0.94 / 0.57 / 0.69; curl50 2.85 / 1.07 / 0.54 -> 2.58 /
// 0.98 / 0.54; with visibility completeness@1 is lower on all four, Hausdorff higher on all but
// curl50 (a tie).
// Poisson stays the default: it wins or ties on F@1, completeness and Hausdorff everywhere, and on
// the mean with 25-50 views (bench/results/renders/spread50-slice-y60-*: the lid against the
// bulge). A deeper inside tetrahedron (5 or 15 mm behind the sample, not half a spacing) made
// spread50 worse (mean 1.89, 2.07 against 1.65 mm, before the segment stage's wrist fix);
// visibility_quality_weight 0.2 / 5: mean 1.660 / 1.614 mm, median 0.687 / 0.555, fingers apart
// 0.84 / 0.82 (against 0.86 at 1).
//
// Errors: InputError for bad options; Error when there are too few points, no normals, or
// Poisson fails, or (visibility) the samples do not span a volume.
#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "handrig/core/options.h"
#include "handrig/geometry/camera.h"
#include "handrig/io/depth_map.h"
#include "handrig/io/ply.h"

namespace handrig {

enum class MeshMethod { kPoisson, kVisibility };
template <>
struct EnumNames<MeshMethod> {
  static constexpr std::array<std::pair<MeshMethod, const char*>, 2> kNames{
      {{MeshMethod::kPoisson, "poisson"}, {MeshMethod::kVisibility, "visibility"}}};
};

struct MeshOptions {
  MeshMethod method = MeshMethod::kPoisson;  // surface reconstruction method
  double sample_spacing_mm = 1.0;  // voxel size for averaging the points; the Poisson spacing
  double grid_voxel_mm = 0.7;      // grid of the implicit function: marching cubes, handle cuts
  int max_hole_edges = 300;        // holes with at most this many edges are filled
  int smooth_iterations = 3;       // Taubin λ/μ pairs
  double smooth_lambda = 0.5;      // Taubin shrink step
  double smooth_mu = -0.53;        // Taubin inflate step
  int target_faces = 40000;        // decimation target (no decimation when already below)
  int min_points = 1000;           // fewer input points is a failure
  // Mask carving (needs MeshInput::views): space outside the hand masks of at least
  // carve_min_views views (by more than carve_margin_mm) is not hand. 0 views: no carving.
  int carve_min_views = 4;     // 1 = the strict visual hull; k tolerates k-1 bad masks per point
  double carve_margin_mm = 1;  // tolerance of the mask borders, mm
  // Free-space carving (needs MeshView::depth): space that at least freespace_min_views depth
  // maps see through (in front of their surface by more than freespace_margin_mm) is not hand.
  int freespace_min_views = 2;         // 0: no free-space carving
  double freespace_margin_mm = 1;      // along the view's z; ~3x the MVS depth noise
  int freespace_depth_downsample = 2;  // the stage wrapper min-pools the depth maps by this
  // Finger tube prior (needs MeshInput::joints, mesh/tube_prior.h): unseen space in a finger
  // bone's slab, nearer to its fitted axis than to any other hand part and farther from it than
  // the fitted radius + tube_margin_mm, is not hand (the curtain under the fingers).
  bool tube_prior = true;
  double tube_margin_mm = 1.5;    // beyond the fitted radius
  // Between two neighbouring fingers closer than two margins, a cleft this wide halfway between
  // their tubes (mesh_internal TubePrior::CleftDistance); 0: none.
  double tube_cleft_width_mm = 1.5;
  double tube_max_rms_mm = 0.9;   // circle fits with a larger inlier RMS are skipped (< 1.6)
  double tube_min_arc_deg = 120;  // ... or whose inliers cover less arc about the axis
  // Palm thickness prior (needs MeshInput::joints, mesh/palm_prior.h): unseen space over the
  // palm farther than palm_max_thickness x the knuckle span (index to pinky MCP) from the seen
  // side (1.5 x that at the wrist) is not hand (the bulge under a raised palm).
  // Seen from one side only (a hand on a table), the unseen underside is carved up to a slab
  // palm_thickness x the span thick under the seen back (1.3 x that at the wrist).
  bool palm_prior = true;
  double palm_max_thickness = 0.65;  // adults: ~0.5
  double palm_thickness = 0.5;       // the estimate; 0: none
  // method visibility (mesh/visibility.h): the smoothness of one Delaunay facet, in lines of
  // sight (Labatut et al. 2009: larger closes unseen parts more smoothly, smaller follows the
  // samples more closely).
  double visibility_quality_weight = 1;

  void Describe(Fields& f);
  void Check() const;  // throws InputError naming the bad option
};

// One view of the dense workspace with its hand mask and depth map, for carving.
struct MeshView {
  Camera camera;           // undistorted camera of the dense workspace (geometry/camera.h)
  Rigid3d cam_from_world;  // world = the points' frame
  cv::Mat mask;            // CV_8UC1 of the camera's size, 255 hand / 0 not (segment/masks);
                           // empty: this view does not carve by mask
  // z-depth along the camera's axis, model units, of every surface the view saw (hand, table,
  // backdrop: dense/stereo/depth_maps/*.geometric.bin), <= 0 where unknown. Any size: pixel
  // (x, y) of the camera is (x, y) * depth size / camera size in the map. Empty (width 0): this
  // view does not carve by free space.
  FloatMap depth = {};
};

// The depth map downsampled by `factor` (>= 1) keeping the nearest valid depth of each
// factor x factor block (<= 0 when none is valid): free space shrinks, never grows. The output
// is ceil(width / factor) x ceil(height / factor).
FloatMap MinPoolDepth(const FloatMap& depth, int factor);

// n . x = offset with unit n pointing into the kept part (the hand).
struct CutPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();
  double offset = 0;
};

struct MeshInput {
  const PointCloud& points;                              // positions and normals (required)
  const std::vector<std::vector<uint32_t>>& visibility;  // per point camera indices, or empty
  // World, indexed by visibility entries; also where the cameras stood, for the palm prior's
  // underside estimate (mesh/palm_prior.h), as are the support planes' normals.
  const std::vector<Eigen::Vector3d>& camera_centres;
  std::optional<CutPlane> wrist_cut;                     // cap here; empty: no cut
  double metres_per_unit = 1;
  // Planes the hand cannot pass (the table: segment's SegmentResult::planes, normal toward the
  // cameras). Poisson bulges where nothing was seen (the palm facing the table) are clipped here.
  std::vector<CutPlane> support_planes = {};
  // Views with hand masks: the surface is kept inside the masks (visual hull, see
  // MeshOptions::carve_min_views). Empty: no carving.
  std::vector<MeshView> views = {};
  // The 21 hand joints (MediaPipe order, core/hand_joints.h; world, model units; empty optional
  // where missing), for the tube prior: only the bones' directions and extents are used. Empty:
  // no tube prior.
  std::vector<std::optional<Eigen::Vector3d>> joints = {};
};

// Topology and size of a triangle mesh (by vertex indices; no welding).
struct MeshStats {
  size_t vertices = 0, faces = 0;
  int components = 0;       // connected through shared edges
  int genus = 0;            // from the Euler characteristic, when watertight
  bool watertight = false;  // every edge shared by exactly two faces in opposite directions
  size_t boundary_edges = 0, non_manifold_edges = 0;
  double volume = 0;  // signed (positive when oriented outward), model units^3
  double area = 0;    // model units^2
};
MeshStats AnalyseMesh(const TriangleMesh& mesh);

struct MeshSummary {
  std::string method;
  size_t input_points = 0;
  size_t flipped_normals = 0;  // re-oriented toward their cameras
  size_t surface_samples = 0;  // after voxel averaging, plus cap points
  size_t cap_points = 0;
  bool forearm_on_support = false;  // the wrist rests on a support plane (mesh/wrist_section.h)
  int support_clips = 0;            // support planes bounding the surface
  int carve_views = 0;              // views whose mask bounds the surface (non-empty masks)
  size_t carved_samples = 0;        // samples outside the mask hull, dropped
  int freespace_views = 0;          // views whose depth map bounds the surface (some valid depth)
  size_t mask_carved_points = 0;    // grid points inside the surface set outside by the masks
  size_t freespace_carved_points = 0;  // ... by the free space (the larger of the two decides)
  size_t tube_carved_points = 0;       // ... by the finger tube prior
  size_t tube_outside_samples = 0;     // samples beyond their tube's radius + margin (no shield)
  size_t palm_carved_points = 0;       // ... by the palm thickness prior
  double palm_thickness_mm = 0;        // its thickness bound at the MCPs (0: not applied)
  size_t palm_anchored_cells = 0;      // its height-map cells with an anchor
  double palm_underside_mm = 0;        // the underside estimate's thickness at the MCPs (0: none)
  size_t palm_underside_cells = 0;     // its height-map cells
  std::string palm_underside_skipped;  // why no estimate (cameras all round, ...); empty: made
  // Per finger bone tried by the tube prior: the fit, and why it was skipped (empty: used).
  struct TubeBone {
    std::string name;
    size_t samples = 0, inliers = 0;
    double radius_mm = 0, rms_mm = 0, arc_deg = 0;
    std::string skipped;
  };
  std::vector<TubeBone> tube_bones;
  int tube_bones_used = 0;
  // method visibility: lines of sight traced, Delaunay tetrahedra, those the cut put inside.
  size_t visibility_lines = 0, visibility_cells = 0, visibility_inside_cells = 0;
  size_t grid_points = 0;     // points of the sampled implicit function
  int raw_components = 0;     // 6-components of the grid's inside set (1 kept)
  size_t dropped_voxels = 0;  // inside voxels of the others
  int cavities_filled = 0;    // enclosed outside components (bubbles)
  int handles_cut = 0;        // groups of inside voxels the genus-0 growth left out
  size_t cut_voxels = 0;
  size_t raw_faces = 0;  // marching cubes output
  int holes_filled = 0;
  int holes_left = 0;
  MeshStats final;
  double volume_ml = 0;         // final volume in millilitres (cm^3)
  double seconds_surface = 0;   // Poisson or visibility, and the grid of max(surface, bound)
  double seconds_topology = 0;  // components, cavities, handle cuts
  double seconds_cleanup = 0, seconds_total = 0;
  std::vector<std::string> warnings;
};
nlohmann::json ToJson(const MeshSummary& summary);

// summary may be null.
TriangleMesh ReconstructHandMesh(const MeshInput& input, const MeshOptions& options,
                                 MeshSummary* summary);

// Keeps the part with normal . x - offset >= 0 and closes the cut flat (CGAL clip). The mesh must
// be closed for a closed result. Useful to cut the GT hand like the reconstruction.
void ClipMeshWithPlane(TriangleMesh* mesh, const CutPlane& plane);

}  // namespace handrig
