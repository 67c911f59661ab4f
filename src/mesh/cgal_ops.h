#pragma once
// The mesh module's CGAL operations, behind plain data types (CGAL's headers stay in
// cgal_ops.cpp: compile time).
#include <Eigen/Core>
#include <array>
#include <vector>

#include "handrig/io/ply.h"

namespace handrig::mesh_internal {

// CGAL's Poisson indicator function of oriented points (negative inside, 0 at the points on
// average, arbitrary scale) at the points of a grid and at extra probe points. The grid point
// (i, j, k) is origin + voxel (i, j, k), value index (k n[1] + j) n[0] + i. Evaluated in parallel
// (ParallelFor, one copy of the function per slab); the values do not depend on the thread
// count. Throws Error when CGAL's solver fails.
struct PoissonValues {
  std::vector<float> grid;
  std::vector<double> probes;
};
PoissonValues EvaluatePoisson(const std::vector<Eigen::Vector3d>& points,
                              const std::vector<Eigen::Vector3d>& normals,
                              const Eigen::Vector3d& origin, double voxel,
                              const std::array<int, 3>& n,
                              const std::vector<Eigen::Vector3d>& probes);

struct RepairStats {
  int components = 0;  // before keeping the largest
  int holes_filled = 0, holes_left = 0;
};

// Largest component only, non-manifold vertices split, holes of <= max_hole_edges filled.
RepairStats RepairMesh(TriangleMesh* mesh, int max_hole_edges);

// CGAL's edge collapse (Lindstrom-Turk cost and placement) down to about target_faces. Every
// collapse passes the link condition, so a closed 2-manifold keeps its genus and components.
void SimplifyMesh(TriangleMesh* mesh, int target_faces);

// Keeps normal . x - offset >= 0, closed when the mesh was closed.
void ClipWithPlane(TriangleMesh* mesh, const Eigen::Vector3d& normal, double offset);

}  // namespace handrig::mesh_internal
