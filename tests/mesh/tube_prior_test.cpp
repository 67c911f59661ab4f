// The finger tube prior: a finger (capsule) lying on a table, seen only from above.
#include "../../src/mesh/tube_prior.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "handrig/core/hand_joints.h"
#include "handrig/geometry/marching_cubes.h"
#include "handrig/geometry/mesh_distance.h"
#include "handrig/geometry/raycast.h"
#include "handrig/mesh/mesh.h"
#include "inside.h"

namespace handrig {
namespace {

using mesh_internal::kNotCarved;
using mesh_internal::TubeParams;
using mesh_internal::TubePrior;

// An index finger: a capsule of radius 8 mm along y from -30 to 30 mm, its axis 8 mm above the
// table z = 0 (it lies on it). Metres.
constexpr double kR = 0.008, kHalf = 0.030;
const Eigen::Vector3d kA(0, -kHalf, kR), kB(0, kHalf, kR);

// Samples on the part of the surface whose normal has z >= min_nz (the cameras see the top and
// the sides down to about the axis' height less 1.6 mm: an arc of ~203 degrees), 0.2 mm noise.
PointCloud UpperSamples(double min_nz) {
  PointCloud cloud;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.0002);
  const double step = 0.0005;
  auto add = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    if (n.z() < min_nz) return;
    cloud.positions.push_back((p + noise(rng) * n).cast<float>());
    cloud.normals.push_back(n.cast<float>());
  };
  const int around = static_cast<int>(2 * M_PI * kR / step);
  for (double y = -kHalf; y <= kHalf; y += step)
    for (int k = 0; k < around; ++k) {
      const double a = 2 * M_PI * k / around;
      const Eigen::Vector3d n(std::cos(a), 0, std::sin(a));
      add(Eigen::Vector3d(0, y, kR) + kR * n, n);
    }
  // The hemispherical ends.
  for (int end : {-1, 1})
    for (int i = 0; i < around / 4; ++i) {
      const double polar = (i + 0.5) * M_PI / 2 / (around / 4);  // from the axis
      const int ring = std::max(1, static_cast<int>(around * std::sin(polar)));
      for (int k = 0; k < ring; ++k) {
        const double a = 2 * M_PI * k / ring;
        const Eigen::Vector3d n(std::sin(polar) * std::cos(a), end * std::cos(polar),
                                std::sin(polar) * std::sin(a));
        add((end > 0 ? kB : kA) + kR * n, n);
      }
    }
  return cloud;
}

// The joints of the index finger (and the wrist), each off the true axis by a few mm (the
// keypoints' error): the prior must take only their direction and extent. The TIP joint is 1 mm
// inside the fingertip's end, as in synth's ground truth.
std::vector<std::optional<Eigen::Vector3d>> FingerJoints() {
  std::vector<std::optional<Eigen::Vector3d>> j(kNumHandJoints);
  const Eigen::Vector3d off(0.003, 0, -0.002);  // 3 mm sideways, 2 mm down
  j[kWristJoint] = Eigen::Vector3d(0, -0.09, kR) + off;
  const double y[4] = {-0.030, -0.006, 0.014, 0.037};  // MCP, PIP, DIP, TIP
  for (int k = 0; k < 4; ++k)
    j[DigitJoint(1, k)] = Eigen::Vector3d(0.0005 * k, y[k], kR) + off;  // ~1 deg of yaw
  return j;
}

TubeParams Params() {
  TubeParams p;
  p.margin = 0.0015;
  p.search_radius = 0.020;
  p.min_radius = 0.003;
  p.max_radius = 0.015;
  p.max_rms = 0.0008;
  p.inlier = 0.0016;
  return p;
}

std::vector<Eigen::Vector3d> Positions(const PointCloud& c) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : c.positions) out.push_back(p.cast<double>());
  return out;
}
std::vector<Eigen::Vector3d> Normals(const PointCloud& c) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& n : c.normals) out.push_back(n.cast<double>());
  return out;
}

TEST(TubePrior, FitsTheTrueAxisAndRadiusFromTheUpperSamples) {
  const PointCloud cloud = UpperSamples(-0.2);
  const TubePrior tube(FingerJoints(), Positions(cloud), Normals(cloud), Params());
  ASSERT_EQ(tube.fits().size(), 3u);  // the index finger's three bones; no other digit
  EXPECT_EQ(tube.num_used(), 3);
  for (const auto& f : tube.fits()) {
    SCOPED_TRACE(f.name);
    EXPECT_TRUE(f.skipped.empty()) << f.skipped;
    EXPECT_NEAR(f.radius, kR, 0.0005);
    EXPECT_GT(f.arc_deg, 180);
    // The fitted axis is the true one (x = 0, z = 8 mm), not the joints' (3 mm and 2 mm off).
    for (double t : {0.0, 0.5, 1.0}) {
      const Eigen::Vector3d a = f.Axis(t);
      EXPECT_NEAR(a.x(), 0, 0.0005);
      EXPECT_NEAR(a.z(), kR, 0.0005);
    }
  }
  // Under the finger beside its contact with the table, 3.5 mm outside the capsule: outside the
  // tube; inside the capsule, or within its margin: not carved; beyond the tip's joint plane and
  // far proximal: not this prior's to say.
  EXPECT_GT(tube.SignedDistance({0.0105, 0, 0.0015}), 0);
  EXPECT_EQ(tube.SignedDistance({0.004, 0, 0.004}), kNotCarved);
  EXPECT_EQ(tube.SignedDistance({0.0088, 0, kR}), kNotCarved);  // 0.8 mm out, within the margin
  EXPECT_EQ(tube.SignedDistance({0.0105, 0.039, 0.0015}), kNotCarved);
  EXPECT_EQ(tube.SignedDistance({0.0105, -0.05, 0.0015}), kNotCarved);
}

TEST(TubePrior, SkipsBonesItCannotFit) {
  // Only the samples with y < -8 mm: the PIP-DIP and DIP-TIP bones have none.
  PointCloud cloud = UpperSamples(-0.2), part;
  for (size_t i = 0; i < cloud.size(); ++i)
    if (cloud.positions[i].y() < -0.008) {
      part.positions.push_back(cloud.positions[i]);
      part.normals.push_back(cloud.normals[i]);
    }
  const TubePrior some(FingerJoints(), Positions(part), Normals(part), Params());
  ASSERT_EQ(some.fits().size(), 3u);
  EXPECT_TRUE(some.fits()[0].skipped.empty());
  EXPECT_EQ(some.fits()[1].skipped, "too few samples");
  EXPECT_EQ(some.fits()[2].skipped, "too few samples");
  // Only the very top (n.z >= 0.9, an arc of ~50 degrees): too short an arc to trust a radius.
  const PointCloud top = UpperSamples(0.9);
  const TubePrior none(FingerJoints(), Positions(top), Normals(top), Params());
  EXPECT_EQ(none.num_used(), 0);
  for (const auto& f : none.fits()) EXPECT_FALSE(f.skipped.empty()) << f.name;
  EXPECT_EQ(none.SignedDistance({0.0105, 0, 0.0015}), kNotCarved);
  // A plane (no tube at all): no plausible circle.
  PointCloud flat;
  for (double x = -0.012; x <= 0.012; x += 0.0005)
    for (double y = -0.03; y <= 0.03; y += 0.0005) {
      flat.positions.emplace_back(x, y, 0.016);
      flat.normals.emplace_back(0, 0, 1);
    }
  const TubePrior plane(FingerJoints(), Positions(flat), Normals(flat), Params());
  EXPECT_EQ(plane.num_used(), 0);
}

// Two fingers (capsules of radius 8 mm along y, `gap` apart) lying on the table z = 0, joined to a
// palm (a rounded slab 44 x 44 x 20 mm at their proximal end); the cameras see what faces up and
// the sides down to 1.6 mm below the fingers' axes (n.z >= -0.2), never the undersides.
struct TwoFingers {
  double gap = 0.005;
  double X() const { return kR + gap / 2; }  // finger axes at x = -+X()
  static double Segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& b) {
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    return (p - (a + t * (b - a))).norm();
  }
  double Distance(const Eigen::Vector3d& p) const {
    const double x = X();
    double d = Segment(p, {-x, -kHalf, kR}, {-x, kHalf, kR});
    d = std::min(d, Segment(p, {x, -kHalf, kR}, {x, kHalf, kR}));
    d -= kR;
    const Eigen::Vector3d q =
        (p - Eigen::Vector3d(0, -0.052, 0.010)).cwiseAbs() - Eigen::Vector3d(0.014, 0.014, 0.002);
    const double palm = q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0) - 0.008;
    return std::min(d, palm);
  }
};

struct TwoFingerCase {
  TwoFingers shape;
  TriangleMesh gt;
  PointCloud points;
  std::vector<std::optional<Eigen::Vector3d>> joints;
};

// min_nz: the samples are where the surface normal's z is at least this.
TwoFingerCase MakeTwoFingers(double gap = 0.005, double min_nz = -0.2) {
  TwoFingerCase c;
  c.shape.gap = gap;
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-0.03, -0.08, -0.001),
                                Eigen::Vector3d(0.03, 0.05, 0.025));
  c.gt = MarchingCubes([&](const Eigen::Vector3d& p) { return c.shape.Distance(p); }, box, 0.0005);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.0002);
  const SurfaceSamples samples = SampleSurface(c.gt.vertices, c.gt.faces, 60000, 9);
  for (size_t i = 0; i < samples.points.size(); ++i) {
    const Eigen::Vector3i f = c.gt.faces[samples.faces[i]];
    const Eigen::Vector3d n = (c.gt.vertices[f[1]] - c.gt.vertices[f[0]])
                                  .cross(c.gt.vertices[f[2]] - c.gt.vertices[f[0]])
                                  .cast<double>()
                                  .normalized();
    if (n.z() < min_nz) continue;
    c.points.positions.push_back((samples.points[i] + noise(rng) * n).cast<float>());
    c.points.normals.push_back(n.cast<float>());
  }
  // Index (x < 0) and middle finger joints, each off the axes by 3 mm sideways and 2 mm down;
  // TIP joints 1 mm inside the fingertips' ends.
  c.joints.resize(kNumHandJoints);
  const Eigen::Vector3d off(0.003, 0, -0.002);
  c.joints[kWristJoint] = Eigen::Vector3d(0, -0.074, 0.010) + off;
  const double y[4] = {-0.030, -0.006, 0.014, kHalf + kR - 0.001};
  for (int digit : {1, 2})
    for (int k = 0; k < 4; ++k)
      c.joints[DigitJoint(digit, k)] =
          Eigen::Vector3d((digit == 1 ? -1 : 1) * c.shape.X(), y[k], kR) + off;
  return c;
}

// The mesh input of a two-finger case: its points and joints on the table z = 0, no cameras.
MeshInput TwoFingerInput(const TwoFingerCase& c) {
  static const std::vector<std::vector<uint32_t>> kNoVisibility;
  static const std::vector<Eigen::Vector3d> kNoCentres;
  MeshInput input{c.points,   kNoVisibility,
                  kNoCentres, std::nullopt,
                  1,          {CutPlane{Eigen::Vector3d::UnitZ(), 0}}};
  input.joints = c.joints;
  return input;
}

struct CurtainResult {
  int crevice_inside = 0, crevice_probes = 0;  // probes in the crevices under the fingers, mm^3
  double max_mm = 0;   // largest distance to the truth along the fingers (distal of the palm)
  double mean_mm = 0;  // ... mean
  double volume_ml = 0;
};

CurtainResult Measure(const TwoFingers& shape, const TriangleMesh& mesh,
                      const MeshSummary& summary) {
  CurtainResult r;
  const RayCaster caster(mesh.vertices, mesh.faces);
  // Probes on a 1 mm lattice 2.5-6 mm outside the fingers and below their axes, along them
  // (distal of the palm's reach): the crevices between their undersides and the table, which no
  // camera sees. Each probe inside the mesh is a mm^3 of curtain.
  for (double x = -0.0245; x <= 0.025; x += 0.001)
    for (double y = -0.015; y <= 0.025; y += 0.001)
      for (double z = 0.0005; z < kR; z += 0.001) {
        const double d = shape.Distance({x, y, z});
        if (d < 0.0025 || d > 0.006) continue;
        ++r.crevice_probes;
        r.crevice_inside += Inside(caster, {x, y, z});
      }
  const SurfaceSamples s = SampleSurface(mesh.vertices, mesh.faces, 30000, 3);
  size_t n = 0;
  for (const auto& p : s.points) {
    if (p.y() < -kHalf + 0.015 || p.y() > kHalf - 0.002) continue;  // the palm's, fingertips
    const double d = std::abs(shape.Distance(p)) * 1e3;
    r.max_mm = std::max(r.max_mm, d);
    r.mean_mm += d;
    ++n;
  }
  r.mean_mm /= std::max<size_t>(n, 1);
  r.volume_ml = summary.volume_ml;
  return r;
}

TEST(ReconstructHandMesh, TubePriorOpensTheCrevicesUnderTheFingers) {
  const TwoFingerCase c = MakeTwoFingers();
  MeshInput input = TwoFingerInput(c);
  MeshOptions options;
  options.tube_prior = false;
  MeshSummary plain, tubed;
  const TriangleMesh without = ReconstructHandMesh(input, options, &plain);
  options.tube_prior = true;
  const TriangleMesh with = ReconstructHandMesh(input, options, &tubed);
  const CurtainResult a = Measure(c.shape, without, plain), b = Measure(c.shape, with, tubed);
  const double truth_ml = AnalyseMesh(c.gt).volume * 1e6;
  std::printf(
      "%zu points; without the tube prior: %d/%d crevice probes inside, along the fingers mean "
      "%.2f max %.2f mm, %.2f ml; with (%d/%zu bones, %zu grid points carved): %d/%d, mean %.2f "
      "max %.2f mm, %.2f ml, genus %d; truth %.2f ml\n",
      c.points.size(), a.crevice_inside, a.crevice_probes, a.mean_mm, a.max_mm, a.volume_ml,
      tubed.tube_bones_used, tubed.tube_bones.size(), tubed.tube_carved_points, b.crevice_inside,
      b.crevice_probes, b.mean_mm, b.max_mm, b.volume_ml, tubed.final.genus, truth_ml);
  // Without it Poisson hangs a curtain from the lowest samples down to the table. Measured: 317
  // mm^3 of the crevices filled, along the fingers mean 0.72 mm, max 5.07 mm; with the prior 0,
  // 0.39 mm, 1.84 mm (volume 63.8 -> 63.1 ml, truth 60.0).
  EXPECT_GE(a.crevice_inside, 200);
  EXPECT_GT(a.max_mm, 4);
  EXPECT_EQ(plain.tube_bones.size(), 0u);
  // With it the crevices are open and the fingers' surface is within the margin (and a voxel or
  // two of marching cubes and smoothing) of the truth.
  EXPECT_EQ(tubed.tube_bones_used, 6);
  EXPECT_EQ(b.crevice_inside, 0);
  EXPECT_LT(b.max_mm, options.tube_margin_mm + 1);
  EXPECT_LT(b.mean_mm, 0.7 * a.mean_mm);
  EXPECT_LT(std::abs(b.volume_ml - truth_ml), std::abs(a.volume_ml - truth_ml));
  EXPECT_TRUE(tubed.final.watertight);
  EXPECT_EQ(tubed.final.components, 1);
  EXPECT_EQ(tubed.final.genus, 0);
}

// Two fingers 6 mm apart (the index and middle fingers near their base in the bench's captures:
// 4.4-6 mm), where the depth maps bled into the gap: samples 1.8-2.2 mm off each finger's side
// (along 36 mm of the gap, 6 mm high), their normals facing the gap (bench spread50: 2.5 % of the
// samples lie beyond their tube's radius + margin; those near the index-middle gap 1.4-2.4 mm off
// the GT surface). They lie within two spacings of the gap's midline, so that they kept the tube
// from carving it and Poisson bridged the fingers. Samples outside their tube's radius + margin do
// not hold the tube back: the midline is (almost everywhere) outside the mesh.
TEST(ReconstructHandMesh, SamplesBleedingIntoTheGapDoNotJoinTheFingers) {
  TwoFingerCase c = MakeTwoFingers(0.006);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uniform(0, 1);
  std::normal_distribution<double> noise(0, 0.0002);
  const double side = c.shape.gap / 2;  // the fingers' sides facing the gap at x = -+side
  int bled = 0;
  for (double y = -0.012; y <= 0.024; y += 0.0005)             // along the gap
    for (double z = kR - 0.001; z <= kR + 0.001; z += 0.0005)  // the axes' height +- 1 mm
      for (int s : {-1, 1}) {
        if (uniform(rng) < 0.5) continue;  // half of the depth maps' pixels there bled
        const double off = 0.0020 + 0.0004 * uniform(rng);
        const Eigen::Vector3d p(s * (side - off), y, z);
        const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();  // toward the cameras above
        c.points.positions.push_back((p + noise(rng) * n).cast<float>());
        c.points.normals.push_back(n.cast<float>());
        ++bled;
      }
  MeshInput input = TwoFingerInput(c);
  MeshSummary s;
  const TriangleMesh mesh = ReconstructHandMesh(input, MeshOptions{}, &s);
  // Probes on the gap's midline x = 0, along the fingers (distal of the palm's reach) and at the
  // axes' height +- 3 mm: 3 mm from either finger, outside the truth.
  const RayCaster caster(mesh.vertices, mesh.faces);
  int probes = 0, joined = 0;
  for (double y = -0.005; y <= 0.024; y += 0.001)
    for (double z = kR - 0.003; z <= kR + 0.003; z += 0.001) {
      EXPECT_GT(c.shape.Distance({0, y, z}), 0.0029);
      ++probes;
      joined += Inside(caster, {0, y, z});
    }
  const CurtainResult r = Measure(c.shape, mesh, s);
  std::printf(
      "%zu points (%d bled into the gap), %zu samples outside their tube; midline probes inside "
      "the mesh: %d of %d; along the fingers mean %.2f max %.2f mm; %zu grid points carved by "
      "the tubes, genus %d\n",
      c.points.size(), bled, s.tube_outside_samples, joined, probes, r.mean_mm, r.max_mm,
      s.tube_carved_points, s.final.genus);
  EXPECT_EQ(s.tube_bones_used, 6);
  EXPECT_GT(s.tube_outside_samples, 100u);
  // Measured: 65 of 174 probes inside when every sample held the tube back, 7 with this rule (the
  // bled samples that the circle fits take in, within the fitted radius + margin, still do).
  EXPECT_LT(joined, probes / 10);
  EXPECT_LT(r.mean_mm, 1);
  EXPECT_TRUE(s.final.watertight);
  EXPECT_EQ(s.final.components, 1);
  EXPECT_EQ(s.final.genus, 0);
}

// Two fingers 2 mm apart (curled or flat fingers side by side: bench curl50's and flat25L's gaps
// between the proximal phalanges are 1-3 mm), seen only from above down to n.z = 0.3 (an arc of
// ~145 degrees: the facing sides are never seen). The tubes, within a margin of each other,
// leave the gap to Poisson, which bridges it; the cleft halfway between them opens it distal of
// the web.
TEST(ReconstructHandMesh, TheCleftSeparatesFingersCloserThanTwoTubeMargins) {
  const TwoFingerCase c = MakeTwoFingers(0.002, 0.1);
  const MeshInput input = TwoFingerInput(c);
  MeshOptions options;
  options.tube_cleft_width_mm = 0;
  MeshSummary plain, cleft;
  const TriangleMesh without = ReconstructHandMesh(input, options, &plain);
  options.tube_cleft_width_mm = MeshOptions{}.tube_cleft_width_mm;
  ASSERT_GT(options.tube_cleft_width_mm, 0);
  const TriangleMesh with = ReconstructHandMesh(input, options, &cleft);
  // Probe lines across the gap (x from -1 to 1 mm, outside the truth), along the fingers from 60 %
  // of the way to the PIP joints (y = -20.4 mm is 40 %) to the fingertips, at the axes' height
  // +- 4 mm: the fingers are joined there when every point of the line is inside the mesh (the
  // tubes are fitted to what the cameras saw, so the cleft need not be at x = 0).
  const auto joined = [&](const TriangleMesh& mesh, int* lines) {
    const RayCaster caster(mesh.vertices, mesh.faces);
    int closed = 0;
    *lines = 0;
    for (double y = -0.016; y <= kHalf; y += 0.001)
      for (double z = kR - 0.004; z <= kR + 0.004; z += 0.001) {
        bool open = false;
        for (double x = -0.001; x <= 0.001 && !open; x += 0.0001) {
          EXPECT_GT(c.shape.Distance({x, y, z}), -1e-9);
          open = !Inside(caster, {x, y, z});
        }
        ++*lines;
        closed += !open;
      }
    return closed;
  };
  int lines = 0;
  const int joined_without = joined(without, &lines), joined_with = joined(with, &lines);
  const CurtainResult a = Measure(c.shape, without, plain), b = Measure(c.shape, with, cleft);
  std::printf(
      "lines across the gap closed by the mesh: %d of %d without the cleft, %d with it; along the "
      "fingers mean %.2f / %.2f mm, max %.2f / %.2f mm; genus %d / %d\n",
      joined_without, lines, joined_with, a.mean_mm, b.mean_mm, a.max_mm, b.max_mm,
      plain.final.genus, cleft.final.genus);
  for (const auto& t : cleft.tube_bones)
    std::printf("  %s: r %.2f mm, arc %.0f deg %s\n", t.name.c_str(), t.radius_mm, t.arc_deg,
                t.skipped.c_str());
  EXPECT_EQ(cleft.tube_bones_used, 6);
  EXPECT_GT(joined_without, lines / 2);
  EXPECT_LT(joined_with, lines / 10);
  EXPECT_LT(b.mean_mm, a.mean_mm + 0.05);
  EXPECT_TRUE(cleft.final.watertight);
  EXPECT_EQ(cleft.final.components, 1);
  EXPECT_EQ(cleft.final.genus, 0);
}

}  // namespace
}  // namespace handrig
