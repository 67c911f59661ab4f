// All of the mesh module's CGAL use for Poisson and repair (one translation unit: compile time).
#include "cgal_ops.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/facets_in_complex_2_to_triangle_mesh.h>
#include <CGAL/Implicit_surface_3.h>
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
#include <CGAL/Surface_mesh_default_triangulation_3.h>
#include <CGAL/make_surface_mesh.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>
#include <utility>

#include "handrig/core/error.h"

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

TriangleMesh PoissonReconstruct(const std::vector<Eigen::Vector3d>& points,
                                const std::vector<Eigen::Vector3d>& normals,
                                const PoissonParams& params) {
  using PointWithNormal = std::pair<Point, Vector>;
  using Function = CGAL::Poisson_reconstruction_function<K>;
  using Tr = CGAL::Surface_mesher::Surface_mesh_default_triangulation_3_generator<K>::Type;
  using C2t3 = CGAL::Surface_mesh_complex_2_in_triangulation_3<Tr>;
  using Surface = CGAL::Implicit_surface_3<K, Function>;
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
  // The meshed function: Poisson's (negative inside) limited by the bound.
  auto value = [&function, &params](const Point& p) -> double {
    const double f = function(p);
    if (!params.bound) return f;
    return std::max(f, params.bound(Eigen::Vector3d(p.x(), p.y(), p.z())));
  };
  Point inner = function.get_inner_point();
  if (params.bound && !(value(inner) < 0)) {
    // Poisson's inner point was carved away: the deepest of the points pushed inward.
    double best = 0;
    for (size_t i = 0; i < points.size(); i += std::max<size_t>(1, points.size() / 2000)) {
      const Eigen::Vector3d q = points[i] - 2 * params.spacing * normals[i];
      const Point c(q.x(), q.y(), q.z());
      const double v = value(c);
      if (v < best) {
        best = v;
        inner = c;
      }
    }
    if (!(best < 0))
      throw Error("mesh: no point is inside both the Poisson surface and the hand masks",
                  "the masks and the points disagree everywhere",
                  "check segment/masks, or set mesh.carve_min_views=0");
  }
  // A sphere around the inner point that holds all the points (and their surface).
  double radius2 = 0;
  for (const auto& p : points)
    radius2 =
        std::max(radius2, (p - Eigen::Vector3d(inner.x(), inner.y(), inner.z())).squaredNorm());
  const K::Sphere_3 bsphere = function.bounding_sphere();
  const double sphere_radius = params.bound ? 1.2 * std::sqrt(radius2) + 10 * params.spacing
                                            : 5.0 * std::sqrt(bsphere.squared_radius());
  const double dichotomy_error = params.distance * params.spacing / 1000.0;
  const Surface surface(value, K::Sphere_3(inner, sphere_radius * sphere_radius),
                        dichotomy_error / sphere_radius);
  const CGAL::Surface_mesh_default_criteria_3<Tr> criteria(
      params.angle_deg, params.radius * params.spacing, params.distance * params.spacing);
  Tr tr;
  C2t3 c2t3(tr);
  CGAL::make_surface_mesh(c2t3, surface, criteria, CGAL::Manifold_with_boundary_tag());
  if (tr.number_of_vertices() == 0)
    throw Error("mesh: Poisson reconstruction produced no surface",
                "the implicit function has "
                "no zero level set inside its bounding sphere",
                "check the hand points' normals");
  Mesh mesh;
  CGAL::facets_in_complex_2_to_triangle_mesh(c2t3, mesh);
  return FromCgal(mesh);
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
