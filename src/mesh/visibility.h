#pragma once
// The visibility mesher's solid (mesh.method visibility): Labatut, Pons & Keriven, "Robust and
// efficient surface reconstruction from range data", Computer Graphics Forum 28(8), 2009.
//
// The samples' 3D Delaunay triangulation (CGAL) labels each tetrahedron inside or outside the
// hand by a minimum s-t cut (Boost's Boykov-Kolmogorov max-flow):
//  - data term, per line of sight from an eye to a sample it saw: the tetrahedron where the
//    line enters the triangulation is outside, every facet it crosses costs one line to cut with
//    the camera's side inside, and the tetrahedron just behind the sample is inside;
//  - smoothness term, per facet: quality_weight x (1 - min(cos phi1, cos phi2)), phi the angles
//    between the facet's plane and its two tetrahedra's circumspheres (a facet of the surface is
//    nearly tangent to both; a facet through the middle of a big flat tetrahedron is not).
// Space no line of sight crossed (the side of the hand on the table, the inside of a raised
// wrist) goes where the cut is cheapest, as in the paper; the stage's bounds (table, masks,
// free space, tubes) act on it afterwards, as on Poisson's guess.
//
// Units: those of the samples (model units). The triangulation is enclosed in a box twice the
// samples' size whose corners are outside by construction.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <vector>

namespace handrig::mesh_internal {

struct SightLines {
  std::vector<Eigen::Vector3d> points;             // the samples
  std::vector<std::vector<Eigen::Vector3d>> eyes;  // per sample, where it was seen from (>= 1)
};

struct VisibilityParams {
  double quality_weight = 1;  // smoothness of one facet, in lines of sight
  double behind = 0;          // the inside tetrahedron is the one this far behind the sample
};

struct VisibilityStats {
  size_t vertices = 0, cells = 0, lines = 0;
  size_t inside_cells = 0, surface_facets = 0;
  double seconds_delaunay = 0, seconds_lines = 0, seconds_cut = 0, seconds_grid = 0;
};

// The labelled solid on the grid of points origin + voxel (i, j, k), value index
// (k n[1] + j) n[0] + i: the distance to the cut's surface (exact within 2 voxels of it, a
// chamfer estimate deeper inside, 2 voxels everywhere farther outside), negative inside.
// Throws Error when there are fewer than 4 samples or they do not span a volume.
std::vector<float> EvaluateVisibility(const SightLines& lines, const Eigen::Vector3d& origin,
                                      double voxel, const std::array<int, 3>& n,
                                      const VisibilityParams& params, VisibilityStats* stats);

}  // namespace handrig::mesh_internal
