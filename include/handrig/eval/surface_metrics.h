#pragma once
// Surface accuracy: a reconstructed mesh or point cloud against the GT hand mesh, both in the GT
// frame (metres); and the topology of a mesh.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <vector>

#include "handrig/eval/stats.h"
#include "handrig/geometry/camera.h"
#include "handrig/geometry/mesh_distance.h"
#include "handrig/io/depth_map.h"
#include "handrig/io/ply.h"

namespace handrig {

struct MeshComparisonOptions {
  size_t num_samples = 200000;                        // per surface, uniform by area
  uint64_t seed = 1;                                  // sampling is deterministic for a seed
  std::vector<double> thresholds_m = {0.001, 0.002};  // F-score / completeness thresholds
};

struct ThresholdScore {
  double threshold_m = 0;
  double precision = 0;  // fraction of reconstructed samples within the threshold of the GT mesh
  double recall = 0;     // fraction of GT samples within the threshold of the reconstruction
  double fscore = 0;     // harmonic mean of precision and recall (0 when both are 0)
};

struct MeshComparison {
  size_t num_samples = 0;
  ErrorStats accuracy_m;               // rec samples -> GT mesh distances
  ErrorStats completeness_m;           // GT samples -> rec mesh distances
  double hausdorff_m = 0;              // max of both directed maxima (over the samples)
  std::vector<ThresholdScore> scores;  // one per MeshComparisonOptions::thresholds_m
};

// Both meshes in the same frame. HR_CHECKs that both have a non-zero area.
MeshComparison CompareMeshes(const TriangleMesh& rec, const TriangleMesh& gt,
                             const MeshComparisonOptions& options = {});

// What the GT views show at a point (GT frame): in how many views it lies on the hand's surface,
// and in how many the view looks through it at the scene farther behind (it is empty space).
struct PointSight {
  int on_hand = 0, seen_through = 0;
};
using SightOfPoints =
    std::function<std::vector<PointSight>(const std::vector<Eigen::Vector3d>& points)>;

// CompareMeshes split by what the views show, in one pass. A GT sample is seen when it lies on
// the hand in 2 or more views. A reconstructed sample is seen when its closest GT point is, or
// when 2 or more views look through it: the views held the answer there (a web between fingers
// that the views see through counts against the seen side). `seen` compares those samples,
// `unseen` the others: a hand on a table is never shown from below, and there the surface can
// only be guessed. Two views are what stereo needs at the least, not a guarantee (grazing angles,
// short baselines). A side without samples has counts 0 (ToJson: "missing").
struct SightSplitComparison {
  double seen_gt_fraction = 0;   // of the GT samples
  double seen_rec_fraction = 0;  // of the reconstructed samples
  MeshComparison all, seen, unseen;
};
SightSplitComparison CompareMeshesBySight(const TriangleMesh& rec, const TriangleMesh& gt,
                                          const SightOfPoints& sight,
                                          const MeshComparisonOptions& options = {});

// The faces whose centroid lies more than `margin` on the positive side of the plane
// normal . x = offset (normal: unit), vertices unchanged. The mesh eval compares both meshes
// after the workspace's wrist cut: the GT loses its forearm stub, the reconstruction its cap.
TriangleMesh FacesAbovePlane(const TriangleMesh& mesh, const Eigen::Vector3d& normal, double offset,
                             double margin);

// Keys: num_samples, accuracy_mm {mean_mm, median_mm, p95_mm, max_mm}, completeness_mm {same},
// hausdorff_mm, and per threshold T (as "1mm", "2mm", "0.5mm"): completeness_<T> (= recall),
// fscore_<T> {precision, recall, fscore}.
nlohmann::json ToJson(const MeshComparison& comparison);
// Keys: seen_gt_fraction, seen_rec_fraction, seen and unseen: {rec_samples, gt_samples, and the
// keys of a MeshComparison without num_samples}, or {rec_samples, gt_samples, missing} when one
// of the counts is 0. (`all` is ToJson(MeshComparison), reported on its own.)
nlohmann::json ToJson(const SightSplitComparison& comparison);

struct MeshTopology {
  size_t num_vertices = 0, num_faces = 0;
  size_t boundary_edges = 0;      // used by one face
  size_t non_manifold_edges = 0;  // used by more than two faces
  size_t misoriented_edges = 0;   // used by two faces in the same direction
  int num_components = 0;         // faces connected through shared edges
  long euler_characteristic = 0;  // V - E + F over the vertices that faces use
  // Every edge used by exactly two faces, in opposite directions.
  bool watertight() const {
    return num_faces > 0 && boundary_edges == 0 && non_manifold_edges == 0 &&
           misoriented_edges == 0;
  }
  // Handles summed over the components (sphere 0, torus 1); meaningful when watertight.
  int genus() const { return static_cast<int>(num_components - euler_characteristic / 2); }
};

// Works on vertex indices (no welding of coincident vertices). Faces with a repeated index count
// as faces but their degenerate edges are ignored.
MeshTopology AnalyseTopology(const TriangleMesh& mesh);

// Keys: num_vertices, num_faces, watertight, boundary_edges, non_manifold_edges,
// misoriented_edges, num_components, genus (null unless watertight).
nlohmann::json ToJson(const MeshTopology& topology);

// A point cloud (e.g. fused.ply) against the GT hand: only points within near_m of the GT hand
// surface count as "on the hand" (the cloud also holds the table and the room); their distances
// are the accuracy. The distances are therefore truncated at near_m: read them together with
// near_fraction and the mesh's completeness.
struct CloudComparison {
  size_t num_points = 0;
  size_t num_near = 0;  // points within near_m of the GT surface
  double near_m = 0;
  ErrorStats distance_m;  // of the near points
  double within_1mm = 0;  // fraction of the near points
  double within_2mm = 0;
};

CloudComparison CompareCloudToMesh(const std::vector<Eigen::Vector3d>& points,
                                   const MeshDistance& gt_surface, double near_m = 0.005);

// One GT view of the whole scene: camera (any model; pixel centres at +0.5), pose, z-depth map
// (metres, the camera's size, 0 = nothing) and hand mask (CV_8UC1 of the same size, 255 = hand).
struct GtSceneView {
  Camera camera;
  Rigid3d cam_from_world;
  FloatMap depth;
  cv::Mat mask;
};

// Per point, the GT views in which it lies on the GT scene surface (|z - depth| <= tolerance_m
// at its pixel), inside the hand mask (hand) or outside it (background), and those whose scene
// lies farther than tolerance_m behind it (through: the view sees through the point).
struct SurfaceVotes {
  std::vector<int> hand, background, through;
};
void AddSurfaceVotes(const std::vector<Eigen::Vector3d>& points, const GtSceneView& view,
                     double tolerance_m, SurfaceVotes* votes);
// The points the views show to be the scene beside the hand (the table at the fingers' edges):
// on the surface outside the hand mask in at least two views and in more views than inside it.
// Points that no view puts on a surface (floaters, errors) are not background: they count.
std::vector<bool> SeenAsBackground(const SurfaceVotes& votes);
// Per point, votes.hand and votes.through.
std::vector<PointSight> SightOf(const SurfaceVotes& votes);

// Keys: num_points, num_near_hand, near_hand_mm, mean_mm, median_mm, p95_mm, max_mm, within_1mm,
// within_2mm.
nlohmann::json ToJson(const CloudComparison& comparison);

}  // namespace handrig
