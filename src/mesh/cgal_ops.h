#pragma once
// The mesh module's CGAL operations, behind plain data types (CGAL's headers stay in
// cgal_ops.cpp: compile time).
#include <Eigen/Core>
#include <functional>
#include <vector>

#include "handrig/io/ply.h"

namespace handrig::mesh_internal {

struct PoissonParams {
  double spacing = 0;  // model units
  double angle_deg = 20, radius = 2.5, distance = 0.25;
  // Optional: the region the surface may enclose, as a function of a world point that is > 0
  // outside it (model units). The meshed solid is {Poisson inside} ∩ {bound <= 0}: the zero set
  // of max(poisson, bound), closed where the bound cuts (a flat cap on a plane).
  std::function<double(const Eigen::Vector3d&)> bound;
};

// CGAL Poisson reconstruction of oriented points; throws Error when CGAL fails. The mesher starts
// from a point inside the solid: Poisson's inner point, or else the best of the points pushed
// inward along their normals.
TriangleMesh PoissonReconstruct(const std::vector<Eigen::Vector3d>& points,
                                const std::vector<Eigen::Vector3d>& normals,
                                const PoissonParams& params);

struct RepairStats {
  int components = 0;  // before keeping the largest
  int holes_filled = 0, holes_left = 0;
};

// Largest component only, non-manifold vertices split, holes of <= max_hole_edges filled.
RepairStats RepairMesh(TriangleMesh* mesh, int max_hole_edges);

// Keeps normal . x - offset >= 0, closed when the mesh was closed.
void ClipWithPlane(TriangleMesh* mesh, const Eigen::Vector3d& normal, double offset);

}  // namespace handrig::mesh_internal
