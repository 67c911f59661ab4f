#include "handrig/eval/surface_metrics.h"

#include <fmt/format.h>

#include <algorithm>
#include <numeric>
#include <unordered_map>
#include <utility>

#include "handrig/core/error.h"
#include "handrig/core/threads.h"

namespace handrig {

namespace {

// "1mm", "2mm", "0.5mm" for a threshold in metres.
std::string ThresholdName(double threshold_m) { return fmt::format("{:g}mm", threshold_m * 1e3); }

double FScore(double precision, double recall) {
  return precision + recall > 0 ? 2 * precision * recall / (precision + recall) : 0;
}

SurfaceSamples SamplesOf(const TriangleMesh& mesh, size_t count, uint64_t seed) {
  SurfaceSamples samples = SampleSurface(mesh.vertices, mesh.faces, count, seed);
  HR_CHECK(!samples.points.empty(), "mesh comparison: a mesh has no area");
  return samples;
}

// accuracy: reconstructed samples -> GT distances; completeness: GT samples -> reconstruction.
MeshComparison Score(std::vector<double> accuracy, std::vector<double> completeness,
                     const MeshComparisonOptions& options) {
  MeshComparison comparison;
  comparison.num_samples = options.num_samples;
  for (double threshold : options.thresholds_m) {
    ThresholdScore score;
    score.threshold_m = threshold;
    score.precision = FractionWithin(accuracy, threshold);
    score.recall = FractionWithin(completeness, threshold);
    score.fscore = FScore(score.precision, score.recall);
    comparison.scores.push_back(score);
  }
  comparison.accuracy_m = ComputeErrorStats(std::move(accuracy));
  comparison.completeness_m = ComputeErrorStats(std::move(completeness));
  comparison.hausdorff_m = std::max(comparison.accuracy_m.max, comparison.completeness_m.max);
  return comparison;
}

// The values whose flag is `keep`.
std::vector<double> Where(const std::vector<double>& values, const std::vector<bool>& flags,
                          bool keep) {
  std::vector<double> kept;
  for (size_t i = 0; i < values.size(); ++i)
    if (flags[i] == keep) kept.push_back(values[i]);
  return kept;
}

double FractionTrue(const std::vector<bool>& flags) {
  return flags.empty() ? 0
                       : static_cast<double>(std::count(flags.begin(), flags.end(), true)) /
                             static_cast<double>(flags.size());
}

}  // namespace

MeshComparison CompareMeshes(const TriangleMesh& rec, const TriangleMesh& gt,
                             const MeshComparisonOptions& options) {
  const MeshDistance rec_surface(rec.vertices, rec.faces);
  const MeshDistance gt_surface(gt.vertices, gt.faces);
  return Score(gt_surface.Distances(SamplesOf(rec, options.num_samples, options.seed).points),
               rec_surface.Distances(SamplesOf(gt, options.num_samples, options.seed + 1).points),
               options);
}

SightSplitComparison CompareMeshesBySight(const TriangleMesh& rec, const TriangleMesh& gt,
                                          const SightOfPoints& sight,
                                          const MeshComparisonOptions& options) {
  const MeshDistance rec_surface(rec.vertices, rec.faces);
  const MeshDistance gt_surface(gt.vertices, gt.faces);
  const SurfaceSamples rec_samples = SamplesOf(rec, options.num_samples, options.seed);
  const SurfaceSamples gt_samples = SamplesOf(gt, options.num_samples, options.seed + 1);
  const size_t num_gt = gt_samples.points.size(), num_rec = rec_samples.points.size();
  // One query of `sight`: the GT samples, the GT points closest to the rec samples, the rec
  // samples.
  std::vector<Eigen::Vector3d> queries = gt_samples.points;
  queries.resize(num_gt + 2 * num_rec);
  std::vector<double> accuracy(num_rec);
  ParallelFor(0, static_cast<int>(num_rec), [&](int i) {
    const MeshPoint closest = gt_surface.Closest(rec_samples.points[i]);
    accuracy[i] = closest.distance;
    queries[num_gt + i] = closest.point;
    queries[num_gt + num_rec + i] = rec_samples.points[i];
  });
  const std::vector<PointSight> seen = sight(queries);
  HR_CHECK(seen.size() == queries.size(), "CompareMeshesBySight: sight's answer size");
  constexpr int kMinViews = 2;
  std::vector<bool> gt_seen(num_gt), rec_seen(num_rec);
  for (size_t i = 0; i < num_gt; ++i) gt_seen[i] = seen[i].on_hand >= kMinViews;
  for (size_t i = 0; i < num_rec; ++i)
    rec_seen[i] = seen[num_gt + i].on_hand >= kMinViews ||
                  seen[num_gt + num_rec + i].seen_through >= kMinViews;
  const std::vector<double> completeness = rec_surface.Distances(gt_samples.points);
  SightSplitComparison split;
  split.seen_gt_fraction = FractionTrue(gt_seen);
  split.seen_rec_fraction = FractionTrue(rec_seen);
  split.seen = Score(Where(accuracy, rec_seen, true), Where(completeness, gt_seen, true), options);
  split.unseen =
      Score(Where(accuracy, rec_seen, false), Where(completeness, gt_seen, false), options);
  split.all = Score(accuracy, completeness, options);
  return split;
}

nlohmann::json ToJson(const MeshComparison& c) {
  nlohmann::json json = {{"num_samples", c.num_samples},
                         {"accuracy_mm", StatsToJson(c.accuracy_m, 1e3, "_mm")},
                         {"completeness_mm", StatsToJson(c.completeness_m, 1e3, "_mm")},
                         {"hausdorff_mm", c.hausdorff_m * 1e3}};
  for (const ThresholdScore& s : c.scores) {
    const std::string name = ThresholdName(s.threshold_m);
    json["completeness_" + name] = s.recall;
    json["fscore_" + name] = {
        {"precision", s.precision}, {"recall", s.recall}, {"fscore", s.fscore}};
  }
  return json;
}

nlohmann::json ToJson(const SightSplitComparison& c) {
  auto side = [](const MeshComparison& m) {
    nlohmann::json json = {{"missing", "no samples on this side"}};
    if (m.accuracy_m.count > 0 && m.completeness_m.count > 0) {
      json = ToJson(m);
      json.erase("num_samples");
    }
    json["rec_samples"] = m.accuracy_m.count;
    json["gt_samples"] = m.completeness_m.count;
    return json;
  };
  return {{"seen_gt_fraction", c.seen_gt_fraction},
          {"seen_rec_fraction", c.seen_rec_fraction},
          {"seen", side(c.seen)},
          {"unseen", side(c.unseen)}};
}

namespace {

// Union-find over face indices.
struct DisjointSets {
  explicit DisjointSets(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  size_t Find(size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Union(size_t a, size_t b) { parent[Find(a)] = Find(b); }
  std::vector<size_t> parent;
};

struct EdgeUse {
  std::vector<uint32_t> faces;
  int forward = 0;  // uses as (low index -> high index)
};

}  // namespace

MeshTopology AnalyseTopology(const TriangleMesh& mesh) {
  MeshTopology topology;
  topology.num_vertices = mesh.vertices.size();
  topology.num_faces = mesh.faces.size();
  std::unordered_map<uint64_t, EdgeUse> edges;  // key: low vertex index << 32 | high
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.faces[f][k], b = mesh.faces[f][(k + 1) % 3];
      if (a == b) continue;
      const uint64_t key = static_cast<uint64_t>(std::min(a, b)) << 32 | std::max(a, b);
      EdgeUse& use = edges[key];
      use.faces.push_back(static_cast<uint32_t>(f));
      use.forward += a < b ? 1 : 0;
    }
  }
  DisjointSets components(mesh.faces.size());
  for (const auto& [edge, use] : edges) {
    if (use.faces.size() == 1) ++topology.boundary_edges;
    if (use.faces.size() > 2) ++topology.non_manifold_edges;
    if (use.faces.size() == 2 && use.forward != 1) ++topology.misoriented_edges;
    for (uint32_t f : use.faces) components.Union(use.faces[0], f);
  }
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    if (components.Find(f) == f) ++topology.num_components;
  }
  std::vector<bool> used(mesh.vertices.size(), false);
  for (const Eigen::Vector3i& face : mesh.faces)
    for (int k = 0; k < 3; ++k) used[face[k]] = true;
  topology.euler_characteristic = static_cast<long>(std::count(used.begin(), used.end(), true)) -
                                  static_cast<long>(edges.size()) +
                                  static_cast<long>(mesh.faces.size());
  return topology;
}

nlohmann::json ToJson(const MeshTopology& t) {
  return {{"num_vertices", t.num_vertices},
          {"num_faces", t.num_faces},
          {"watertight", t.watertight()},
          {"boundary_edges", t.boundary_edges},
          {"non_manifold_edges", t.non_manifold_edges},
          {"misoriented_edges", t.misoriented_edges},
          {"num_components", t.num_components},
          {"genus", t.watertight() ? nlohmann::json(t.genus()) : nlohmann::json()}};
}

CloudComparison CompareCloudToMesh(const std::vector<Eigen::Vector3d>& points,
                                   const MeshDistance& gt_surface, double near_m) {
  CloudComparison comparison;
  comparison.num_points = points.size();
  comparison.near_m = near_m;
  std::vector<double> distances = gt_surface.Distances(points, near_m);
  std::erase_if(distances, [&](double d) { return !(d <= near_m); });
  comparison.num_near = distances.size();
  comparison.within_1mm = FractionWithin(distances, 0.001);
  comparison.within_2mm = FractionWithin(distances, 0.002);
  comparison.distance_m = ComputeErrorStats(std::move(distances));
  return comparison;
}

void AddSurfaceVotes(const std::vector<Eigen::Vector3d>& points, const GtSceneView& view,
                     double tolerance_m, SurfaceVotes* votes) {
  HR_CHECK(view.depth.width == view.camera.width && view.depth.height == view.camera.height &&
               view.depth.channels == 1,
           "AddSurfaceVotes: the depth map is not the camera's size");
  HR_CHECK(view.mask.type() == CV_8UC1 && view.mask.cols == view.camera.width &&
               view.mask.rows == view.camera.height,
           "AddSurfaceVotes: the mask is not CV_8UC1 of the camera's size");
  votes->hand.resize(points.size(), 0);
  votes->background.resize(points.size(), 0);
  votes->through.resize(points.size(), 0);
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d px;
    double z = 0;
    if (!ProjectWorldPoint(view.camera, view.cam_from_world, points[i], &px, &z)) continue;
    const int col = static_cast<int>(std::floor(px.x())), row = static_cast<int>(std::floor(px.y()));
    if (col < 0 || row < 0 || col >= view.camera.width || row >= view.camera.height) continue;
    const float depth = view.depth.data[view.depth.Index(row, col)];
    if (!(depth > 0)) continue;
    if (depth - z > tolerance_m) ++votes->through[i];
    if (std::abs(z - depth) > tolerance_m) continue;
    ++(view.mask.at<uint8_t>(row, col) ? votes->hand : votes->background)[i];
  }
}

std::vector<bool> SeenAsBackground(const SurfaceVotes& votes) {
  std::vector<bool> background(votes.background.size());
  for (size_t i = 0; i < background.size(); ++i)
    background[i] = votes.background[i] >= 2 && votes.background[i] > votes.hand[i];
  return background;
}

std::vector<PointSight> SightOf(const SurfaceVotes& votes) {
  std::vector<PointSight> sight(votes.hand.size());
  for (size_t i = 0; i < sight.size(); ++i) sight[i] = {votes.hand[i], votes.through[i]};
  return sight;
}

nlohmann::json ToJson(const CloudComparison& c) {
  return {{"num_points", c.num_points},
          {"num_near_hand", c.num_near},
          {"near_hand_mm", c.near_m * 1e3},
          {"mean_mm", c.distance_m.mean * 1e3},
          {"median_mm", c.distance_m.median * 1e3},
          {"p95_mm", c.distance_m.p95 * 1e3},
          {"max_mm", c.distance_m.max * 1e3},
          {"within_1mm", c.within_1mm},
          {"within_2mm", c.within_2mm}};
}

TriangleMesh FacesAbovePlane(const TriangleMesh& mesh, const Eigen::Vector3d& normal, double offset,
                             double margin) {
  TriangleMesh kept;
  kept.vertices = mesh.vertices;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d centroid =
        (mesh.vertices[f[0]] + mesh.vertices[f[1]] + mesh.vertices[f[2]]).cast<double>() / 3;
    if (normal.dot(centroid) - offset > margin) kept.faces.push_back(f);
  }
  return kept;
}

}  // namespace handrig
