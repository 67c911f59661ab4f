#pragma once
// Analytic meshes for the eval tests.
#include <Eigen/Core>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "handrig/io/ply.h"

namespace handrig::testing {

// An icosphere: the icosahedron subdivided `levels` times (20 * 4^levels faces), vertices on the
// sphere of `radius` around `centre`, faces counter-clockwise seen from outside; watertight.
inline TriangleMesh Icosphere(int levels, double radius = 1,
                              const Eigen::Vector3d& centre = Eigen::Vector3d::Zero()) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> midpoints;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = midpoints.find(key);
      if (it != midpoints.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return midpoints[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& face : f) {
      const int ab = midpoint(face[0], face[1]), bc = midpoint(face[1], face[2]),
                ca = midpoint(face[2], face[0]);
      next.emplace_back(face[0], ab, ca);
      next.emplace_back(face[1], bc, ab);
      next.emplace_back(face[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    f = std::move(next);
  }
  TriangleMesh mesh;
  for (const auto& p : v) mesh.vertices.push_back((centre + radius * p).cast<float>());
  mesh.faces = f;
  return mesh;
}

// An axis-aligned box from lo to hi, 12 faces counter-clockwise seen from outside; watertight.
inline TriangleMesh Box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  TriangleMesh mesh;
  for (int c = 0; c < 8; ++c)
    mesh.vertices.emplace_back(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(),
                               c & 4 ? hi.z() : lo.z());
  // Per axis, the low and the high face as quads of corner indices.
  const int quads[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4},
                           {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  const Eigen::Vector3f centre = (0.5 * (lo + hi)).cast<float>();
  for (const auto& q : quads)
    for (const Eigen::Vector3i& f :
         {Eigen::Vector3i(q[0], q[1], q[2]), Eigen::Vector3i(q[0], q[2], q[3])}) {
      const Eigen::Vector3f& a = mesh.vertices[f[0]];
      const Eigen::Vector3f n = (mesh.vertices[f[1]] - a).cross(mesh.vertices[f[2]] - a);
      mesh.faces.push_back(n.dot(a - centre) > 0 ? f : Eigen::Vector3i(f[0], f[2], f[1]));
    }
  return mesh;
}

// All meshes in one (vertex indices offset).
inline TriangleMesh Merged(const std::vector<TriangleMesh>& meshes) {
  TriangleMesh all;
  for (const TriangleMesh& m : meshes) {
    const int offset = static_cast<int>(all.vertices.size());
    all.vertices.insert(all.vertices.end(), m.vertices.begin(), m.vertices.end());
    for (const Eigen::Vector3i& f : m.faces)
      all.faces.push_back(f + Eigen::Vector3i::Constant(offset));
  }
  return all;
}

// A torus about z: ring radius big, tube radius small, nu x nv quads split in two, faces
// consistently oriented; watertight, genus 1.
inline TriangleMesh Torus(double big, double small, int nu, int nv) {
  TriangleMesh m;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      m.vertices.emplace_back(static_cast<float>((big + small * std::cos(v)) * std::cos(u)),
                              static_cast<float>((big + small * std::cos(v)) * std::sin(u)),
                              static_cast<float>(small * std::sin(v)));
    }
  auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + (j + nv) % nv; };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      m.faces.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      m.faces.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return m;
}

}  // namespace handrig::testing
