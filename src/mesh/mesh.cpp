#include "handrig/mesh/mesh.h"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <optional>
#include <unordered_map>

#include "cgal_ops.h"
#include "free_space.h"
#include "grid_topology.h"
#include "handrig/core/error.h"
#include "handrig/core/threads.h"
#include "handrig/geometry/marching_cubes.h"
#include "mask_hull.h"
#include "palm_prior.h"
#include "tube_prior.h"
#include "visibility.h"
#include "wrist_section.h"

namespace handrig {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// Flips normals that face away from the majority of the cameras that saw the point.
size_t OrientNormalsTowardCameras(const MeshInput& in, std::vector<Eigen::Vector3d>* normals) {
  if (in.visibility.empty()) return 0;
  size_t flipped = 0;
  for (size_t i = 0; i < normals->size(); ++i) {
    const Eigen::Vector3d p = in.points.positions[i].cast<double>();
    int vote = 0;
    for (uint32_t c : in.visibility[i]) {
      if (c >= in.camera_centres.size()) continue;
      vote += (*normals)[i].dot(in.camera_centres[c] - p) >= 0 ? 1 : -1;
    }
    if (vote < 0) {
      (*normals)[i] = -(*normals)[i];
      ++flipped;
    }
  }
  return flipped;
}

// Voxel-averaged hand points; cameras: the union of the cameras that saw the voxel's points
// (visibility indices; empty for a point nobody saw, such as the wrist cap's).
struct Samples {
  std::vector<Eigen::Vector3d> points, normals;
  std::vector<std::vector<uint32_t>> cameras;

  void Add(const Eigen::Vector3d& p, const Eigen::Vector3d& n, std::vector<uint32_t> seen_by) {
    points.push_back(p);
    normals.push_back(n);
    cameras.push_back(std::move(seen_by));
  }
  // Keeps the samples whose point passes `keep`; returns how many went.
  template <class Pred>
  size_t KeepIf(Pred keep) {
    Samples kept;
    for (size_t i = 0; i < points.size(); ++i)
      if (keep(points[i])) kept.Add(points[i], normals[i], std::move(cameras[i]));
    const size_t removed = points.size() - kept.points.size();
    *this = std::move(kept);
    return removed;
  }
};

// Mean position and mean normal per voxel of size `voxel` (noise down, density even).
Samples VoxelAverage(const std::vector<Eigen::Vector3d>& pts,
                     const std::vector<Eigen::Vector3d>& normals,
                     const std::vector<std::vector<uint32_t>>& visibility, double voxel) {
  struct Acc {
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
    int count = 0;
    std::vector<uint32_t> cameras;
  };
  auto key = [voxel](const Eigen::Vector3d& p) {
    const int64_t x = static_cast<int64_t>(std::floor(p.x() / voxel)) & 0x1FFFFF;
    const int64_t y = static_cast<int64_t>(std::floor(p.y() / voxel)) & 0x1FFFFF;
    const int64_t z = static_cast<int64_t>(std::floor(p.z() / voxel)) & 0x1FFFFF;
    return (x << 42) | (y << 21) | z;
  };
  std::unordered_map<int64_t, Acc> grid;
  grid.reserve(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    Acc& a = grid[key(pts[i])];
    a.p += pts[i];
    a.n += normals[i];
    ++a.count;
    if (!visibility.empty())
      a.cameras.insert(a.cameras.end(), visibility[i].begin(), visibility[i].end());
  }
  Samples out;
  for (auto& [k, a] : grid) {
    if (a.n.norm() < 1e-9) continue;  // opposite normals cancel: a thin sheet, skip
    std::sort(a.cameras.begin(), a.cameras.end());
    a.cameras.erase(std::unique(a.cameras.begin(), a.cameras.end()), a.cameras.end());
    out.Add(a.p / a.count, a.n.normalized(), std::move(a.cameras));
  }
  return out;
}

// Points on the plane `beyond` proximal to the cut, inside the wrist section, normals out of the
// hand: Poisson closes the wrist just beyond the cut, and the bound cuts it flat at the plane.
size_t AddCapPoints(const mesh_internal::WristSection& section, double spacing, double beyond,
                    Samples* s) {
  if (section.hull.empty()) return 0;
  Eigen::AlignedBox2d box;
  for (const auto& h : section.hull) box.extend(h);
  size_t added = 0;
  for (double a = box.min().x(); a <= box.max().x(); a += spacing)
    for (double b = box.min().y(); b <= box.max().y(); b += spacing) {
      if (!mesh_internal::InsideConvex(section.hull, {a, b})) continue;
      s->Add(section.At(a, b, beyond), -section.normal, {});
      ++added;
    }
  return added;
}

// Vertex neighbours through edges.
std::vector<std::vector<int>> Neighbours(const TriangleMesh& m) {
  std::vector<std::vector<int>> nb(m.vertices.size());
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      nb[f[k]].push_back(f[(k + 1) % 3]);
      nb[f[k]].push_back(f[(k + 2) % 3]);
    }
  for (auto& n : nb) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
  return nb;
}

// Taubin λ|μ smoothing with umbrella weights (no shrinkage to first order).
void TaubinSmooth(TriangleMesh* m, int iterations, double lambda, double mu) {
  const auto nb = Neighbours(*m);
  std::vector<Eigen::Vector3f> next(m->vertices.size());
  auto step = [&](double factor) {
    for (size_t i = 0; i < m->vertices.size(); ++i) {
      if (nb[i].empty()) {
        next[i] = m->vertices[i];
        continue;
      }
      Eigen::Vector3f mean = Eigen::Vector3f::Zero();
      for (int j : nb[i]) mean += m->vertices[j];
      mean /= static_cast<float>(nb[i].size());
      next[i] = m->vertices[i] + static_cast<float>(factor) * (mean - m->vertices[i]);
    }
    m->vertices.swap(next);
  };
  for (int it = 0; it < iterations; ++it) {
    step(lambda);
    step(mu);
  }
}

void ComputeVertexNormals(TriangleMesh* m) {
  m->normals.assign(m->vertices.size(), Eigen::Vector3f::Zero());
  for (const auto& f : m->faces) {
    const Eigen::Vector3f n =
        (m->vertices[f[1]] - m->vertices[f[0]]).cross(m->vertices[f[2]] - m->vertices[f[0]]);
    for (int k = 0; k < 3; ++k) m->normals[f[k]] += n;  // area weighted
  }
  for (auto& n : m->normals) n.normalize();
}

void FlipFaces(TriangleMesh* m) {
  for (auto& f : m->faces) std::swap(f[1], f[2]);
}

// "Is there a sample within r of p?" on a hash grid of cell r.
class NearSamples {
 public:
  NearSamples(const std::vector<Eigen::Vector3d>& points, double r) : r_(r), points_(points) {
    for (size_t i = 0; i < points.size(); ++i) cells_[Key(Cell(points[i]))].push_back(i);
  }
  bool Any(const Eigen::Vector3d& p) const {
    const Eigen::Vector3i c = Cell(p);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (size_t i : it->second)
            if ((points_[i] - p).squaredNorm() <= r_ * r_) return true;
        }
    return false;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const {
    return (p / r_).array().floor().cast<int>();
  }
  static int64_t Key(const Eigen::Vector3i& c) {
    return (static_cast<int64_t>(c.x() & 0x1FFFFF) << 42) |
           (static_cast<int64_t>(c.y() & 0x1FFFFF) << 21) | (c.z() & 0x1FFFFF);
  }
  double r_;
  const std::vector<Eigen::Vector3d>& points_;
  std::unordered_map<int64_t, std::vector<size_t>> cells_;
};

// Which part of the bound made a grid point outside.
enum class BoundTerm { kNone, kBox, kPlane, kMask, kFreeSpace, kTube, kPalm };

// Signed distance (> 0 outside) to the region the hand may occupy: in front of the support planes,
// distal of the wrist cut, inside the mask hull (by more than the margin), outside the space the
// depth maps see through, and inside a box around the samples (so that the surface never reaches
// the mesher's bounding sphere).
struct HandBound {
  std::vector<CutPlane> planes;  // normal into the allowed side
  const mesh_internal::MaskHull* hull = nullptr;
  double hull_margin = 0;
  const mesh_internal::FreeSpace* free_space = nullptr;
  const mesh_internal::TubePrior* tube = nullptr;  // the fingers' tubes
  const mesh_internal::PalmPrior* palm = nullptr;  // the palm's thickness
  // Where a point was seen the points decide, not the masks or the depth maps: a mask error (a
  // finger missed in two views) or a depth map bleeding the table into a finger's edge must not
  // punch a tunnel through observed surface. The carving acts on the space that no point
  // supports (the unseen palm's Poisson bulge, webs between and under the fingers).
  const NearSamples* seen = nullptr;
  // The tube prior is held back only by the samples its tubes explain (within the fitted radius
  // + margin, or where no tube applies): a sample farther out, where the tube carves, is not the
  // finger's surface as its circle fit sees it, but mostly a depth edge bleeding into the gap
  // between two fingers, and must not keep the gap filled (tests/mesh/tube_prior_test).
  const NearSamples* seen_by_tube = nullptr;
  // The cleft between two fingers is held back only by a sample inside it (within half its width):
  // the fingers' seen sides next to it are not in its way.
  const NearSamples* seen_in_cleft = nullptr;
  Eigen::AlignedBox3d box;

  double operator()(const Eigen::Vector3d& p, BoundTerm* term = nullptr) const {
    BoundTerm t = BoundTerm::kNone;
    double d = (box.min() - p).cwiseMax(p - box.max()).maxCoeff();
    if (d > 0) t = BoundTerm::kBox;
    for (const CutPlane& c : planes) {
      const double e = c.offset - c.normal.dot(p);
      if (e > d) {
        d = e;
        if (d > 0) t = BoundTerm::kPlane;
      }
    }
    // The seen-sample lookups are cheap, the carving terms are not (every view, every bone).
    if (d <= 0 && (hull || free_space || tube || palm)) {
      const bool near_sample = seen && seen->Any(p);
      // seen_by_tube holds a subset of seen's samples.
      const bool near_tube_sample = near_sample && (!seen_by_tube || seen_by_tube->Any(p));
      const double h =
          hull && !near_sample ? hull->SignedDistance(p) - hull_margin : mesh_internal::kNotCarved;
      const double f =
          free_space && !near_sample ? free_space->SignedDistance(p) : mesh_internal::kNotCarved;
      const double u =
          std::max(tube && !near_tube_sample ? tube->SignedDistance(p) : mesh_internal::kNotCarved,
                   tube && seen_in_cleft && !seen_in_cleft->Any(p) ? tube->CleftDistance(p)
                                                                   : mesh_internal::kNotCarved);
      const double m = palm && !near_sample ? palm->SignedDistance(p) : mesh_internal::kNotCarved;
      // The deepest carving term names the carve; on a tie the first listed.
      const std::array<std::pair<double, BoundTerm>, 4> carving = {{{m, BoundTerm::kPalm},
                                                                    {u, BoundTerm::kTube},
                                                                    {f, BoundTerm::kFreeSpace},
                                                                    {h, BoundTerm::kMask}}};
      const auto& [carve, by] =
          *std::max_element(carving.begin(), carving.end(),
                            [](const auto& a, const auto& b) { return a.first < b.first; });
      if (carve > d) {
        d = carve;
        if (d > 0) t = by;
      }
    }
    if (term) *term = t;
    return d;
  }
};

// Drops the samples outside the mask hull (MVS outliers off the hand's silhouettes).
size_t RemoveCarvedSamples(const mesh_internal::MaskHull& hull, double margin, Samples* s) {
  return s->KeepIf([&](const Eigen::Vector3d& p) { return hull.SignedDistance(p) <= margin; });
}

// The grid that holds the meshed region: the bound's box and two voxels more (its border points
// are outside).
mesh_internal::ValueGrid MakeGrid(const Eigen::AlignedBox3d& box, double voxel) {
  mesh_internal::ValueGrid g;
  g.voxel = voxel;
  g.origin = box.min().array() - 2 * voxel;
  for (int a = 0; a < 3; ++a)
    g.n[a] = static_cast<int>(std::ceil((box.max()[a] - box.min()[a]) / voxel)) + 5;
  return g;
}

// Poisson's value over its median gradient at the samples: roughly a signed distance near the
// surface, in model units, so that it can be compared with the bound's distances.
double PoissonScale(double spacing, const std::vector<double>& probes) {
  std::vector<double> gradient;
  for (size_t i = 0; 2 * i + 1 < probes.size(); ++i)
    gradient.push_back((probes[2 * i + 1] - probes[2 * i]) / (2 * spacing));
  std::nth_element(gradient.begin(), gradient.begin() + gradient.size() / 2, gradient.end());
  const double g = gradient.empty() ? 0 : gradient[gradient.size() / 2];
  if (!(g > 0))
    throw Error("mesh: the Poisson function does not grow along the normals",
                "the hand points' normals point inward or are inconsistent",
                "check the fused cloud's normals");
  return g;
}

// Grid points inside the Poisson surface that the bound set outside, by the part that did it.
struct BoundCounts {
  size_t by_masks = 0, by_free_space = 0, by_tube = 0, by_palm = 0, by_planes_or_box = 0;
  BoundCounts& operator+=(const BoundCounts& o) {
    by_masks += o.by_masks, by_free_space += o.by_free_space, by_tube += o.by_tube;
    by_palm += o.by_palm;
    by_planes_or_box += o.by_planes_or_box;
    return *this;
  }
};

// Poisson's indicator function on the grid as a signed distance (model units, < 0 inside).
void PoissonDistances(const Samples& s, double spacing, mesh_internal::ValueGrid* g) {
  std::vector<Eigen::Vector3d> probes;
  const size_t step = std::max<size_t>(1, s.points.size() / 4000);
  for (size_t i = 0; i < s.points.size(); i += step) {
    probes.push_back(s.points[i] - spacing * s.normals[i]);
    probes.push_back(s.points[i] + spacing * s.normals[i]);
  }
  mesh_internal::PoissonValues poisson =
      mesh_internal::EvaluatePoisson(s.points, s.normals, g->origin, g->voxel, g->n, probes);
  const double scale = PoissonScale(spacing, poisson.probes);
  g->values = std::move(poisson.grid);
  for (float& v : g->values) v = static_cast<float>(v / scale);
}

// The visibility mesher's solid on the grid (mesh/visibility.h). A sample is seen from its
// cameras; one no camera saw (the wrist cap, a cloud without .vis) from a point 10 spacings out
// along its normal.
void VisibilityDistances(const Samples& s, const std::vector<Eigen::Vector3d>& camera_centres,
                         double spacing, const mesh_internal::VisibilityParams& params,
                         mesh_internal::ValueGrid* g, MeshSummary* summary) {
  mesh_internal::SightLines lines;
  lines.points = s.points;
  lines.eyes.resize(s.points.size());
  for (size_t i = 0; i < s.points.size(); ++i) {
    for (uint32_t c : s.cameras[i])
      if (c < camera_centres.size()) lines.eyes[i].push_back(camera_centres[c]);
    if (lines.eyes[i].empty()) lines.eyes[i].push_back(s.points[i] + 10 * spacing * s.normals[i]);
  }
  mesh_internal::VisibilityStats stats;
  g->values = mesh_internal::EvaluateVisibility(lines, g->origin, g->voxel, g->n, params, &stats);
  summary->visibility_lines = stats.lines;
  summary->visibility_cells = stats.cells;
  summary->visibility_inside_cells = stats.inside_cells;
  spdlog::info(
      "mesh: visibility: {} vertices, {} tetrahedra ({:.1f} s), {} lines of sight ({:.1f} s), "
      "cut: {} inside ({:.1f} s), {} surface facets on the grid ({:.1f} s)",
      stats.vertices, stats.cells, stats.seconds_delaunay, stats.lines, stats.seconds_lines,
      stats.inside_cells, stats.seconds_cut, stats.surface_facets, stats.seconds_grid);
}

// max(surface, bound) at the grid points. The bound is evaluated only where the surface is
// inside or within two voxels of it (elsewhere the maximum is outside anyway).
void ApplyBound(const HandBound& bound, mesh_internal::ValueGrid* grid, BoundCounts* counts) {
  mesh_internal::ValueGrid& g = *grid;
  std::vector<BoundCounts> slab_counts(g.n[2]);
  ParallelFor(0, g.n[2], [&](int k) {
    BoundCounts& c = slab_counts[k];
    for (int j = 0; j < g.n[1]; ++j)
      for (int i = 0; i < g.n[0]; ++i) {
        float& v = g.values[g.Index(i, j, k)];
        if (v >= 2 * g.voxel) continue;
        BoundTerm term = BoundTerm::kNone;
        const double b = bound(g.Point(i, j, k), &term);
        if (v < 0 && b > 0) {
          c.by_masks += term == BoundTerm::kMask;
          c.by_free_space += term == BoundTerm::kFreeSpace;
          c.by_tube += term == BoundTerm::kTube;
          c.by_palm += term == BoundTerm::kPalm;
          c.by_planes_or_box += term == BoundTerm::kPlane || term == BoundTerm::kBox;
        }
        v = static_cast<float>(std::max<double>(v, b));
      }
  });
  for (const BoundCounts& c : slab_counts) *counts += c;
}

// The surface of the grid's values by marching cubes (trilinear between the grid points, values
// clamped to two voxels: MarchingCubes then evaluates every grid point).
TriangleMesh ExtractSurface(const mesh_internal::ValueGrid& g) {
  const float clamp = static_cast<float>(2 * g.voxel);
  auto at = [&](int i, int j, int k) {
    i = std::clamp(i, 0, g.n[0] - 1);
    j = std::clamp(j, 0, g.n[1] - 1);
    k = std::clamp(k, 0, g.n[2] - 1);
    return std::clamp(g.values[g.Index(i, j, k)], -clamp, clamp);
  };
  const ScalarField field = [&](const Eigen::Vector3d& p) -> double {
    Eigen::Vector3d u = (p - g.origin) / g.voxel;
    for (int a = 0; a < 3; ++a)
      if (std::abs(u[a] - std::round(u[a])) < 1e-6) u[a] = std::round(u[a]);
    const Eigen::Vector3d f = u.array().floor();
    const int i = static_cast<int>(f.x()), j = static_cast<int>(f.y()), k = static_cast<int>(f.z());
    const Eigen::Vector3d t = u - f;
    double value = 0;
    for (int c = 0; c < 8; ++c) {
      const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
      const double w =
          (dx ? t.x() : 1 - t.x()) * (dy ? t.y() : 1 - t.y()) * (dz ? t.z() : 1 - t.z());
      if (w != 0) value += w * at(i + dx, j + dy, k + dz);
    }
    return value;
  };
  // The last grid point is one voxel short of the box's end: MarchingCubes' grid is this one.
  const Eigen::AlignedBox3d box(
      g.origin,
      g.origin + (Eigen::Vector3d(g.n[0], g.n[1], g.n[2]).array() - 1.001).matrix() * g.voxel);
  return MarchingCubes(field, box, g.voxel);
}

// The tube prior from the joints and the samples, its fits reported in the summary.
mesh_internal::TubePrior MakeTubePrior(const std::vector<std::optional<Eigen::Vector3d>>& joints,
                                       const Samples& samples, const MeshOptions& options,
                                       double mm, MeshSummary* summary) {
  mesh_internal::TubeParams params;
  params.margin = options.tube_margin_mm * mm;
  params.search_radius = 20 * mm;  // a finger's radius (<= 15 mm) and the joints' ~6 mm error
  params.min_radius = 3 * mm;
  params.max_radius = 15 * mm;
  params.max_rms = options.tube_max_rms_mm * mm;
  // Inliers of the circle fit: MVS noise after voxel averaging (~0.3-0.5 mm) and a finger's
  // section being no perfect circle. Wider (2-2.4 mm) takes the web and the palm's edge in near
  // the MCP joints and biases the proximal bones' fits (tests/mesh/tube_prior_test).
  params.inlier = 1.6 * mm;
  params.min_arc_deg = options.tube_min_arc_deg;
  params.cleft_width = options.tube_cleft_width_mm * mm;
  mesh_internal::TubePrior tube(joints, samples.points, samples.normals, params);
  std::string skipped;
  for (const mesh_internal::TubeFit& f : tube.fits()) {
    summary->tube_bones.push_back(
        {f.name, f.samples, f.inliers, f.radius / mm, f.rms / mm, f.arc_deg, f.skipped});
    spdlog::debug("mesh: tube {}: {} samples, {} inliers, r/rms {:.2f}/{:.2f} mm, arc {:.0f} deg{}",
                  f.name, f.samples, f.inliers, f.radius / mm, f.rms / mm, f.arc_deg,
                  f.skipped.empty() ? "" : ": skipped, " + f.skipped);
    if (!f.skipped.empty())
      skipped += (skipped.empty() ? "" : ", ") + f.name + " (" + f.skipped + ")";
  }
  summary->tube_bones_used = tube.num_used();
  if (!skipped.empty()) summary->warnings.push_back("tube prior skipped " + skipped);
  return tube;
}

bool SameTopology(const MeshStats& a, const MeshStats& b) {
  return a.watertight == b.watertight && a.components == b.components && a.genus == b.genus;
}

}  // namespace

MeshStats AnalyseMesh(const TriangleMesh& m) {
  MeshStats s;
  s.vertices = m.vertices.size();
  s.faces = m.faces.size();
  // Directed edge counts.
  std::map<std::pair<int, int>, int> directed;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      const int a = f[k], b = f[(k + 1) % 3];
      if (a != b) ++directed[{a, b}];
    }
  size_t misoriented = 0, edges = 0;
  std::map<std::pair<int, int>, int> undirected;
  for (const auto& [e, c] : directed)
    undirected[{std::min(e.first, e.second), std::max(e.first, e.second)}] += c;
  for (const auto& [e, c] : undirected) {
    ++edges;
    if (c == 1) ++s.boundary_edges;
    if (c > 2) ++s.non_manifold_edges;
    if (c == 2) {
      const auto it = directed.find(e);
      if (it != directed.end() && it->second != 1) ++misoriented;
    }
  }
  // Components through shared edges (union-find on faces via vertices of shared edges).
  std::vector<int> parent(m.faces.size());
  for (size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::map<std::pair<int, int>, int> first_face;
  for (size_t i = 0; i < m.faces.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const int a = m.faces[i][k], b = m.faces[i][(k + 1) % 3];
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      const auto [it, inserted] = first_face.emplace(key, static_cast<int>(i));
      if (!inserted) parent[find(static_cast<int>(i))] = find(it->second);
    }
  for (size_t i = 0; i < parent.size(); ++i)
    s.components += find(static_cast<int>(i)) == static_cast<int>(i);
  s.watertight =
      s.faces > 0 && s.boundary_edges == 0 && s.non_manifold_edges == 0 && misoriented == 0;
  // Vertices used by faces (isolated vertices do not count for the Euler characteristic).
  std::vector<char> used(m.vertices.size(), 0);
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) used[f[k]] = 1;
  const long v = std::count(used.begin(), used.end(), 1);
  const long chi = v - static_cast<long>(edges) + static_cast<long>(s.faces);
  s.genus = s.watertight ? static_cast<int>((2 * s.components - chi) / 2) : 0;
  // Volume about the centroid: on a mesh with a hole (an open wrist cap) the signed volume about
  // a far origin has an arbitrary sign, about a point inside it stays that of the orientation.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : m.vertices) centroid += p.cast<double>();
  if (!m.vertices.empty()) centroid /= static_cast<double>(m.vertices.size());
  for (const auto& f : m.faces) {
    const Eigen::Vector3d a = m.vertices[f[0]].cast<double>() - centroid,
                          b = m.vertices[f[1]].cast<double>() - centroid,
                          c = m.vertices[f[2]].cast<double>() - centroid;
    s.volume += a.dot(b.cross(c)) / 6.0;
    s.area += 0.5 * (b - a).cross(c - a).norm();
  }
  return s;
}

FloatMap MinPoolDepth(const FloatMap& depth, int factor) {
  HR_CHECK(factor >= 1 && depth.channels <= 1);
  if (factor == 1 || depth.width == 0) return depth;
  FloatMap out = FloatMap::Filled((depth.width + factor - 1) / factor,
                                  (depth.height + factor - 1) / factor, 1, 0.0f);
  for (int r = 0; r < depth.height; ++r)
    for (int c = 0; c < depth.width; ++c) {
      const float d = depth.data[depth.Index(r, c)];
      float& o = out.data[out.Index(r / factor, c / factor)];
      if (d > 0 && (o <= 0 || d < o)) o = d;
    }
  return out;
}

void ClipMeshWithPlane(TriangleMesh* mesh, const CutPlane& plane) {
  mesh_internal::ClipWithPlane(mesh, plane.normal, plane.offset);
  mesh->normals.clear();
  mesh->colors.clear();
}

namespace {

void CheckInput(const MeshInput& in, const MeshOptions& options) {
  const size_t count = in.points.size();
  if (count < static_cast<size_t>(options.min_points))
    throw Error(
        "mesh: too few hand points (" + std::to_string(count) + ")",
        "the segment stage kept fewer than mesh.min_points = " + std::to_string(options.min_points),
        "check the segment stage's summary");
  if (!in.points.HasNormals())
    throw Error("mesh: the hand points have no normals", "Poisson needs oriented points",
                "the fused cloud must carry normals (COLMAP's stereo_fusion writes them)");
  HR_CHECK(in.visibility.empty() || in.visibility.size() == count);
  HR_CHECK(in.metres_per_unit > 0);
}

// The input points with their normals turned toward the cameras, averaged per voxel of `spacing`.
Samples AveragedSamples(const MeshInput& in, const MeshOptions& options, double spacing,
                        MeshSummary* summary) {
  const PointCloud& cloud = in.points;
  std::vector<Eigen::Vector3d> pts(cloud.size()), normals(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    pts[i] = cloud.positions[i].cast<double>();
    normals[i] = cloud.normals[i].cast<double>().normalized();
  }
  summary->flipped_normals = OrientNormalsTowardCameras(in, &normals);
  // Only the visibility mesher uses the samples' cameras.
  static const std::vector<std::vector<uint32_t>> kNoCameras;
  return VoxelAverage(pts, normals,
                      options.method == MeshMethod::kVisibility ? in.visibility : kNoCameras,
                      spacing);
}

// The palm prior from the joints, the samples, the cameras and the tables, reported in the summary.
mesh_internal::PalmPrior MakePalmPrior(const MeshInput& in, const Samples& samples,
                                       const MeshOptions& options, double spacing, double mm,
                                       MeshSummary* summary) {
  std::vector<Eigen::Vector3d> table_normals;
  for (const CutPlane& plane : in.support_planes) table_normals.push_back(plane.normal);
  mesh_internal::PalmPrior palm(
      in.joints, samples.points, in.camera_centres, table_normals,
      mesh_internal::PalmParams{.max_thickness = options.palm_max_thickness,
                                .est_thickness = options.palm_thickness,
                                .cell = 2 * spacing});
  summary->palm_anchored_cells = palm.anchored_cells();
  if (!palm.used()) {
    summary->warnings.push_back("palm prior skipped: " + palm.skipped());
    return palm;
  }
  if (palm.anchored_cells() > 0) summary->palm_thickness_mm = palm.thickness() / mm;
  summary->palm_underside_cells = palm.underside_cells();
  if (palm.underside_cells() > 0) summary->palm_underside_mm = palm.est_thickness() / mm;
  summary->palm_underside_skipped = palm.underside_skipped();
  return palm;
}

// The bound and what it points into. Built in place (BuildBound), never copied or moved.
struct BoundParts {
  BoundParts() = default;
  BoundParts(const BoundParts&) = delete;
  BoundParts& operator=(const BoundParts&) = delete;

  std::optional<mesh_internal::WristSection> section;
  std::optional<mesh_internal::MaskHull> hull;
  std::optional<mesh_internal::FreeSpace> free_space;
  std::optional<mesh_internal::TubePrior> tube;
  std::optional<mesh_internal::PalmPrior> palm;
  std::vector<Eigen::Vector3d> tube_samples;  // the samples inside the fitted tubes
  std::optional<NearSamples> seen, seen_by_tube, seen_in_cleft;
  HandBound bound;
};

// The wrist cut drops the samples beyond it (they would bulge the surface past the cap), the mask
// hull those outside the hand masks; the cap's points are added. Then the carving terms, the
// seen-sample indices (over the final samples: they must not change after) and the box.
void BuildBound(const MeshInput& in, const MeshOptions& options, double mm, Samples* samples,
                BoundParts* parts, MeshSummary* summary) {
  const double spacing = options.sample_spacing_mm * mm;
  HandBound& bound = parts->bound;
  if (in.wrist_cut) {
    const CutPlane& cut = *in.wrist_cut;
    samples->KeepIf([&](const Eigen::Vector3d& p) { return cut.normal.dot(p) - cut.offset >= 0; });
    parts->section =
        mesh_internal::MakeWristSection(cut, in.support_planes, samples->points, spacing);
  }
  const mesh_internal::WristSection* section = parts->section ? &*parts->section : nullptr;
  if (options.carve_min_views > 0 && !in.views.empty()) {
    parts->hull.emplace(in.views, options.carve_min_views, section, options.carve_margin_mm * mm);
    summary->carve_views = parts->hull->num_views();
    bound.hull = &*parts->hull;
    bound.hull_margin = options.carve_margin_mm * mm;
    summary->carved_samples = RemoveCarvedSamples(*parts->hull, bound.hull_margin, samples);
  }
  if (section) {
    summary->forearm_on_support = section->on_support;
    summary->cap_points = AddCapPoints(*section, spacing, 2 * spacing, samples);
    bound.planes.push_back(*in.wrist_cut);
  }
  for (const CutPlane& plane : in.support_planes) bound.planes.push_back(plane);
  summary->support_clips = static_cast<int>(in.support_planes.size());
  summary->surface_samples = samples->points.size();
  if (samples->points.size() < static_cast<size_t>(options.min_points) / 4)
    throw Error("mesh: too few hand samples left (" + std::to_string(samples->points.size()) + ")",
                std::to_string(summary->carved_samples) + " were outside the hand masks",
                "check segment/masks, or set mesh.carve_min_views=0");
  if (options.freespace_min_views > 0 && !in.views.empty()) {
    // Discs of one spacing's radius close the gaps between neighbouring samples.
    parts->free_space.emplace(in.views, samples->points, spacing, options.freespace_min_views,
                              options.freespace_margin_mm * mm);
    summary->freespace_views = parts->free_space->num_views();
    if (parts->free_space->num_views() > 0) bound.free_space = &*parts->free_space;
  }
  if (options.tube_prior && !in.joints.empty()) {
    parts->tube = MakeTubePrior(in.joints, *samples, options, mm, summary);
    if (parts->tube->num_used() > 0) bound.tube = &*parts->tube;
  } else if (options.tube_prior) {
    summary->warnings.push_back("tube prior: no joints given, not applied");
  }
  if (options.palm_prior && !in.joints.empty()) {
    parts->palm = MakePalmPrior(in, *samples, options, spacing, mm, summary);
    if (parts->palm->used()) bound.palm = &*parts->palm;
  } else if (options.palm_prior) {
    summary->warnings.push_back("palm prior: no joints given, not applied");
  }
  if (bound.hull || bound.free_space || bound.tube || bound.palm) {
    parts->seen.emplace(samples->points, 2 * spacing);
    bound.seen = &*parts->seen;
  }
  if (bound.tube) {
    for (const Eigen::Vector3d& p : samples->points)
      if (bound.tube->SignedDistance(p) <= 0) parts->tube_samples.push_back(p);
    summary->tube_outside_samples = samples->points.size() - parts->tube_samples.size();
    parts->seen_by_tube.emplace(parts->tube_samples, 2 * spacing);
    bound.seen_by_tube = &*parts->seen_by_tube;
    if (options.tube_cleft_width_mm > 0) {
      parts->seen_in_cleft.emplace(samples->points, 0.5 * options.tube_cleft_width_mm * mm);
      bound.seen_in_cleft = &*parts->seen_in_cleft;
    }
  }
  for (const auto& p : samples->points) bound.box.extend(p);
  bound.box.min().array() -= 10 * spacing;
  bound.box.max().array() += 10 * spacing;
}

// The implicit surface on the grid (Poisson or visibility), bounded, its topology made a ball's.
mesh_internal::ValueGrid BoundedSurfaceGrid(const MeshInput& in, const MeshOptions& options,
                                            double mm, const Samples& samples,
                                            const HandBound& bound, MeshSummary* summary) {
  auto t = Clock::now();
  const double spacing = options.sample_spacing_mm * mm;
  const double voxel = options.grid_voxel_mm * mm;
  mesh_internal::ValueGrid grid = MakeGrid(bound.box, voxel);
  if (options.method == MeshMethod::kPoisson)
    PoissonDistances(samples, spacing, &grid);
  else
    VisibilityDistances(samples, in.camera_centres, spacing,
                        {options.visibility_quality_weight, 0.5 * spacing}, &grid, summary);
  BoundCounts counts;
  ApplyBound(bound, &grid, &counts);
  summary->grid_points = grid.size();
  summary->mask_carved_points = counts.by_masks;
  summary->freespace_carved_points = counts.by_free_space;
  summary->tube_carved_points = counts.by_tube;
  summary->palm_carved_points = counts.by_palm;
  summary->seconds_surface = Seconds(t);
  t = Clock::now();
  const auto topology = mesh_internal::MakeBallTopology(&grid, static_cast<float>(0.5 * voxel),
                                                        static_cast<float>(-0.5 * voxel));
  summary->raw_components = topology.inside_components;
  summary->dropped_voxels = topology.dropped_voxels;
  summary->cavities_filled = topology.cavities;
  summary->handles_cut = topology.handles_cut;
  summary->cut_voxels = topology.cut_voxels;
  summary->seconds_topology = Seconds(t);
  if (topology.inside_components == 0)
    throw Error("mesh: the implicit surface encloses nothing",
                "no grid point is inside both the Poisson surface and the bounds (table, wrist "
                "cut, hand masks)",
                "check segment/masks, or set mesh.carve_min_views=0");
  return grid;
}

void LogSurface(const MeshSummary& s, const MeshOptions& options) {
  spdlog::info(
      "mesh: {} on {} samples ({} cap, {} carved by {} masks), {} grid points of {:.2f} mm, "
      "{} inside the surface carved by masks, {} by the free space of {} depth maps, {} by {} "
      "finger tubes, {} samples outside them, {} by the palm's thickness ({:.1f} s); {} inside "
      "component(s), {} cavities filled, {} handle(s) cut ({} voxels, {:.1f} s) -> {} faces",
      s.method, s.surface_samples, s.cap_points, s.carved_samples, s.carve_views, s.grid_points,
      options.grid_voxel_mm, s.mask_carved_points, s.freespace_carved_points, s.freespace_views,
      s.tube_carved_points, s.tube_bones_used, s.tube_outside_samples, s.palm_carved_points,
      s.seconds_surface, s.raw_components, s.cavities_filled, s.handles_cut, s.cut_voxels,
      s.seconds_topology, s.raw_faces);
}

// Repair (a safety net), smoothing, the flat cuts back onto their planes, decimation that keeps
// the topology, outward faces and vertex normals. Returns the final stats.
MeshStats CleanUp(const MeshOptions& options, const std::vector<CutPlane>& planes,
                  TriangleMesh* mesh, MeshSummary* summary) {
  if (!AnalyseMesh(*mesh).watertight) {
    // Marching cubes closes the surface by construction: a safety net only.
    const auto repair = mesh_internal::RepairMesh(mesh, options.max_hole_edges);
    summary->holes_filled = repair.holes_filled;
    summary->holes_left = repair.holes_left;
    summary->warnings.push_back("marching cubes left an open surface: repaired");
  }
  if (options.smooth_iterations > 0)
    TaubinSmooth(mesh, options.smooth_iterations, options.smooth_lambda, options.smooth_mu);
  // Smoothing moves the flat cuts a little past their planes: back onto them.
  for (auto& v : mesh->vertices)
    for (const CutPlane& c : planes) {
      const double d = c.normal.dot(v.cast<double>()) - c.offset;
      if (d < 0) v -= (d * c.normal).cast<float>();
    }
  if (static_cast<int>(mesh->faces.size()) > options.target_faces) {
    const TriangleMesh undecimated = *mesh;
    const MeshStats before = AnalyseMesh(undecimated);
    mesh_internal::SimplifyMesh(mesh, options.target_faces);
    if (!SameTopology(AnalyseMesh(*mesh), before)) {
      *mesh = undecimated;
      summary->warnings.push_back("decimation changed the topology: kept it undecimated (" +
                                  std::to_string(mesh->faces.size()) + " faces)");
    }
  }
  MeshStats stats = AnalyseMesh(*mesh);
  if (stats.volume < 0) {
    FlipFaces(mesh);
    stats.volume = -stats.volume;
  }
  ComputeVertexNormals(mesh);
  return stats;
}

}  // namespace

TriangleMesh ReconstructHandMesh(const MeshInput& in, const MeshOptions& options,
                                 MeshSummary* summary_out) {
  options.Check();
  CheckInput(in, options);
  const auto t0 = Clock::now();
  MeshSummary summary;
  summary.method = EnumToString(options.method);
  summary.input_points = in.points.size();
  const double mm = 1e-3 / in.metres_per_unit;
  Samples samples = AveragedSamples(in, options, options.sample_spacing_mm * mm, &summary);
  BoundParts parts;
  BuildBound(in, options, mm, &samples, &parts, &summary);
  mesh_internal::ValueGrid grid =
      BoundedSurfaceGrid(in, options, mm, samples, parts.bound, &summary);
  const auto t = Clock::now();  // extraction and clean-up
  TriangleMesh mesh = ExtractSurface(grid);
  grid = {};
  summary.raw_faces = mesh.faces.size();
  LogSurface(summary, options);
  const MeshStats stats = CleanUp(options, parts.bound.planes, &mesh, &summary);
  summary.seconds_cleanup = Seconds(t);
  summary.final = stats;
  summary.volume_ml = stats.volume * std::pow(in.metres_per_unit, 3) * 1e6;
  if (!stats.watertight)
    summary.warnings.push_back("the mesh is not watertight (" +
                               std::to_string(stats.boundary_edges) + " boundary, " +
                               std::to_string(stats.non_manifold_edges) + " non-manifold edges)");
  if (stats.components != 1)
    summary.warnings.push_back(std::to_string(stats.components) + " components");
  summary.seconds_total = Seconds(t0);
  spdlog::info("mesh: {} faces, {} vertices, genus {}, {}watertight, {:.1f} ml, {:.1f} s",
               stats.faces, stats.vertices, stats.genus, stats.watertight ? "" : "NOT ",
               summary.volume_ml, summary.seconds_total);
  for (const auto& w : summary.warnings) spdlog::warn("mesh: {}", w);
  if (summary_out) *summary_out = summary;
  return mesh;
}

namespace {
nlohmann::json TubeBonesJson(const std::vector<MeshSummary::TubeBone>& bones) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& b : bones)
    out.push_back({{"name", b.name},
                   {"samples", b.samples},
                   {"inliers", b.inliers},
                   {"radius_mm", b.radius_mm},
                   {"rms_mm", b.rms_mm},
                   {"arc_deg", b.arc_deg},
                   {"skipped", b.skipped}});
  return out;
}
}  // namespace

nlohmann::json ToJson(const MeshSummary& s) {
  return {{"method", s.method},
          {"input_points", s.input_points},
          {"flipped_normals", s.flipped_normals},
          {"surface_samples", s.surface_samples},
          {"cap_points", s.cap_points},
          {"forearm_on_support", s.forearm_on_support},
          {"support_clips", s.support_clips},
          {"carve_views", s.carve_views},
          {"carved_samples", s.carved_samples},
          {"freespace_views", s.freespace_views},
          {"mask_carved_points", s.mask_carved_points},
          {"freespace_carved_points", s.freespace_carved_points},
          {"tube_carved_points", s.tube_carved_points},
          {"tube_outside_samples", s.tube_outside_samples},
          {"tube_bones_used", s.tube_bones_used},
          {"tube_bones", TubeBonesJson(s.tube_bones)},
          {"palm_carved_points", s.palm_carved_points},
          {"palm_thickness_mm", s.palm_thickness_mm},
          {"palm_anchored_cells", s.palm_anchored_cells},
          {"palm_underside_mm", s.palm_underside_mm},
          {"palm_underside_cells", s.palm_underside_cells},
          {"palm_underside_skipped", s.palm_underside_skipped},
          {"visibility_lines", s.visibility_lines},
          {"visibility_cells", s.visibility_cells},
          {"visibility_inside_cells", s.visibility_inside_cells},
          {"grid_points", s.grid_points},
          {"dropped_voxels", s.dropped_voxels},
          {"cavities_filled", s.cavities_filled},
          {"handles_cut", s.handles_cut},
          {"cut_voxels", s.cut_voxels},
          {"raw_faces", s.raw_faces},
          {"raw_components", s.raw_components},
          {"holes_filled", s.holes_filled},
          {"holes_left", s.holes_left},
          {"faces", s.final.faces},
          {"vertices", s.final.vertices},
          {"components", s.final.components},
          {"genus", s.final.genus},
          {"watertight", s.final.watertight},
          {"volume_ml", s.volume_ml},
          {"seconds_surface", s.seconds_surface},
          {"seconds_topology", s.seconds_topology},
          {"seconds_cleanup", s.seconds_cleanup},
          {"seconds", s.seconds_total},
          {"warnings", s.warnings}};
}

}  // namespace handrig
