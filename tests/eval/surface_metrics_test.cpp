#include "handrig/eval/surface_metrics.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "test_meshes.h"

namespace handrig {
namespace {

using testing::Icosphere;

MeshComparisonOptions Options(size_t samples, std::vector<double> thresholds) {
  MeshComparisonOptions options;
  options.num_samples = samples;
  options.thresholds_m = std::move(thresholds);
  return options;
}

// Icosphere level 6: edges ~ 1.6 % of the radius, so facets deviate from the sphere by < 0.04 %.
TEST(CompareMeshes, SphereOfRadius1001AgainstTheUnitSphere) {
  const TriangleMesh gt = Icosphere(6, 1.0);
  const TriangleMesh rec = Icosphere(6, 1.001);
  const MeshComparison c = CompareMeshes(rec, gt, Options(50000, {0.0005, 0.002}));
  EXPECT_NEAR(c.accuracy_m.mean, 0.001, 5e-5);
  EXPECT_NEAR(c.accuracy_m.median, 0.001, 5e-5);
  EXPECT_NEAR(c.completeness_m.mean, 0.001, 5e-5);
  EXPECT_NEAR(c.hausdorff_m, 0.001, 5e-5);
  ASSERT_EQ(c.scores.size(), 2u);
  EXPECT_LT(c.scores[0].fscore, 0.001);   // 0.5 mm
  EXPECT_GT(c.scores[1].fscore, 0.9999);  // 2 mm
}

TEST(CompareMeshes, MissingHalfHalvesTheCompleteness) {
  const TriangleMesh gt = Icosphere(5, 1.0);
  TriangleMesh rec = gt;
  std::erase_if(rec.faces, [&](const Eigen::Vector3i& f) {
    return rec.vertices[f[0]].z() + rec.vertices[f[1]].z() + rec.vertices[f[2]].z() < 0;
  });
  const MeshComparison c = CompareMeshes(rec, gt, Options(50000, {0.001, 0.002}));
  EXPECT_NEAR(c.scores[0].recall, 0.5, 0.02);
  EXPECT_NEAR(c.scores[1].recall, 0.5, 0.02);
  EXPECT_GT(c.scores[0].precision, 0.9999);
  EXPECT_NEAR(c.scores[0].fscore, 2 * 0.5 / 1.5, 0.02);
  EXPECT_NEAR(c.completeness_m.max, std::sqrt(2.0), 0.05);  // the south pole to the equator
  EXPECT_NEAR(c.hausdorff_m, std::sqrt(2.0), 0.05);
  EXPECT_NEAR(c.accuracy_m.max, 0, 1e-6);
  const nlohmann::json json = ToJson(c);
  EXPECT_NEAR(json["completeness_1mm"].get<double>(), 0.5, 0.02);
  EXPECT_NEAR(json["fscore_2mm"]["recall"].get<double>(), 0.5, 0.02);
  EXPECT_NEAR(json["hausdorff_mm"].get<double>(), 1000 * c.hausdorff_m, 1e-9);
}

// What views from above would show of the unit sphere: its upper half lies on the hand in two
// views; they see through the space below z = -1.2 (the sphere's shadow is left out for brevity).
std::vector<PointSight> UpperHalfSeen(const std::vector<Eigen::Vector3d>& points) {
  std::vector<PointSight> sight;
  for (const Eigen::Vector3d& p : points) {
    const bool on_upper_half = std::abs(p.norm() - 1) < 1e-3 && p.z() > 0;
    sight.push_back({on_upper_half ? 2 : 0, p.z() < -1.2 ? 2 : 0});
  }
  return sight;
}

// The reconstruction's lower half lies 1 % of the radius outside the GT's; two blobs (0.2 wide)
// float 0.4-0.6 away, one over the seen top (classed by its closest GT point) and one in the
// space the views see through below (classed by itself). Both count against the seen side.
TEST(CompareMeshesBySight, SplitsTheErrorsByWhatTheViewsShow) {
  const TriangleMesh gt = Icosphere(5, 1.0);
  TriangleMesh sphere = gt;
  for (Eigen::Vector3f& v : sphere.vertices)
    if (v.z() < 0) v *= 1.01f;
  const TriangleMesh rec =
      testing::Merged({sphere, testing::Box({-0.1, -0.1, 1.4}, {0.1, 0.1, 1.6}),
                       testing::Box({-0.1, -0.1, -1.6}, {0.1, 0.1, -1.4})});
  const SightSplitComparison c =
      CompareMeshesBySight(rec, gt, UpperHalfSeen, Options(50000, {0.005}));
  EXPECT_NEAR(c.seen_gt_fraction, 0.5, 0.02);
  // The blobs are 2 x 0.24 of the reconstruction's 4 pi + 0.48 area.
  EXPECT_NEAR(c.seen_rec_fraction, (2 * M_PI + 0.48) / (4 * M_PI + 0.48), 0.02);
  // The blobs' far corners, (+-0.1, +-0.1, +-1.6), are the farthest from the sphere.
  EXPECT_NEAR(c.seen.accuracy_m.max, std::sqrt(0.02 + 1.6 * 1.6) - 1, 0.01);
  EXPECT_LT(c.seen.completeness_m.mean, 3e-4);  // only faces across the equator are off
  EXPECT_NEAR(c.unseen.accuracy_m.median, 0.01, 5e-4);
  EXPECT_LT(c.unseen.accuracy_m.max, 0.02);  // no blob on the unseen side
  EXPECT_NEAR(c.unseen.completeness_m.median, 0.01, 5e-4);
  EXPECT_LT(c.unseen.scores[0].fscore, 0.05);
  EXPECT_EQ(ToJson(c.all), ToJson(CompareMeshes(rec, gt, Options(50000, {0.005}))));
  const nlohmann::json json = ToJson(c);
  EXPECT_NEAR(json["unseen"]["accuracy_mm"]["median_mm"].get<double>(), 10, 0.5);
  EXPECT_EQ(json["seen"]["rec_samples"].get<size_t>() + json["unseen"]["rec_samples"].get<size_t>(),
            50000u);
  EXPECT_FALSE(json["seen"].contains("num_samples"));
  // Nothing seen: the seen side has no samples and says so.
  const SightOfPoints blind = [](const std::vector<Eigen::Vector3d>& points) {
    return std::vector<PointSight>(points.size());
  };
  const nlohmann::json none = ToJson(CompareMeshesBySight(rec, gt, blind, Options(5000, {0.005})));
  EXPECT_TRUE(none["seen"].contains("missing"));
  EXPECT_EQ(none["seen"]["gt_samples"].get<size_t>(), 0u);
  EXPECT_EQ(none["unseen"]["gt_samples"].get<size_t>(), 5000u);
}

TEST(CompareMeshes, IsDeterministic) {
  const TriangleMesh gt = Icosphere(3, 1.0);
  const TriangleMesh rec = Icosphere(2, 1.01);
  EXPECT_EQ(ToJson(CompareMeshes(rec, gt, Options(5000, {0.01}))),
            ToJson(CompareMeshes(rec, gt, Options(5000, {0.01}))));
}

TEST(AnalyseTopology, ClosedSphereIsWatertightWithOneComponent) {
  const MeshTopology t = AnalyseTopology(Icosphere(3));
  EXPECT_TRUE(t.watertight());
  EXPECT_EQ(t.num_components, 1);
  EXPECT_EQ(t.num_faces, 20u * 64);
}

TEST(AnalyseTopology, GenusCountsHandles) {
  EXPECT_EQ(AnalyseTopology(Icosphere(2)).genus(), 0);
  const MeshTopology torus = AnalyseTopology(testing::Torus(2, 1, 24, 12));
  ASSERT_TRUE(torus.watertight());
  EXPECT_EQ(torus.genus(), 1);
  EXPECT_EQ(ToJson(torus)["genus"], 1);
  TriangleMesh holed = testing::Torus(2, 1, 24, 12);
  holed.faces.pop_back();
  EXPECT_TRUE(ToJson(AnalyseTopology(holed))["genus"].is_null());
}

TEST(AnalyseTopology, DetectsAHoleAndAFlippedFace) {
  TriangleMesh holed = Icosphere(2);
  holed.faces.pop_back();
  const MeshTopology h = AnalyseTopology(holed);
  EXPECT_FALSE(h.watertight());
  EXPECT_EQ(h.boundary_edges, 3u);
  EXPECT_EQ(h.misoriented_edges, 0u);

  TriangleMesh flipped = Icosphere(2);
  std::swap(flipped.faces[0][1], flipped.faces[0][2]);
  const MeshTopology f = AnalyseTopology(flipped);
  EXPECT_FALSE(f.watertight());
  EXPECT_EQ(f.boundary_edges, 0u);
  EXPECT_EQ(f.misoriented_edges, 3u);

  TriangleMesh fin = Icosphere(1);  // a third face on an existing edge
  fin.vertices.push_back({3, 3, 3});
  fin.faces.emplace_back(fin.faces[0][0], fin.faces[0][1],
                         static_cast<int>(fin.vertices.size()) - 1);
  EXPECT_EQ(AnalyseTopology(fin).non_manifold_edges, 1u);
}

TEST(AnalyseTopology, CountsTwoComponents) {
  TriangleMesh two = Icosphere(2, 1.0);
  const TriangleMesh other = Icosphere(2, 1.0, {5, 0, 0});
  const int offset = static_cast<int>(two.vertices.size());
  two.vertices.insert(two.vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& f : other.faces) two.faces.push_back(f + Eigen::Vector3i::Constant(offset));
  const MeshTopology t = AnalyseTopology(two);
  EXPECT_EQ(t.num_components, 2);
  EXPECT_TRUE(t.watertight());
  EXPECT_EQ(t.genus(), 0);
}

TEST(CompareCloudToMesh, KeepsOnlyPointsNearTheSurface) {
  const TriangleMesh gt = Icosphere(5, 0.05);
  const MeshDistance surface(gt.vertices, gt.faces);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 100; ++i) {  // 1.5 mm outside the surface
    const Eigen::Vector3d dir =
        Eigen::Vector3d(std::cos(i), std::sin(i), 0.3 * std::cos(3 * i)).normalized();
    points.push_back(dir * 0.0515);
  }
  for (int i = 0; i < 50; ++i) points.push_back({0.001 * i, 0, -0.2});  // a table, far away
  const CloudComparison c = CompareCloudToMesh(points, surface, 0.005);
  EXPECT_EQ(c.num_points, 150u);
  EXPECT_EQ(c.num_near, 100u);
  EXPECT_NEAR(c.distance_m.mean, 0.0015, 2e-5);
  EXPECT_NEAR(c.within_2mm, 1.0, 1e-12);
  EXPECT_NEAR(c.within_1mm, 0.0, 1e-12);
}

// Not asserted (DESIGN.md §5): the cost of the mesh section for a 100 k-triangle hand.
TEST(CompareMeshes, TimingOnAHundredThousandTriangles) {
  const TriangleMesh gt = Icosphere(7, 0.05);     // 327 680 faces
  const TriangleMesh rec = Icosphere(6, 0.0505);  // 81 920 faces
  const auto start = std::chrono::steady_clock::now();
  const MeshComparison c = CompareMeshes(rec, gt);
  const auto compared = std::chrono::steady_clock::now();
  const MeshTopology t = AnalyseTopology(rec);
  const auto analysed = std::chrono::steady_clock::now();
  EXPECT_NEAR(c.accuracy_m.median, 0.0005, 2e-5);
  EXPECT_TRUE(t.watertight());
  std::printf("%zu vs %zu faces, 2 x %zu samples: compare %.2f s, topology %.2f s\n",
              rec.faces.size(), gt.faces.size(), c.num_samples,
              std::chrono::duration<double>(compared - start).count(),
              std::chrono::duration<double>(analysed - compared).count());
}

// A unit sphere cut at z = 0.5: the cap beyond is dropped, the rest kept, vertices untouched.
TEST(FacesAbovePlane, KeepsTheSideTheNormalPointsTo) {
  const TriangleMesh sphere = Icosphere(4);
  const TriangleMesh kept = FacesAbovePlane(sphere, Eigen::Vector3d(0, 0, -1), -0.5, 0.01);
  EXPECT_EQ(kept.vertices.size(), sphere.vertices.size());
  ASSERT_GT(kept.faces.size(), 0u);
  EXPECT_LT(kept.faces.size(), sphere.faces.size());
  double area_kept = 0, area_all = 0;
  auto area = [&](const Eigen::Vector3i& f) {
    const Eigen::Vector3d a = sphere.vertices[f[0]].cast<double>(),
                          b = sphere.vertices[f[1]].cast<double>(),
                          c = sphere.vertices[f[2]].cast<double>();
    return 0.5 * (b - a).cross(c - a).norm();
  };
  for (const auto& f : kept.faces) {
    const double z =
        (sphere.vertices[f[0]] + sphere.vertices[f[1]] + sphere.vertices[f[2]]).z() / 3;
    EXPECT_LT(z, 0.5 - 0.01 + 1e-6);
    area_kept += area(f);
  }
  for (const auto& f : sphere.faces) area_all += area(f);
  // A spherical cap of height h has area 2 pi h: here h = 0.5 (+ the margin), of 4 pi.
  EXPECT_NEAR(area_kept / area_all, 1 - 0.49 / 2, 0.02);
}

// A table (z = 0) with a 10 cm square "hand" block on it (top at z = 1 cm), seen from above by
// two cameras: each view's z-depth map and hand mask, rendered analytically.
GtSceneView BlockOnTable(const Eigen::Vector3d& eye) {
  GtSceneView v;
  v.camera = MakeCamera(CameraModel::kPinhole, 160, 120, 150, {80, 60});
  v.cam_from_world = LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  v.depth.width = 160;
  v.depth.height = 120;
  v.depth.channels = 1;
  v.depth.data.assign(160 * 120, 0);
  v.mask = cv::Mat(120, 160, CV_8UC1, cv::Scalar(0));
  const Eigen::Matrix3d world_from_cam = v.cam_from_world.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3d centre = CameraCenter(v.cam_from_world);
  for (int row = 0; row < 120; ++row)
    for (int col = 0; col < 160; ++col) {
      // Points at z-depth d along this pixel's ray: centre + d * ray.
      const Eigen::Vector3d ray = world_from_cam * CameraRayFromImage(v.camera, {col + 0.5, row + 0.5});
      const double top = (0.01 - centre.z()) / ray.z();
      const Eigen::Vector3d on_top = centre + top * ray;
      const bool hand = std::abs(on_top.x()) < 0.05 && std::abs(on_top.y()) < 0.05;
      v.depth.data[v.depth.Index(row, col)] = static_cast<float>(hand ? top : -centre.z() / ray.z());
      v.mask.at<uint8_t>(row, col) = hand ? 255 : 0;
    }
  return v;
}

TEST(SurfaceVotes, TheTableBesideTheHandIsBackgroundFloatersAreNot) {
  const std::vector<Eigen::Vector3d> points = {
      {0.07, 0.0, 0.0},     // the table beside the block
      {0.0, 0.02, 0.01},    // the block's top
      {0.07, 0.0, 0.004},   // 4 mm above the table: on no surface, stays (an error)
      {0.0, 0.0, 0.0005},   // under the block's top: hidden in both views
      {0.0, -0.08, 0.0008}  // the table, within the tolerance
  };
  SurfaceVotes votes;
  for (const Eigen::Vector3d& eye : {Eigen::Vector3d(0.03, 0, 0.5), Eigen::Vector3d(-0.03, 0, 0.5)})
    AddSurfaceVotes(points, BlockOnTable(eye), 1.5e-3, &votes);
  EXPECT_EQ(votes.background, (std::vector<int>{2, 0, 0, 0, 2}));
  EXPECT_EQ(votes.hand, (std::vector<int>{0, 2, 0, 0, 0}));
  EXPECT_EQ(SeenAsBackground(votes), (std::vector<bool>{true, false, false, false, true}));
  // The views see through the floater above the table and through nothing else.
  EXPECT_EQ(votes.through, (std::vector<int>{0, 0, 2, 0, 0}));
  const std::vector<PointSight> sight = SightOf(votes);
  EXPECT_EQ(sight[1].on_hand, 2);
  EXPECT_EQ(sight[2].seen_through, 2);
  // One view is not enough to call a point background.
  SurfaceVotes one;
  AddSurfaceVotes(points, BlockOnTable({0.03, 0, 0.5}), 1.5e-3, &one);
  EXPECT_EQ(SeenAsBackground(one), std::vector<bool>(points.size(), false));
}

}  // namespace
}  // namespace handrig
