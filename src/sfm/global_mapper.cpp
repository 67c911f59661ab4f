// The global mapper's steps, in order.
#include "handrig/sfm/global_mapper.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include "handrig/core/error.h"
#include "handrig/core/log.h"
#include "handrig/sfm/positioning.h"
#include "handrig/sfm/reconstruction.h"
#include "handrig/sfm/rotation_averaging.h"
#include "handrig/sfm/tracks.h"
#include "handrig/sfm/view_graph.h"

namespace handrig {

void GlobalMapperOptions::Describe(Fields& f) {
  f("global_min_pair_inliers", min_pair_inliers, "global: inliers an image pair needs");
  f("global_max_epipolar_error_px", max_epipolar_error_px, "global: Sampson inlier threshold, px");
  f("global_max_loop_error_deg", max_loop_error_deg,
    "global: triangle-loop rotation tolerance, deg");
  f("global_max_alternative_poses", max_alternative_poses,
    "global: other poses a pair keeps for the loops to choose (repeated texture)");
  f("global_max_rotation_error_deg", max_rotation_error_deg,
    "global: pair vs averaged rotation tolerance, deg");
  f("global_positioning_tracks_per_image", positioning_tracks_per_image,
    "global: tracks per image used for positioning");
  f("global_positioning_min_track_length", positioning_min_track_length,
    "global: shortest track used for positioning");
  f("global_seed", seed, "global: seed of the random initial positions");
  f("global_max_reprojection_error_px", max_reprojection_error_px,
    "global: observations reprojecting worse are dropped, px");
  f("global_min_triangulation_angle_deg", min_triangulation_angle_deg,
    "global: points under a smaller angle are dropped, deg");
  f("global_min_image_points", min_image_points,
    "global: points an image needs to stay registered");
  f("global_ba_max_iterations", ba_max_iterations, "global: iterations per bundle adjustment");
  f("global_refine_intrinsics", refine_intrinsics,
    "global: refine focal and distortion at the end");
  f("global_check_min_registered_fraction", check_min_registered_fraction,
    "global: self-check, registered fraction needed");
  f("global_check_max_mean_reprojection_px", check_max_mean_reprojection_px,
    "global: self-check, largest mean reprojection error, px");
  f("global_fallback_to_colmap", fallback_to_colmap,
    "global: run colmap mapper when a self-check fails (false: fail)");
}

void GlobalMapperOptions::Check() const {
  Require(min_pair_inliers >= 8, "sfm.global_min_pair_inliers", ">= 8");
  Require(max_epipolar_error_px > 0, "sfm.global_max_epipolar_error_px", "> 0");
  Require(max_loop_error_deg > 0 && max_loop_error_deg < 90, "sfm.global_max_loop_error_deg",
          "in (0, 90)");
  Require(max_alternative_poses >= 0 && max_alternative_poses <= 5,
          "sfm.global_max_alternative_poses", "in [0, 5]");
  Require(max_rotation_error_deg > 0 && max_rotation_error_deg < 90,
          "sfm.global_max_rotation_error_deg", "in (0, 90)");
  Require(positioning_tracks_per_image >= 10, "sfm.global_positioning_tracks_per_image", ">= 10");
  Require(positioning_min_track_length >= 2, "sfm.global_positioning_min_track_length", ">= 2");
  Require(max_reprojection_error_px > 0, "sfm.global_max_reprojection_error_px", "> 0");
  Require(min_triangulation_angle_deg >= 0 && min_triangulation_angle_deg < 45,
          "sfm.global_min_triangulation_angle_deg", "in [0, 45)");
  Require(min_image_points >= 6, "sfm.global_min_image_points", ">= 6");
  Require(ba_max_iterations >= 1, "sfm.global_ba_max_iterations", ">= 1");
  Require(check_min_registered_fraction > 0 && check_min_registered_fraction <= 1,
          "sfm.global_check_min_registered_fraction", "in (0, 1]");
  Require(check_max_mean_reprojection_px > 0, "sfm.global_check_max_mean_reprojection_px", "> 0");
}

namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::map<uint32_t, Eigen::Matrix3d> AverageValidRotations(const ViewGraph& graph) {
  std::vector<RelativeRotation> edges;
  for (const ImagePair& p : graph.pairs)
    if (p.valid)
      edges.push_back(
          {p.image_id1, p.image_id2, p.rotation, static_cast<double>(p.inliers.size())});
  return AverageRotations(edges, RotationAveragingOptions{});
}

// The longest tracks, until every image has `per_image` of them (a track counts for all its
// images); only tracks of at least min_length registered views.
std::vector<int> SelectPositioningTracks(const std::vector<Track>& tracks,
                                         const std::map<uint32_t, Eigen::Matrix3d>& rotations,
                                         int per_image, int min_length) {
  std::vector<std::pair<int, int>> by_length;  // (registered views, track index)
  for (int t = 0; t < static_cast<int>(tracks.size()); ++t) {
    int n = 0;
    for (const TrackObservation& o : tracks[t]) n += rotations.count(o.image_id) ? 1 : 0;
    if (n >= min_length) by_length.emplace_back(n, t);
  }
  std::stable_sort(by_length.begin(), by_length.end(),
                   [](auto& a, auto& b) { return a.first > b.first; });
  std::map<uint32_t, int> count;
  std::vector<int> selected;
  for (const auto& [n, t] : by_length) {
    bool needed = false;
    for (const TrackObservation& o : tracks[t])
      if (rotations.count(o.image_id) && count[o.image_id] < per_image) needed = true;
    if (!needed) continue;
    selected.push_back(t);
    for (const TrackObservation& o : tracks[t]) ++count[o.image_id];
  }
  return selected;
}

// Global positioning of the selected tracks; fills recon->poses and recon->points.
void PositionCameras(const std::vector<Track>& tracks, const std::vector<int>& selected,
                     const std::map<uint32_t, Eigen::Matrix3d>& rotations,
                     const GlobalMapperOptions& options, Reconstruction* recon) {
  std::vector<BearingTrack> bearings;
  for (int t : selected) {
    BearingTrack b;
    for (const TrackObservation& o : tracks[t])
      if (rotations.count(o.image_id))
        b.views.emplace_back(o.image_id,
                             NormalizedFromImage(recon->CameraOf(o.image_id), recon->Keypoint(o))
                                 .homogeneous()
                                 .normalized());
    bearings.push_back(std::move(b));
  }
  GlobalPositioningOptions gp;
  gp.seed = static_cast<unsigned>(options.seed);
  const GlobalPositioningResult result = SolveGlobalPositions(rotations, bearings, gp);
  if (!result.usable || result.centres.empty())
    throw Error("global positioning failed", "Ceres found no usable solution",
                "use --set sfm.mapper=incremental");
  spdlog::debug("global positioning: cost {:.4g} -> {:.4g} in {} iterations", result.initial_cost,
                result.final_cost, result.iterations);
  recon->poses.clear();
  for (const auto& [id, centre] : result.centres) {
    Rigid3d pose;
    pose.rotation = Eigen::Quaterniond(rotations.at(id)).normalized();
    pose.translation = -(rotations.at(id) * centre);
    recon->poses[id] = pose;
  }
  recon->points.clear();
  for (size_t i = 0; i < selected.size(); ++i) {
    SfmPoint p;
    p.xyz = result.points[i];
    for (const TrackObservation& o : tracks[selected[i]])
      if (recon->poses.count(o.image_id)) p.track.push_back(o);
    if (p.track.size() >= 2) recon->points.push_back(std::move(p));
  }
}

void LogStep(const char* step, const Reconstruction& recon) {
  size_t observations = 0;
  for (const SfmPoint& p : recon.points) observations += p.track.size();
  spdlog::debug("global mapper: {}: {} images, {} points, {} observations, {:.3f} px mean", step,
                recon.poses.size(), recon.points.size(), observations,
                MeanReprojectionErrorPx(recon));
}

// Unregisters images with fewer than min_points observations, removing their observations;
// returns their ids.
std::vector<uint32_t> DropWeakImages(int min_points, const TriangulationOptions& tri,
                                     Reconstruction* recon) {
  std::vector<uint32_t> dropped;
  for (const auto& [id, n] : ObservationsPerImage(*recon))
    if (n < min_points) dropped.push_back(id);
  for (uint32_t id : dropped) recon->poses.erase(id);
  FilterPoints(tri, recon);
  return dropped;
}

// Registered images whose rotation moved more than max_deg away from its averaged global rotation
// in the adjustment: a weakly connected image that the positioning put in the wrong place (its
// points then come from wrong matches, e.g. of a repeated texture) and that the adjustment turned
// to fit them.
std::vector<uint32_t> DriftedImages(const Reconstruction& recon,
                                    const std::map<uint32_t, Eigen::Matrix3d>& rotations,
                                    double max_deg) {
  std::vector<uint32_t> drifted;
  for (const auto& [id, pose] : recon.poses)
    if (RotationAngleDeg(rotations.at(id).transpose() * pose.rotation.toRotationMatrix()) > max_deg)
      drifted.push_back(id);
  return drifted;
}

// Unregisters the drifted images, then places each of them and of the `weak` images (dropped
// with too few points: the positioning put them far off) again with its averaged rotation and the
// centre most of its correspondences with the others' points agree on. Returns how many were
// placed again.
int RelocaliseImages(const std::vector<Track>& tracks,
                     const std::map<uint32_t, Eigen::Matrix3d>& rotations,
                     const GlobalMapperOptions& options, const TriangulationOptions& tri,
                     const std::vector<uint32_t>& weak, Reconstruction* recon,
                     std::vector<uint32_t>* drifted) {
  // The positioning starts from the averaged rotations and the adjustment holds one pose fixed,
  // so the adjusted model keeps the averaged rotations' frame.
  *drifted = DriftedImages(*recon, rotations, options.max_rotation_error_deg);
  if (drifted->empty() && weak.empty()) return 0;
  for (uint32_t id : *drifted) recon->poses.erase(id);
  FilterPoints(tri, recon);
  LocalisationOptions loc;
  loc.max_reprojection_px = options.max_reprojection_error_px;
  loc.min_inliers = options.min_image_points;
  loc.seed = static_cast<unsigned>(options.seed);
  int placed = 0;
  auto place = [&](uint32_t id, const char* why) {
    const int inliers = LocaliseWithKnownRotation(tracks, id, rotations.at(id), loc, recon);
    spdlog::debug("global mapper: image {} {}: {} with {} agreeing points", id, why,
                  recon->poses.count(id) ? "placed again" : "left unregistered", inliers);
    placed += recon->poses.count(id) ? 1 : 0;
  };
  for (uint32_t id : *drifted) place(id, "drifted from its averaged rotation");
  for (uint32_t id : weak) place(id, "kept too few points");
  return placed;
}

}  // namespace

void RefineReconstruction(const std::vector<Track>& tracks,
                          const std::map<uint32_t, Eigen::Matrix3d>& rotations,
                          const GlobalMapperOptions& options, bool refine_principal_point,
                          Reconstruction* recon, GlobalMapperSummary* summary) {
  BundleAdjustmentOptions fixed;
  fixed.refine_focal = fixed.refine_distortion = fixed.refine_principal_point = false;
  fixed.max_iterations = options.ba_max_iterations;
  TriangulationOptions tri;
  tri.max_reprojection_px = options.max_reprojection_error_px;
  tri.min_angle_deg = options.min_triangulation_angle_deg;
  TriangulationOptions loose = tri;
  loose.min_angle_deg = 0;

  // Global positioning is not a reprojection fit: a few rounds of adjustment with a shrinking
  // outlier threshold bring the model to pixel accuracy before the intrinsics are freed.
  for (const double factor : {8.0, 2.0, 1.0}) {
    BundleAdjust(fixed, recon);
    loose.max_reprojection_px = factor * tri.max_reprojection_px;
    FilterPoints(loose, recon);
    LogStep("adjusted (intrinsics fixed)", *recon);
  }
  const std::vector<uint32_t> weak = DropWeakImages(options.min_image_points, loose, recon);
  std::vector<uint32_t> drifted;
  summary->relocalised_images =
      RelocaliseImages(tracks, rotations, options, loose, weak, recon, &drifted);
  summary->drifted_images = static_cast<int>(drifted.size());
  summary->weak_images = static_cast<int>(weak.size());
  TriangulateTracks(tracks, tri, recon);
  LogStep("re-triangulated", *recon);
  if (!drifted.empty() || summary->relocalised_images > 0) {
    BundleAdjust(fixed, recon);
    FilterPoints(tri, recon);
    LogStep("adjusted with the relocalised images", *recon);
  }

  BundleAdjustmentOptions full = fixed;
  full.refine_focal = full.refine_distortion = options.refine_intrinsics;
  full.refine_principal_point = options.refine_intrinsics && refine_principal_point;
  BundleAdjust(full, recon);
  FilterPoints(tri, recon);
  LogStep("adjusted (intrinsics refined)", *recon);
  TriangulateTracks(tracks, tri, recon);
  BundleAdjust(full, recon);
  FilterPoints(tri, recon);
  DropWeakImages(options.min_image_points, tri, recon);
  LogStep("final", *recon);
}

namespace {

// Like COLMAP's mapper: camera centres' 10-90 % box spans 10 units, centred on its middle.
void NormalizeScale(Reconstruction* recon) {
  if (recon->poses.size() < 2) return;
  std::vector<double> axis[3];
  for (const auto& [id, pose] : recon->poses) {
    const Eigen::Vector3d c = CameraCenter(pose);
    for (int k = 0; k < 3; ++k) axis[k].push_back(c[k]);
  }
  Eigen::Vector3d low, high;
  for (int k = 0; k < 3; ++k) {
    std::sort(axis[k].begin(), axis[k].end());
    low[k] = axis[k][static_cast<size_t>(0.1 * (axis[k].size() - 1))];
    high[k] = axis[k][static_cast<size_t>(0.9 * (axis[k].size() - 1))];
  }
  const double extent = (high - low).norm();
  if (!(extent > 0)) return;
  const double scale = 10 / extent;
  const Eigen::Vector3d middle = 0.5 * (low + high);
  for (auto& [id, pose] : recon->poses) {
    const Eigen::Vector3d c = scale * (CameraCenter(pose) - middle);
    pose.translation = -(pose.rotation * c);
  }
  for (SfmPoint& p : recon->points) p.xyz = scale * (p.xyz - middle);
}

void CheckResult(const GlobalMapperOptions& options, GlobalMapperSummary* s) {
  const double fraction = s->images ? double(s->registered) / s->images : 0;
  if (fraction < options.check_min_registered_fraction)
    s->check_failure =
        fmt::format("registered {} of {} images ({:.0f} %, need {:.0f} %)", s->registered,
                    s->images, 100 * fraction, 100 * options.check_min_registered_fraction);
  else if (s->mean_reprojection_error_px > options.check_max_mean_reprojection_px)
    s->check_failure =
        fmt::format("mean reprojection error {:.2f} px (at most {:.2f} px)",
                    s->mean_reprojection_error_px, options.check_max_mean_reprojection_px);
  s->checks_passed = s->check_failure.empty();
}

}  // namespace

GlobalMapperResult RunGlobalMapper(const MatchDatabase& database,
                                   const GlobalMapperOptions& options, bool refine_principal_point,
                                   int threads) {
  GlobalMapperResult result;
  GlobalMapperSummary& s = result.summary;
  s.images = static_cast<int>(database.images.size());
  s.database_pairs = static_cast<int>(database.pairs.size());

  auto start = Clock::now();
  RelativePoseOptions rel;
  rel.min_inliers = options.min_pair_inliers;
  rel.max_sampson_error_px = options.max_epipolar_error_px;
  rel.max_alternatives = options.max_alternative_poses;
  ViewGraph graph = BuildViewGraph(database, rel, threads);
  s.view_graph_pairs = static_cast<int>(graph.pairs.size());
  s.ambiguous_pairs = static_cast<int>(std::count_if(
      graph.pairs.begin(), graph.pairs.end(), [](auto& p) { return !p.alternatives.empty(); }));
  s.switched_pairs = ChooseAlternativesByLoops(&graph, options.max_loop_error_deg);
  s.loop_rejected_pairs = FilterByTriangleLoops(&graph, options.max_loop_error_deg);
  KeepLargestComponent(&graph);
  if (graph.NumValid() == 0)
    throw Error("the global mapper found no image pair with a usable relative pose",
                fmt::format("{} verified pairs in the database, none with {} inliers in front of "
                            "both cameras",
                            s.database_pairs, options.min_pair_inliers),
                "photograph with more overlap, or use --set sfm.mapper=incremental");
  s.seconds_view_graph = SecondsSince(start);

  start = Clock::now();
  std::map<uint32_t, Eigen::Matrix3d> rotations = AverageValidRotations(graph);
  s.rotation_rejected_pairs =
      FilterByGlobalRotations(&graph, rotations, options.max_rotation_error_deg);
  if (s.rotation_rejected_pairs > 0) {
    const std::vector<uint32_t> component = KeepLargestComponent(&graph);
    rotations = AverageValidRotations(graph);
  }
  s.component_images = static_cast<int>(rotations.size());
  s.seconds_rotations = SecondsSince(start);
  spdlog::debug(
      "global mapper: {} pairs with a pose ({} ambiguous, {} switched by loops), {} loop-rejected, "
      "{} rotation-rejected, {} images",
      s.view_graph_pairs, s.ambiguous_pairs, s.switched_pairs, s.loop_rejected_pairs,
      s.rotation_rejected_pairs, s.component_images);

  start = Clock::now();
  TrackStats track_stats;
  const std::vector<Track> tracks = BuildTracks(graph, database.images, 2.0, &track_stats);
  s.tracks = track_stats.kept;
  s.inconsistent_tracks = track_stats.dropped_inconsistent;
  s.seconds_tracks = SecondsSince(start);

  start = Clock::now();
  Reconstruction recon;
  recon.cameras = database.cameras;
  recon.images = &database.images;
  const std::vector<int> selected =
      SelectPositioningTracks(tracks, rotations, options.positioning_tracks_per_image,
                              options.positioning_min_track_length);
  s.positioning_tracks = static_cast<int>(selected.size());
  PositionCameras(tracks, selected, rotations, options, &recon);
  LogStep("positioned", recon);
  s.seconds_positioning = SecondsSince(start);

  start = Clock::now();
  RefineReconstruction(tracks, rotations, options, refine_principal_point, &recon, &s);
  NormalizeScale(&recon);
  s.seconds_refinement = SecondsSince(start);

  result.model = ToSparseModel(recon);
  s.registered = static_cast<int>(recon.poses.size());
  s.points = static_cast<int>(recon.points.size());
  s.mean_reprojection_error_px = MeanReprojectionErrorPx(recon);
  s.mean_track_length = result.model.MeanTrackLength();
  for (const auto& [id, image] : database.images)
    if (!recon.poses.count(id)) s.unregistered.push_back(image.name);
  CheckResult(options, &s);
  return result;
}

}  // namespace handrig
