#include "handrig/eval/finger_separation.h"

#include <cmath>
#include <limits>

#include "handrig/core/error.h"
#include "handrig/geometry/raycast.h"

namespace handrig {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kDigitNames[kNumDigits] = {"thumb", "index", "middle", "ring", "pinky"};

// The point at fraction t of the arc length of a digit's chain (base joint .. tip).
Eigen::Vector3d PointAlongDigit(const std::array<Eigen::Vector3d, kNumHandJoints>& joints,
                                int digit, double t) {
  const int first = digit == 0 ? 1 : 0;  // the thumb's chain starts at its MCP, as the fingers'
  double total = 0;
  for (int k = first; k < 3; ++k)
    total += (joints[DigitJoint(digit, k + 1)] - joints[DigitJoint(digit, k)]).norm();
  double left = t * total;
  for (int k = first; k < 3; ++k) {
    const Eigen::Vector3d& a = joints[DigitJoint(digit, k)];
    const Eigen::Vector3d& b = joints[DigitJoint(digit, k + 1)];
    const double length = (b - a).norm();
    if (left <= length || k == 2) return a + (b - a) * std::min(1.0, left / length);
    left -= length;
  }
  return joints[DigitJoint(digit, 3)];
}

bool Inside(const RayCaster& caster, const Eigen::Vector3d& point) {
  // Axis directions, tilted a little so that rays do not run along grid-aligned edges.
  static const Eigen::Vector3f kDirections[6] = {Eigen::Vector3f(1, 0.013f, 0.021f).normalized(),
                                                 Eigen::Vector3f(-1, 0.017f, -0.011f).normalized(),
                                                 Eigen::Vector3f(0.019f, 1, 0.012f).normalized(),
                                                 Eigen::Vector3f(-0.014f, -1, 0.018f).normalized(),
                                                 Eigen::Vector3f(0.011f, 0.016f, 1).normalized(),
                                                 Eigen::Vector3f(0.015f, -0.012f, -1).normalized()};
  int back_faces = 0;
  for (const Eigen::Vector3f& direction : kDirections) {
    Ray ray;
    ray.origin = point.cast<float>();
    ray.direction = direction;
    const RayHit hit = caster.Intersect(ray);
    back_faces += hit.hit() && hit.normal.dot(direction) > 0;
  }
  return back_faces >= 4;
}

// The width of the gap at `point` (outside the mesh) along `direction`: the distances to the
// first surface either way; infinite when a ray meets none (the gap is open that way).
double GapWidth(const RayCaster& caster, const Eigen::Vector3d& point,
                const Eigen::Vector3d& direction) {
  double width = 0;
  for (const double sign : {1.0, -1.0}) {
    Ray ray;
    ray.origin = point.cast<float>();
    ray.direction = (sign * direction).cast<float>();
    const RayHit hit = caster.Intersect(ray);
    if (!hit.hit()) return std::numeric_limits<double>::infinity();
    width += hit.distance;
  }
  return width;
}

// NaN without samples.
double Fraction(int part, int whole) { return whole > 0 ? double(part) / whole : kNaN; }

}  // namespace

FingerSeparation CompareFingerSeparation(const TriangleMesh& rec, const TriangleMesh& gt,
                                         const std::array<Eigen::Vector3d, kNumHandJoints>& joints,
                                         int num_samples, double min_gap_width) {
  HR_CHECK(num_samples > 0, "num_samples must be positive");
  HR_CHECK(min_gap_width >= 0, "min_gap_width must not be negative");
  const RayCaster rec_caster(rec.vertices, rec.faces), gt_caster(gt.vertices, gt.faces);
  FingerSeparation s;
  s.finger_separated.fill(kNaN);
  s.min_separated = s.min_separated_wide = kNaN;
  s.min_gap_width = min_gap_width;
  for (int pair = 0; pair < kNumDigitPairs; ++pair) {
    int separated = 0, separated_wide = 0;
    for (int i = 1; i <= num_samples; ++i) {
      const double t = static_cast<double>(i) / num_samples;
      const Eigen::Vector3d a = PointAlongDigit(joints, pair, t);
      const Eigen::Vector3d b = PointAlongDigit(joints, pair + 1, t);
      const Eigen::Vector3d mid = 0.5 * (a + b);
      if (Inside(gt_caster, mid)) continue;
      ++s.gap_samples[pair];
      const bool apart = !Inside(rec_caster, mid);
      separated += apart;
      if (GapWidth(gt_caster, mid, (b - a).normalized()) >= min_gap_width) {
        ++s.wide_gap_samples[pair];
        separated_wide += apart;
      }
    }
    s.separated[pair] = Fraction(separated, s.gap_samples[pair]);
    s.separated_wide[pair] = Fraction(separated_wide, s.wide_gap_samples[pair]);
    // fmin ignores the NaN of "not yet known".
    s.min_separated_wide = std::fmin(s.min_separated_wide, s.separated_wide[pair]);
    if (std::isnan(s.separated[pair])) continue;
    for (int digit : {pair, pair + 1})
      s.finger_separated[digit] = std::fmin(s.finger_separated[digit], s.separated[pair]);
    s.min_separated = std::fmin(s.min_separated, s.separated[pair]);
  }
  return s;
}

nlohmann::json ToJson(const FingerSeparation& s) {
  auto number = [](double x) { return std::isnan(x) ? nlohmann::json() : nlohmann::json(x); };
  nlohmann::json pairs = nlohmann::json::array();
  for (int pair = 0; pair < kNumDigitPairs; ++pair)
    pairs.push_back({{"digits", {kDigitNames[pair], kDigitNames[pair + 1]}},
                     {"gap_samples", s.gap_samples[pair]},
                     {"separated", number(s.separated[pair])},
                     {"wide_gap_samples", s.wide_gap_samples[pair]},
                     {"separated_wide", number(s.separated_wide[pair])}});
  nlohmann::json fingers = nlohmann::json::array();
  for (double f : s.finger_separated) fingers.push_back(number(f));
  return {{"pairs", pairs},
          {"finger_separated", fingers},
          {"min_separated", number(s.min_separated)},
          {"min_separated_wide", number(s.min_separated_wide)},
          {"min_gap_width", s.min_gap_width}};
}

}  // namespace handrig
