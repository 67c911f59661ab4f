// Free-space carving: the space the depth maps see through is not hand.
#include "../../src/mesh/free_space.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "../../src/mesh/mask_hull.h"
#include "../../src/mesh/wrist_section.h"
#include "handrig/geometry/marching_cubes.h"
#include "handrig/geometry/mesh_distance.h"
#include "handrig/geometry/raycast.h"
#include "handrig/mesh/mesh.h"
#include "inside.h"

namespace handrig {
namespace {

using mesh_internal::FreeSpace;
using mesh_internal::kNotCarved;

// A camera 0.3 m above the origin looking down (-z), 64 x 48 px, f = 60 px.
MeshView TopView() {
  MeshView v;
  v.camera = MakeCamera(CameraModel::kPinhole, 64, 48, 60, {32, 24});
  v.cam_from_world = LookAt({0, 0, 0.3}, {0, 0, 0}, Eigen::Vector3d::UnitY());
  return v;
}

TEST(FreeSpace, InFrontOfTheDepthIsEmptyBehindItIsNot) {
  MeshView v = TopView();
  v.depth = FloatMap::Filled(64, 48, 1, 0.3f);  // the table z = 0, seen from 0.3 m
  const std::vector<MeshView> views{v};
  const FreeSpace free(views, {}, 0, 1, 0.001);
  EXPECT_EQ(free.num_views(), 1);
  // 0.1 m above the table: in front of the depth by 0.1 m, less the 1 mm margin.
  EXPECT_NEAR(free.SignedDistance({0.01, 0.01, 0.1}), 0.1 - 0.001, 1e-6);
  // 0.5 mm above the table: within the margin.
  EXPECT_LT(free.SignedDistance({0, 0, 0.0005}), 0);
  // Behind the surface (under the table): not carved.
  EXPECT_LT(free.SignedDistance({0, 0, -0.01}), 0);
  // Outside the image: this view says nothing.
  EXPECT_EQ(free.SignedDistance({1, 0, 0.1}), kNotCarved);
  // Two views needed, one has depth: nothing is carved.
  EXPECT_EQ(FreeSpace(views, {}, 0, 2, 0.001).SignedDistance({0, 0, 0.1}), kNotCarved);
}

TEST(FreeSpace, AViewWithoutDepthCarvesNothing) {
  MeshView none = TopView();  // no depth map
  MeshView invalid = TopView();
  invalid.depth = FloatMap::Filled(64, 48, 1, 0.0f);  // every pixel unknown
  const std::vector<MeshView> views{none, invalid};
  const FreeSpace free(views, {}, 0, 1, 0.001);
  EXPECT_EQ(free.num_views(), 0);
  EXPECT_EQ(free.SignedDistance({0, 0, 0.1}), kNotCarved);
  // Unknown depth at the pixel of the point, known elsewhere: nothing there.
  MeshView holed = TopView();
  holed.depth = FloatMap::Filled(64, 48, 1, 0.3f);
  for (int r = 20; r < 28; ++r)
    for (int c = 28; c < 36; ++c) holed.depth.at(r, c) = 0;
  const std::vector<MeshView> one{holed};
  EXPECT_EQ(FreeSpace(one, {}, 0, 1, 0.001).SignedDistance({0, 0, 0.1}), kNotCarved);
  EXPECT_GT(FreeSpace(one, {}, 0, 1, 0.001).SignedDistance({0.05, 0.05, 0.1}), 0);
}

TEST(FreeSpace, SmallerDepthMapsAndTheNearerSideOfAnEdge) {
  MeshView v = TopView();
  // Half the camera's size; a box 0.1 m tall (depth 0.2) on the left half of the image.
  v.depth = FloatMap::Filled(32, 24, 1, 0.3f);
  for (int r = 0; r < 24; ++r)
    for (int c = 0; c < 16; ++c) v.depth.at(r, c) = 0.2f;
  const std::vector<MeshView> views{v};
  const FreeSpace free(views, {}, 0, 1, 0);
  // Camera pixel x = 20 (map 10): the box; z-depth of a point at height h is 0.3 - h.
  const double x_box = (20 - 32) * 0.3 / 60, x_table = (44 - 32) * 0.3 / 60;
  EXPECT_NEAR(free.SignedDistance({x_box, 0, 0.05}), 0.2 - 0.25, 1e-6);  // inside the box
  EXPECT_NEAR(free.SignedDistance({x_table, 0, 0.05}), 0.05, 1e-6);      // above the table
  // On the edge's pixel (camera x = 32, between map pixels 15 and 16) the box's depth wins.
  EXPECT_NEAR(free.SignedDistance({0, 0, 0.15}), 0.2 - 0.15, 1e-6);
}

TEST(FreeSpace, NothingIsCarvedBehindTheHandsSamples) {
  // The depth map says "table" everywhere (it missed the hand), but a sample 0.1 m above the
  // table is in front: nothing behind the sample's disc is carved, beside it the table decides.
  MeshView v = TopView();
  v.depth = FloatMap::Filled(64, 48, 1, 0.3f);
  const std::vector<MeshView> views{v};
  const std::vector<Eigen::Vector3d> samples{{0, 0, 0.1}};
  const FreeSpace free(views, samples, 0.01, 1, 0.001);
  EXPECT_LT(free.SignedDistance({0, 0, 0.09}), 0);        // under the sample
  EXPECT_LT(free.SignedDistance({0.005, 0, 0.09}), 0);    // under its disc
  EXPECT_GT(free.SignedDistance({0.02, 0, 0.09}), 0.08);  // beside it
  EXPECT_GT(free.SignedDistance({0, 0, 0.11}), 0);        // in front of it
}

// A wrist lying on the table (z = 0) along y, cut at y = 0 (the hand at y > 0): the cameras see
// its top (a half circle of radius 20 mm at height 20 mm), and a fingertip touches the table.
std::vector<Eigen::Vector3d> LyingWristSamples() {
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i <= 36; ++i) {
    const double a = M_PI * i / 36;
    for (double y : {0.0, 0.002, 0.004})
      samples.push_back({0.02 * std::cos(a), y, 0.02 + 0.02 * std::sin(a)});
  }
  for (int i = 0; i < 200; ++i) samples.push_back({0, 0.05 + 0.0005 * i, 0.001});
  return samples;
}
const CutPlane kWristCut{Eigen::Vector3d::UnitY(), 0};
const CutPlane kTable{Eigen::Vector3d::UnitZ(), 0};

TEST(WristSection, TheForearmHidesWhatLiesInItsShadowFromCamerasBehindTheCut) {
  const auto samples = LyingWristSamples();
  const auto section = mesh_internal::MakeWristSection(kWristCut, {kTable}, samples, 0.001);
  // The cap covers what was seen; the forearm reaches down to the table.
  EXPECT_TRUE(section.on_support);
  EXPECT_FALSE(mesh_internal::InsideConvex(section.hull, section.InPlane({0, 0, 0.005})));
  EXPECT_TRUE(mesh_internal::InsideConvex(section.forearm, section.InPlane({0, 0, 0.005})));
  EXPECT_TRUE(mesh_internal::InsideConvex(section.hull, section.InPlane({0, 0, 0.03})));
  // Held 0.1 m above the table: the forearm is what was seen.
  std::vector<Eigen::Vector3d> raised = samples;
  for (auto& p : raised) p.z() += 0.1;
  EXPECT_FALSE(mesh_internal::MakeWristSection(kWristCut, {kTable}, raised, 0.001).on_support);
  // The underside of the wrist just past the cut, seen from a camera behind and above the
  // forearm: hidden. From a camera in front of the hand, or beside the forearm: not.
  const Eigen::Vector3d under{0, 0.01, 0.005};
  EXPECT_TRUE(section.ForearmHides(under, {0, -0.3, 0.2}, 0));
  EXPECT_FALSE(section.ForearmHides(under, {0, 0.3, 0.2}, 0));
  EXPECT_FALSE(section.ForearmHides(under, {0.3, -0.01, 0.005}, 0));
  // A ray that passes 2 mm beside the section: hidden only with a wider margin.
  const Eigen::Vector3d beside{0.022, 0.01, 0.005};
  EXPECT_FALSE(section.ForearmHides(beside, {0.022, -0.3, 0.005}, 0.001));
  EXPECT_TRUE(section.ForearmHides(beside, {0.022, -0.3, 0.005}, 0.003));
}

TEST(MaskHull, AViewBehindTheCutSaysNothingInTheForearmsShadow) {
  // One camera behind and above the forearm looking at the wrist's underside; its mask has the
  // hand elsewhere (the forearm and sleeve cover the point's pixel).
  const Eigen::Vector3d under{0, 0.01, 0.005};
  MeshView v;
  v.camera = MakeCamera(CameraModel::kPinhole, 64, 48, 60, {32, 24});
  v.cam_from_world = LookAt({0, -0.3, 0.2}, under, Eigen::Vector3d::UnitZ());
  v.mask = cv::Mat::zeros(48, 64, CV_8UC1);
  v.mask.rowRange(0, 8).setTo(255);
  const std::vector<MeshView> views{v};
  const auto section =
      mesh_internal::MakeWristSection(kWristCut, {kTable}, LyingWristSamples(), 0.001);
  EXPECT_GT(mesh_internal::MaskHull(views, 1, nullptr, 0).SignedDistance(under), 0);
  EXPECT_EQ(mesh_internal::MaskHull(views, 1, &section, 0.001).SignedDistance(under), kNotCarved);
  // Above the forearm's top the mask decides.
  const Eigen::Vector3d above{0, 0.01, 0.06};
  EXPECT_GT(mesh_internal::MaskHull(views, 1, &section, 0.001).SignedDistance(above), 0);
}

TEST(MinPoolDepth, KeepsTheNearestValidDepthOfEachBlock) {
  FloatMap d = FloatMap::Filled(5, 3, 1, 0.0f);
  d.at(0, 0) = 2;
  d.at(1, 1) = 1;  // block (0, 0): min 1
  d.at(0, 2) = 3;  // block (0, 1): 3 (the others invalid)
  d.at(2, 4) = 4;  // block (1, 2)
  const FloatMap p = MinPoolDepth(d, 2);
  ASSERT_EQ(p.width, 3);
  ASSERT_EQ(p.height, 2);
  EXPECT_EQ(p.at(0, 0), 1);
  EXPECT_EQ(p.at(0, 1), 3);
  EXPECT_EQ(p.at(0, 2), 0);  // nothing valid
  EXPECT_EQ(p.at(1, 0), 0);
  EXPECT_EQ(p.at(1, 2), 4);
}

// Two fingers (capsules of radius 8 mm, 5 mm apart, along y) lying on a table at z = 0, joined by
// a palm (a capsule along x at their proximal end). The points cover only what faces up (MVS sees
// neither the fingers' undersides nor the narrow gap's lower half); the depth maps of all views
// see the table through the gap and beside the fingers.
struct FingerScene {
  static constexpr double kRadius = 0.008, kGap = 0.005;
  static constexpr double kHalfLength = 0.03;
  double x_axis = kRadius + kGap / 2;  // finger axes at x = +-x_axis, z = kRadius

  static double Capsule(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& b) {
    const Eigen::Vector3d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    return (p - (a + t * ab)).norm() - kRadius;
  }
  double Distance(const Eigen::Vector3d& p) const {
    const double z = kRadius, palm_y = -kHalfLength;
    double d = Capsule(p, {-x_axis, palm_y, z}, {-x_axis, kHalfLength, z});
    d = std::min(d, Capsule(p, {x_axis, palm_y, z}, {x_axis, kHalfLength, z}));
    return std::min(d, Capsule(p, {-x_axis, palm_y, z}, {x_axis, palm_y, z}));
  }
};

struct FingerCase {
  FingerScene scene;
  TriangleMesh gt;
  PointCloud points;
  std::vector<std::vector<uint32_t>> visibility;
  std::vector<Eigen::Vector3d> centres;
  std::vector<MeshView> views;  // with depth maps (half the camera's size, 0.3 mm noise)
};

FingerCase MakeFingerCase() {
  FingerCase c;
  const FingerScene& s = c.scene;
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-0.03, -0.05, -0.001),
                                Eigen::Vector3d(0.03, 0.05, 0.02));
  c.gt = MarchingCubes([&](const Eigen::Vector3d& p) { return s.Distance(p); }, box, 0.0004);
  // Occluders: the fingers and the table.
  std::vector<Eigen::Vector3f> verts = c.gt.vertices;
  std::vector<Eigen::Vector3i> faces = c.gt.faces;
  const int b = static_cast<int>(verts.size());
  for (const auto& q : {Eigen::Vector3f(-1, -1, 0), Eigen::Vector3f(1, -1, 0),
                        Eigen::Vector3f(1, 1, 0), Eigen::Vector3f(-1, 1, 0)})
    verts.push_back(q);
  faces.emplace_back(b, b + 1, b + 2);
  faces.emplace_back(b, b + 2, b + 3);
  const RayCaster caster(verts, faces);
  // Rings of twelve views at 55 and six at 75 degrees elevation, one from the top, two along the
  // fingers.
  std::vector<Eigen::Vector3d> eyes;
  for (int i = 0; i < 18; ++i) {
    const double a = 2 * M_PI * i / (i < 12 ? 12 : 6), e = (i < 12 ? 55 : 75) * M_PI / 180;
    eyes.emplace_back(0.25 * std::cos(e) * std::cos(a), 0.25 * std::cos(e) * std::sin(a),
                      0.25 * std::sin(e));
  }
  eyes.emplace_back(0.01, 0.0, 0.25);
  eyes.emplace_back(0.0, 0.22, 0.12);
  eyes.emplace_back(0.0, -0.22, 0.12);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.0003);
  for (const Eigen::Vector3d& eye : eyes) {
    MeshView v;
    v.camera = MakeCamera(CameraModel::kPinhole, 640, 480, 800, {320, 240});
    v.cam_from_world = LookAt(eye, {0, 0, 0.005}, Eigen::Vector3d::UnitZ());
    v.depth = FloatMap::Filled(320, 240, 1, 0.0f);
    const Rigid3d world_from_cam = v.cam_from_world.Inverse();
    for (int r = 0; r < 240; ++r)
      for (int col = 0; col < 320; ++col) {
        const Eigen::Vector3d ray = CameraRayFromImage(v.camera, {2 * col + 1.0, 2 * r + 1.0});
        Ray w;
        w.origin = eye.cast<float>();
        w.direction = (world_from_cam.rotation * ray).cast<float>();  // t = z-depth
        const RayHit h = caster.Intersect(w);
        if (h.hit()) v.depth.at(r, col) = static_cast<float>(h.distance + noise(rng));
      }
    c.views.push_back(std::move(v));
    c.centres.push_back(eye);
  }
  // Points on the upward-facing surface, seen by at least two views.
  const SurfaceSamples samples = SampleSurface(c.gt.vertices, c.gt.faces, 60000, 9);
  for (size_t i = 0; i < samples.points.size(); ++i) {
    const Eigen::Vector3i f = c.gt.faces[samples.faces[i]];
    const Eigen::Vector3d n = (c.gt.vertices[f[1]] - c.gt.vertices[f[0]])
                                  .cross(c.gt.vertices[f[2]] - c.gt.vertices[f[0]])
                                  .cast<double>()
                                  .normalized();
    if (n.z() < 0.25) continue;
    std::vector<uint32_t> vis;
    for (size_t v = 0; v < eyes.size(); ++v) {
      const Eigen::Vector3d to = eyes[v] - samples.points[i];
      if (n.dot(to.normalized()) < 0.2) continue;
      Ray ray;
      ray.origin = samples.points[i].cast<float>();
      ray.direction = to.normalized().cast<float>();
      ray.t_near = 0.0003f;
      ray.t_far = static_cast<float>(to.norm());
      if (!caster.Occluded(ray)) vis.push_back(static_cast<uint32_t>(v));
    }
    if (vis.size() < 2) continue;
    c.points.positions.push_back((samples.points[i] + noise(rng) * n).cast<float>());
    c.points.normals.push_back(n.cast<float>());
    c.visibility.push_back(std::move(vis));
  }
  return c;
}

struct FingerResult {
  int gap_inside = 0;  // of the probes in the gap between the fingers, those inside the mesh
  int gap_probes = 0;
  double between_mean_mm = 0;  // surface between the finger axes, below them: distance to GT
  double between_p95_mm = 0;
  bool axes_inside = true;  // the fingers themselves were not carved
};

FingerResult Measure(const FingerCase& c, const TriangleMesh& mesh) {
  FingerResult r;
  const RayCaster rec(mesh.vertices, mesh.faces);
  // Probes in the gap, along the fingers (from 2 mm beyond the palm's edge), from 2 mm above the
  // table to the axes' height (within the 1 mm margin of the table a film of Poisson's web is
  // left: nothing proves it empty).
  for (double y = -0.02; y <= 0.025; y += 0.005)
    for (double z : {0.002, 0.0035, 0.005, 0.007}) {
      ++r.gap_probes;
      r.gap_inside += Inside(rec, {0, y, z});
    }
  for (double y = -0.02; y <= 0.02; y += 0.01)
    for (double x : {-c.scene.x_axis, c.scene.x_axis})
      r.axes_inside = r.axes_inside && Inside(rec, {x, y, FingerScene::kRadius});
  const MeshDistance to_gt(c.gt.vertices, c.gt.faces);
  const SurfaceSamples s = SampleSurface(mesh.vertices, mesh.faces, 50000, 3);
  std::vector<Eigen::Vector3d> under;
  for (const auto& p : s.points)
    if (p.z() < FingerScene::kRadius && std::abs(p.x()) < c.scene.x_axis &&
        p.y() > -FingerScene::kHalfLength + FingerScene::kRadius)
      under.push_back(p);
  std::vector<double> d = to_gt.Distances(under);
  for (double x : d) r.between_mean_mm += x * 1000 / d.size();
  std::sort(d.begin(), d.end());
  r.between_p95_mm = d.empty() ? 0 : d[d.size() * 95 / 100] * 1000;
  return r;
}

TEST(ReconstructHandMesh, FreeSpaceSeparatesFingersOnATable) {
  const FingerCase c = MakeFingerCase();
  const CutPlane table{Eigen::Vector3d::UnitZ(), 0};
  MeshInput input{c.points, c.visibility, c.centres, std::nullopt, 1, {table}};
  MeshOptions options;
  MeshSummary plain, carved;
  const TriangleMesh without = ReconstructHandMesh(input, options, &plain);
  input.views = c.views;  // depth maps, no masks
  const TriangleMesh with = ReconstructHandMesh(input, options, &carved);
  const FingerResult a = Measure(c, without), b = Measure(c, with);
  std::printf(
      "%zu points; without free space: %d/%d gap probes inside, between the fingers mean %.2f "
      "p95 %.2f mm; with (%d views, %zu grid points carved): %d/%d, mean %.2f p95 %.2f mm, "
      "genus %d\n",
      c.points.size(), a.gap_inside, a.gap_probes, a.between_mean_mm, a.between_p95_mm,
      carved.freespace_views, carved.freespace_carved_points, b.gap_inside, b.gap_probes,
      b.between_mean_mm, b.between_p95_mm, carved.final.genus);
  EXPECT_EQ(carved.freespace_views, static_cast<int>(c.views.size()));
  // Without the depth maps Poisson webs the fingers together under the gap.
  EXPECT_GE(a.gap_inside, a.gap_probes / 4);
  // With them the gap is empty and the surface between the fingers is closer to the truth. (Under
  // the fingers no view sees the table: there the surface stays Poisson's guess. Measured: 36/36
  // -> 0/36 probes, mean 1.76 -> 1.52 mm, p95 4.67 -> 4.41 mm.)
  EXPECT_EQ(b.gap_inside, 0);
  EXPECT_LT(b.between_mean_mm, 0.9 * a.between_mean_mm);
  EXPECT_LT(b.between_p95_mm, a.between_p95_mm);
  EXPECT_TRUE(b.axes_inside) << "free space carved into a finger";
  EXPECT_TRUE(carved.final.watertight);
  EXPECT_EQ(carved.final.components, 1);
  EXPECT_EQ(carved.final.genus, 0);
}

TEST(ReconstructHandMesh, ViewsWithoutDepthChangeNothing) {
  const FingerCase c = MakeFingerCase();
  const CutPlane table{Eigen::Vector3d::UnitZ(), 0};
  MeshInput input{c.points, c.visibility, c.centres, std::nullopt, 1, {table}};
  const TriangleMesh plain = ReconstructHandMesh(input, {}, nullptr);
  for (MeshView v : c.views) {
    v.depth = {};
    input.views.push_back(v);
  }
  MeshSummary s;
  const TriangleMesh same = ReconstructHandMesh(input, {}, &s);
  EXPECT_EQ(s.freespace_views, 0);
  EXPECT_EQ(s.freespace_carved_points, 0u);
  EXPECT_TRUE(same.vertices == plain.vertices);
  EXPECT_TRUE(same.faces == plain.faces);
}

}  // namespace
}  // namespace handrig
