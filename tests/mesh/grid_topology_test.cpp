#include "../../src/mesh/grid_topology.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "handrig/geometry/marching_cubes.h"
#include "handrig/mesh/mesh.h"

namespace handrig::mesh_internal {
namespace {

uint32_t Bit(int x, int y, int z) { return 1u << (9 * (z + 1) + 3 * (y + 1) + (x + 1)); }

TEST(IsSimple6, HandComputedNeighbourhoods) {
  EXPECT_FALSE(IsSimple6(0));                             // an isolated voxel: a new component
  EXPECT_TRUE(IsSimple6(Bit(1, 0, 0)));                   // the tip of a line
  EXPECT_FALSE(IsSimple6(Bit(1, 0, 0) | Bit(-1, 0, 0)));  // inside a line: it would split it
  EXPECT_FALSE(IsSimple6((1u << 27) - 1));                // removing it leaves a cavity
  EXPECT_FALSE(IsSimple6(Bit(1, 1, 0)));                  // edge neighbours are not 6-adjacent
  // A plane z <= 0 (the voxel on its surface): simple.
  uint32_t half = 0;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y) half |= Bit(x, y, -1) | Bit(x, y, 0);
  EXPECT_TRUE(IsSimple6(half & ~Bit(0, 0, 0)));
  // A ring around the voxel in the plane z = 0: adding it closes the hole (a tunnel).
  uint32_t ring = 0;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      if (x != 0 || y != 0) ring |= Bit(x, y, 0);
  EXPECT_FALSE(IsSimple6(ring));
}

ValueGrid BoxGrid(int n, double voxel) {
  ValueGrid g;
  g.voxel = voxel;
  g.n = {n, n, n};
  g.values.assign(g.size(), 1.0f);
  return g;
}

TriangleMesh Surface(const ValueGrid& g) {
  auto field = [&](const Eigen::Vector3d& p) -> double {
    const Eigen::Vector3d u = (p - g.origin) / g.voxel;
    const int i = std::clamp(static_cast<int>(std::lround(u.x())), 0, g.n[0] - 1);
    const int j = std::clamp(static_cast<int>(std::lround(u.y())), 0, g.n[1] - 1);
    const int k = std::clamp(static_cast<int>(std::lround(u.z())), 0, g.n[2] - 1);
    return g.values[g.Index(i, j, k)];
  };
  const Eigen::Vector3d end =
      g.origin + g.voxel * (Eigen::Vector3d(g.n[0], g.n[1], g.n[2]).array() - 1.001).matrix();
  return MarchingCubes(field, {g.origin, end}, g.voxel);
}

// Whatever IsSimple6 calls simple, flipping it leaves marching cubes' surface with the same
// components and genus (the surface's topology is the one the test claims to preserve).
TEST(IsSimple6, FlippingASimpleVoxelKeepsTheSurfaceTopology) {
  std::mt19937 rng(7);
  int simple = 0, checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    ValueGrid g = BoxGrid(7, 1);
    for (int k = 1; k < 6; ++k)
      for (int j = 1; j < 6; ++j)
        for (int i = 1; i < 6; ++i) g.values[g.Index(i, j, k)] = rng() % 100 < 55 ? -1.0f : 1.0f;
    const MeshStats before = AnalyseMesh(Surface(g));
    if (!before.watertight) continue;
    const int i = 2 + rng() % 3, j = 2 + rng() % 3, k = 2 + rng() % 3;
    uint32_t nb = 0;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (g.values[g.Index(i + dx, j + dy, k + dz)] < 0) nb |= Bit(dx, dy, dz);
    ++checked;
    if (!IsSimple6(nb)) continue;
    ++simple;
    float& v = g.values[g.Index(i, j, k)];
    v = -v;
    const MeshStats after = AnalyseMesh(Surface(g));
    EXPECT_TRUE(after.watertight);
    EXPECT_EQ(after.components, before.components) << "trial " << trial;
    EXPECT_EQ(after.genus, before.genus) << "trial " << trial;
  }
  EXPECT_GT(checked, 250);
  EXPECT_GT(simple, 30);
}

// A solid torus (genus 1) with a thin stretch: one cut there, genus 0, the rest untouched.
TEST(MakeBallTopology, CutsATorusAtItsThinnestCrossSection) {
  ValueGrid g = BoxGrid(48, 0.1);
  g.origin = Eigen::Vector3d(-2.4, -2.4, -2.4);
  for (int k = 0; k < 48; ++k)
    for (int j = 0; j < 48; ++j)
      for (int i = 0; i < 48; ++i) {
        const Eigen::Vector3d p = g.Point(i, j, k);
        const double ring = std::hypot(p.x(), p.y()) - 1.4;
        // Tube radius 0.6, thinned to 0.25 around +x.
        const double angle = std::atan2(p.y(), p.x());
        const double radius = 0.6 - 0.35 * std::exp(-angle * angle / 0.1);
        g.values[g.Index(i, j, k)] = static_cast<float>(std::hypot(ring, p.z()) - radius);
      }
  const MeshStats torus = AnalyseMesh(Surface(g));
  ASSERT_EQ(torus.genus, 1);
  const TopologyStats s = MakeBallTopology(&g, 0.05f, -0.05f);
  EXPECT_EQ(s.inside_components, 1);
  EXPECT_EQ(s.cavities, 0);
  EXPECT_EQ(s.handles_cut, 1);
  const MeshStats ball = AnalyseMesh(Surface(g));
  EXPECT_TRUE(ball.watertight);
  EXPECT_EQ(ball.components, 1);
  EXPECT_EQ(ball.genus, 0);
  // The thin cross-section has ~pi 2.5^2 = 20 voxels; the thick one ~113.
  EXPECT_LT(s.cut_voxels, 40u);
  for (int k = 0; k < 48; ++k)
    for (int j = 0; j < 48; ++j)
      for (int i = 0; i < 48; ++i) {
        const Eigen::Vector3d p = g.Point(i, j, k);
        if (g.values[g.Index(i, j, k)] == 0.05f) {
          EXPECT_GT(p.x(), 1.0) << "cut away from the thin part";
        }
      }
}

TEST(MakeBallTopology, KeepsTheLargestComponentAndFillsCavities) {
  ValueGrid g = BoxGrid(30, 0.1);
  for (int k = 0; k < 30; ++k)
    for (int j = 0; j < 30; ++j)
      for (int i = 0; i < 30; ++i) {
        const Eigen::Vector3d p = g.Point(i, j, k);
        const double big = (p - Eigen::Vector3d(1.2, 1.5, 1.5)).norm();
        const double small = (p - Eigen::Vector3d(2.6, 1.5, 1.5)).norm() - 0.2;
        double v = std::max(big - 0.9, 0.4 - big);  // a hollow ball
        v = std::min(v, small);
        g.values[g.Index(i, j, k)] = static_cast<float>(v);
      }
  const TopologyStats s = MakeBallTopology(&g, 0.05f, -0.05f);
  EXPECT_EQ(s.inside_components, 2);
  EXPECT_EQ(s.cavities, 1);
  EXPECT_GT(s.cavity_voxels, 100u);
  EXPECT_EQ(s.handles_cut, 0);
  const MeshStats m = AnalyseMesh(Surface(g));
  EXPECT_EQ(m.components, 1);
  EXPECT_EQ(m.genus, 0);
}

}  // namespace
}  // namespace handrig::mesh_internal
