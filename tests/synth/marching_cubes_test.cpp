#include "handrig/geometry/marching_cubes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <set>
#include <utility>

namespace handrig {
namespace {

long EulerCharacteristic(const TriangleMesh& mesh) {
  std::set<std::pair<int, int>> edges;
  for (const Eigen::Vector3i& f : mesh.faces)
    for (int c = 0; c < 3; ++c) edges.emplace(std::minmax(f[c], f[(c + 1) % 3]));
  return long(mesh.vertices.size()) - long(edges.size()) + long(mesh.faces.size());
}

TEST(MarchingCubes, SphereIsClosedOutwardAndOnTheSurface) {
  const double radius = 0.7;
  auto sphere = [&](const Eigen::Vector3d& p) { return p.norm() - radius; };
  const TriangleMesh mesh =
      MarchingCubes(sphere, {Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1)}, 0.05);
  ASSERT_GT(mesh.faces.size(), 1000u);
  EXPECT_TRUE(IsWatertight(mesh));
  EXPECT_EQ(EulerCharacteristic(mesh), 2);
  for (const Eigen::Vector3f& v : mesh.vertices) EXPECT_NEAR(v.norm(), radius, 0.01);
  for (size_t v = 0; v < mesh.vertices.size(); ++v)
    EXPECT_GT(mesh.normals[v].dot(mesh.vertices[v].normalized()), 0.99);
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3f a = mesh.vertices[f[0]], b = mesh.vertices[f[1]], c = mesh.vertices[f[2]];
    EXPECT_GT((b - a).cross(c - a).dot(a + b + c), 0) << "face not counter-clockwise from outside";
  }
}

TEST(MarchingCubes, TorusHasGenusOne) {
  auto torus = [](const Eigen::Vector3d& p) {
    const double q = std::hypot(p.x(), p.y()) - 0.6;
    return std::hypot(q, p.z()) - 0.25;
  };
  const TriangleMesh mesh =
      MarchingCubes(torus, {Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1)}, 0.04);
  EXPECT_TRUE(IsWatertight(mesh));
  EXPECT_EQ(EulerCharacteristic(mesh), 0);
}

// A random field has many ambiguous faces: the mesh must still be watertight.
TEST(MarchingCubes, RandomFieldIsWatertight) {
  auto noise = [](const Eigen::Vector3d& p) {
    if (p.cwiseAbs().maxCoeff() > 0.9) return 1.0;  // positive on the border
    const auto h = static_cast<uint32_t>(std::lround(p.x() * 100) * 73856093 ^
                                         std::lround(p.y() * 100) * 19349663 ^
                                         std::lround(p.z() * 100) * 83492791);
    return ((h * 2654435761u) >> 16 & 1023) / 1023.0 - 0.45;
  };
  const TriangleMesh mesh =
      MarchingCubes(noise, {Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1)}, 0.1);
  ASSERT_GT(mesh.faces.size(), 500u);
  EXPECT_TRUE(IsWatertight(mesh));
}

TEST(MarchingCubes, WatertightCheckDetectsAHole) {
  auto sphere = [](const Eigen::Vector3d& p) { return p.norm() - 0.5; };
  TriangleMesh mesh =
      MarchingCubes(sphere, {Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1)}, 0.1);
  ASSERT_TRUE(IsWatertight(mesh));
  mesh.faces.pop_back();
  EXPECT_FALSE(IsWatertight(mesh));
  TriangleMesh flipped =
      MarchingCubes(sphere, {Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 1)}, 0.1);
  std::swap(flipped.faces[0][1], flipped.faces[0][2]);
  EXPECT_FALSE(IsWatertight(flipped));
}

}  // namespace
}  // namespace handrig
