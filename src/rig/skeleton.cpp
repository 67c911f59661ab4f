// BuildRigSkeleton: missing joints, cross-section centring by ray casting, tips, metacarpals,
// frames, plausibility checks.
#include "handrig/rig/skeleton.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "handrig/core/error.h"
#include "handrig/geometry/hand_proportions.h"
#include "handrig/geometry/raycast.h"

namespace handrig {

namespace {

constexpr double kCarpusRatio = .072;  // wrist -> finger metacarpal base / hand length

const char* const kDigitNames[kNumRigDigits] = {"thumb", "index", "middle", "ring", "pinky"};

Eigen::Vector3d AnyPerpendicular(const Eigen::Vector3d& axis) {
  const Eigen::Vector3d helper =
      std::abs(axis.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return axis.cross(helper).normalized();
}

class MeshProbe {
 public:
  explicit MeshProbe(const TriangleMesh& mesh) : caster_(mesh.vertices, mesh.faces) {}

  RayHit First(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_near,
               double t_far) const {
    Ray ray;
    ray.origin = origin.cast<float>();
    ray.direction = dir.cast<float>();
    ray.t_near = static_cast<float>(t_near);
    ray.t_far = static_cast<float>(t_far);
    return caster_.Intersect(ray);
  }

  // Majority of three first hits leaving the surface (outward normals point along the ray).
  bool Inside(const Eigen::Vector3d& p) const {
    static const Eigen::Vector3d kDirs[3] = {Eigen::Vector3d(0.48, 0.6, 0.64).normalized(),
                                             Eigen::Vector3d(-0.7, 0.1, 0.7).normalized(),
                                             Eigen::Vector3d(0.3, -0.9, -0.3).normalized()};
    int exits = 0;
    for (const Eigen::Vector3d& d : kDirs) {
      const RayHit hit = First(p, d, 0, std::numeric_limits<double>::infinity());
      if (hit.hit() && hit.normal.cast<double>().dot(d) > 0) ++exits;
    }
    return exits >= 2;
  }

  // The inside interval of the line p + t u that contains p, or else the nearest one within
  // max_dist: its midpoint t and length.
  struct Chord {
    bool valid = false;
    double mid = 0, length = 0;
  };
  Chord ChordAlong(const Eigen::Vector3d& p, const Eigen::Vector3d& u, double max_dist) const {
    const RayHit fp = First(p, u, 0, max_dist), fm = First(p, -u, 0, max_dist);
    const bool exit_p = fp.hit() && fp.normal.cast<double>().dot(u) > 0;
    const bool exit_m = fm.hit() && fm.normal.cast<double>().dot(-u) > 0;
    if (exit_p && exit_m)
      return {true, (fp.distance - fm.distance) / 2.0, double(fp.distance) + fm.distance};
    if (exit_p || exit_m) return {};  // inconsistent (open mesh, or p on the surface)
    Chord best;
    double best_entry = max_dist;
    for (const double sign : {1.0, -1.0}) {
      const RayHit& entry = sign > 0 ? fp : fm;
      if (!entry.hit() || entry.distance >= best_entry) continue;
      const Eigen::Vector3d d = sign * u;
      const RayHit leave = First(p, d, entry.distance * (1 + 1e-5) + 1e-9, max_dist);
      if (!leave.hit() || leave.normal.cast<double>().dot(d) <= 0) continue;
      best_entry = entry.distance;
      best = {true, sign * (double(entry.distance) + leave.distance) / 2.0,
              double(leave.distance) - entry.distance};
    }
    return best;
  }

 private:
  RayCaster caster_;
};

struct CentringParams {
  int directions = 12;
  int iterations = 3;
  double max_dist = 0;          // chord search range, world units
  double tolerance = 0;         // stop when the step is smaller, world units
  double max_finger_width = 0;  // a wider chord across a finger spans a neighbour too
  double min_finger_width = 0;  // a narrower one cuts a sliver of the mesh
};

constexpr double kCosThicknessCone = 0.8;  // ~37 degrees around the dorsal direction

// Moves p to the centre of the mesh's cross-section perpendicular to `axis`: for chords through p
// in `directions` directions of the plane, the centre c satisfies (c - p) . u = chord midpoint
// (exact for a circle). Chords longer than 1.6 x the shortest (the palm's width at a knuckle, a
// neighbouring finger) are left out, so a joint in the palm is centred in its thickness only.
// With `thickness_only` (a unit vector), only chords within ~37 degrees of it count: joints in the
// palm (knuckles, thumb base) are centred between its front and back, not across its width.
std::optional<Eigen::Vector3d> CentreInCrossSection(
    const MeshProbe& probe, Eigen::Vector3d p, const Eigen::Vector3d& axis,
    const CentringParams& params, const std::optional<Eigen::Vector3d>& thickness_only = {}) {
  const Eigen::Vector3d u1 = AnyPerpendicular(axis), u2 = axis.cross(u1).normalized();
  bool measured = false;
  for (int it = 0; it < params.iterations; ++it) {
    std::vector<std::pair<Eigen::Vector2d, MeshProbe::Chord>> chords;
    double shortest = std::numeric_limits<double>::infinity();
    for (int k = 0; k < params.directions; ++k) {
      const double theta = M_PI * k / params.directions;
      const Eigen::Vector2d c(std::cos(theta), std::sin(theta));
      const Eigen::Vector3d u = c.x() * u1 + c.y() * u2;
      if (thickness_only && std::abs(u.dot(*thickness_only)) < kCosThicknessCone) continue;
      const MeshProbe::Chord chord = probe.ChordAlong(p, u, params.max_dist);
      if (!chord.valid) continue;
      chords.push_back({c, chord});
      shortest = std::min(shortest, chord.length);
    }
    if (chords.empty()) return std::nullopt;
    Eigen::Matrix2d a = 0.1 * Eigen::Matrix2d::Identity();  // keeps unmeasured directions still
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    for (const auto& [c, chord] : chords) {
      if (chord.length > 1.6 * shortest) continue;
      a += c * c.transpose();
      b += chord.mid * c;
    }
    Eigen::Vector3d step3 = [&] {
      const Eigen::Vector2d step = a.ldlt().solve(b);
      return Eigen::Vector3d(step.x() * u1 + step.y() * u2);
    }();
    // In the palm only the thickness is measured: the chords tilted up to 37 degrees from it
    // must not walk the joint across the palm's width.
    if (thickness_only) step3 = step3.dot(*thickness_only) * *thickness_only;
    p += step3;
    const Eigen::Vector3d& step = step3;
    measured = true;
    if (step.norm() < params.tolerance) break;
  }
  if (!measured) return std::nullopt;
  return p;
}

// The lateral offset from p, within a quarter of a finger's width either way (MediaPipe places
// joints across a finger within 1-3 mm; the groove to a neighbour is half a width away), of the
// highest point of the back of the fingers, where rays from inside along `dorsal` leave the mesh
// (less than a width away), refined by a parabola: touching fingers are one solid in the mesh, but
// the back of each finger is still a ridge over its axis. 0 when the highest point is at the end of
// the search (no ridge: a smoothed-over mesh, a slope).
double RidgeOffset(const MeshProbe& probe, const Eigen::Vector3d& p, const Eigen::Vector3d& lateral,
                   const Eigen::Vector3d& dorsal, double width, const CentringParams& params) {
  constexpr int kSteps = 6;  // each way
  const double spacing = 0.25 * width / kSteps;
  std::array<double, 2 * kSteps + 1> height;
  for (int k = -kSteps; k <= kSteps; ++k) {
    const RayHit back = probe.First(p + k * spacing * lateral, dorsal, 0, params.max_dist);
    const bool leaves =
        back.hit() && back.normal.cast<double>().dot(dorsal) > 0 && back.distance < width;
    height[k + kSteps] = leaves ? back.distance : -std::numeric_limits<double>::infinity();
  }
  const int best = std::max_element(height.begin(), height.end()) - height.begin();
  if (best == 0 || best == 2 * kSteps || !std::isfinite(height[best - 1]) ||
      !std::isfinite(height[best + 1]))
    return 0;
  const double h0 = height[best - 1], h1 = height[best], h2 = height[best + 1];
  const double curvature = h0 - 2 * h1 + h2;  // <= 0 at a maximum
  const double vertex = curvature < 0 ? 0.5 * (h0 - h2) / curvature : 0;
  return (best - kSteps + vertex) * spacing;
}

// Moves p to the centre of a finger's cross-section perpendicular to `axis` from the surfaces a
// capture sees: laterally, the midpoint of the chord across the finger's width; dorsally, half
// that width below the back of the finger (a finger's cross-section at a joint is about as deep
// as it is wide). A hand photographed on a table never shows its palmar side: there the mesh is
// the visual hull's or the table cut's guess and the full cross-section's centre sinks toward
// the palm (measured 3-5 mm on hand24). Fingers that touch (a fist, a curled hand's fingers side
// by side) are one solid in the mesh: a chord across them is wider than a finger. There the
// finger's width is `touching_width` (the spacing of the neighbour it touches; 0: unknown): the
// joint moves under the ridge of the finger's back near it (else keeps its detected lateral
// place) and to half that width below the back, and `*touches` is set; with no width it is not
// centred (nullopt).
std::optional<Eigen::Vector3d> CentreBelowDorsalSurface(const MeshProbe& probe, Eigen::Vector3d p,
                                                        const Eigen::Vector3d& axis,
                                                        const Eigen::Vector3d& dorsal_hint,
                                                        double touching_width,
                                                        const CentringParams& params,
                                                        bool* touches) {
  const Eigen::Vector3d dorsal = (dorsal_hint - dorsal_hint.dot(axis) * axis).normalized();
  const Eigen::Vector3d lateral = axis.cross(dorsal).normalized();
  *touches = false;
  for (int it = 0; it < params.iterations; ++it) {
    const MeshProbe::Chord across = probe.ChordAlong(p, lateral, params.max_dist);
    if (!across.valid || across.length < params.min_finger_width) return std::nullopt;
    double width = across.length, step_lateral = across.mid;
    if (across.length > params.max_finger_width) {
      if (touching_width <= 0) return std::nullopt;
      width = touching_width;
      // Once: the ridge does not depend on the depth the search starts from.
      step_lateral = *touches ? 0 : RidgeOffset(probe, p, lateral, dorsal, width, params);
      *touches = true;
    }
    p += step_lateral * lateral;
    const RayHit back = probe.First(p, dorsal, 0, params.max_dist);
    if (!back.hit() || back.normal.cast<double>().dot(dorsal) <= 0) return std::nullopt;
    // With an assumed width, a back farther than that is not the finger's (a thumb over it).
    if (*touches && back.distance > width) return std::nullopt;
    const double step_dorsal = back.distance - 0.5 * width;
    p += step_dorsal * dorsal;
    if (std::abs(step_lateral) + std::abs(step_dorsal) < params.tolerance) break;
  }
  return p;
}

// The width of finger joint j (PIP or DIP) where it touches a neighbour: the smallest distance,
// across the finger's axis, to the same joint of an adjacent finger (two touching fingers' axes
// lie about a finger's width apart), when it is a plausible finger width; else 0.
double TouchingWidth(const std::array<Eigen::Vector3d, kNumHandJoints>& q, int j,
                     const Eigen::Vector3d& axis, const CentringParams& params) {
  const int digit = (j - 1) / 4, k = (j - 1) % 4;
  double width = std::numeric_limits<double>::infinity();
  for (const int neighbour : {digit - 1, digit + 1}) {
    if (neighbour < 1 || neighbour >= kNumRigDigits) continue;
    const Eigen::Vector3d d = q[DigitJoint(neighbour, k)] - q[j];
    width = std::min(width, (d - d.dot(axis) * axis).norm());
  }
  return width >= params.min_finger_width && width <= params.max_finger_width ? width : 0;
}

// Why a tip fitted to the surface (`fitted`, where the ray from the distal segment along `dir`
// leaves the mesh) is not trusted, or "" when it is. A fingertip that touches the palm or another
// finger continues into it in the mesh, so the ray leaves far beyond the detected tip `t0`. A
// fingertip the mesh lacks (curled under the hand, unseen) ends the ray short of the detected tip:
// the detector sees the end of the fingertip, so a fitted tip nearer the DIP than the detected one
// by more than the detector's along-finger uncertainty (`max_shortfall`) is not the fingertip's
// end. (Detected tips fall short of the end, rarely beyond it: on the bench's spread25 the fitted
// tips lie 1-8 mm beyond them.) Lengths in world units; `mm` world units per hand mm.
std::string WhyTipFitIsRefused(const RayHit& hit, const Eigen::Vector3d& dir,
                               const Eigen::Vector3d& fitted, const Eigen::Vector3d& t0,
                               const Eigen::Vector3d& dip, double max_shift, double max_shortfall,
                               double inset, double mm) {
  if (!hit.hit() || hit.normal.cast<double>().dot(dir) <= 0)
    return "no fingertip surface found beyond the distal joint";
  // The ray starts halfway along the distal segment: leaving the mesh within the tip's inset of
  // there, it leaves through a cut across the finger, not through a fingertip.
  if (hit.distance <= inset)
    return "the mesh ends halfway along the distal segment (is the fingertip missing from the "
           "mesh?)";
  // A ray along the finger leaves its rounded end within 60 degrees of the normal unless it runs
  // within 0.13 radii of the finger's side (sin 60 = 0.87): a steeper exit is through the side.
  constexpr double kCosMaxExitAngle = 0.5;
  if (hit.normal.cast<double>().dot(dir) < kCosMaxExitAngle)
    return "the distal segment leaves the mesh through its side, not its end (is the fingertip "
           "missing from the mesh?)";
  if ((fitted - t0).norm() > max_shift)
    return "no fingertip surface found near the detected tip (it touches the palm or a finger?)";
  const double shortfall = (t0 - dip).norm() - (fitted - dip).norm();
  if (shortfall > max_shortfall)
    return fmt::format(
        "the surface ends {:.1f} hand-mm short of the detected tip (is the fingertip missing "
        "from the mesh?)",
        shortfall / mm);
  return "";
}

// Lengthens the distal bone of a digit whose fingertip the mesh lacks (`why`: WhyTipFitIsRefused)
// from the centred DIP `dip` to the detected tip `detected`. The detector marks the end of the
// fingertip it sees: on a curled finger that is the back of the fingertip, short of its end (the
// curl50 capture's index tip: 13 % of the palm's length short along the distal bone in the median
// view). So a bone shorter than the digit's proportion (`expected`, Buchholz 1992) by more than
// adults differ (`spread`; 0: never lengthened) is lengthened to it along the direction dip ->
// detected; else the detection is kept. Warns either way; true when lengthened.
bool LengthenShortTip(const Eigen::Vector3d& dip, const Eigen::Vector3d& detected, double expected,
                      double spread, double mm, const char* digit, const std::string& why,
                      Eigen::Vector3d* tip, std::vector<std::string>* warnings) {
  const Eigen::Vector3d bone = detected - dip;
  if (spread > 0 && bone.norm() > 0 && bone.norm() < expected - spread) {
    warnings->push_back(fmt::format(
        "{} tip: {}; the detected distal bone ({:.1f} hand-mm) is lengthened to the usual "
        "{:.1f} along its direction",
        digit, why, bone.norm() / mm, expected / mm));
    *tip = dip + bone.normalized() * expected;
    return true;
  }
  warnings->push_back(fmt::format("{} tip: {}; kept where detected", digit, why));
  *tip = detected;
  return false;
}

// Along each digit, the inner joints (finger PIP and DIP, thumb IP) where the detection and the
// digit's proportions agree best. The detector places these joints along the finger less well
// than across it (on hand24, DIPs 4-8 mm short of the joint centres while 1 mm off the axis),
// while the digit's base (centred) and tip (fitted to the surface) bound the chain well. Each
// joint's arclength along the chain base -> tip is the inverse-variance mean of the detected
// one and the anatomical share of the chain (Buchholz 1992 segment ratios), then the joint is put
// back on the chain's polyline at that arclength.
void PlaceAlongDigits(const SkeletonOptions& options, double mm,
                      const std::array<RigJointSource, kNumHandJoints>& source,
                      std::array<Eigen::Vector3d, kNumHandJoints>* joints) {
  if (options.along_proportion_sd_hand_mm <= 0) return;
  const double var_detected = std::pow(options.along_detection_sd_hand_mm * mm, 2);
  const double var_proportion = std::pow(options.along_proportion_sd_hand_mm * mm, 2);
  const double w_proportion = var_detected / (var_detected + var_proportion);
  auto& q = *joints;
  for (int digit = 0; digit < kNumRigDigits; ++digit) {
    // The chain: thumb MCP -> IP -> TIP; fingers MCP -> PIP -> DIP -> TIP.
    std::vector<int> chain;
    for (int k = digit == 0 ? 1 : 0; k < 4; ++k) chain.push_back(DigitJoint(digit, k));
    if (source[chain.back()] != RigJointSource::kFitted) continue;  // no reliable tip
    std::vector<double> arc = {0}, share = {0};
    for (size_t i = 1; i < chain.size(); ++i) {
      arc.push_back(arc.back() + (q[chain[i]] - q[chain[i - 1]]).norm());
      share.push_back(share.back() + HandBoneRatio(chain[i]));
    }
    const std::vector<Eigen::Vector3d> polyline = [&] {
      std::vector<Eigen::Vector3d> out;
      for (int j : chain) out.push_back(q[j]);
      return out;
    }();
    auto point_at = [&](double t) {
      for (size_t i = 1; i < polyline.size(); ++i)
        if (t <= arc[i] || i + 1 == polyline.size()) {
          const double u = (t - arc[i - 1]) / std::max(arc[i] - arc[i - 1], 1e-12);
          return Eigen::Vector3d(polyline[i - 1] + u * (polyline[i] - polyline[i - 1]));
        }
      return polyline.back();
    };
    for (size_t i = 1; i + 1 < chain.size(); ++i) {
      const double anatomical = share[i] / share.back() * arc.back();
      q[chain[i]] = point_at((1 - w_proportion) * arc[i] + w_proportion * anatomical);
    }
  }
}

// Places undetected joints by proportions (documented fallback): a finger's base from its
// neighbours, inner joints on the line between detected ones, missing end joints continuing the
// last bone's direction. Tips are fitted to the fingertip surface later.
void PlaceMissingJoints(std::array<Eigen::Vector3d, kNumHandJoints>* pos,
                        std::array<bool, kNumHandJoints>* known, double hand_length,
                        std::vector<std::string>* warnings) {
  auto& p = *pos;
  auto& k = *known;
  for (int digit = 0; digit < kNumRigDigits; ++digit) {
    const int base = DigitJoint(digit, 0);
    if (!k[base]) {
      const int n1 = digit == 1 ? 2 : digit == 4 ? 3 : digit - 1;
      const int n2 = digit == 1 ? 3 : digit == 4 ? 2 : digit + 1;
      const bool between = digit == 2 || digit == 3;
      if (digit == 0 || !k[DigitJoint(n1, 0)] || !k[DigitJoint(n2, 0)])
        throw InputError(
            fmt::format("skeleton: the {} base joint was not detected", kDigitNames[digit]),
            "it cannot be placed from the neighbouring fingers either",
            "photograph the hand so that every finger is seen from several sides");
      p[base] = between ? Eigen::Vector3d(0.5 * (p[DigitJoint(n1, 0)] + p[DigitJoint(n2, 0)]))
                        : Eigen::Vector3d(2.0 * p[DigitJoint(n1, 0)] - p[DigitJoint(n2, 0)]);
      k[base] = true;
      warnings->push_back(fmt::format("{} base joint not detected: placed between its neighbours",
                                      kDigitNames[digit]));
    }
    for (int i = 1; i < 4; ++i) {
      const int j = DigitJoint(digit, i);
      if (k[j]) continue;
      int next = -1;
      for (int n = i + 1; n < 4; ++n)
        if (k[DigitJoint(digit, n)]) {
          next = n;
          break;
        }
      const int prev = DigitJoint(digit, i - 1);
      if (next >= 0) {
        double before = 0, total = 0;
        for (int n = i; n <= next; ++n) {
          total += HandBoneRatio(DigitJoint(digit, n));
          if (n == i) before = total;
        }
        p[j] = p[prev] + before / total * (p[DigitJoint(digit, next)] - p[prev]);
      } else {
        const Eigen::Vector3d dir = (p[prev] - p[ParentJoint(prev)]).normalized();
        p[j] = p[prev] + HandBoneRatio(j) * hand_length * dir;
      }
      k[j] = true;
      warnings->push_back(
          fmt::format("{} joint {} not detected: placed by proportions", kDigitNames[digit], i));
    }
  }
}

struct HandAxes {
  Eigen::Vector3d x, y, z;  // z dorsal, y distal, x = y cross z
  Eigen::Vector3d ulnar;    // toward the little finger
};

HandAxes ComputeHandAxes(const Skeleton& s) {
  const Eigen::Vector3d wrist = s.position[kRigWrist];
  const Eigen::Vector3d index = s.position[RigDigitJoint(1, 1)],
                        middle = s.position[RigDigitJoint(2, 1)],
                        pinky = s.position[RigDigitJoint(4, 1)];
  HandAxes a;
  // +y of the wrist points at its frame child, the middle metacarpal base (on the wrist -> MCP
  // line when BuildRigSkeleton placed it).
  a.y = (s.position[RigJointChild(kRigWrist)] - wrist).normalized();
  if (!a.y.allFinite()) a.y = (middle - wrist).normalized();
  Eigen::Vector3d palmar = (index - wrist).cross(pinky - wrist);
  Eigen::Vector3d dorsal = s.side == Handedness::kRight ? -palmar : palmar;
  dorsal -= dorsal.dot(a.y) * a.y;
  HR_CHECK(dorsal.norm() > 0, "degenerate palm");
  a.z = dorsal.normalized();
  a.x = a.y.cross(a.z);
  a.ulnar = s.side == Handedness::kRight ? a.x : -a.x;
  return a;
}

// A finger flexed this far at its PIP and DIP together (an open hand: 10-30 degrees, a relaxed
// one up to ~60) turns its pad and tip toward the palm or the table, away from photos taken from
// above.
constexpr double kCurledFingerDeg = 75;

// The warning for fingers curled past kCurledFingerDeg in the rest pose (frames computed), or "".
std::string CurledFingersWarning(const Skeleton& s) {
  std::string curled;
  for (int digit = 1; digit < kNumRigDigits; ++digit) {
    const double bend =
        RestFlexionDeg(s, RigDigitJoint(digit, 2)) + RestFlexionDeg(s, RigDigitJoint(digit, 3));
    if (bend > kCurledFingerDeg)
      curled +=
          fmt::format("{}{} {:.0f} deg", curled.empty() ? "" : ", ", kDigitNames[digit], bend);
  }
  if (curled.empty()) return "";
  return fmt::format(
      "curled fingers ({}, flexion at the PIP and DIP together): the photos see little of a curled "
      "finger's underside and tip, so the mesh and the joints there are guesses; for the most "
      "accurate rig, photograph the hand open and flat on the table",
      curled);
}

// Columns x, y, z with y = bone direction and z the given dorsal reference made perpendicular.
Eigen::Matrix3d FrameFrom(const Eigen::Vector3d& y, const Eigen::Vector3d& dorsal_hint,
                          const Eigen::Vector3d& fallback_dorsal) {
  Eigen::Vector3d z = dorsal_hint - dorsal_hint.dot(y) * y;
  if (z.norm() < 1e-3 * dorsal_hint.norm()) z = fallback_dorsal - fallback_dorsal.dot(y) * y;
  z.normalize();
  Eigen::Matrix3d r;
  r.col(0) = y.cross(z);
  r.col(1) = y;
  r.col(2) = z;
  return r;
}

}  // namespace

void SkeletonOptions::Describe(Fields& f) {
  f("centring_directions", centring_directions,
    "chord directions per cross-section when centring a joint (over 180 degrees)");
  f("centring_iterations", centring_iterations, "re-measurements of a joint's cross-section");
  f("max_centring_shift_hand_mm", max_centring_shift_hand_mm,
    "larger centring moves are refused (joint kept, warning); mm at a 185 mm hand");
  f("tip_inset_hand_mm", tip_inset_hand_mm,
    "tip joints lie this far inside the fingertip's end; mm at a 185 mm hand");
  f("min_confidence", min_confidence, "joints detected with less confidence count as missing");
  f("finger_centring", finger_centring,
    "finger PIP/DIP centres: below_dorsal_surface (half the width under the back of the finger; "
    "for captures that never see the palm) or cross_section (all chords)");
  f("max_finger_width_hand_mm", max_finger_width_hand_mm,
    "a chord across a finger wider than this spans a touching neighbour: the joint goes under "
    "the ridge of the finger's back, half the neighbours' spacing deep (warning); mm at a 185 mm "
    "hand");
  f("min_finger_width_hand_mm", min_finger_width_hand_mm,
    "a chord across a finger narrower than this cuts a sliver of the mesh: the joint is not "
    "centred (warning); mm at a 185 mm hand");
  f("along_detection_sd_hand_mm", along_detection_sd_hand_mm,
    "uncertainty of a detected PIP/DIP/IP along its finger; mm at a 185 mm hand");
  f("along_proportion_sd_hand_mm", along_proportion_sd_hand_mm,
    "uncertainty of the same joint placed by the finger's proportions, and how much shorter than "
    "its proportion a detected distal bone may be where the mesh lacks the fingertip (0: neither "
    "is used); hand mm");
  f("bone_ratio_tolerance", bone_ratio_tolerance,
    "warn when a bone's length differs from the anatomical proportion by more than this fraction");
  f("max_outside_fraction", max_outside_fraction,
    "warn when more than this fraction of a bone lies outside the mesh");
}

void SkeletonOptions::Check() const {
  Require(centring_directions >= 2 && centring_directions <= 64, "skeleton.centring_directions",
          "in [2, 64]");
  Require(centring_iterations >= 1 && centring_iterations <= 20, "skeleton.centring_iterations",
          "in [1, 20]");
  Require(max_centring_shift_hand_mm > 0, "skeleton.max_centring_shift_hand_mm", "> 0");
  Require(tip_inset_hand_mm >= 0 && tip_inset_hand_mm < 10, "skeleton.tip_inset_hand_mm",
          "in [0, 10)");
  Require(min_confidence >= 0 && min_confidence <= 1, "skeleton.min_confidence", "in [0, 1]");
  Require(max_finger_width_hand_mm > 0, "skeleton.max_finger_width_hand_mm", "> 0");
  Require(min_finger_width_hand_mm >= 0 && min_finger_width_hand_mm < max_finger_width_hand_mm,
          "skeleton.min_finger_width_hand_mm", "in [0, max_finger_width_hand_mm)");
  Require(along_detection_sd_hand_mm > 0, "skeleton.along_detection_sd_hand_mm", "> 0");
  Require(along_proportion_sd_hand_mm >= 0, "skeleton.along_proportion_sd_hand_mm", ">= 0");
  Require(bone_ratio_tolerance > 0, "skeleton.bone_ratio_tolerance", "> 0");
  Require(max_outside_fraction >= 0 && max_outside_fraction <= 1, "skeleton.max_outside_fraction",
          "in [0, 1]");
}

void ComputeJointFrames(Skeleton* skeleton) {
  Skeleton& s = *skeleton;
  const HandAxes hand = ComputeHandAxes(s);
  auto bone = [&](int j) { return (s.position[RigJointChild(j)] - s.position[j]).normalized(); };
  s.rotation[kRigWrist].col(0) = hand.x;
  s.rotation[kRigWrist].col(1) = hand.y;
  s.rotation[kRigWrist].col(2) = hand.z;
  for (int digit = 0; digit < kNumRigDigits; ++digit) {
    const int first = RigDigitJoint(digit, 0);
    const int num_bones = digit == 0 ? 3 : 4;  // bones with a child (the tip has none)
    // Dorsal reference of the metacarpal: the back of the hand (thumb: its nail faces away from
    // the palm and the other fingers).
    const Eigen::Vector3d dorsal0 = digit == 0 ? Eigen::Vector3d(hand.z - hand.ulnar) : hand.z;
    const Eigen::Matrix3d base = FrameFrom(bone(first), dorsal0, hand.z);
    // The flexion axis of the digit's phalanges: from their bend when they are bent enough,
    // else the base frame's x. Flexion turns each bone toward -z: y_k x y_(k+1) = -sin * x.
    // A kink about the dorsal axis is abduction (a spread finger, a misplaced knuckle), not
    // flexion: that part of the bend is left out, and a bend axis far from the base frame's x
    // is not trusted (the pinky of a spread hand otherwise "flexes" into the ring finger).
    const int first_phalanx = digit == 0 ? first : first + 1;
    Eigen::Vector3d bend = Eigen::Vector3d::Zero();
    for (int j = first_phalanx; j + 1 < first + num_bones; ++j) bend -= bone(j).cross(bone(j + 1));
    bend -= bend.dot(base.col(2)) * base.col(2);
    Eigen::Vector3d axis = base.col(0);
    constexpr double kCosMaxAxisTilt = 0.7;  // 45 degrees
    if (bend.norm() > 0.25 && std::abs(bend.normalized().dot(axis)) > kCosMaxAxisTilt)
      axis = bend.dot(axis) >= 0 ? bend.normalized() : -bend.normalized();
    s.rotation[first] = base;
    for (int j = first_phalanx; j < first + num_bones; ++j) {
      if (j == first) {
        s.rotation[j] = FrameFrom(bone(j), axis.cross(bone(j)), dorsal0);
        continue;
      }
      s.rotation[j] = FrameFrom(bone(j), axis.cross(bone(j)), s.rotation[j - 1].col(2));
    }
    const int tip = first + num_bones;
    s.rotation[tip] = s.rotation[tip - 1];
  }
}

Skeleton BuildRigSkeleton(const HandJoints3d& joints, const TriangleMesh& mesh,
                          const SkeletonOptions& options, SkeletonSummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  options.Check();
  if (mesh.faces.empty())
    throw InputError("skeleton: the hand mesh has no faces", "mesh/hand.ply is empty",
                     "re-run the mesh stage");
  std::array<bool, kNumHandJoints> known{};
  for (int j = 0; j < kNumHandJoints; ++j)
    known[j] = joints.confidence[j] >= options.min_confidence && joints.confidence[j] > 0 &&
               joints.position[j].allFinite();
  if (!known[0])
    throw InputError("skeleton: the wrist joint was not detected",
                     "the rig is built outward from the wrist",
                     "photograph the hand with the wrist visible");

  Skeleton s;
  s.side = joints.side;
  std::vector<std::string>& warnings = s.warnings;
  std::array<Eigen::Vector3d, kNumHandJoints> p = joints.position;
  const std::array<bool, kNumHandJoints> detected = known;
  const double hand_length = EstimateHandLength(p, known, &joints.confidence);
  if (hand_length <= 0)
    throw InputError("skeleton: no bone of the hand was detected",
                     "no joint other than the wrist and the digits' bases has a usable detection",
                     "check keypoints/joints3d.json (the keypoints3d stage)");
  PlaceMissingJoints(&p, &known, hand_length, &warnings);

  const double mm = hand_length / kReferenceHandMm;  // world units per hand mm
  const MeshProbe probe(mesh);
  CentringParams params;
  params.directions = options.centring_directions;
  params.iterations = options.centring_iterations;
  params.max_dist = 70 * mm;
  params.tolerance = 0.01 * mm;
  params.max_finger_width = options.max_finger_width_hand_mm * mm;
  params.min_finger_width = options.min_finger_width_hand_mm * mm;
  const double max_shift = options.max_centring_shift_hand_mm * mm;

  std::array<RigJointSource, kNumHandJoints> source;
  for (int j = 0; j < kNumHandJoints; ++j)
    source[j] = detected[j] ? RigJointSource::kDetected : RigJointSource::kAnatomical;
  // The cross-section at a joint is perpendicular to the mean of its two bones' directions.
  auto axis_at = [&](const std::array<Eigen::Vector3d, kNumHandJoints>& q, int j) {
    if (j == 0) return Eigen::Vector3d((q[DigitJoint(2, 0)] - q[0]).normalized());
    const Eigen::Vector3d in = (q[j] - q[ParentJoint(j)]).normalized();
    const Eigen::Vector3d out = (q[j + 1] - q[j]).normalized();
    return Eigen::Vector3d((in + out).normalized());
  };
  // The back of the hand, from the palm's plane (wrist, index and pinky MCP), and the axis the
  // fingers flex about (across the palm, perpendicular to wrist -> middle MCP).
  Eigen::Vector3d dorsal =
      (p[DigitJoint(1, 0)] - p[0]).cross(p[DigitJoint(4, 0)] - p[0]).normalized();
  if (joints.side == Handedness::kRight) dorsal = -dorsal;
  const Eigen::Vector3d flexion_axis =
      (p[DigitJoint(2, 0)] - p[0]).normalized().cross(dorsal).normalized();
  // The back of a finger at a joint turns with the finger's flexion: the palm's dorsal direction
  // turned about the flexion axis as far as the joint's axis is (a curled finger's distal
  // phalanx points back toward the wrist, its nail away from the palm).
  auto finger_dorsal = [&](const Eigen::Vector3d& axis) {
    return Eigen::Vector3d(flexion_axis.cross(axis).normalized());
  };
  std::array<Eigen::Vector3d, kNumHandJoints> centred = p;
  std::array<bool, kNumHandJoints> touches{};  // centred where fingers touch
  for (int pass = 0; pass < 2; ++pass) {
    const std::array<Eigen::Vector3d, kNumHandJoints> current = centred;
    for (int j = 0; j < kNumHandJoints; ++j) {
      if (IsTipJoint(j)) continue;
      const bool in_palm = j > 0 && ParentJoint(j) == 0;  // finger MCPs, thumb CMC
      const bool below_dorsal = options.finger_centring == FingerCentring::kBelowDorsalSurface;
      const bool finger_phalanx = j > 4 && !in_palm;  // finger PIP, DIP
      const Eigen::Vector3d axis = axis_at(current, j);
      bool touching = false;
      const std::optional<Eigen::Vector3d> c =
          below_dorsal && finger_phalanx
              ? CentreBelowDorsalSurface(probe, current[j], axis, finger_dorsal(axis),
                                         TouchingWidth(current, j, axis, params), params, &touching)
              : CentreInCrossSection(probe, current[j], axis, params,
                                     in_palm ? std::optional<Eigen::Vector3d>(
                                                   (dorsal - dorsal.dot(axis) * axis).normalized())
                                             : std::nullopt);
      if (c && (*c - p[j]).norm() <= max_shift && probe.Inside(*c)) {
        centred[j] = *c;
        if (detected[j]) source[j] = RigJointSource::kCentred;
        touches[j] = touching;
      } else if (pass == 1) {
        centred[j] = p[j];
        if (detected[j]) source[j] = RigJointSource::kDetected;
        touches[j] = false;
      }
    }
  }
  for (int j = 0; j < kNumHandJoints; ++j)
    if (!IsTipJoint(j) && (centred[j] - p[j]).norm() > 0 && source[j] == RigJointSource::kDetected)
      centred[j] = p[j];
  // Tips: on the axis of the distal segment, tip_inset inside the end of the fingertip.
  for (int digit = 0; digit < kNumRigDigits; ++digit) {
    const int tip = DigitJoint(digit, 3), dip = DigitJoint(digit, 2);
    const Eigen::Vector3d a = centred[dip], t0 = p[tip];
    Eigen::Vector3d m = a + 0.5 * (t0 - a);
    if (auto c = CentreInCrossSection(probe, m, (t0 - a).normalized(), params);
        c && (*c - m).norm() <= max_shift)
      m = *c;
    const Eigen::Vector3d dir = (m - a).norm() > 0.5 * mm ? Eigen::Vector3d((m - a).normalized())
                                                          : Eigen::Vector3d((t0 - a).normalized());
    const RayHit hit = probe.First(m, dir, 0, params.max_dist);
    const Eigen::Vector3d fitted =
        m + std::max(0.0, hit.distance - options.tip_inset_hand_mm * mm) * dir;
    spdlog::debug(
        "skeleton: {} tip ray leaves the mesh {:.2f} hand-mm past the distal midpoint, "
        "at {:.0f} degrees to the surface normal",
        kDigitNames[digit], hit.distance / mm,
        std::acos(std::clamp(hit.normal.cast<double>().dot(dir), -1.0, 1.0)) * 180 / M_PI);
    const std::string refused = WhyTipFitIsRefused(hit, dir, fitted, t0, a, max_shift,
                                                   options.along_detection_sd_hand_mm * mm,
                                                   options.tip_inset_hand_mm * mm, mm);
    if (refused.empty()) {
      centred[tip] = fitted;
      source[tip] = RigJointSource::kFitted;
    } else {
      if (LengthenShortTip(a, t0, HandBoneRatio(tip) * hand_length,
                           options.along_proportion_sd_hand_mm * mm, mm, kDigitNames[digit],
                           refused, &centred[tip], &warnings))
        source[tip] = RigJointSource::kAnatomical;
    }
  }
  for (int j = 0; j < kNumHandJoints; ++j)
    if (detected[j] && source[j] == RigJointSource::kDetected && !IsTipJoint(j))
      warnings.push_back(fmt::format(
          "joint {} could not be centred inside the mesh{}; kept where "
          "detected",
          RigJointName(RigJointFromDetected(j)), probe.Inside(p[j]) ? "" : " (it lies outside)"));

  std::string touching;
  for (int j = 0; j < kNumHandJoints; ++j)
    if (touches[j] && source[j] == RigJointSource::kCentred)
      touching +=
          (touching.empty() ? "" : ", ") + std::string(RigJointName(RigJointFromDetected(j)));
  if (!touching.empty())
    warnings.push_back(fmt::format(
        "fingers touch at {}: centred under the ridge of the finger's back, half the spacing to "
        "its neighbour deep",
        touching));

  PlaceAlongDigits(options, mm, source, &centred);

  // The 25 rig joints.
  for (int j = 0; j < kNumHandJoints; ++j) {
    const int r = RigJointFromDetected(j);
    s.position[r] = centred[j];
    s.confidence[r] = detected[j] ? joints.confidence[j] : 0.0;
    s.source[r] = source[j];
  }
  for (int digit = 1; digit < kNumRigDigits; ++digit) {
    const int mc = RigDigitJoint(digit, 0), mcp = RigDigitJoint(digit, 1);
    const double fraction = kCarpusRatio / (kCarpusRatio + ExpectedBoneRatio(mc));
    // On the line between the centred wrist and MCP (both inside): centring across the carpus
    // would pull all four bases together.
    const Eigen::Vector3d w = s.position[kRigWrist];
    s.position[mc] = w + fraction * (s.position[mcp] - w);
    s.confidence[mc] = std::min(s.confidence[kRigWrist], s.confidence[mcp]);
    s.source[mc] = RigJointSource::kAnatomical;
  }
  for (int j = 0; j < kNumRigJoints; ++j) s.limits[j] = DefaultJointLimits(j);

  // Hand length along the middle finger's bones.
  s.hand_length = 0;
  for (int j = RigDigitJoint(2, 4); j != kRigWrist; j = RigJointParent(j))
    s.hand_length += (s.position[j] - s.position[RigJointParent(j)]).norm();
  ComputeJointFrames(&s);
  if (const std::string curled = CurledFingersWarning(s); !curled.empty())
    warnings.push_back(curled);

  // Plausibility: bones inside the mesh, bone proportions.
  double worst_outside = 0;
  for (int j = 1; j < kNumRigJoints; ++j) {
    const int parent = RigJointParent(j);
    const Eigen::Vector3d a = s.position[parent], b = s.position[j];
    int outside = 0;
    constexpr int kSamples = 11;
    for (int i = 0; i < kSamples; ++i)
      if (!probe.Inside(a + (b - a) * (i / double(kSamples - 1)))) ++outside;
    const double fraction = outside / double(kSamples);
    worst_outside = std::max(worst_outside, fraction);
    if (fraction > options.max_outside_fraction)
      warnings.push_back(fmt::format("bone {} -> {}: {:.0f} % of it lies outside the mesh",
                                     RigJointName(parent), RigJointName(j), 100 * fraction));
  }
  for (int j = 1; j < kNumRigJoints; ++j) {
    if (RigJointIsTip(j) || ExpectedBoneRatio(j) == 0) continue;
    const double length = (s.position[RigJointChild(j)] - s.position[j]).norm();
    const double ratio = length / (ExpectedBoneRatio(j) * s.hand_length);
    if (std::abs(ratio - 1) > options.bone_ratio_tolerance)
      warnings.push_back(fmt::format(
          "bone {}: length {:.1f} hand-mm is {:.0f} % of the usual {:.1f}", RigJointName(j),
          length / mm, 100 * ratio, ExpectedBoneRatio(j) * kReferenceHandMm));
  }
  for (int j = 0; j < kNumRigJoints; ++j) {
    const Eigen::Vector3d& q = s.position[j];
    spdlog::debug("skeleton: {:34s} {:10s} ({:.4f}, {:.4f}, {:.4f})", RigJointName(j),
                  EnumToString(s.source[j]), q.x(), q.y(), q.z());
  }
  for (int j = 0; j < kNumHandJoints; ++j)
    spdlog::debug("skeleton: {} moved {:.2f} hand-mm", RigJointName(RigJointFromDetected(j)),
                  (centred[j] - joints.position[j]).norm() / mm);
  for (const std::string& w : warnings) spdlog::warn("skeleton: {}", w);

  if (summary) {
    *summary = {};
    std::vector<double> shifts;
    for (int j = 0; j < kNumHandJoints; ++j)
      if (detected[j]) shifts.push_back((centred[j] - joints.position[j]).norm());
    for (double d : shifts) summary->mean_shift += d / shifts.size();
    summary->max_shift = *std::max_element(shifts.begin(), shifts.end());
    for (int j = 0; j < kNumRigJoints; ++j) {
      summary->num_centred += s.source[j] == RigJointSource::kCentred;
      summary->num_anatomical += s.source[j] == RigJointSource::kAnatomical;
      summary->num_detected_kept += s.source[j] == RigJointSource::kDetected;
    }
    summary->max_outside_fraction = worst_outside;
    summary->hand_length = s.hand_length;
    summary->warnings = warnings;
    summary->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return s;
}

}  // namespace handrig
