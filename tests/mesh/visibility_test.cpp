// The visibility mesher's solid (Delaunay + lines of sight + minimum cut) against shapes whose
// inside is known.
#include "../../src/mesh/visibility.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "handrig/core/error.h"

namespace handrig {
namespace {

using mesh_internal::EvaluateVisibility;
using mesh_internal::SightLines;
using mesh_internal::VisibilityStats;

constexpr double kRadius = 0.02;  // 20 mm sphere at the origin

// Points on a sphere (golden spiral), each seen from the eyes on a 0.3 m ring that face it.
SightLines SphereSeenAllRound(int n, std::vector<Eigen::Vector3d>* eyes_out = nullptr) {
  std::vector<Eigen::Vector3d> eyes;
  for (int e = 0; e < 12; ++e)
    for (const double z : {-0.15, 0.0, 0.15}) {
      const double a = 2 * M_PI * e / 12;
      eyes.push_back({0.3 * std::cos(a), 0.3 * std::sin(a), z});
    }
  eyes.push_back({0, 0, 0.3});
  eyes.push_back({0, 0, -0.3});
  SightLines lines;
  for (int i = 0; i < n; ++i) {
    const double z = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - z * z), phi = i * 2.399963;
    const Eigen::Vector3d p = kRadius * Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z);
    std::vector<Eigen::Vector3d> seen_from;
    for (const auto& e : eyes)
      if ((e - p).dot(p) > 0.3 * (e - p).norm() * p.norm()) seen_from.push_back(e);
    lines.points.push_back(p);
    lines.eyes.push_back(seen_from);
  }
  if (eyes_out) *eyes_out = eyes;
  return lines;
}

struct Labels {
  int wrong = 0, checked = 0;
};

// Grid points farther than `margin` from the sphere: inside iff within the radius.
Labels CheckSphere(const std::vector<float>& v, const Eigen::Vector3d& origin, double voxel,
                   const std::array<int, 3>& n, double margin) {
  Labels l;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const Eigen::Vector3d p = origin + voxel * Eigen::Vector3d(i, j, k);
        const double d = p.norm() - kRadius;
        if (std::abs(d) < margin) continue;
        ++l.checked;
        const float value = v[(size_t(k) * n[1] + j) * n[0] + i];
        if ((value < 0) != (d < 0)) ++l.wrong;
      }
  return l;
}

const Eigen::Vector3d kOrigin(-0.03, -0.03, -0.03);
constexpr double kVoxel = 0.001;
const std::array<int, 3> kN{61, 61, 61};

TEST(Visibility, ASphereSeenAllRoundIsLabelledInsideAndOutside) {
  const SightLines lines = SphereSeenAllRound(3000);
  VisibilityStats stats;
  const std::vector<float> v = EvaluateVisibility(lines, kOrigin, kVoxel, kN, {1, 0.0005}, &stats);
  EXPECT_GT(stats.inside_cells, 1000u);
  EXPECT_GT(stats.lines, 3000u * 5);
  const Labels l = CheckSphere(v, kOrigin, kVoxel, kN, 1.5 * kVoxel);
  std::printf("%zu tetrahedra, %zu inside, %zu surface facets; %d of %d grid points wrong\n",
              stats.cells, stats.inside_cells, stats.surface_facets, l.wrong, l.checked);
  EXPECT_GT(l.checked, 150000);
  EXPECT_EQ(l.wrong, 0);
  // Near the surface the values are distances: at the centre's depth they are the chamfer
  // estimate, 20 mm within a voxel's chamfer error (~8 %).
  const float centre = v[(size_t(30) * kN[1] + 30) * kN[0] + 30];
  EXPECT_NEAR(-centre, kRadius, 0.08 * kRadius);
  const float near_surface = v[(size_t(30) * kN[1] + 30) * kN[0] + 30 + 20];  // x = 20 mm
  EXPECT_LE(std::abs(near_surface), 0.6 * kVoxel);
}

// Lines of sight carve: a cluster of outliers floating 6 mm outside the sphere, each seen from
// one eye only, lies on the lines along which other eyes saw the sphere behind it.
TEST(Visibility, OutliersThatOtherViewsSawThroughAreOutside) {
  std::vector<Eigen::Vector3d> eyes;
  SightLines lines = SphereSeenAllRound(3000, &eyes);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.001);
  const Eigen::Vector3d cluster(kRadius + 0.006, 0, 0);
  for (int i = 0; i < 40; ++i) {
    lines.points.push_back(cluster + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    lines.eyes.push_back({eyes[i % eyes.size()]});
  }
  const std::vector<float> v = EvaluateVisibility(lines, kOrigin, kVoxel, kN, {1, 0.0005}, nullptr);
  auto at = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3i g = ((p - kOrigin) / kVoxel).array().round().cast<int>();
    return v[(size_t(g.z()) * kN[1] + g.y()) * kN[0] + g.x()];
  };
  EXPECT_GT(at(cluster), 0) << "the outlier cluster became solid";
  const Labels l = CheckSphere(v, kOrigin, kVoxel, kN, 1.5 * kVoxel);
  EXPECT_LE(l.wrong, l.checked / 1000) << l.wrong << " of " << l.checked;
}

// The lines are traced on several threads; the counts are integers, so the solid is the same.
TEST(Visibility, TwoRunsGiveTheSameValues) {
  const SightLines lines = SphereSeenAllRound(2000);
  const auto a = EvaluateVisibility(lines, kOrigin, kVoxel, kN, {1, 0.0005}, nullptr);
  const auto b = EvaluateVisibility(lines, kOrigin, kVoxel, kN, {1, 0.0005}, nullptr);
  EXPECT_TRUE(a == b);
}

TEST(Visibility, FlatOrTooFewSamplesFailClearly) {
  SightLines few;
  few.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  few.eyes.assign(3, {Eigen::Vector3d(0, 0, 1)});
  EXPECT_THROW(EvaluateVisibility(few, kOrigin, kVoxel, kN, {}, nullptr), Error);
  SightLines flat;
  for (int i = 0; i < 100; ++i) {
    flat.points.push_back({0.001 * (i % 10), 0.001 * (i / 10), 0});
    flat.eyes.push_back({Eigen::Vector3d(0, 0, 1)});
  }
  EXPECT_THROW(EvaluateVisibility(flat, kOrigin, kVoxel, kN, {}, nullptr), Error);
}

}  // namespace
}  // namespace handrig
