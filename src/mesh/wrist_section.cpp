#include "wrist_section.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace handrig::mesh_internal {
namespace {

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

// The feet on a support plane (the table) of the points near the cut, when the hand rests on it:
// the hand's lowest samples (1st percentile) are no farther above the plane than the cut's seen
// cross-section is tall. A hand held above the table, or a far plane (a backdrop), gives none.
std::vector<Eigen::Vector3d> FeetOnSupport(const std::vector<Eigen::Vector3d>& near,
                                           const std::vector<Eigen::Vector3d>& samples,
                                           const std::vector<CutPlane>& supports) {
  std::vector<Eigen::Vector3d> feet;
  for (const CutPlane& plane : supports) {
    const Eigen::Vector3d m = plane.normal.normalized();
    auto height = [&](const Eigen::Vector3d& p) { return m.dot(p) - plane.offset; };
    double lowest = std::numeric_limits<double>::infinity(), highest = -lowest;
    for (const auto& p : near) {
      lowest = std::min(lowest, height(p));
      highest = std::max(highest, height(p));
    }
    std::vector<double> heights;
    for (const auto& p : samples) heights.push_back(height(p));
    auto low = heights.begin() + heights.size() / 100;
    std::nth_element(heights.begin(), low, heights.end());
    if (!(*low <= highest - lowest)) continue;
    for (const auto& p : near) feet.push_back(p - height(p) * m);
  }
  return feet;
}

}  // namespace

std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && Cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && Cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

bool InsideConvex(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& q) {
  for (size_t i = 0; i < hull.size(); ++i)
    if (Cross(hull[i], hull[(i + 1) % hull.size()], q) < 0) return false;
  return true;
}

WristSection MakeWristSection(const CutPlane& cut, const std::vector<CutPlane>& supports,
                              const std::vector<Eigen::Vector3d>& samples, double spacing) {
  WristSection s;
  s.normal = cut.normal.normalized();
  s.offset = cut.offset / cut.normal.norm();
  s.u = s.normal.unitOrthogonal();
  s.v = s.normal.cross(s.u);
  std::vector<Eigen::Vector3d> near;
  for (const auto& p : samples) {
    const double d = s.normal.dot(p) - s.offset;
    if (d >= 0 && d < 4 * spacing) near.push_back(p);
  }
  if (near.size() < 10) return s;
  std::vector<Eigen::Vector2d> in_plane;
  for (const auto& p : near) in_plane.push_back(s.InPlane(p));
  s.hull = ConvexHull(in_plane);
  if (s.hull.size() < 3) {
    s.hull.clear();
    return s;
  }
  const std::vector<Eigen::Vector3d> feet = FeetOnSupport(near, samples, supports);
  s.on_support = !feet.empty();
  for (const auto& p : feet) in_plane.push_back(s.InPlane(p));
  s.forearm = ConvexHull(in_plane);
  for (size_t i = 0; i < s.forearm.size(); ++i) {
    const Eigen::Vector2d e0 = s.forearm[i], edge = s.forearm[(i + 1) % s.forearm.size()] - e0;
    if (edge.norm() == 0) continue;
    const Eigen::Vector2d inward = Eigen::Vector2d(-edge.y(), edge.x()).normalized();
    s.forearm_edges.push_back({inward, inward.dot(e0)});
  }
  return s;
}

bool WristSection::ForearmHides(const Eigen::Vector3d& p, const Eigen::Vector3d& camera,
                                double margin) const {
  if (forearm_edges.empty()) return false;
  const double wp = offset - normal.dot(p), wc = offset - normal.dot(camera);  // > 0: beyond
  if (!(wp < 0 && wc > 0)) return false;
  // The part of the segment beyond the cut, in the plane's coordinates: from the crossing a to
  // the camera b. Cyrus-Beck clipping against the section's edges, each moved out by margin.
  const Eigen::Vector2d a = InPlane(p + (wp / (wp - wc)) * (camera - p)), b = InPlane(camera);
  double t0 = 0, t1 = 1;
  for (const Edge& e : forearm_edges) {
    const double sa = e.inward.dot(a) - e.offset + margin, sb = e.inward.dot(b) - e.offset + margin;
    if (sa < 0 && sb < 0) return false;
    if (sa < 0) t0 = std::max(t0, sa / (sa - sb));
    if (sb < 0) t1 = std::min(t1, sa / (sa - sb));
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace handrig::mesh_internal
