// All of the mesh module's CGAL use for Poisson and repair (one translation unit: compile time).
#include "cgal_ops.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Poisson_reconstruction_function.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/clip.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>
#include <utility>

#include "handrig/core/error.h"
#include "handrig/core/threads.h"

namespace handrig::mesh_internal {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vector = K::Vector_3;
using Mesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

Mesh ToCgal(const TriangleMesh& in) {
  // Through a polygon soup, which also repairs what a Surface_mesh cannot hold (non-manifold
  // edges and vertices are split, inconsistent orientation fixed where possible).
  std::vector<Point> points;
  points.reserve(in.vertices.size());
  for (const auto& v : in.vertices) points.emplace_back(v.x(), v.y(), v.z());
  std::vector<std::vector<std::size_t>> polygons;
  polygons.reserve(in.faces.size());
  for (const auto& f : in.faces)
    polygons.push_back({static_cast<std::size_t>(f[0]), static_cast<std::size_t>(f[1]),
                        static_cast<std::size_t>(f[2])});
  PMP::repair_polygon_soup(points, polygons);
  PMP::orient_polygon_soup(points, polygons);
  Mesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);
  return mesh;
}

TriangleMesh FromCgal(const Mesh& mesh) {
  TriangleMesh out;
  std::map<Mesh::Vertex_index, int> index;
  for (auto v : mesh.vertices()) {
    index[v] = static_cast<int>(out.vertices.size());
    const Point& p = mesh.point(v);
    out.vertices.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                              static_cast<float>(p.z()));
  }
  for (auto f : mesh.faces()) {
    Eigen::Vector3i tri;
    int k = 0;
    for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k < 3) tri[k] = index[v];
      ++k;
    }
    if (k == 3) out.faces.push_back(tri);
  }
  return out;
}

}  // namespace

PoissonValues EvaluatePoisson(const std::vector<Eigen::Vector3d>& points,
                              const std::vector<Eigen::Vector3d>& normals,
                              const Eigen::Vector3d& origin, double voxel,
                              const std::array<int, 3>& n,
                              const std::vector<Eigen::Vector3d>& probes) {
  using PointWithNormal = std::pair<Point, Vector>;
  using Function = CGAL::Poisson_reconstruction_function<K>;
  std::vector<PointWithNormal> input;
  input.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i)
    input.emplace_back(Point(points[i].x(), points[i].y(), points[i].z()),
                       Vector(normals[i].x(), normals[i].y(), normals[i].z()));
  Function function(input.begin(), input.end(), CGAL::First_of_pair_property_map<PointWithNormal>(),
                    CGAL::Second_of_pair_property_map<PointWithNormal>());
  if (!function.compute_implicit_function())
    throw Error("mesh: Poisson reconstruction failed", "CGAL's linear solver did not converge",
                "check that the hand points have consistent normals");
  // CGAL 5.5 caches each cell's barycentric coordinates on first use, and its "thread-safe"
  // cache is not: a thread that loses the race to fill a cell returns at once and reads it half
  // written (Cached_bary_coord::is_initialized), which made the grid, and so the mesh, differ
  // from run to run. Every cache is filled here, on one thread, before the threads read them.
  for (auto c = function.tr().finite_cells_begin(); c != function.tr().finite_cells_end(); ++c)
    function.initialize_matrix_entry(c);
  PoissonValues out;
  out.grid.resize(static_cast<size_t>(n[0]) * n[1] * n[2]);
  // One copy per slab: each keeps its own locate hint (the triangulation is shared, read only),
  // and walking a slab in order keeps the hint next to the query.
  ParallelFor(0, n[2], [&](int k) {
    const Function f = function;
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const Eigen::Vector3d p = origin + voxel * Eigen::Vector3d(i, j, k);
        out.grid[(static_cast<size_t>(k) * n[1] + j) * n[0] + i] =
            static_cast<float>(f(Point(p.x(), p.y(), p.z())));
      }
  });
  out.probes.reserve(probes.size());
  for (const auto& p : probes) out.probes.push_back(function(Point(p.x(), p.y(), p.z())));
  return out;
}

RepairStats RepairMesh(TriangleMesh* in, int max_hole_edges) {
  RepairStats stats;
  Mesh mesh = ToCgal(*in);
  PMP::remove_isolated_vertices(mesh);
  auto fcc = mesh.add_property_map<Mesh::Face_index, std::size_t>("f:cc").first;
  stats.components = static_cast<int>(PMP::connected_components(mesh, fcc));
  if (stats.components > 1) PMP::keep_largest_connected_components(mesh, 1);
  mesh.remove_property_map(fcc);
  PMP::duplicate_non_manifold_vertices(mesh);
  mesh.collect_garbage();
  // Holes: one border cycle each.
  std::vector<Mesh::Halfedge_index> borders;
  PMP::extract_boundary_cycles(mesh, std::back_inserter(borders));
  for (auto h : borders) {
    int length = 0;
    for (auto hh : CGAL::halfedges_around_face(h, mesh)) {
      (void)hh;
      ++length;
    }
    if (length > max_hole_edges) {
      ++stats.holes_left;
      continue;
    }
    std::vector<Mesh::Face_index> faces;
    std::vector<Mesh::Vertex_index> vertices;
    PMP::triangulate_and_refine_hole(mesh, h, std::back_inserter(faces),
                                     std::back_inserter(vertices));
    ++stats.holes_filled;
  }
  mesh.collect_garbage();
  *in = FromCgal(mesh);
  return stats;
}

void SimplifyMesh(TriangleMesh* in, int target_faces) {
  namespace SMS = CGAL::Surface_mesh_simplification;
  Mesh mesh = ToCgal(*in);
  // A closed triangle mesh has 3/2 edges per face.
  const SMS::Count_stop_predicate<Mesh> stop(static_cast<std::size_t>(1.5 * target_faces));
  SMS::edge_collapse(mesh, stop);
  mesh.collect_garbage();
  *in = FromCgal(mesh);
}

void ClipWithPlane(TriangleMesh* in, const Eigen::Vector3d& normal, double offset) {
  Mesh mesh = ToCgal(*in);
  // CGAL keeps the negative side of its plane: a x + b y + c z + d < 0.
  const K::Plane_3 clipper(-normal.x(), -normal.y(), -normal.z(), offset);
  const bool closed = CGAL::is_closed(mesh);
  PMP::clip(mesh, clipper, CGAL::parameters::clip_volume(closed));
  mesh.collect_garbage();
  *in = FromCgal(mesh);
}

}  // namespace handrig::mesh_internal
