#pragma once
// The hand's cross-section at the wrist cut, and the forearm beyond it.
//
// The segment stage cuts the forearm off with a plane (MeshInput::wrist_cut). The section is the
// convex hull, in that plane, of the samples next to the cut; the mesher closes the wrist over it
// (the cap). The forearm, which the hand masks call "not hand", continues beyond the cut over the
// section and, when the hand rests on a support plane (the table), down to it: a wrist lying on
// the table shows the cameras its top only, its unseen underside reaches toward the table. That
// prism hides from a camera behind the cut whatever lies in its shadow (mesh/mask_hull.h).
#include <Eigen/Core>
#include <vector>

#include "handrig/mesh/mesh.h"

namespace handrig::mesh_internal {

// Andrew's monotone chain; the counter-clockwise convex hull of 2D points.
std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> p);
bool InsideConvex(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& q);

struct WristSection {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();  // unit, into the hand
  double offset = 0;                                  // normal . x = offset on the cut
  Eigen::Vector3d u = Eigen::Vector3d::UnitZ(), v = Eigen::Vector3d::UnitX();  // in-plane basis
  std::vector<Eigen::Vector2d> hull;     // counter-clockwise in (u, v); empty: no section
  std::vector<Eigen::Vector2d> forearm;  // the hull and the samples' feet on a support plane
  bool on_support = false;               // the forearm reaches down to a support plane
  // The forearm polygon's edges as half-planes: inside where inward . q >= offset (unit inward).
  struct Edge {
    Eigen::Vector2d inward;
    double offset = 0;
  };
  std::vector<Edge> forearm_edges;

  Eigen::Vector2d InPlane(const Eigen::Vector3d& x) const { return {u.dot(x), v.dot(x)}; }
  // The point of the plane `beyond` proximal to the cut at in-plane coordinates (a, b).
  Eigen::Vector3d At(double a, double b, double beyond) const {
    return normal * (offset - beyond) + a * u + b * v;
  }
  // True when the segment from p (on the hand's side of the cut) to a camera centre behind the
  // cut passes through the forearm: its section, widened by margin (model units), extruded
  // proximally without end.
  bool ForearmHides(const Eigen::Vector3d& p, const Eigen::Vector3d& camera, double margin) const;
};

// The samples within 4 spacings of the cut on the hand's side make the section; fewer than 10:
// an empty section.
WristSection MakeWristSection(const CutPlane& cut, const std::vector<CutPlane>& supports,
                              const std::vector<Eigen::Vector3d>& samples, double spacing);

}  // namespace handrig::mesh_internal
