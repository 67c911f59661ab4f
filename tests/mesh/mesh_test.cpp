#include "handrig/mesh/mesh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "../eval/test_meshes.h"
#include "../segment/hand_scene.h"
#include "handrig/core/threads.h"
#include "handrig/geometry/camera.h"
#include "handrig/geometry/mesh_distance.h"
#include "handrig/geometry/raycast.h"
#include "inside.h"

namespace handrig {
namespace {

TriangleMesh Cube(double size) {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back(static_cast<float>((i & 1) * size),
                            static_cast<float>(((i >> 1) & 1) * size),
                            static_cast<float>(((i >> 2) & 1) * size));
  // Outward, counter-clockwise.
  const int q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : q) {
    m.faces.emplace_back(f[0], f[1], f[2]);
    m.faces.emplace_back(f[0], f[2], f[3]);
  }
  return m;
}

TEST(MeshOptions, DefaultsDescribeAndCheck) {
  MeshOptions o;
  EXPECT_NO_THROW(o.Check());
  EXPECT_EQ(o.target_faces, 40000);
  EXPECT_EQ(o.method, MeshMethod::kPoisson);
  for (auto& f : FieldsOf(o))
    if (f.name == "method") f.set("visibility");
  EXPECT_EQ(o.method, MeshMethod::kVisibility);
  o.sample_spacing_mm = 2.5;  // fewer than 8 samples across a finger
  EXPECT_THROW(o.Check(), InputError);
}

TEST(AnalyseMesh, CubeAndTorus) {
  const MeshStats cube = AnalyseMesh(Cube(2));
  EXPECT_TRUE(cube.watertight);
  EXPECT_EQ(cube.components, 1);
  EXPECT_EQ(cube.genus, 0);
  EXPECT_NEAR(cube.volume, 8, 1e-9);
  EXPECT_NEAR(cube.area, 24, 1e-9);
  const MeshStats torus = AnalyseMesh(testing::Torus(2, 0.5, 40, 20));
  EXPECT_TRUE(torus.watertight);
  EXPECT_EQ(torus.genus, 1);
  TriangleMesh open = Cube(1);
  open.faces.pop_back();
  const MeshStats o = AnalyseMesh(open);
  EXPECT_FALSE(o.watertight);
  EXPECT_EQ(o.boundary_edges, 3u);
}

TEST(ClipMeshWithPlane, CutsACubeInHalfAndClosesIt) {
  TriangleMesh m = Cube(2);
  ClipMeshWithPlane(&m, {Eigen::Vector3d::UnitZ(), 1.0});  // keep z >= 1
  const MeshStats s = AnalyseMesh(m);
  EXPECT_TRUE(s.watertight);
  EXPECT_NEAR(std::abs(s.volume), 4, 1e-6);
  for (const auto& v : m.vertices) EXPECT_GE(v.z(), 1 - 1e-6);
}

TEST(ReconstructHandMesh, BadInputFailsClearly) {
  PointCloud few;
  few.positions.assign(10, Eigen::Vector3f::Zero());
  few.normals.assign(10, Eigen::Vector3f::UnitZ());
  const std::vector<std::vector<uint32_t>> vis;
  const std::vector<Eigen::Vector3d> centres;
  EXPECT_THROW(ReconstructHandMesh({few, vis, centres, std::nullopt, 1}, {}, nullptr), Error);
  MeshOptions visibility;
  visibility.method = MeshMethod::kVisibility;
  EXPECT_THROW(ReconstructHandMesh({few, vis, centres, std::nullopt, 1}, visibility, nullptr),
               Error);
  visibility.visibility_quality_weight = -1;
  EXPECT_THROW(visibility.Check(), InputError);
}

struct Accuracy {
  double mean_mm = 0, p95_mm = 0, max_mm = 0, completeness_1mm = 0;
};

Accuracy Compare(const TriangleMesh& rec, const TriangleMesh& gt) {
  const MeshDistance to_gt(gt.vertices, gt.faces), to_rec(rec.vertices, rec.faces);
  const auto rs = SampleSurface(rec.vertices, rec.faces, 100000, 3);
  const auto gs = SampleSurface(gt.vertices, gt.faces, 100000, 4);
  std::vector<double> d = to_gt.Distances(rs.points);
  Accuracy a;
  for (double x : d) a.mean_mm += x * 1000 / d.size();
  std::sort(d.begin(), d.end());
  a.p95_mm = d[d.size() * 95 / 100] * 1000;
  a.max_mm = d.back() * 1000;
  const std::vector<double> c = to_rec.Distances(gs.points);
  a.completeness_1mm =
      static_cast<double>(std::count_if(c.begin(), c.end(), [](double x) { return x <= 0.001; })) /
      c.size();
  return a;
}

MeshOptions TestOptions() {
  MeshOptions o;
  if (const char* sp = std::getenv("HANDRIG_MESH_SPACING")) o.sample_spacing_mm = std::atof(sp);
  if (const char* v = std::getenv("HANDRIG_MESH_VOXEL")) o.grid_voxel_mm = std::atof(v);
  return o;
}

struct HandCase {
  test::HandScene scene;
  CutPlane cut;
  CutPlane table{Eigen::Vector3d::UnitZ(), 0};
  PointCloud points;
  std::vector<std::vector<uint32_t>> visibility;
  std::vector<Eigen::Vector3d> centres;
  TriangleMesh gt_cut;

  // The mesh stage's input: the points, their cameras, the wrist cut and the table.
  MeshInput Input() const { return {points, visibility, centres, cut, 1, {table}}; }
};

HandCase MakeCase(const test::SceneOptions& o) {
  HandCase c{test::MakeHandScene(o), {}, {Eigen::Vector3d::UnitZ(), 0}, {}, {}, {}, {}};
  const auto& j = c.scene.joints;
  const Eigen::Vector3d axis = (j[9] - j[0]).normalized();
  c.cut = {axis, axis.dot(j[0]) - 0.030};
  for (size_t i = 0; i < c.scene.num_hand; ++i) {
    if (c.cut.normal.dot(c.scene.cloud.positions[i].cast<double>()) - c.cut.offset < 0) continue;
    c.points.positions.push_back(c.scene.cloud.positions[i]);
    c.points.normals.push_back(c.scene.cloud.normals[i]);
    c.visibility.push_back(c.scene.visibility[i]);
  }
  for (const auto& cam : c.scene.cameras) c.centres.push_back(CameraCenter(cam.cam_from_world));
  c.gt_cut = c.scene.gt;
  ClipMeshWithPlane(&c.gt_cut, c.cut);
  return c;
}

void CheckHandMesh(const HandCase& c, const TriangleMesh& mesh, const MeshSummary& s,
                   double max_mean_mm, double max_p95_mm, double min_completeness) {
  const Accuracy a = Compare(mesh, c.gt_cut);
  if (const char* dump = std::getenv("HANDRIG_DUMP_MESH")) {
    WritePlyMesh(std::string(dump) + "_rec.ply", mesh);
    WritePlyMesh(std::string(dump) + "_gt.ply", c.gt_cut);
  }
  std::printf("GT cut: genus %d, watertight %d\n", AnalyseMesh(c.gt_cut).genus,
              AnalyseMesh(c.gt_cut).watertight);
  std::printf(
      "%zu points -> %zu faces, %zu vertices, genus %d, %s, %.1f ml (GT %.1f ml); accuracy mean "
      "%.3f mm, p95 %.3f mm, completeness@1mm %.3f; surface %.1f s, total %.1f s\n",
      s.input_points, s.final.faces, s.final.vertices, s.final.genus,
      s.final.watertight ? "watertight" : "NOT watertight", s.volume_ml,
      AnalyseMesh(c.gt_cut).volume * 1e6, a.mean_mm, a.p95_mm, a.completeness_1mm,
      s.seconds_surface, s.seconds_total);
  EXPECT_EQ(s.final.components, 1);
  EXPECT_TRUE(s.final.watertight);
  EXPECT_EQ(s.final.genus, 0);  // no fingers touch in these captures
  EXPECT_GT(s.final.volume, 0);
  EXPECT_LE(s.final.faces, 40000u * 1.02);
  EXPECT_LE(a.mean_mm, max_mean_mm);
  EXPECT_LE(a.p95_mm, max_p95_mm);
  EXPECT_GE(a.completeness_1mm, min_completeness);
  // Nothing beyond the wrist cut.
  for (const auto& v : mesh.vertices)
    EXPECT_GE(c.cut.normal.dot(v.cast<double>()) - c.cut.offset, -1e-4);
  // Fingers stay apart: points between neighbouring fingers (midpoints of PIP-PIP and DIP-DIP)
  // that are outside the GT are outside the mesh.
  const RayCaster rec(mesh.vertices, mesh.faces), gt(c.gt_cut.vertices, c.gt_cut.faces);
  const auto& j = c.scene.joints;
  const int pairs[][2] = {{6, 10}, {7, 11}, {10, 14}, {11, 15}, {14, 18}, {15, 19}, {3, 6}};
  int checked = 0;
  for (const auto& p : pairs) {
    const Eigen::Vector3d mid = 0.5 * (j[p[0]] + j[p[1]]);
    if (Inside(gt, mid)) continue;
    ++checked;
    EXPECT_FALSE(Inside(rec, mid)) << "fingers " << p[0] << " and " << p[1] << " are joined";
  }
  EXPECT_GE(checked, 5);
}

TEST(ReconstructHandMesh, PoissonFromVisibleHandPointsMatchesTheGroundTruth) {
  const HandCase c = MakeCase({});
  MeshSummary s;
  const TriangleMesh mesh = ReconstructHandMesh(c.Input(), TestOptions(), &s);
  EXPECT_GT(s.flipped_normals, c.points.size() / 20);  // ~10 % were flipped by the scene
  EXPECT_GT(s.cap_points, 100u);
  // The palm faces the table and is seen by no camera: there the surface is Poisson's guess
  // (clipped by the table), about 1 mm mean / 5.4 mm p95 off with 80 % completeness — the issue's
  // 0.4 / 1.2 mm / 90 % hold for all-round data (next test), not for this capture geometry.
  CheckHandMesh(c, mesh, s, 1.3, 6.5, 0.75);
  // Where there are points, the surface passes through them.
  const MeshDistance rec(mesh.vertices, mesh.faces);
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : c.points.positions) pts.push_back(p.cast<double>());
  std::vector<double> d = rec.Distances(pts);
  double mean = 0;
  for (double x : d) mean += x / d.size();
  std::sort(d.begin(), d.end());
  std::printf("input points to the mesh: mean %.3f mm, p95 %.3f mm\n", mean * 1000,
              d[d.size() * 95 / 100] * 1000);
  EXPECT_LE(mean, 0.0004);
  EXPECT_LE(d[d.size() * 95 / 100], 0.001);
  EXPECT_TRUE(ToJson(s).contains("genus"));
}

TEST(ReconstructHandMesh, PoissonFromAllRoundPointsMeetsTheIssueTargets) {
  test::SceneOptions o;
  o.only_visible = false;
  o.hand_samples = 80000;
  o.flipped_normals = 0;  // unseen points have no cameras to re-orient them
  const HandCase c = MakeCase(o);
  MeshSummary s;
  const TriangleMesh mesh = ReconstructHandMesh(c.Input(), TestOptions(), &s);
  CheckHandMesh(c, mesh, s, 0.4, 1.2, 0.90);
}

// The visibility mesher on the same capture: the surface follows the seen points as closely as
// Poisson's; under the palm, which no camera saw, the minimum cut closes the hand with the
// cheapest lid instead of Poisson's bulge down to the table.
TEST(ReconstructHandMesh, VisibilityFromVisibleHandPointsMatchesTheGroundTruth) {
  const HandCase c = MakeCase({});
  MeshOptions options = TestOptions();
  options.method = MeshMethod::kVisibility;
  MeshSummary s;
  const TriangleMesh mesh = ReconstructHandMesh(c.Input(), options, &s);
  EXPECT_EQ(s.method, "visibility");
  EXPECT_GT(s.visibility_lines, c.points.size());
  EXPECT_GT(s.visibility_inside_cells, 1000u);
  CheckHandMesh(c, mesh, s, 2.4, 9.5, 0.70);  // measured 2.13 mm, 8.74 mm, 0.74
}

// Points all round the hand, most of them seen by no camera (the scene's visibility covers the
// visible ones only): those are seen along their normals.
TEST(ReconstructHandMesh, VisibilityFromAllRoundPointsMeetsTheIssueTargets) {
  test::SceneOptions o;
  o.only_visible = false;
  o.hand_samples = 80000;
  o.flipped_normals = 0;
  const HandCase c = MakeCase(o);
  MeshOptions options = TestOptions();
  options.method = MeshMethod::kVisibility;
  MeshSummary s;
  const TriangleMesh mesh = ReconstructHandMesh(c.Input(), options, &s);
  CheckHandMesh(c, mesh, s, 0.4, 1.2, 0.90);
}

// Oriented points on the surface of a ball (radius 20 mm) with a thin loop (a 1.2 mm tube on a
// 12 mm ring) half outside it: Poisson's surface has a handle, the mesh must not.
TEST(ReconstructHandMesh, AThinLoopIsCutToGenusZero) {
  const double ball = 0.020, ring = 0.012, tube = 0.0012;
  const Eigen::Vector3d ring_centre(0, 0, ball);  // on the ball's top: half the ring outside
  PointCloud cloud;
  std::mt19937 rng(3);
  std::normal_distribution<double> gauss;
  auto ring_distance = [&](const Eigen::Vector3d& p) {  // torus in the x-z plane
    const Eigen::Vector3d q = p - ring_centre;
    return std::hypot(std::hypot(q.x(), q.z()) - ring, q.y()) - tube;
  };
  auto add = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    cloud.positions.push_back(p.cast<float>());
    cloud.normals.push_back(n.normalized().cast<float>());
  };
  while (cloud.positions.size() < 60000) {
    const Eigen::Vector3d d = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
    if (ring_distance(ball * d) > 0) add(ball * d, d);
    // A point on the torus: angle around the ring u, around the tube v.
    const double u = 2 * M_PI * (rng() % 100000) / 1e5, v = 2 * M_PI * (rng() % 100000) / 1e5;
    const Eigen::Vector3d axis(std::cos(u), 0, std::sin(u));
    const Eigen::Vector3d normal = std::cos(v) * axis + std::sin(v) * Eigen::Vector3d::UnitY();
    const Eigen::Vector3d p = ring_centre + ring * axis + tube * normal;
    if (p.norm() > ball) add(p, normal);
  }
  const std::vector<std::vector<uint32_t>> vis;
  const std::vector<Eigen::Vector3d> centres;
  MeshOptions o = TestOptions();
  o.sample_spacing_mm = 0.4;
  o.grid_voxel_mm = 0.25;
  MeshSummary s;
  const TriangleMesh mesh = ReconstructHandMesh({cloud, vis, centres, std::nullopt, 1}, o, &s);
  std::printf("%zu faces, genus %d, %d handle(s) cut (%zu voxels)\n", s.final.faces, s.final.genus,
              s.handles_cut, s.cut_voxels);
  EXPECT_TRUE(s.final.watertight);
  EXPECT_EQ(s.final.components, 1);
  EXPECT_EQ(s.final.genus, 0);
  EXPECT_EQ(s.handles_cut, 1);    // the loop was there, and was cut once
  EXPECT_LT(s.cut_voxels, 200u);  // through the tube (~ pi (1.2 / 0.25)^2 = 72 voxels)
  // The rest of the loop is still there: a point on the ring's top is inside the mesh.
  const RayCaster caster(mesh.vertices, mesh.faces);
  EXPECT_TRUE(Inside(caster, ring_centre + Eigen::Vector3d(0, 0, ring)));
}

// The GT hand masks of samples/hand24, one per camera of the scene.
std::vector<MeshView> GtMaskViews(const test::HandScene& scene) {
  std::vector<MeshView> views;
  for (const auto& cam : scene.cameras) {
    const auto png = test::Hand24Gt() / "masks" /
                     std::filesystem::path(cam.name).replace_extension(".png").filename();
    cv::Mat mask = cv::imread(png.string(), cv::IMREAD_GRAYSCALE);
    EXPECT_FALSE(mask.empty()) << png;
    views.push_back({cam.camera, cam.cam_from_world, mask});
  }
  return views;
}

// Two runs give the same surface, not always the same triangles: CGAL 5.5's Poisson solution on
// the same points can differ in its last digits from run to run (measured here: two outcomes,
// the implicit function 1e-5 relative apart, 0.0002 ml of 367 ml), and the decimation turns that
// into other triangles of the same surface (0.0007 mm mean, 0.15 mm max apart). Its racy
// barycentric cache, which made runs differ by garbage values, is filled before the threads
// read it (cgal_ops.cpp).
TEST(ReconstructHandMesh, TwoRunsGiveTheSameSurface) {
  const HandCase c = MakeCase({});
  MeshInput input = c.Input();
  input.views = GtMaskViews(c.scene);
  MeshSummary sa, sb;
  const TriangleMesh a = ReconstructHandMesh(input, TestOptions(), &sa);
  const TriangleMesh b = ReconstructHandMesh(input, TestOptions(), &sb);
  const auto checksum = [](const TriangleMesh& m) {  // to compare runs, builds and machines
    double sum = 0;
    for (size_t i = 0; i < m.vertices.size(); ++i)
      sum += (i % 101 + 1) * m.vertices[i].cast<double>().dot(Eigen::Vector3d(1, 2, 3));
    return sum;
  };
  const Accuracy ab = Compare(a, b), ba = Compare(b, a);
  std::printf(
      "mesh checksums %.17g %.17g; %.6f / %.6f ml; run 1 to run 2 mean %.5f max %.5f mm, back "
      "mean %.5f max %.5f mm\n",
      checksum(a), checksum(b), sa.volume_ml, sb.volume_ml, ab.mean_mm, ab.max_mm, ba.mean_mm,
      ba.max_mm);
  EXPECT_EQ(sa.final.faces, sb.final.faces);
  EXPECT_EQ(sa.final.genus, sb.final.genus);
  EXPECT_EQ(sa.final.watertight, sb.final.watertight);
  EXPECT_NEAR(sa.volume_ml, sb.volume_ml, 1e-4 * sa.volume_ml);
  EXPECT_LT(std::max(ab.mean_mm, ba.mean_mm), 0.01);
  EXPECT_LT(std::max(ab.max_mm, ba.max_mm), 0.5);  // half the sample spacing
}

TEST(ReconstructHandMesh, MaskCarvingBoundsTheUnseenPalm) {
  const HandCase c = MakeCase({});
  MeshInput input = c.Input();
  MeshSummary plain, carved;
  const TriangleMesh without = ReconstructHandMesh(input, TestOptions(), &plain);
  input.views = GtMaskViews(c.scene);
  const TriangleMesh with = ReconstructHandMesh(input, TestOptions(), &carved);
  const Accuracy a = Compare(without, c.gt_cut), b = Compare(with, c.gt_cut);
  const double gt_ml = AnalyseMesh(c.gt_cut).volume * 1e6;
  std::printf(
      "without masks: mean %.3f p95 %.3f mm, %.1f ml; with: mean %.3f p95 %.3f mm, %.1f "
      "ml (GT %.1f ml), %d views, %zu samples carved\n",
      a.mean_mm, a.p95_mm, plain.volume_ml, b.mean_mm, b.p95_mm, carved.volume_ml, gt_ml,
      carved.carve_views, carved.carved_samples);
  EXPECT_EQ(carved.carve_views, static_cast<int>(c.scene.cameras.size()));
  // Measured (GT masks, visible points, carve_min_views 4): mean 1.10 -> 1.00 mm, p95 5.6 -> 5.0
  // mm, volume 370 -> 362 ml against 327 ml. What the masks cannot bound is under the palm (no
  // camera sees between the palm and the table): the volume still errs on the large side there.
  EXPECT_LT(b.mean_mm, a.mean_mm);
  EXPECT_LT(b.p95_mm, a.p95_mm);
  EXPECT_LT(std::abs(carved.volume_ml - gt_ml), std::abs(plain.volume_ml - gt_ml));
  EXPECT_GT(carved.volume_ml, gt_ml * 0.97);  // the masks did not carve into the hand
  CheckHandMesh(c, with, carved, 1.3, 6.5, 0.75);
}

// The segment stage's masks end at the wrist cut: the forearm beyond it is "not hand" there.
// Pixels whose first hit on the GT hand lies beyond the cut are cleared.
void ClearForearm(const RayCaster& gt, const CutPlane& cut, MeshView* v) {
  const Eigen::Quaterniond world_from_cam = v->cam_from_world.rotation.conjugate();
  const Eigen::Vector3d centre = CameraCenter(v->cam_from_world);
  for (int r = 0; r < v->mask.rows; ++r)
    for (int c = 0; c < v->mask.cols; ++c) {
      if (v->mask.at<uint8_t>(r, c) == 0) continue;
      const Eigen::Vector3d dir =
          world_from_cam * CameraRayFromImage(v->camera, {c + 0.5, r + 0.5});
      const RayHit hit = gt.Intersect({centre.cast<float>(), dir.cast<float>()});
      if (!hit.hit()) continue;
      const Eigen::Vector3d p = centre + hit.distance * dir;
      if (cut.normal.dot(p) - cut.offset < 0) v->mask.at<uint8_t>(r, c) = 0;
    }
}

TEST(ReconstructHandMesh, MasksEndingAtTheWristCutKeepTheWristsUnderside) {
  // Seen from behind the cut, the forearm (cleared from the masks) stands in front of the
  // wrist's underside, which no camera sees: those views must not carve it.
  const HandCase c = MakeCase({});
  MeshInput input = c.Input();
  input.views = GtMaskViews(c.scene);
  MeshSummary whole_s, cut_s;
  const TriangleMesh whole = ReconstructHandMesh(input, TestOptions(), &whole_s);
  const RayCaster gt(c.scene.gt.vertices, c.scene.gt.faces);
  ParallelFor(0, static_cast<int>(input.views.size()),
              [&](int i) { ClearForearm(gt, c.cut, &input.views[i]); });
  const TriangleMesh cut = ReconstructHandMesh(input, TestOptions(), &cut_s);
  const Accuracy a = Compare(whole, c.gt_cut), b = Compare(cut, c.gt_cut);
  std::printf(
      "GT masks: mean %.3f p95 %.3f mm, completeness@1mm %.3f, %.1f ml; masks ending at the cut: "
      "mean %.3f p95 %.3f mm, completeness@1mm %.3f, %.1f ml; forearm on the table %d\n",
      a.mean_mm, a.p95_mm, a.completeness_1mm, whole_s.volume_ml, b.mean_mm, b.p95_mm,
      b.completeness_1mm, cut_s.volume_ml, cut_s.forearm_on_support);
  EXPECT_TRUE(cut_s.forearm_on_support);
  EXPECT_NEAR(cut_s.volume_ml, whole_s.volume_ml, 0.01 * whole_s.volume_ml);
  EXPECT_LT(b.mean_mm, a.mean_mm + 0.05);
  EXPECT_GT(b.completeness_1mm, a.completeness_1mm - 0.01);
}

TEST(ReconstructHandMesh, OneBadMaskDoesNotCutAFingerOff) {
  const HandCase c = MakeCase({});
  MeshInput input = c.Input();
  input.views = GtMaskViews(c.scene);
  // Erase the index finger (joints 5-8) from the first carve_min_views - 1 views that see its
  // tip: that many bad masks are tolerated.
  const auto& j = c.scene.joints;
  int erased = 0;
  for (MeshView& v : input.views) {
    if (erased == MeshOptions{}.carve_min_views - 1) break;
    Eigen::Vector2d tip, mcp;
    if (!ProjectWorldPoint(v.camera, v.cam_from_world, j[8], &tip) ||
        !ProjectWorldPoint(v.camera, v.cam_from_world, j[5], &mcp))
      continue;
    if (v.mask.at<uint8_t>(static_cast<int>(tip.y()), static_cast<int>(tip.x())) == 0) continue;
    cv::line(v.mask, {static_cast<int>(tip.x()), static_cast<int>(tip.y())},
             {static_cast<int>(mcp.x()), static_cast<int>(mcp.y())}, 0, 60);
    ++erased;
  }
  EXPECT_EQ(erased, MeshOptions{}.carve_min_views - 1);
  MeshSummary s;
  const TriangleMesh mesh = ReconstructHandMesh(input, TestOptions(), &s);
  const RayCaster rec(mesh.vertices, mesh.faces);
  EXPECT_TRUE(Inside(rec, 0.5 * (j[6] + j[7]))) << "the index finger was carved away";
  input.views[0].mask = cv::Mat(3, 3, CV_8UC1, cv::Scalar(255));  // not the camera's size
  EXPECT_THROW(ReconstructHandMesh(input, TestOptions(), nullptr), Error);
}

}  // namespace
}  // namespace handrig
