#include "tube_prior.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "handrig/core/hand_joints.h"
#include "handrig/geometry/segment_distance.h"

namespace handrig::mesh_internal {
namespace {

// The circle through three points; false when they are (nearly) collinear.
bool CircleThrough(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                   Eigen::Vector2d* centre, double* radius) {
  const double d =
      2 * (a.x() * (b.y() - c.y()) + b.x() * (c.y() - a.y()) + c.x() * (a.y() - b.y()));
  if (std::abs(d) < 1e-18) return false;
  const double a2 = a.squaredNorm(), b2 = b.squaredNorm(), c2 = c.squaredNorm();
  *centre = {(a2 * (b.y() - c.y()) + b2 * (c.y() - a.y()) + c2 * (a.y() - b.y())) / d,
             (a2 * (c.x() - b.x()) + b2 * (a.x() - c.x()) + c2 * (b.x() - a.x())) / d};
  *radius = (a - *centre).norm();
  return true;
}

// The arc (degrees) the directions cover: 360 less the largest gap between sorted angles.
double CoveredArcDeg(std::vector<double> angles) {
  if (angles.size() < 2) return 0;
  std::sort(angles.begin(), angles.end());
  double gap = angles.front() + 2 * M_PI - angles.back();
  for (size_t i = 1; i < angles.size(); ++i) gap = std::max(gap, angles[i] - angles[i - 1]);
  return (2 * M_PI - gap) * 180 / M_PI;
}

// The distal bones are fitted on their proximal part only: the fingertip's cap (about a radius
// before the TIP joint) narrows the tube and would tilt the fitted axis into it.
constexpr double kTipFit = 0.6;

const char* kDigitNames[kNumDigits] = {"thumb", "index", "middle", "ring", "pinky"};
const char* kFingerJointNames[4] = {"MCP", "PIP", "DIP", "TIP"};
const char* kThumbJointNames[4] = {"CMC", "MCP", "IP", "TIP"};

}  // namespace

bool FitMovingCircle(const std::vector<Eigen::Vector2d>& q, const std::vector<double>& t,
                     const TubeParams& params, CircleFit* fit) {
  const size_t n = q.size();
  if (n < 3) return false;
  // RANSAC with a fixed centre (the start; the centre's motion along the bone is refined below).
  std::mt19937 rng(12345);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  Eigen::Vector2d best_centre = Eigen::Vector2d::Zero();
  double best_radius = 0;
  size_t best_count = 0;
  for (int it = 0; it < 300; ++it) {
    const size_t i = pick(rng), j = pick(rng), k = pick(rng);
    if (i == j || j == k || i == k) continue;
    Eigen::Vector2d c;
    double r;
    if (!CircleThrough(q[i], q[j], q[k], &c, &r)) continue;
    if (r < params.min_radius || r > params.max_radius) continue;
    size_t count = 0;
    for (const auto& p : q) count += std::abs((p - c).norm() - r) < params.inlier;
    if (count > best_count) {
      best_count = count;
      best_centre = c;
      best_radius = r;
    }
  }
  if (best_count < 3) return false;
  // Gauss-Newton on (c0, c1, r) of r_i = |q_i - c0 - c1 t_i| - r, Huber weights (k = inlier / 2),
  // points beyond 3 inlier distances left out.
  Eigen::Matrix<double, 5, 1> x;
  x << best_centre.x(), best_centre.y(), 0, 0, best_radius;
  const double huber = 0.5 * params.inlier;
  for (int iter = 0; iter < 20; ++iter) {
    Eigen::Matrix<double, 5, 5> jtj = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> jtr = Eigen::Matrix<double, 5, 1>::Zero();
    double weights = 0;
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d c = x.head<2>() + t[i] * x.segment<2>(2);
      const Eigen::Vector2d d = q[i] - c;
      const double rho = d.norm();
      if (rho < 1e-12) continue;
      const double res = rho - x[4];
      if (std::abs(res) > 3 * params.inlier) continue;
      const double w = std::abs(res) <= huber ? 1.0 : huber / std::abs(res);
      const Eigen::Vector2d dir = d / rho;
      Eigen::Matrix<double, 5, 1> jac;
      jac << -dir.x(), -dir.y(), -dir.x() * t[i], -dir.y() * t[i], -1;
      jtj += w * jac * jac.transpose();
      jtr += w * jac * res;
      weights += w;
    }
    if (weights < 3) return false;
    // A weak prior on a still centre keeps c1 defined when the samples cover little length.
    jtj.block<2, 2>(2, 2) += 1e-3 * weights * Eigen::Matrix2d::Identity();
    const Eigen::Matrix<double, 5, 1> step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) return false;
    x += step;
    if (step.norm() < 1e-9 * (1 + x.norm())) break;
  }
  fit->c0 = x.head<2>();
  fit->c1 = x.segment<2>(2);
  fit->radius = x[4];
  std::vector<double> angles;
  double sum2 = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d d = q[i] - fit->c0 - t[i] * fit->c1;
    const double res = d.norm() - fit->radius;
    if (std::abs(res) >= params.inlier) continue;
    sum2 += res * res;
    angles.push_back(std::atan2(d.y(), d.x()));
  }
  fit->inliers = angles.size();
  fit->rms = angles.empty() ? 0 : std::sqrt(sum2 / angles.size());
  fit->arc_deg = CoveredArcDeg(angles);
  return true;
}

TubePrior::TubePrior(const std::vector<std::optional<Eigen::Vector3d>>& joints,
                     const std::vector<Eigen::Vector3d>& samples,
                     const std::vector<Eigen::Vector3d>& normals, const TubeParams& params)
    : params_(params) {
  if (joints.size() != static_cast<size_t>(kNumHandJoints)) return;
  auto add_part = [&](int i, int j) {
    if (joints[i] && joints[j]) parts_.push_back({*joints[i], *joints[j], -1});
  };
  for (int d = 0; d < kNumDigits; ++d) add_part(kWristJoint, DigitJoint(d, 0));
  for (int d = 1; d + 1 < kNumDigits; ++d) add_part(DigitJoint(d, 0), DigitJoint(d + 1, 0));
  std::vector<int> bone_part;  // per fits_ entry: its index in parts_
  for (int d = 0; d < kNumDigits; ++d)
    for (int k = 0; k < 3; ++k) {
      const int i = DigitJoint(d, k), j = DigitJoint(d, k + 1);
      if (!joints[i] || !joints[j]) continue;
      parts_.push_back({*joints[i], *joints[j], -1});
      if (d == 0 && k == 0) continue;  // the thumb's CMC-MCP: the thenar, palm
      const char* const* names = d == 0 ? kThumbJointNames : kFingerJointNames;
      TubeFit f;
      f.digit = d;
      f.bone = d == 0 ? k - 1 : k;
      f.name = std::string(kDigitNames[d]) + " " + names[k] + "-" + names[k + 1];
      f.a = *joints[i];
      f.length = (*joints[j] - *joints[i]).norm();
      if (f.length < 1e-9) continue;
      f.u = (*joints[j] - *joints[i]) / f.length;
      f.e1 = f.u.unitOrthogonal();
      f.e2 = f.u.cross(f.e1);
      fits_.push_back(f);
      bone_part.push_back(static_cast<int>(parts_.size() - 1));
    }
  for (size_t b = 0; b < fits_.size(); ++b) {
    TubeFit& f = fits_[b];
    const Segment& own = parts_[bone_part[b]];
    std::vector<Eigen::Vector2d> q;
    std::vector<double> t;
    std::vector<size_t> index;
    for (size_t s = 0; s < samples.size(); ++s) {
      const Eigen::Vector3d x = samples[s] - f.a;
      const double along = x.dot(f.u) / f.length;
      if (along < 0 || along > (f.bone == 2 || (f.digit == 0 && f.bone == 1) ? kTipFit : 1))
        continue;
      const Eigen::Vector2d proj(f.e1.dot(x), f.e2.dot(x));
      if (proj.norm() > params.search_radius) continue;
      const double mine = SegmentDistance(samples[s], own.a, own.b);
      bool nearest = true;
      for (size_t p = 0; p < parts_.size() && nearest; ++p)
        if (static_cast<int>(p) != bone_part[b] &&
            SegmentDistance(samples[s], parts_[p].a, parts_[p].b) < mine)
          nearest = false;
      if (!nearest) continue;
      q.push_back(proj);
      t.push_back(along);
      index.push_back(s);
    }
    f.samples = q.size();
    if (q.size() < static_cast<size_t>(params.min_samples)) {
      f.skipped = "too few samples";
      continue;
    }
    CircleFit c;
    if (!FitMovingCircle(q, t, params, &c)) {
      f.skipped = "no circle";
      continue;
    }
    f.c0 = c.c0;
    f.c1 = c.c1;
    f.radius = c.radius;
    f.inliers = c.inliers;
    f.rms = c.rms;
    f.arc_deg = c.arc_deg;
    // Outward normals: the samples must see the axis behind them.
    double outward = 0;
    size_t counted = 0;
    for (size_t i = 0; i < q.size(); ++i) {
      const Eigen::Vector2d d = q[i] - c.c0 - t[i] * c.c1;
      if (std::abs(d.norm() - c.radius) >= params.inlier || d.norm() < 1e-12) continue;
      const Eigen::Vector3d radial = (d.x() * f.e1 + d.y() * f.e2).normalized();
      outward += normals[index[i]].dot(radial);
      ++counted;
    }
    outward = counted ? outward / counted : 0;
    if (c.inliers < static_cast<size_t>(params.min_samples) || 2 * c.inliers < q.size())
      f.skipped = "too few inliers";
    else if (c.radius < params.min_radius || c.radius > params.max_radius)
      f.skipped = "implausible radius";
    else if (c.arc_deg < params.min_arc_deg)
      f.skipped = "arc too short";
    else if (c.rms > params.max_rms)
      f.skipped = "residual too high";
    else if (outward < 0.5)
      f.skipped = "normals not outward";
    if (f.skipped.empty()) {
      Segment& seg = parts_[bone_part[b]];
      seg.a = f.Axis(0);
      seg.b = f.Axis(1);
      seg.fit = static_cast<int>(b);
    }
  }
}

int TubePrior::num_used() const {
  return static_cast<int>(std::count_if(fits_.begin(), fits_.end(),
                                        [](const TubeFit& f) { return f.skipped.empty(); }));
}

int TubePrior::NearestPartFit(const Eigen::Vector3d& p) const {
  size_t nearest = 0;
  double nearest_distance = std::numeric_limits<double>::infinity();
  for (size_t s = 0; s < parts_.size(); ++s) {
    const double d = SegmentDistance(p, parts_[s].a, parts_[s].b);
    if (d < nearest_distance) {
      nearest_distance = d;
      nearest = s;
    }
  }
  return parts_[nearest].fit;
}

double TubePrior::SignedDistance(const Eigen::Vector3d& p) const {
  double best = kNotCarved;
  int digits = 0;  // bit per digit: one of its used tubes holds p in its slab
  for (size_t s = 0; s < parts_.size(); ++s) {
    const Segment& seg = parts_[s];
    if (seg.fit < 0) continue;
    const TubeFit& f = fits_[seg.fit];
    const double t = f.Along(p);
    if (t < 0 || t > 1) continue;
    const double d = f.AxisDistance(p, t) - f.radius - params_.margin;
    if (d <= 0) return kNotCarved;  // inside a tube (with its margin): never carved
    best = best == kNotCarved ? d : std::min(best, d);
    digits |= 1 << f.digit;
  }
  if (digits == 0) return kNotCarved;
  // The nearest part of the skeleton must be a used tube of one of those digits (near a joint
  // plane the next bone's end may be nearer than the bone whose slab holds p); near the palm or
  // an unfitted bone this prior says nothing. Between two fingers' tubes either may be the
  // nearest: both said outside.
  const int fit = NearestPartFit(p);
  return fit >= 0 && (digits >> fits_[fit].digit) & 1 ? best : kNotCarved;
}

double TubePrior::CleftDistance(const Eigen::Vector3d& p) const {
  // The interdigital webs reach about a third along the proximal phalanges (dorsally less):
  // nearer the knuckles the fingers are joined.
  constexpr double kWebFraction = 0.4;
  const double half_width = 0.5 * params_.cleft_width;
  if (half_width <= 0) return kNotCarved;
  // Per digit: p's distance to the surface of its nearest used tube whose slab holds p.
  std::array<double, 5> surface;
  surface.fill(std::numeric_limits<double>::infinity());
  for (const Segment& seg : parts_) {
    if (seg.fit < 0) continue;
    const TubeFit& f = fits_[seg.fit];
    const double t = f.Along(p);
    if (t < (f.bone == 0 ? kWebFraction : 0) || t > 1) continue;
    surface[f.digit] = std::min(surface[f.digit], f.AxisDistance(p, t) - f.radius);
  }
  int pair = -1;  // the first digit of the neighbouring pair whose cleft holds p
  double off_halfway = 0;
  for (int a = 1; a + 1 < 5; ++a) {
    const double sa = surface[a], sb = surface[a + 1];
    if (!std::isfinite(sa) || !std::isfinite(sb)) continue;
    // A wide gap (the tubes carve it), off the cleft, or deep inside both fingers where they cross.
    const double reach = params_.margin + half_width;
    if (std::max(sa, sb) > reach || std::min(sa, sb) < -reach) continue;
    const double off = 0.5 * std::abs(sa - sb);
    if (off < 2 * half_width && (pair < 0 || off < off_halfway)) {
      pair = a;
      off_halfway = off;
    }
  }
  if (pair < 0) return kNotCarved;
  const int fit = NearestPartFit(p);
  if (fit < 0 || (fits_[fit].digit != pair && fits_[fit].digit != pair + 1)) return kNotCarved;
  return half_width - off_halfway;
}

}  // namespace handrig::mesh_internal
