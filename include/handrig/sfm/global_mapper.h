#pragma once
// handrig's global structure-from-motion mapper (`sfm.mapper: global`), after GLOMAP:
//   1. view graph: relative poses of the verified pairs (view_graph.h), with their alternatives
//      (repeated texture) chosen by triangle loops, triangle-loop filter, largest connected
//      component;
//   2. robust rotation averaging (rotation_averaging.h), pairs that disagree with the result
//      dropped and the rotations re-averaged;
//   3. tracks by union-find (tracks.h);
//   4. global positioning of cameras and points from random initial positions (positioning.h);
//   5. bundle adjustment with the intrinsics fixed, filtering by reprojection error; images whose
//      rotation left the averaged one by more than max_rotation_error_deg, and those left with
//      too few points, are placed again with the averaged rotation (LocaliseWithKnownRotation,
//      reconstruction.h); then
//      re-triangulation of all tracks, bundle adjustment with focal and distortion refined,
//      filtering by reprojection error and triangulation angle, and a final bundle adjustment.
// Input: the matches database as data; output: a COLMAP SparseModel (poses cam_from_world,
// normalised like COLMAP's mapper: camera centres spanning about 10 units) and a summary.
#include <cstdint>
#include <string>
#include <vector>

#include "handrig/core/options.h"
#include "handrig/io/colmap_model.h"
#include "handrig/sfm/database.h"
#include "handrig/sfm/reconstruction.h"
#include "handrig/sfm/tracks.h"

namespace handrig {

// Field names start with "global_": they live in the `sfm:` section next to colmap mapper's.
struct GlobalMapperOptions {
  int min_pair_inliers = 30;          // pairs with fewer cheirality-consistent inliers are dropped
  double max_epipolar_error_px = 1;   // Sampson distance for a match to count as an inlier, px
  double max_loop_error_deg = 5;      // triangle loops composing to more than this are bad
  int max_alternative_poses = 2;      // other well-supported poses a pair keeps for the loops
  double max_rotation_error_deg = 5;  // pairs disagreeing with the averaged rotations are dropped
  int positioning_tracks_per_image = 400;    // longest tracks used in global positioning, per image
  int positioning_min_track_length = 3;      // shorter tracks are only triangulated afterwards
  int seed = 1;                              // random initial positions
  double max_reprojection_error_px = 4;      // observations reprojecting worse are dropped
  double min_triangulation_angle_deg = 1.5;  // points seen under a smaller angle are dropped
  int min_image_points = 20;                 // images observing fewer points are left unregistered
  int ba_max_iterations = 50;                // per bundle adjustment
  bool refine_intrinsics = true;             // refine focal and distortion in the final adjustments
  // Self-checks; when one fails the sfm stage falls back to colmap mapper.
  double check_min_registered_fraction = 0.95;  // of the database's images
  double check_max_mean_reprojection_px = 1.5;  // mean over all observations
  bool fallback_to_colmap = true;  // false: a failed self-check fails the stage instead

  void Describe(Fields& f);
  void Check() const;
};

struct GlobalMapperSummary {
  int images = 0;                   // in the database
  int database_pairs = 0;           // verified pairs read
  int view_graph_pairs = 0;         // with a relative pose
  int ambiguous_pairs = 0;          // with at least one alternative pose
  int switched_pairs = 0;           // whose loops chose an alternative over the best pose
  int loop_rejected_pairs = 0;      // dropped by the triangle-loop filter
  int rotation_rejected_pairs = 0;  // dropped after rotation averaging
  int component_images = 0;         // images in the largest component
  int tracks = 0;                   // consistent tracks
  int inconsistent_tracks = 0;      // dropped
  int positioning_tracks = 0;
  int drifted_images = 0;      // whose adjusted rotation left the averaged one (then relocalised)
  int weak_images = 0;         // left with too few points by the adjustment (then relocalised)
  int relocalised_images = 0;  // of those two, placed again with the averaged rotation
  int registered = 0;
  int points = 0;
  double mean_reprojection_error_px = 0;
  double mean_track_length = 0;
  std::vector<std::string> unregistered;  // image names
  // Seconds per step: view graph, rotations, tracks, positioning, refinement.
  double seconds_view_graph = 0, seconds_rotations = 0, seconds_tracks = 0, seconds_positioning = 0,
         seconds_refinement = 0;
  bool checks_passed = false;
  std::string check_failure;  // why the self-checks failed (empty when they passed)
};

struct GlobalMapperResult {
  SparseModel model;
  GlobalMapperSummary summary;
};

// Throws Error when the database holds no usable pair at all. A reconstruction that is built but
// fails its self-checks is returned with summary.checks_passed = false.
// threads: for the relative poses of the pairs (the Ceres solves run on one thread). The model is
// the same for any thread count and on every run.
GlobalMapperResult RunGlobalMapper(const MatchDatabase& database,
                                   const GlobalMapperOptions& options, bool refine_principal_point,
                                   int threads);

// Step 5 on a positioned model (exposed for tests): the adjustments, the relocalisation of drifted
// and weak images with their averaged `rotations` (cam_from_world, per image id), the
// re-triangulation of `tracks` and the final adjustments. Fills the summary's drifted_images,
// weak_images and relocalised_images.
void RefineReconstruction(const std::vector<Track>& tracks,
                          const std::map<uint32_t, Eigen::Matrix3d>& rotations,
                          const GlobalMapperOptions& options, bool refine_principal_point,
                          Reconstruction* recon, GlobalMapperSummary* summary);

}  // namespace handrig
