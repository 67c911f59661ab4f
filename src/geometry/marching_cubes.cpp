#include "handrig/geometry/marching_cubes.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <unordered_map>
#include <vector>

#include "handrig/core/error.h"
#include "handrig/core/threads.h"

namespace handrig {

namespace {

// Cube corner c is at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1) in grid steps.
// Cube edge e joins corners kEdgeCorners[e][0] < kEdgeCorners[e][1] (they differ in one bit).
struct CubeGeometry {
  std::array<std::array<int, 2>, 12> edge_corners;
  int edge_of[8][8];
  // The 6 faces, each as 4 corners counter-clockwise seen from outside the cube.
  std::array<std::array<int, 4>, 6> faces;
};

CubeGeometry MakeCubeGeometry() {
  CubeGeometry g{};
  int e = 0;
  for (int a = 0; a < 8; ++a)
    for (int bit = 0; bit < 3; ++bit)
      if (!(a & (1 << bit))) {
        const int b = a | (1 << bit);
        g.edge_corners[e] = {a, b};
        g.edge_of[a][b] = g.edge_of[b][a] = e;
        ++e;
      }
  int f = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;  // e_u x e_v = e_axis
    for (int side = 0; side < 2; ++side) {
      // Counter-clockwise around +e_axis is (0,0),(1,0),(1,1),(0,1) in (u, v); reversed for
      // -e_axis.
      const int uv_ccw[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (int k = 0; k < 4; ++k) {
        const int* uv = uv_ccw[side ? k : (4 - k) % 4];
        g.faces[f][k] = (side << axis) | (uv[0] << u) | (uv[1] << v);
      }
      ++f;
    }
  }
  return g;
}

const CubeGeometry& Cube() {
  static const CubeGeometry geometry = MakeCubeGeometry();
  return geometry;
}

bool EdgesShareCubeFace(int e1, int e2) {
  const CubeGeometry& g = Cube();
  const int c[4] = {g.edge_corners[e1][0], g.edge_corners[e1][1], g.edge_corners[e2][0],
                    g.edge_corners[e2][1]};
  for (int bit = 0; bit < 3; ++bit) {
    const int m = 1 << bit;
    const int ones = !!(c[0] & m) + !!(c[1] & m) + !!(c[2] & m) + !!(c[3] & m);
    if (ones == 0 || ones == 4) return true;
  }
  return false;
}

// One closed polygon of a cube configuration: its vertices as cube edges, in order, oriented so
// that the fan (v[apex], v[i], v[i+1]) faces outward. apex < 0: fan from an added centroid.
struct CubePolygon {
  std::vector<int> edges;
  int apex = 0;
};

using Configuration = std::vector<CubePolygon>;

// The apex of a fan whose diagonals all pass through the cube interior, or -1.
int SafeFanApex(const std::vector<int>& loop) {
  const int n = static_cast<int>(loop.size());
  if (n == 3) return 0;
  for (int apex = 0; apex < n; ++apex) {
    bool safe = true;
    for (int k = 2; k < n - 1 && safe; ++k)
      safe = !EdgesShareCubeFace(loop[apex], loop[(apex + k) % n]);
    if (safe) return apex;
  }
  return -1;
}

// Polygons of one inside/outside configuration (bit c set: corner c inside).
Configuration MakeConfiguration(int inside_bits) {
  const CubeGeometry& g = Cube();
  auto inside = [&](int corner) { return (inside_bits >> corner) & 1; };
  std::array<int, 12> next;
  next.fill(-1);
  for (const auto& face : g.faces) {
    // Each maximal run of inside corners (cyclically) gets one segment, from the edge entering the
    // run to the edge leaving it: ambiguous faces thus separate their inside corners.
    for (int k = 0; k < 4; ++k) {
      const int prev = face[(k + 3) % 4];
      if (!inside(face[k]) || inside(prev)) continue;
      int last = k;
      while (inside(face[(last + 1) % 4])) last = (last + 1) % 4;
      next[g.edge_of[prev][face[k]]] = g.edge_of[face[last]][face[(last + 1) % 4]];
    }
  }
  Configuration polygons;
  std::array<bool, 12> used{};
  for (int start = 0; start < 12; ++start) {
    if (next[start] < 0 || used[start]) continue;
    CubePolygon polygon;
    for (int e = start; !used[e]; e = next[e]) {
      used[e] = true;
      polygon.edges.push_back(e);
    }
    polygon.apex = SafeFanApex(polygon.edges);
    polygons.push_back(std::move(polygon));
  }
  return polygons;
}

const std::array<Configuration, 256>& Configurations() {
  static const std::array<Configuration, 256> table = [] {
    std::array<Configuration, 256> t;
    for (int c = 0; c < 256; ++c) t[c] = MakeConfiguration(c);
    return t;
  }();
  return table;
}

struct Grid {
  Eigen::Vector3d origin;
  double voxel;
  int n[3];  // points per axis
  std::vector<float> values;

  size_t Index(int i, int j, int k) const { return (size_t(k) * n[1] + j) * n[0] + i; }
  Eigen::Vector3d Point(int i, int j, int k) const {
    return origin + voxel * Eigen::Vector3d(i, j, k);
  }
};

// Evaluates the field on blocks of kBlock^3 grid points. A block whose centre is farther from the
// surface than the block's half diagonal (with a safety factor, for fields that are only roughly
// distance-like) cannot contain a sign change or touch one, so it is filled with the centre value
// instead of being evaluated point by point.
Grid SampleGrid(const ScalarField& field, const Eigen::AlignedBox3d& box, double voxel) {
  constexpr int kBlock = 4;
  Grid grid;
  grid.origin = box.min();
  grid.voxel = voxel;
  for (int a = 0; a < 3; ++a)
    grid.n[a] = std::max(2, static_cast<int>(std::ceil(box.sizes()[a] / voxel)) + 1);
  grid.values.resize(size_t(grid.n[0]) * grid.n[1] * grid.n[2]);
  auto value_at = [&](int i, int j, int k) {
    // Exact zeros would put vertices on grid points; nudge them outside.
    const double value = field(grid.Point(i, j, k));
    return value == 0 ? 1e-9f : static_cast<float>(value);
  };
  const int blocks[3] = {(grid.n[0] + kBlock - 1) / kBlock, (grid.n[1] + kBlock - 1) / kBlock,
                         (grid.n[2] + kBlock - 1) / kBlock};
  const double half_diagonal = 0.5 * (kBlock - 1) * voxel * std::sqrt(3.0);
  ParallelFor(0, blocks[2], [&](int bk) {
    for (int bj = 0; bj < blocks[1]; ++bj)
      for (int bi = 0; bi < blocks[0]; ++bi) {
        const int lo[3] = {bi * kBlock, bj * kBlock, bk * kBlock};
        int hi[3];
        for (int a = 0; a < 3; ++a) hi[a] = std::min(lo[a] + kBlock, grid.n[a]);
        const Eigen::Vector3d centre =
            grid.origin +
            0.5 * voxel * Eigen::Vector3d(lo[0] + hi[0] - 1, lo[1] + hi[1] - 1, lo[2] + hi[2] - 1);
        const double d = field(centre);
        const bool far = std::abs(d) > 1.5 * half_diagonal + voxel;
        for (int k = lo[2]; k < hi[2]; ++k)
          for (int j = lo[1]; j < hi[1]; ++j)
            for (int i = lo[0]; i < hi[0]; ++i)
              grid.values[grid.Index(i, j, k)] = far ? static_cast<float>(d) : value_at(i, j, k);
      }
  });
  return grid;
}

// One vertex per grid edge whose ends have different signs; index 3 * point + axis -> vertex.
struct EdgeVertices {
  std::unordered_map<size_t, int> index;
  std::vector<Eigen::Vector3f> positions;
};

EdgeVertices MakeEdgeVertices(const Grid& grid) {
  EdgeVertices out;
  for (int k = 0; k < grid.n[2]; ++k)
    for (int j = 0; j < grid.n[1]; ++j)
      for (int i = 0; i < grid.n[0]; ++i) {
        const float f0 = grid.values[grid.Index(i, j, k)];
        const int ijk[3] = {i, j, k};
        for (int axis = 0; axis < 3; ++axis) {
          if (ijk[axis] + 1 >= grid.n[axis]) continue;
          int q[3] = {i, j, k};
          ++q[axis];
          const float f1 = grid.values[grid.Index(q[0], q[1], q[2])];
          if ((f0 < 0) == (f1 < 0)) continue;
          const double t = std::clamp(double(f0) / (double(f0) - f1), 1e-4, 1 - 1e-4);
          Eigen::Vector3d p = grid.Point(i, j, k);
          p[axis] += t * grid.voxel;
          out.index[3 * grid.Index(i, j, k) + axis] = static_cast<int>(out.positions.size());
          out.positions.push_back(p.cast<float>());
        }
      }
  return out;
}

// The faces of the cubes in grid slab k (cells k..k+1 in z). Centroid vertices are appended to
// `centroids` and referenced as -(1 + their index).
void PolygoniseSlab(const Grid& grid, const EdgeVertices& ev, int k,
                    std::vector<Eigen::Vector3i>* faces, std::vector<Eigen::Vector3f>* centroids) {
  const CubeGeometry& g = Cube();
  const auto& table = Configurations();
  for (int j = 0; j + 1 < grid.n[1]; ++j)
    for (int i = 0; i + 1 < grid.n[0]; ++i) {
      int config = 0;
      for (int c = 0; c < 8; ++c)
        if (grid.values[grid.Index(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1))] < 0)
          config |= 1 << c;
      if (config == 0 || config == 255) continue;
      for (const CubePolygon& polygon : table[config]) {
        std::vector<int> loop;
        for (int e : polygon.edges) {
          const int a = g.edge_corners[e][0];
          const int axis = std::countr_zero(unsigned(g.edge_corners[e][1] ^ a));
          const size_t point = grid.Index(i + (a & 1), j + ((a >> 1) & 1), k + ((a >> 2) & 1));
          loop.push_back(ev.index.at(3 * point + axis));
        }
        const int n = static_cast<int>(loop.size());
        if (polygon.apex >= 0) {
          for (int s = 1; s + 1 < n; ++s)
            faces->emplace_back(loop[polygon.apex], loop[(polygon.apex + s) % n],
                                loop[(polygon.apex + s + 1) % n]);
          continue;
        }
        Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
        for (int v : loop) centroid += ev.positions[v];
        centroids->push_back(centroid / n);
        const int c = -static_cast<int>(centroids->size());
        for (int s = 0; s < n; ++s) faces->emplace_back(c, loop[s], loop[(s + 1) % n]);
      }
    }
}

Eigen::Vector3f FieldNormal(const ScalarField& field, const Eigen::Vector3f& p, double h) {
  Eigen::Vector3d gradient;
  for (int a = 0; a < 3; ++a) {
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    step[a] = h;
    gradient[a] = field(p.cast<double>() + step) - field(p.cast<double>() - step);
  }
  return gradient.normalized().cast<float>();
}

}  // namespace

TriangleMesh MarchingCubes(const ScalarField& field, const Eigen::AlignedBox3d& box, double voxel) {
  HR_CHECK(voxel > 0 && !box.isEmpty(), "MarchingCubes: empty box or non-positive voxel");
  const Grid grid = SampleGrid(field, box, voxel);
  EdgeVertices ev = MakeEdgeVertices(grid);
  const int num_slabs = grid.n[2] - 1;
  std::vector<std::vector<Eigen::Vector3i>> slab_faces(num_slabs);
  std::vector<std::vector<Eigen::Vector3f>> slab_centroids(num_slabs);
  ParallelFor(0, num_slabs,
              [&](int k) { PolygoniseSlab(grid, ev, k, &slab_faces[k], &slab_centroids[k]); });
  TriangleMesh mesh;
  mesh.vertices = std::move(ev.positions);
  for (int k = 0; k < num_slabs; ++k) {
    const int offset = static_cast<int>(mesh.vertices.size());
    mesh.vertices.insert(mesh.vertices.end(), slab_centroids[k].begin(), slab_centroids[k].end());
    for (Eigen::Vector3i f : slab_faces[k]) {
      for (int c = 0; c < 3; ++c)
        if (f[c] < 0) f[c] = offset - f[c] - 1;
      mesh.faces.push_back(f);
    }
  }
  mesh.normals.resize(mesh.vertices.size());
  ParallelFor(0, static_cast<int>(mesh.vertices.size()),
              [&](int v) { mesh.normals[v] = FieldNormal(field, mesh.vertices[v], 0.5 * voxel); });
  return mesh;
}

bool IsWatertight(const TriangleMesh& mesh) {
  // Directed edge (a, b) -> number of uses; closed and oriented iff each is used once and its
  // reverse exists.
  std::unordered_map<uint64_t, int> directed;
  directed.reserve(mesh.faces.size() * 3);
  for (const Eigen::Vector3i& f : mesh.faces)
    for (int c = 0; c < 3; ++c) {
      const uint64_t a = uint32_t(f[c]), b = uint32_t(f[(c + 1) % 3]);
      if (a == b) return false;
      if (++directed[(a << 32) | b] > 1) return false;
    }
  for (const auto& [key, count] : directed) {
    const uint64_t reverse = (key << 32) | (key >> 32);
    if (!directed.count(reverse)) return false;
  }
  return true;
}

}  // namespace handrig
