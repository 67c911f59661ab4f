#pragma once
// Topology of the inside set of a sampled implicit function, made that of a ball before the
// surface is extracted (geometry/marching_cubes.h).
//
// Digital topology: the inside set {value < 0} is 6-connected and the outside 18-connected,
// which is how MarchingCubes joins corners (an ambiguous cube face separates its inside corners;
// two outside corners on a cube's body diagonal are not joined). With that pair the surface's
// components and genus are those of the voxel sets, and a voxel is "simple" (adding or removing
// it changes neither) by Bertrand and Malandain's topological numbers T6+ = 1 and T18 = 1
// ("A new characterization of three-dimensional simple points", Pattern Recognition Letters
// 15, 1994).
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace handrig::mesh_internal {

// Values at the points of a regular grid, index (k * n[1] + j) * n[0] + i; < 0 inside.
struct ValueGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // point (0, 0, 0)
  double voxel = 1;                                  // spacing, model units
  std::array<int, 3> n{0, 0, 0};                     // points per axis
  std::vector<float> values;

  size_t Index(int i, int j, int k) const { return (static_cast<size_t>(k) * n[1] + j) * n[0] + i; }
  Eigen::Vector3d Point(int i, int j, int k) const {
    return origin + voxel * Eigen::Vector3d(i, j, k);
  }
  size_t size() const { return static_cast<size_t>(n[0]) * n[1] * n[2]; }
};

// Whether the centre of a 3x3x3 neighbourhood (bit 9 z + 3 y + x set: inside; the centre's own
// bit is ignored) is simple for the (6, 18) topology: T6+(x, X) = 1 and T18(x, X̄) = 1.
bool IsSimple6(uint32_t neighbourhood);

struct TopologyStats {
  int inside_components = 0;  // 6-components of the inside set before the repair
  size_t dropped_voxels = 0;  // inside voxels of all but the largest component
  int cavities = 0;           // outside components enclosed by the inside (bubbles)
  size_t cavity_voxels = 0;   // filled
  int handles_cut = 0;        // 18-connected groups of inside voxels left out by the growth
  size_t cut_voxels = 0;
};

// Makes the inside set a topological ball with the fewest changes where the field is weakest:
// keeps the largest inside component, fills cavities, then grows the inside from its deepest
// voxel by simple voxels only, deepest (most negative value) first. An inside voxel that the
// growth cannot add without closing a loop is set to `cut_value` (> 0): every handle is cut
// through its weakest cross-section, a voxel thick. The grid's border points must be outside.
// Deterministic (ties by index).
TopologyStats MakeBallTopology(ValueGrid* grid, float cut_value, float fill_value);

}  // namespace handrig::mesh_internal
