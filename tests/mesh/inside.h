#pragma once
// Point-in-mesh test for the mesh tests: ray parity, the majority over three directions (a ray
// grazing an edge or a vertex miscounts in one direction, rarely in two).
#include <Eigen/Core>

#include "handrig/geometry/raycast.h"

namespace handrig {

inline bool Inside(const RayCaster& caster, const Eigen::Vector3d& p) {
  int votes = 0;
  for (const Eigen::Vector3f& d : {Eigen::Vector3f(1, 0.1f, 0.05f), Eigen::Vector3f(-0.1f, 1, 0.2f),
                                   Eigen::Vector3f(0.05f, -0.2f, 1)}) {
    Ray ray;
    ray.origin = p.cast<float>();
    ray.direction = d.normalized();
    int crossings = 0;
    for (int k = 0; k < 1000; ++k) {
      const RayHit h = caster.Intersect(ray);
      if (!h.hit()) break;
      ++crossings;
      ray.t_near = h.distance + 1e-6f;
    }
    votes += crossings % 2;
  }
  return votes >= 2;
}

}  // namespace handrig
