// EvaluateVisibility: Delaunay (CGAL), lines of sight through it, the minimum cut (Boost), and
// the labelled tetrahedra sampled on the grid.
#include "visibility.h"

// GCC 12 reports maybe-uninitialized iterators inside Boost.Graph's max-flow (a false positive
// in boost/graph/detail/adj_list_edge_iterator.hpp, instantiated in this file).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Delaunay_triangulation_cell_base_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_cell_base_with_info_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/boykov_kolmogorov_max_flow.hpp>
#include <chrono>
#include <cmath>
#include <limits>

#include "handrig/core/error.h"
#include "handrig/core/threads.h"

namespace handrig::mesh_internal {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_3<int, K>;  // sample index, -1: box corner
using Cb = CGAL::Triangulation_cell_base_with_info_3<int, K,     // graph node, -1: infinite
                                                     CGAL::Delaunay_triangulation_cell_base_3<K>>;
using Delaunay = CGAL::Delaunay_triangulation_3<K, CGAL::Triangulation_data_structure_3<Vb, Cb>>;
using Cell = Delaunay::Cell_handle;
using Point = K::Point_3;

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

Point ToCgal(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }
Eigen::Vector3d ToEigen(const Point& p) { return {p.x(), p.y(), p.z()}; }

struct Box {
  Eigen::Vector3d centre;
  double half = 0;  // half the side of the cube
};

// The triangulation of the samples and the 8 corners of a cube twice their size.
Delaunay Triangulate(const std::vector<Eigen::Vector3d>& points, Box* cube) {
  Eigen::AlignedBox3d box;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) box.extend(p), mean += p / double(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::Vector3d spread =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
  if (!(spread[0] > 1e-12 * spread[2]))
    throw Error("mesh: the hand samples do not span a volume",
                "they lie on a plane or a line: no solid to label",
                "check segment/hand_points.ply");
  cube->centre = box.center();
  cube->half = std::max(box.sizes().maxCoeff(), 1e-9);
  std::vector<std::pair<Point, int>> input;
  input.reserve(points.size() + 8);
  for (size_t i = 0; i < points.size(); ++i) input.push_back({ToCgal(points[i]), int(i)});
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner =
        cube->centre + cube->half * Eigen::Vector3d(c & 1 ? 1 : -1, c & 2 ? 1 : -1, c & 4 ? 1 : -1);
    input.push_back({ToCgal(corner), -1});
  }
  Delaunay dt(input.begin(), input.end());
  for (Cell c : dt.all_cell_handles()) c->info() = -1;
  int index = 0;
  for (Cell c : dt.finite_cell_handles()) c->info() = index++;
  return dt;
}

// Where the line from `eye` to `p` (inside the cube) enters the cube shrunk by 1 %.
Eigen::Vector3d EntryPoint(const Box& cube, const Eigen::Vector3d& p, const Eigen::Vector3d& eye) {
  const double h = 0.99 * cube.half;
  const Eigen::Vector3d d = eye - p;
  double t = 1;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-300) continue;
    const double bound = d[a] > 0 ? cube.centre[a] + h : cube.centre[a] - h;
    t = std::min(t, (bound - p[a]) / d[a]);
  }
  return p + std::max(0.0, t) * d;
}

// Lines of sight counted per tetrahedron: where they enter, behind their sample, and per facet
// (cell, i) the lines that cross it from the cell into neighbour i.
struct LineCounts {
  std::vector<uint32_t> enter, behind, crossing;  // crossing: 4 per cell
  explicit LineCounts(size_t cells = 0) : enter(cells), behind(cells), crossing(4 * cells) {}
  void Add(const LineCounts& o) {
    for (size_t i = 0; i < enter.size(); ++i) enter[i] += o.enter[i], behind[i] += o.behind[i];
    for (size_t i = 0; i < crossing.size(); ++i) crossing[i] += o.crossing[i];
  }
};

void TraceLine(const Delaunay& dt, const Box& cube, const Eigen::Vector3d& p,
               const Eigen::Vector3d& eye, double behind, Cell* hint, LineCounts* counts) {
  const Eigen::Vector3d start = EntryPoint(cube, p, eye);
  const Eigen::Vector3d dir = (p - eye).normalized();
  if ((start - p).norm() < 1e-12 || !dir.allFinite()) return;
  Cell prev;
  for (Cell c : dt.segment_traverser_cell_handles(ToCgal(start), ToCgal(p), *hint)) {
    if (dt.is_infinite(c)) continue;
    int i = 0;
    if (prev == Cell())
      ++counts->enter[c->info()];
    else if (prev->has_neighbor(c, i))  // else the line passed through an edge or a vertex
      ++counts->crossing[4 * prev->info() + i];
    prev = c;
  }
  if (prev == Cell()) return;
  const Cell back = dt.locate(ToCgal(p + behind * dir), prev);
  if (!dt.is_infinite(back)) ++counts->behind[back->info()];
  *hint = prev;
}

LineCounts TraceLines(const Delaunay& dt, const Box& cube, const SightLines& lines, double behind,
                      size_t* num_lines) {
  const size_t cells = dt.number_of_finite_cells();
  constexpr int kChunks = 4;  // counts are integers: the sum does not depend on the split
  std::vector<LineCounts> chunk(kChunks, LineCounts(cells));
  ParallelFor(0, kChunks, [&](int k) {
    Cell hint;
    const size_t begin = lines.points.size() * k / kChunks;
    const size_t end = lines.points.size() * (k + 1) / kChunks;
    for (size_t s = begin; s < end; ++s)
      for (const Eigen::Vector3d& eye : lines.eyes[s])
        TraceLine(dt, cube, lines.points[s], eye, behind, &hint, &chunk[k]);
  });
  for (int k = 1; k < kChunks; ++k) chunk[0].Add(chunk[k]);
  *num_lines = 0;
  for (const auto& e : lines.eyes) *num_lines += e.size();
  return std::move(chunk[0]);
}

// cos of the angle between facet (c, i)'s plane and c's circumsphere: the circumcentre's distance
// to the plane over the radius (1: the sphere touches the plane at the facet's circumcircle,
// which is then tiny; 0: the plane halves the sphere).
double CircumsphereCos(const Cell& c, int i) {
  const Eigen::Vector3d o = ToEigen(c->circumcenter());
  const Eigen::Vector3d a = ToEigen(c->vertex((i + 1) & 3)->point());
  const Eigen::Vector3d b = ToEigen(c->vertex((i + 2) & 3)->point());
  const Eigen::Vector3d d = ToEigen(c->vertex((i + 3) & 3)->point());
  const Eigen::Vector3d normal = (b - a).cross(d - a);
  const double radius = (o - a).norm();
  if (normal.norm() <= 0 || radius <= 0) return 0;
  return std::min(1.0, std::abs(normal.normalized().dot(o - a)) / radius);
}

using GraphTraits = boost::adjacency_list_traits<boost::vecS, boost::vecS, boost::directedS>;
using Graph = boost::adjacency_list<
    boost::vecS, boost::vecS, boost::directedS,
    boost::property<
        boost::vertex_index_t, long,
        boost::property<boost::vertex_color_t, boost::default_color_type,
                        boost::property<boost::vertex_distance_t, long,
                                        boost::property<boost::vertex_predecessor_t,
                                                        GraphTraits::edge_descriptor>>>>,
    boost::property<
        boost::edge_capacity_t, double,
        boost::property<boost::edge_residual_capacity_t, double,
                        boost::property<boost::edge_reverse_t, GraphTraits::edge_descriptor>>>>;

void AddEdgePair(Graph* g, size_t a, size_t b, double ab, double ba) {
  const auto e1 = boost::add_edge(a, b, *g).first;
  const auto e2 = boost::add_edge(b, a, *g).first;
  boost::put(boost::edge_capacity, *g, e1, ab);
  boost::put(boost::edge_capacity, *g, e2, ba);
  boost::put(boost::edge_reverse, *g, e1, e2);
  boost::put(boost::edge_reverse, *g, e2, e1);
}

bool TouchesCube(const Cell& c) {
  for (int v = 0; v < 4; ++v)
    if (c->vertex(v)->info() < 0) return true;
  return false;
}

// Per finite cell: inside the hand (sink side of the minimum cut).
std::vector<char> CutCells(const Delaunay& dt, const LineCounts& counts, double quality_weight) {
  const size_t cells = dt.number_of_finite_cells();
  const size_t source = cells, sink = cells + 1;
  Graph g(cells + 2);
  std::vector<double> from_source(cells), to_sink(cells);
  for (Cell c : dt.finite_cell_handles()) {
    const size_t a = c->info();
    from_source[a] += counts.enter[a];
    to_sink[a] += counts.behind[a];
    if (TouchesCube(c)) from_source[a] = std::numeric_limits<double>::max() / 4;
    for (int i = 0; i < 4; ++i) {
      const Cell d = c->neighbor(i);
      if (dt.is_infinite(d)) {
        from_source[a] += quality_weight * (1 - CircumsphereCos(c, i));
        continue;
      }
      const size_t b = d->info();
      if (b < a) continue;  // each facet once
      const int j = d->index(c);
      const double smooth =
          quality_weight * (1 - std::min(CircumsphereCos(c, i), CircumsphereCos(d, j)));
      AddEdgePair(&g, a, b, counts.crossing[4 * a + i] + smooth,
                  counts.crossing[4 * b + j] + smooth);
    }
  }
  for (size_t a = 0; a < cells; ++a) {
    if (from_source[a] > 0) AddEdgePair(&g, source, a, from_source[a], 0);
    if (to_sink[a] > 0) AddEdgePair(&g, a, sink, to_sink[a], 0);
  }
  boost::boykov_kolmogorov_max_flow(g, source, sink);
  std::vector<char> inside(cells);
  for (size_t a = 0; a < cells; ++a)
    inside[a] = boost::get(boost::vertex_color, g, a) != boost::black_color;
  return inside;
}

// Closest point of triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d ClosestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

struct Grid {
  Eigen::Vector3d origin;
  double voxel;
  std::array<int, 3> n;
  size_t Index(int i, int j, int k) const { return (size_t(k) * n[1] + j) * n[0] + i; }
  Eigen::Vector3d Point(int i, int j, int k) const {
    return origin + voxel * Eigen::Vector3d(i, j, k);
  }
  // Index range of the grid points within [lo, hi] on axis a.
  std::pair<int, int> Range(double lo, double hi, int a) const {
    return {std::max(0, int(std::ceil((lo - origin[a]) / voxel))),
            std::min(n[a] - 1, int(std::floor((hi - origin[a]) / voxel)))};
  }
};

// Calls fn(k_begin, k_end) for blocks of slabs in parallel; blocks never share a grid point.
template <class Fn>
void ForSlabBlocks(const Grid& g, Fn fn) {
  constexpr int kSlabs = 8;
  const int blocks = (g.n[2] + kSlabs - 1) / kSlabs;
  ParallelFor(0, blocks, [&](int b) { fn(b * kSlabs, std::min(g.n[2], (b + 1) * kSlabs)); });
}

struct Tetrahedron {
  Eigen::Vector3d v0;
  Eigen::Matrix3d to_barycentric;
  Eigen::AlignedBox3d box;
};

// 1 at the grid points inside an inside tetrahedron.
std::vector<char> RasteriseInside(const std::vector<Tetrahedron>& tets, const Grid& g) {
  std::vector<char> label(size_t(g.n[0]) * g.n[1] * g.n[2], 0);
  ForSlabBlocks(g, [&](int k_begin, int k_end) {
    for (const Tetrahedron& t : tets) {
      auto [k0, k1] = g.Range(t.box.min().z(), t.box.max().z(), 2);
      k0 = std::max(k0, k_begin), k1 = std::min(k1, k_end - 1);
      if (k0 > k1) continue;
      const auto [i0, i1] = g.Range(t.box.min().x(), t.box.max().x(), 0);
      const auto [j0, j1] = g.Range(t.box.min().y(), t.box.max().y(), 1);
      for (int k = k0; k <= k1; ++k)
        for (int j = j0; j <= j1; ++j)
          for (int i = i0; i <= i1; ++i) {
            const Eigen::Vector3d u = t.to_barycentric * (g.Point(i, j, k) - t.v0);
            constexpr double kEps = 1e-9;
            if (u.minCoeff() >= -kEps && u.sum() <= 1 + kEps) label[g.Index(i, j, k)] = 1;
          }
    }
  });
  return label;
}

// Distance to the nearest surface triangle within `band`, else `band`.
std::vector<float> DistanceBand(const std::vector<std::array<Eigen::Vector3d, 3>>& triangles,
                                const Grid& g, double band) {
  std::vector<float> dist(size_t(g.n[0]) * g.n[1] * g.n[2], float(band));
  ForSlabBlocks(g, [&](int k_begin, int k_end) {
    for (const auto& t : triangles) {
      Eigen::AlignedBox3d box;
      for (const auto& v : t) box.extend(v);
      auto [k0, k1] = g.Range(box.min().z() - band, box.max().z() + band, 2);
      k0 = std::max(k0, k_begin), k1 = std::min(k1, k_end - 1);
      if (k0 > k1) continue;
      const auto [i0, i1] = g.Range(box.min().x() - band, box.max().x() + band, 0);
      const auto [j0, j1] = g.Range(box.min().y() - band, box.max().y() + band, 1);
      for (int k = k0; k <= k1; ++k)
        for (int j = j0; j <= j1; ++j)
          for (int i = i0; i <= i1; ++i) {
            const Eigen::Vector3d p = g.Point(i, j, k);
            float& d = dist[g.Index(i, j, k)];
            d = std::min(d, float((ClosestOnTriangle(p, t[0], t[1], t[2]) - p).norm()));
          }
    }
  });
  return dist;
}

// Deeper inside than the band: the chamfer distance (steps 1, sqrt 2, sqrt 3 voxels) from the
// band's exact values (`band`: not reached), through inside grid points only. Two sweeps.
void ChamferInside(const Grid& g, const std::vector<char>& inside, float band,
                   std::vector<float>* dist) {
  std::vector<std::array<int, 3>> forward;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (dz < 0 || (dz == 0 && (dy < 0 || (dy == 0 && dx < 0)))) forward.push_back({dx, dy, dz});
  auto sweep = [&](int sign) {
    const int k_first = sign > 0 ? 0 : g.n[2] - 1, j_first = sign > 0 ? 0 : g.n[1] - 1,
              i_first = sign > 0 ? 0 : g.n[0] - 1;
    for (int k = k_first; k >= 0 && k < g.n[2]; k += sign)
      for (int j = j_first; j >= 0 && j < g.n[1]; j += sign)
        for (int i = i_first; i >= 0 && i < g.n[0]; i += sign) {
          const size_t at = g.Index(i, j, k);
          if (!inside[at]) continue;
          float& d = (*dist)[at];
          for (const auto& o : forward) {
            const int a = i + sign * o[0], b = j + sign * o[1], c = k + sign * o[2];
            if (a < 0 || b < 0 || c < 0 || a >= g.n[0] || b >= g.n[1] || c >= g.n[2]) continue;
            const size_t from = g.Index(a, b, c);
            if (!inside[from]) continue;
            const float step =
                float(g.voxel * std::sqrt(double(o[0] * o[0] + o[1] * o[1] + o[2] * o[2])));
            d = std::min(d, (*dist)[from] + step);
          }
        }
  };
  for (size_t at = 0; at < dist->size(); ++at)
    if (inside[at] && (*dist)[at] >= band) (*dist)[at] = std::numeric_limits<float>::max() / 4;
  sweep(+1);
  sweep(-1);
}

}  // namespace

std::vector<float> EvaluateVisibility(const SightLines& lines, const Eigen::Vector3d& origin,
                                      double voxel, const std::array<int, 3>& n,
                                      const VisibilityParams& params, VisibilityStats* stats) {
  HR_CHECK(lines.points.size() == lines.eyes.size());
  if (lines.points.size() < 4)
    throw Error("mesh: too few samples for the visibility mesher",
                std::to_string(lines.points.size()) + " samples", "check segment/hand_points.ply");
  VisibilityStats s;
  auto t = Clock::now();
  Box cube;
  const Delaunay dt = Triangulate(lines.points, &cube);
  s.vertices = dt.number_of_vertices();
  s.cells = dt.number_of_finite_cells();
  s.seconds_delaunay = Seconds(t);

  t = Clock::now();
  const LineCounts counts = TraceLines(dt, cube, lines, params.behind, &s.lines);
  s.seconds_lines = Seconds(t);

  t = Clock::now();
  const std::vector<char> inside = CutCells(dt, counts, params.quality_weight);
  s.seconds_cut = Seconds(t);

  t = Clock::now();
  std::vector<Tetrahedron> tets;
  std::vector<std::array<Eigen::Vector3d, 3>> surface;
  for (Cell c : dt.finite_cell_handles()) {
    if (!inside[c->info()]) continue;
    Tetrahedron tet;
    Eigen::Matrix3d edges;
    tet.v0 = ToEigen(c->vertex(0)->point());
    for (int v = 0; v < 4; ++v) tet.box.extend(ToEigen(c->vertex(v)->point()));
    for (int v = 1; v < 4; ++v) edges.col(v - 1) = ToEigen(c->vertex(v)->point()) - tet.v0;
    tet.to_barycentric = edges.inverse();
    if (tet.to_barycentric.allFinite()) tets.push_back(tet);
    for (int i = 0; i < 4; ++i) {
      const Cell d = c->neighbor(i);
      if (!dt.is_infinite(d) && inside[d->info()]) continue;
      surface.push_back({ToEigen(c->vertex((i + 1) & 3)->point()),
                         ToEigen(c->vertex((i + 2) & 3)->point()),
                         ToEigen(c->vertex((i + 3) & 3)->point())});
    }
  }
  s.inside_cells = tets.size();
  s.surface_facets = surface.size();
  const Grid g{origin, voxel, n};
  const std::vector<char> label = RasteriseInside(tets, g);
  std::vector<float> dist = DistanceBand(surface, g, 2 * voxel);
  ChamferInside(g, label, float(2 * voxel), &dist);
  for (size_t at = 0; at < dist.size(); ++at)
    if (label[at]) dist[at] = -dist[at];
  s.seconds_grid = Seconds(t);
  if (stats) *stats = s;
  return dist;
}

}  // namespace handrig::mesh_internal
