#pragma once
// Marching cubes: a closed triangle mesh of the zero level set of a signed distance function.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>

#include "handrig/io/ply.h"

namespace handrig {

// A signed distance (or any function with the same sign): negative inside, positive outside.
using ScalarField = std::function<double(const Eigen::Vector3d&)>;

// Samples `field` on the regular grid with spacing `voxel` covering `box` (in the field's units)
// and returns the surface {field = 0} with vertices on grid edges (linear interpolation),
// per-vertex unit normals from the field's central-difference gradient, and faces counter-clockwise
// seen from outside (the positive side).
//
// Ambiguous cube faces are always resolved by separating the inside corners, the same way from
// both cubes that share the face, so the mesh is watertight (every edge is shared by exactly two
// faces, with opposite directions) when `field` is positive on the boundary of the grid.
// Cube polygons are fanned from a corner that shares no cube face with a non-neighbouring polygon
// vertex, or from an added centroid vertex when there is none, so no edge gets a third face.
// The field is evaluated in parallel (ParallelFor); the result does not depend on the thread count.
// Blocks of the grid far from the surface (|field| > their size) are not evaluated point by point,
// so `field` must not grow faster than the distance (|gradient| <= ~1.5).
TriangleMesh MarchingCubes(const ScalarField& field, const Eigen::AlignedBox3d& box, double voxel);

// Watertightness check: true when every undirected edge is used by exactly two faces, once in each
// direction (closed, edge-manifold, consistently oriented). Faces must not be degenerate.
bool IsWatertight(const TriangleMesh& mesh);

}  // namespace handrig
