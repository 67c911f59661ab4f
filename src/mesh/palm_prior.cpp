#include "palm_prior.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "handrig/core/error.h"
#include "handrig/core/hand_joints.h"
#include "handrig/core/median.h"
#include "handrig/geometry/segment_distance.h"

namespace handrig::mesh_internal {
namespace {

constexpr int kWindow = 2;            // cells each side: a 5 x 5 window
constexpr int kMinWindowCells = 5;    // cells with samples for an anchor
constexpr double kWristGrowth = 0.5;  // T grows by this share of itself from the MCPs to the wrist
// Outside the palm's polygon T grows by the distance to it (a 45 degree chamfer, not a wall: the
// palm's edges are round); toward a digit's footprint, from twice the clearance in, by twice the
// distance (so by 4 clearances, ~45 mm, on the digit's line: nothing there is carved).
constexpr double kEdgeSlope = 1.0, kFootprintSlope = 2.0;
constexpr double kGridMargin = 0.5;  // the height map reaches this share of the span beyond

// Distance to the polygon's boundary.
double DistanceToPolygon(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& polygon) {
  double d = std::numeric_limits<double>::infinity();
  for (size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++)
    d = std::min(d, SegmentDistance(p, polygon[j], polygon[i]));
  return d;
}

// Even-odd rule.
bool InPolygon(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& polygon) {
  bool inside = false;
  for (size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
    const Eigen::Vector2d &a = polygon[i], &b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

// The digits' outer bones: thumb MCP-IP, IP-TIP; fingers PIP-DIP, DIP-TIP.
std::vector<std::pair<int, int>> OuterBones() {
  std::vector<std::pair<int, int>> bones;
  for (int digit = 0; digit < kNumDigits; ++digit)
    for (int k = 1; k < 3; ++k) bones.push_back({DigitJoint(digit, k), DigitJoint(digit, k + 1)});
  return bones;
}

}  // namespace

PalmPrior::PalmPrior(const std::vector<std::optional<Eigen::Vector3d>>& joints,
                     const std::vector<Eigen::Vector3d>& samples, const PalmParams& params) {
  HR_CHECK(params.cell > 0 && params.max_thickness > 0 && params.finger_clearance >= 0);
  if (joints.size() != static_cast<size_t>(kNumHandJoints)) {
    skipped_ = "no joints";
    return;
  }
  const int palm_joints[] = {kWristJoint, DigitJoint(1, 0), DigitJoint(2, 0), DigitJoint(3, 0),
                             DigitJoint(4, 0)};
  for (int j : palm_joints)
    if (!joints[j]) {
      skipped_ = "the wrist or a finger MCP was not detected";
      return;
    }
  const Eigen::Vector3d wrist = *joints[kWristJoint], index = *joints[DigitJoint(1, 0)];
  const Eigen::Vector3d middle = *joints[DigitJoint(2, 0)], pinky = *joints[DigitJoint(4, 0)];
  const double span = (index - pinky).norm();
  const Eigen::Vector3d normal = (index - wrist).cross(pinky - wrist);
  if (!(span > 0) || !(normal.norm() > 0)) {
    skipped_ = "the wrist and the MCPs do not span a plane";
    return;
  }
  origin_ = wrist;
  n_ = normal.normalized();
  e1_ = (middle - wrist) - n_.dot(middle - wrist) * n_;
  if (!(e1_.norm() > 0)) {
    skipped_ = "the wrist and the MCPs do not span a plane";
    return;
  }
  e1_.normalize();
  e2_ = n_.cross(e1_);
  thickness_ = params.max_thickness * span;
  cell_ = params.cell;

  std::vector<Eigen::Vector2d> polygon;
  for (int j : palm_joints) polygon.push_back(InPlane(*joints[j]));
  mcp_reach_ = 0;
  for (size_t i = 1; i < polygon.size(); ++i) mcp_reach_ += polygon[i].x() / 4;
  if (!(mcp_reach_ > 0)) {
    skipped_ = "the MCPs do not lie distal of the wrist";
    return;
  }
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> footprints;
  for (const auto& [a, b] : OuterBones())
    if (joints[a] && joints[b]) footprints.push_back({InPlane(*joints[a]), InPlane(*joints[b])});
  const double clearance = params.finger_clearance * span;

  // The grid covers the polygon, the margin and a window more.
  Eigen::AlignedBox2d box;
  for (const Eigen::Vector2d& q : polygon) box.extend(q);
  box.min().array() -= kGridMargin * span;
  box.max().array() += kGridMargin * span;
  grid_origin_ = box.min().array() - (kWindow + 1) * cell_;
  nx_ = static_cast<int>(std::ceil(box.sizes().x() / cell_)) + 2 * kWindow + 3;
  ny_ = static_cast<int>(std::ceil(box.sizes().y() / cell_)) + 2 * kWindow + 3;
  constexpr float kNone = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> cell_top(size_t(nx_) * ny_, kNone), cell_bottom(size_t(nx_) * ny_, kNone);
  for (const Eigen::Vector3d& p : samples) {
    int i, j;
    if (!CellOf(InPlane(p), &i, &j)) continue;
    const float h = static_cast<float>(n_.dot(p - origin_));
    const size_t c = size_t(j) * nx_ + i;
    cell_top[c] = std::isnan(cell_top[c]) ? h : std::max(cell_top[c], h);
    cell_bottom[c] = std::isnan(cell_bottom[c]) ? h : std::min(cell_bottom[c], h);
  }

  anchors_.assign(size_t(nx_) * ny_, {});
  std::vector<float> tops, bottoms;
  size_t seen_windows = 0;
  for (int j = kWindow; j < ny_ - kWindow; ++j)
    for (int i = kWindow; i < nx_ - kWindow; ++i) {
      const Eigen::Vector2d centre = grid_origin_ + cell_ * Eigen::Vector2d(i + 0.5, j + 0.5);
      double slack =
          InPolygon(centre, polygon) ? 0 : kEdgeSlope * DistanceToPolygon(centre, polygon);
      for (const auto& [a, b] : footprints)
        slack = std::max(slack, kFootprintSlope * (2 * clearance - SegmentDistance(centre, a, b)));
      const double thickness = ThicknessAt(centre) + slack;
      tops.clear();
      bottoms.clear();
      for (int dj = -kWindow; dj <= kWindow; ++dj)
        for (int di = -kWindow; di <= kWindow; ++di) {
          const size_t c = size_t(j + dj) * nx_ + (i + di);
          if (std::isnan(cell_top[c])) continue;
          tops.push_back(cell_top[c]);
          bottoms.push_back(cell_bottom[c]);
        }
      if (tops.size() < static_cast<size_t>(kMinWindowCells)) continue;
      ++seen_windows;
      const double extent = *std::max_element(tops.begin(), tops.end()) -
                            *std::min_element(bottoms.begin(), bottoms.end());
      if (extent >= thickness) continue;
      Anchor& a = anchors_[size_t(j) * nx_ + i];
      a.top = UpperMedian(tops, 0.0f);
      a.bottom = UpperMedian(bottoms, 0.0f);
      a.thickness = static_cast<float>(thickness);
      a.valid = true;
      ++anchored_cells_;
    }
  if (seen_windows == 0)
    skipped_ = "no samples over the palm";
  else if (anchored_cells_ == 0)
    skipped_ = "the samples over the palm are all farther apart than the thickness bound";
}

bool PalmPrior::CellOf(const Eigen::Vector2d& q, int* i, int* j) const {
  const Eigen::Vector2d g = (q - grid_origin_) / cell_;
  if (!(g.x() >= 0 && g.y() >= 0 && g.x() < nx_ && g.y() < ny_)) return false;  // NaN too
  *i = static_cast<int>(g.x());
  *j = static_cast<int>(g.y());
  return true;
}

Eigen::Vector2d PalmPrior::InPlane(const Eigen::Vector3d& p) const {
  return {e1_.dot(p - origin_), e2_.dot(p - origin_)};
}

double PalmPrior::ThicknessAt(const Eigen::Vector2d& q) const {
  const double toward_wrist = std::clamp(1 - q.x() / mcp_reach_, 0.0, 1.0);
  return thickness_ * (1 + kWristGrowth * toward_wrist);
}

std::optional<PalmPrior::Anchor> PalmPrior::AnchorAt(const Eigen::Vector2d& q) const {
  int i, j;
  if (!CellOf(q, &i, &j)) return std::nullopt;
  const Eigen::Vector2d g = (q - grid_origin_) / cell_;
  const Anchor& own = anchors_[size_t(j) * nx_ + i];
  if (!own.valid) return std::nullopt;
  // Bilinear between the four nearest cell centres when all are anchored (no steps of a cell
  // along the chamfers), else the own cell's.
  const double fx = g.x() - 0.5, fy = g.y() - 0.5;
  const int i0 = static_cast<int>(std::floor(fx)), j0 = static_cast<int>(std::floor(fy));
  if (i0 < 0 || j0 < 0 || i0 + 1 >= nx_ || j0 + 1 >= ny_) return own;
  const double u = fx - i0, v = fy - j0;
  Anchor mixed;
  mixed.valid = true;
  for (int dj = 0; dj < 2; ++dj)
    for (int di = 0; di < 2; ++di) {
      const Anchor& c = anchors_[size_t(j0 + dj) * nx_ + (i0 + di)];
      if (!c.valid) return own;
      const float w = static_cast<float>((di ? u : 1 - u) * (dj ? v : 1 - v));
      mixed.top += w * c.top;
      mixed.bottom += w * c.bottom;
      mixed.thickness += w * c.thickness;
    }
  return mixed;
}

double PalmPrior::SignedDistance(const Eigen::Vector3d& p) const {
  if (!used()) return kNotCarved;
  const Eigen::Vector2d q = InPlane(p);
  const std::optional<Anchor> a = AnchorAt(q);
  if (!a) return kNotCarved;
  const double h = n_.dot(p - origin_);
  return std::max((a->top - a->thickness) - h, h - (a->bottom + a->thickness));
}

}  // namespace handrig::mesh_internal
