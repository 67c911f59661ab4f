#include "handrig/synth/hand_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "handrig/core/error.h"
#include "handrig/core/options.h"

namespace handrig {

namespace {

// Blend widths of the smooth unions, mm.
constexpr double kDigitBlendMm = 2.0;     // phalanges and knuckles of one digit
constexpr double kPalmBlendMm = 10.0;     // metacarpals, eminences, palm body
constexpr double kForearmBlendMm = 14.0;  // forearm into the palm
constexpr double kFingerWebMm = 7.0;      // fingers into the palm
constexpr double kThumbWebMm = 9.0;       // thumb phalanges into the palm
// Forearm stub: elliptic cross-section (thickness / width), radii at the wrist and the cut, mm.
constexpr double kForearmAspect = 0.64;
constexpr double kWristHalfWidthMm = 28.0;
constexpr double kForearmHalfWidthMm = 32.0;
constexpr double kForearmCutMm = 65.0;  // proximal end, distance from the wrist joint
constexpr double kMarginMm = 4.0;       // around the surface in Bounds()

double Sign(double x) { return x > 0 ? 1 : (x < 0 ? -1 : 0); }

Eigen::AlignedBox3d ConeBox(const HandSurface::RoundCone& c) {
  Eigen::AlignedBox3d box;
  box.extend(c.a - Eigen::Vector3d::Constant(c.ra)).extend(c.a + Eigen::Vector3d::Constant(c.ra));
  box.extend(c.b - Eigen::Vector3d::Constant(c.rb)).extend(c.b + Eigen::Vector3d::Constant(c.rb));
  return box;
}

}  // namespace

double SmoothMin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

// Exact distance to the convex hull of two spheres (I. Quilez, "distance functions", round cone).
double RoundConeDistance(const Eigen::Vector3d& p, const HandSurface::RoundCone& cone) {
  const Eigen::Vector3d ba = cone.b - cone.a;
  const double l2 = ba.squaredNorm();
  const double rr = cone.ra - cone.rb;
  const double a2 = l2 - rr * rr;
  const double il2 = 1.0 / l2;
  const Eigen::Vector3d pa = p - cone.a;
  const double y = pa.dot(ba);
  const double z = y - l2;
  const double x2 = (pa * l2 - ba * y).squaredNorm();
  const double y2 = y * y * l2;
  const double z2 = z * z * l2;
  const double k = Sign(rr) * rr * rr * x2;
  if (Sign(z) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - cone.rb;
  if (Sign(y) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - cone.ra;
  return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - cone.ra;
}

// Quilez's gradient-normalised approximation; exact on the surface.
double EllipsoidDistance(const Eigen::Vector3d& p, const HandSurface::Ellipsoid& e) {
  const Eigen::Vector3d q = e.axes.transpose() * (p - e.centre);
  const double k0 = q.cwiseQuotient(e.radii).norm();
  const double k1 = q.cwiseQuotient(e.radii.cwiseProduct(e.radii)).norm();
  if (k1 < 1e-12) return -e.radii.minCoeff();
  return k0 * (k0 - 1) / k1;
}

double HandSurface::Digit::Distance(const Eigen::Vector3d& p) const {
  double d = RoundConeDistance(p, segments[0]);
  for (int s = 1; s < 3; ++s) d = SmoothMin(d, RoundConeDistance(p, segments[s]), kDigitBlendMm);
  for (const Eigen::Vector4d& knuckle : knuckles)
    d = SmoothMin(d, (p - knuckle.head<3>()).norm() - knuckle.w(), kDigitBlendMm);
  return d;
}

HandSurface::HandSurface(const HandSkeleton& skeleton) {
  const auto& j = skeleton.joints;
  // Metacarpals from a narrow carpal base to the knuckle heads.
  for (int digit = 1; digit < kNumDigits; ++digit) {
    const Eigen::Vector3d mcp = j[DigitJoint(digit, 0)];
    const double head = kDigitAnatomy[digit].surface_radius[0] + 1.0;
    palm_cones_.push_back(
        {Eigen::Vector3d(0.45 * mcp.x(), 16, -4), mcp, digit == 4 ? 10.0 : 11.0, head});
  }
  const Eigen::Vector3d cmc = j[DigitJoint(0, 0)], thumb_mcp = j[DigitJoint(0, 1)];
  palm_cones_.push_back({cmc, thumb_mcp, 11.5, kDigitAnatomy[0].surface_radius[1] + 0.5});
  // Palm body, the pad under the knuckles, hypothenar and thenar eminences.
  const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
  palm_ellipsoids_.push_back({{3, 48, -6}, identity, {34, 34, 12.5}});
  palm_ellipsoids_.push_back({{4, 68, -10.5}, identity, {34, 11, 8}});
  palm_ellipsoids_.push_back({{24, 30, -9}, identity, {12, 24, 10}});
  const Eigen::Vector3d thumb_axis = (thumb_mcp - cmc).normalized();
  const Eigen::Vector3d side = Eigen::Vector3d::UnitZ().cross(thumb_axis).normalized();
  Eigen::Matrix3d thenar_axes;
  thenar_axes << thumb_axis, side, thumb_axis.cross(side);
  palm_ellipsoids_.push_back(
      {cmc + 0.45 * (thumb_mcp - cmc) + Eigen::Vector3d(7, 0, 1.0), thenar_axes, {22, 14, 10}});
  forearm_ = {{0, 6, 0}, {0, -kForearmCutMm - 25, 0}, kWristHalfWidthMm, kForearmHalfWidthMm};

  for (int digit = 0; digit < kNumDigits; ++digit) {
    const DigitAnatomy& anatomy = kDigitAnatomy[digit];
    Digit& d = digits_[digit];
    const Eigen::Vector3d p[4] = {j[DigitJoint(digit, 0)], j[DigitJoint(digit, 1)],
                                  j[DigitJoint(digit, 2)], j[DigitJoint(digit, 3)]};
    const double* r = anatomy.surface_radius;
    // The thumb's first segment (metacarpal) is part of the palm; start its digit at the MCP.
    const int first = digit == 0 ? 1 : 0;
    const Eigen::Vector3d tip_dir = (p[3] - p[2]).normalized();
    const Eigen::Vector3d tip_centre = p[3] - (r[3] - kTipInsetMm) * tip_dir;
    d.segments[0] = {p[first], p[first + 1], r[first], r[first + 1]};
    d.segments[1] = {p[1], p[2], r[1], r[2]};
    d.segments[2] = {p[2], tip_centre, r[2], r[3]};
    if (digit == 0) d.segments[0] = d.segments[1];
    d.knuckles[0] = {p[1].x(), p[1].y(), p[1].z(), r[1] + 0.7};
    d.knuckles[1] = {p[2].x(), p[2].y(), p[2].z(), r[2] + 0.5};
    Eigen::AlignedBox3d box;
    for (const RoundCone& c : d.segments) box.extend(ConeBox(c));
    d.bound_centre = box.center();
    d.bound_radius = 0.5 * box.diagonal().norm() + 1.0;
    bounds_.extend(box);
  }
  for (const RoundCone& c : palm_cones_) bounds_.extend(ConeBox(c));
  for (const Ellipsoid& e : palm_ellipsoids_) {
    bounds_.extend(e.centre + Eigen::Vector3d::Constant(e.radii.maxCoeff()));
    bounds_.extend(e.centre - Eigen::Vector3d::Constant(e.radii.maxCoeff()));
  }
  const double forearm_z = kForearmAspect * kForearmHalfWidthMm;
  bounds_.extend(Eigen::Vector3d(-kForearmHalfWidthMm, -kForearmCutMm, -forearm_z));
  bounds_.extend(Eigen::Vector3d(kForearmHalfWidthMm, 0, forearm_z));
  bounds_.min() -= Eigen::Vector3d::Constant(kMarginMm);
  bounds_.max() += Eigen::Vector3d::Constant(kMarginMm);
}

double HandSurface::PalmDistance(const Eigen::Vector3d& p) const {
  double d = RoundConeDistance(p, palm_cones_[0]);
  for (size_t i = 1; i < palm_cones_.size(); ++i)
    d = SmoothMin(d, RoundConeDistance(p, palm_cones_[i]), kPalmBlendMm);
  for (const Ellipsoid& e : palm_ellipsoids_)
    d = SmoothMin(d, EllipsoidDistance(p, e), kPalmBlendMm);
  // The forearm is a round cone in a space where the cross-section is circular; scaling the
  // distance back by the aspect keeps it a lower bound of the true distance.
  const Eigen::Vector3d stretched(p.x(), p.y(), p.z() / kForearmAspect);
  const double forearm =
      std::max(kForearmAspect * RoundConeDistance(stretched, forearm_), -(p.y() + kForearmCutMm));
  return SmoothMin(d, forearm, kForearmBlendMm);
}

double HandSurface::Distance(const Eigen::Vector3d& p) const {
  const double palm = PalmDistance(p);
  double d = palm;
  for (int digit = 0; digit < kNumDigits; ++digit) {
    const Digit& g = digits_[digit];
    const double web = digit == 0 ? kThumbWebMm : kFingerWebMm;
    // A digit changes smin(palm, digit) only where it is closer than palm + web.
    if ((p - g.bound_centre).norm() - g.bound_radius >= palm + web) continue;
    d = std::min(d, SmoothMin(palm, g.Distance(p), web));
  }
  return d;
}

Eigen::AlignedBox3d HandSurface::Bounds() const { return bounds_; }

namespace {

void CheckHandOptions(const HandOptions& options) {
  Require(options.scale >= 0.3 && options.scale <= 3, "hand_scale", "must be in [0.3, 3]");
  Require(options.voxel_mm >= 0.2 && options.voxel_mm <= 5, "mesh_voxel_mm", "must be in [0.2, 5]");
  Require(options.table_gap_mm >= 0 && options.table_gap_mm <= 50, "table_gap_mm",
          "must be in [0, 50]");
}

double JointRadiusMm(int joint) {
  if (joint == kWristJoint) return 0;
  return kDigitAnatomy[(joint - 1) / 4].surface_radius[(joint - 1) % 4];
}

}  // namespace

HandModel BuildHand(const HandOptions& options) {
  CheckHandOptions(options);
  const HandSkeleton skeleton = BuildSkeleton(options.pose);
  const HandSurface surface(skeleton);
  TriangleMesh mesh = MarchingCubes([&](const Eigen::Vector3d& p) { return surface.Distance(p); },
                                    surface.Bounds(), options.voxel_mm / options.scale);
  HandModel hand;
  hand.pose = options.pose;
  hand.side = options.side;
  hand.scale = options.scale;
  hand.metres_per_hand_mm = 1e-3 * options.scale;
  float min_z = std::numeric_limits<float>::infinity();
  for (const Eigen::Vector3f& v : mesh.vertices) min_z = std::min(min_z, v.z());
  hand.offset = {0, 0, 1e-3 * options.table_gap_mm - hand.metres_per_hand_mm * min_z};
  const double mirror = options.side == Handedness::kLeft ? -1 : 1;
  auto to_world = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
    return Eigen::Vector3d(mirror * p.x(), p.y(), p.z()) * hand.metres_per_hand_mm + hand.offset;
  };
  for (int i = 0; i < kNumHandJoints; ++i) {
    hand.joints[i] = to_world(skeleton.joints[i]);
    hand.dorsal[i] = {mirror * skeleton.dorsal[i].x(), skeleton.dorsal[i].y(),
                      skeleton.dorsal[i].z()};
    hand.radius[i] = JointRadiusMm(i) * hand.metres_per_hand_mm;
  }
  for (Eigen::Vector3f& v : mesh.vertices) v = to_world(v.cast<double>()).cast<float>();
  for (Eigen::Vector3f& n : mesh.normals) n.x() *= static_cast<float>(mirror);
  if (mirror < 0)
    for (Eigen::Vector3i& f : mesh.faces) std::swap(f[1], f[2]);  // keep counter-clockwise outward
  hand.mesh = std::move(mesh);
  return hand;
}

}  // namespace handrig
