#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "handrig/mvs/mvs.h"
#include "handrig/mvs/patch_match.h"
#include "synthetic_scene.h"

namespace handrig {
namespace {

TEST(MvsOptions, DefaultsPassAndBadValuesAreNamed) {
  MvsOptions options;
  EXPECT_NO_THROW(options.Check());
  options.window_step = 3;
  try {
    options.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("mvs.window_step"), std::string::npos);
  }
  options = MvsOptions();
  options.max_cached_views = options.num_source_views;  // the reference and its sources must fit
  EXPECT_THROW(options.Check(), InputError);
  options = MvsOptions();
  options.filter_free_space_rel_gap = 0;
  EXPECT_THROW(options.Check(), InputError);
  options = MvsOptions();
  options.highlight_radius_px = 0;
  EXPECT_THROW(options.Check(), InputError);
  options = MvsOptions();
  options.filter_num_source_views = 0;
  EXPECT_THROW(options.Check(), InputError);
  options = MvsOptions();
  options.num_geom_passes = 0;
  EXPECT_THROW(options.Check(), InputError);
  MvsOptions o2;
  EXPECT_EQ(FieldsOf(o2).size(), 38u);
  for (const Field& f : FieldsOf(o2))
    if (f.name == "roi") {
      EXPECT_EQ(f.type, "full|hand");
      f.set("hand");
    }
  EXPECT_EQ(o2.roi, MvsRoi::kHand);
}

TEST(Ncc, HandComputedValues) {
  const float a[] = {1, 2, 3, 4}, up[] = {2, 4, 6, 8}, down[] = {4, 3, 2, 1}, w1[] = {1, 1, 1, 1};
  EXPECT_NEAR(WeightedNcc(a, up, w1, 4), 1, 1e-6);
  EXPECT_NEAR(WeightedNcc(a, down, w1, 4), -1, 1e-6);
  // Unweighted: means 0.5 and 0.75, cov 0.5, variances 1 and 0.75 -> 0.5 / sqrt(0.75).
  const float b[] = {0, 1, 0, 1}, c[] = {0, 1, 1, 1};
  EXPECT_NEAR(WeightedNcc(b, c, w1, 4), 0.5 / std::sqrt(0.75), 1e-6);
  // Weighted (2, 1, 1, 0): means 0.25 and 0.5; Σw·da·db = 0.5, Σw·da² = 0.75, Σw·db² = 1.
  const float w2[] = {2, 1, 1, 0};
  EXPECT_NEAR(WeightedNcc(b, c, w2, 4), 0.5 / std::sqrt(0.75), 1e-6);
  // A flat patch is the worst match, not a division by zero.
  const float flat[] = {0.5f, 0.5f, 0.5f, 0.5f};
  EXPECT_EQ(WeightedNcc(a, flat, w1, 4), -1);
  EXPECT_NEAR(BilateralWeight(0.2f, 25, 0.2f, 5), std::exp(-1.0), 1e-6);
  EXPECT_NEAR(BilateralWeight(0, 0, 0.2f, 5), 1, 1e-6);
}

TEST(PlaneHomography, FrontoParallelPlaneIsADisparityShift) {
  // Source camera b to the right of the reference: t = -b x; plane z = Z, normal (0,0,-1), d = Z.
  const double f = 500, b = 0.1, z = 2;
  Eigen::Matrix3d k;
  k << f, 0, 320, 0, f, 240, 0, 0, 1;
  Rigid3d src_from_ref;
  src_from_ref.translation = Eigen::Vector3d(-b, 0, 0);
  const Eigen::Matrix3d h = PlaneHomography(k, k, src_from_ref, {0, 0, -1}, z);
  const Eigen::Vector3d q = h * Eigen::Vector3d(100.5, 50.5, 1);
  EXPECT_NEAR(q.x() / q.z(), 100.5 - f * b / z, 1e-9);  // disparity f b / Z = 25 px
  EXPECT_NEAR(q.y() / q.z(), 50.5, 1e-9);
}

TEST(PlaneHomography, MapsPointsOfASlantedPlaneLikeProjection) {
  const Camera cr{1, CameraModel::kPinhole, 640, 480, {520, 510, 321, 239}};
  const Camera cs{2, CameraModel::kPinhole, 800, 600, {610, 600, 402, 298}};
  Rigid3d src_from_ref;
  src_from_ref.rotation = Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, 1, 0.1).normalized());
  src_from_ref.translation = Eigen::Vector3d(-0.3, 0.05, 0.02);
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.3, -1).normalized();
  const Eigen::Vector3d x0(0.1, -0.05, 1.5);
  const double d = -n.dot(x0);
  const Eigen::Matrix3d h =
      PlaneHomography(CalibrationMatrix(cr), CalibrationMatrix(cs), src_from_ref, n, d);
  for (const Eigen::Vector2d& px :
       {Eigen::Vector2d(10.5, 20.5), Eigen::Vector2d(321, 239), Eigen::Vector2d(600.25, 400.75)}) {
    const Eigen::Vector3d ray = CameraRayFromImage(cr, px);
    const Eigen::Vector3d x = ray * (d / -n.dot(ray));  // the plane point on this pixel's ray
    const Eigen::Vector2d expected = ImageFromCamera(cs, src_from_ref * x);
    const Eigen::Vector3d q = h * Eigen::Vector3d(px.x(), px.y(), 1);
    EXPECT_NEAR(q.x() / q.z(), expected.x(), 1e-8);
    EXPECT_NEAR(q.y() / q.z(), expected.y(), 1e-8);
  }
}

// Reference at the origin looking along +z; sources to its right at the given angles (seen from
// points at depth 1) sharing the given numbers of points.
SparseModel AngleModel(const std::vector<std::pair<double, int>>& sources) {
  SparseModel model;
  model.cameras[1] = Camera{1, CameraModel::kPinhole, 100, 100, {100, 100, 50, 50}};
  auto add_image = [&](uint32_t id, double x) {
    Image im;
    im.id = id;
    im.camera_id = 1;
    im.name = "im" + std::to_string(id);
    im.cam_from_world_translation = Eigen::Vector3d(-x, 0, 0);  // centre at (x, 0, 0)
    model.images[id] = im;
  };
  add_image(1, 0);
  uint64_t pid = 1;
  for (size_t s = 0; s < sources.size(); ++s) {
    const uint32_t id = static_cast<uint32_t>(s + 2);
    add_image(id, std::tan(sources[s].first * M_PI / 180));
    for (int k = 0; k < sources[s].second; ++k, ++pid) {
      Point3D p;
      p.id = pid;
      p.xyz = Eigen::Vector3d(0.001 * k, 0.001 * k, 1);
      for (uint32_t im : {1u, id}) {
        Image& image = model.images[im];
        p.track.push_back({im, static_cast<uint32_t>(image.points2d.size())});
        image.points2d.push_back({50, 50});
        image.point3d_ids.push_back(pid);
      }
      model.points[pid] = p;
    }
  }
  return model;
}

TEST(SelectSourceViews, RanksBySharedPointsAndDropsTinyBaselines) {
  // im2: 10°, 50 points (score 50); im3: 0.5°, 100 points (too small); im4: 20°, 30 points
  // (30); im5: 5°, 80 points (80 * (5 / 10)^2 = 20).
  const SparseModel model = AngleModel({{10, 50}, {0.5, 100}, {20, 30}, {5, 80}});
  const auto views = SelectSourceViews(model, 1, {8, 2, 60, 10});
  ASSERT_EQ(views.size(), 3u);
  EXPECT_EQ(views[0].image_id, 2u);
  EXPECT_EQ(views[0].shared_points, 50);
  EXPECT_NEAR(views[0].median_angle_deg, 10, 0.2);
  EXPECT_EQ(views[1].image_id, 4u);
  EXPECT_EQ(views[2].image_id, 5u);
  EXPECT_EQ(SelectSourceViews(model, 1, {1, 2, 60, 10}).size(), 1u);
  EXPECT_EQ(SelectSourceViews(model, 1, {8, 2, 15, 10}).size(), 2u);  // 20° dropped
  // Optimal angle 0: shared points alone rank (80 > 50 > 30).
  const auto by_points = SelectSourceViews(model, 1, {8, 2, 60, 0});
  ASSERT_EQ(by_points.size(), 3u);
  EXPECT_EQ(by_points[0].image_id, 5u);
}

TEST(SelectSourceViews, SpreadsTheSourcesAroundTheReference) {
  // Every view sees the same 100 points at z = 1; the reference is at x = 0. Sources at 10° and
  // 9° to one side (x > 0) and 7° to the other (scores 100, 81, 49 with the reference alone):
  // the second pick is the far side's, not the first pick's neighbour 1° away (its points now
  // weigh 0.81 x (1 / 10)^2).
  SparseModel model;
  model.cameras[1] = Camera{1, CameraModel::kPinhole, 100, 100, {100, 100, 50, 50}};
  const std::vector<std::pair<uint32_t, double>> centres = {{1, 0}, {2, 10}, {3, 9}, {4, -7}};
  for (const auto& [id, deg] : centres) {
    Image im;
    im.id = id;
    im.camera_id = 1;
    im.name = "im" + std::to_string(id);
    im.cam_from_world_translation = Eigen::Vector3d(-std::tan(deg * M_PI / 180), 0, 0);
    model.images[id] = im;
  }
  for (uint64_t pid = 1; pid <= 100; ++pid) {
    Point3D p;
    p.id = pid;
    p.xyz = Eigen::Vector3d(0.0001 * pid, 0, 1);
    for (const auto& [id, deg] : centres) {
      Image& image = model.images[id];
      p.track.push_back({id, static_cast<uint32_t>(image.points2d.size())});
      image.points2d.push_back({50, 50});
      image.point3d_ids.push_back(pid);
    }
    model.points[pid] = p;
  }
  const auto views = SelectSourceViews(model, 1, {2, 2, 60, 10});
  ASSERT_EQ(views.size(), 2u);
  EXPECT_EQ(views[0].image_id, 2u);
  EXPECT_EQ(views[1].image_id, 4u);  // the other side, not im3 beside im2
  EXPECT_EQ(views[1].shared_points, 100);
  // Without im2's image: im3 is the best, and im2 (never picked) does not push it aside.
  const auto without_im2 =
      SelectSourceViews(model, 1, {2, 2, 60, 10}, [](uint32_t id) { return id != 2; });
  ASSERT_EQ(without_im2.size(), 2u);
  EXPECT_EQ(without_im2[0].image_id, 3u);
  EXPECT_EQ(without_im2[1].image_id, 4u);
}

TEST(ComputeDepthRange, PercentilesWithMargin) {
  SparseModel model;
  model.cameras[1] = Camera{1, CameraModel::kPinhole, 100, 100, {100, 100, 50, 50}};
  Image im;
  im.id = 1;
  im.camera_id = 1;
  for (int k = 1; k <= 100; ++k) {
    Point3D p;
    p.id = k;
    p.xyz = Eigen::Vector3d(0, 0, k);
    p.track.push_back({1, static_cast<uint32_t>(k - 1)});
    im.points2d.push_back({50, 50});
    im.point3d_ids.push_back(k);
    model.points[k] = p;
  }
  model.images[1] = im;
  // Depths 1..100: the 1 % and 99 % points are the 2nd and 99th smallest (2 and 99).
  const DepthRange range = ComputeDepthRange(model, 1, 0.1);
  EXPECT_TRUE(range.valid());
  EXPECT_EQ(range.num_points, 100);
  EXPECT_NEAR(range.min, 2 * 0.9, 1e-9);
  EXPECT_NEAR(range.max, 99 * 1.1, 1e-9);
  // Two points are not enough.
  model.images[1].point3d_ids.assign(100, kNoPoint3D);
  model.images[1].point3d_ids[0] = 5;
  model.images[1].point3d_ids[1] = 6;
  EXPECT_FALSE(ComputeDepthRange(model, 1, 0.1).valid());
}

TEST(ComputeHandRoi, BoxAroundThePointsAboveTheTablePlane) {
  SparseModel model;
  const Camera camera{1, CameraModel::kPinhole, 1000, 800, {800, 800, 500, 400}};
  model.cameras[1] = camera;
  Image im;
  im.id = 1;
  im.camera_id = 1;
  uint64_t pid = 1;
  auto add = [&](double u, double v, double depth) {
    Point3D p;
    p.id = pid;
    p.xyz = depth * CameraRayFromImage(camera, {u, v});
    p.track.push_back({1, static_cast<uint32_t>(im.points2d.size())});
    im.points2d.push_back({u, v});
    im.point3d_ids.push_back(pid);
    model.points[pid++] = p;
  };
  // Table: the plane z = 1 + 0.5 y (camera frame) seen everywhere; hand: 60 points 0.1 above it.
  for (int v = 20; v < 800; v += 40)
    for (int u = 20; u < 1000; u += 40) {
      const Eigen::Vector3d ray = CameraRayFromImage(camera, {u + 0.0, v + 0.0});
      add(u, v, 1 / (1 - 0.5 * ray.y()));
    }
  for (int k = 0; k < 60; ++k) {
    const double u = 400 + (k % 10) * 20, v = 300 + (k / 10) * 30;
    const Eigen::Vector3d ray = CameraRayFromImage(camera, {u, v});
    add(u, v, 0.9 / (1 - 0.5 * ray.y()));
  }
  model.images[1] = im;
  const PixelBox box = ComputeHandRoi(model, 1, 0.1);
  // Hand points span u 400..580, v 300..450; percentiles 2..98 and a 10 % margin around them.
  EXPECT_LE(box.x0, 400);
  EXPECT_GE(box.x0, 370);
  EXPECT_GE(box.x1, 580);
  EXPECT_LE(box.x1, 610);
  EXPECT_LE(box.y0, 300);
  EXPECT_GE(box.y0, 275);
  EXPECT_GE(box.y1, 450);
  EXPECT_LE(box.y1, 475);
  // Without the hand points (only the table), the whole image.
  for (uint64_t id = pid - 60; id < pid; ++id) model.images[1].point3d_ids[id - 1] = kNoPoint3D;
  const PixelBox whole = ComputeHandRoi(model, 1, 0.1);
  EXPECT_EQ(whole.area(), 1000 * 800);
}

TEST(GeometricFilter, RemovesInjectedOutliersAndKeepsTheSurface) {
  test::Surface plane;
  plane.normal = Eigen::Vector3d(0.2, 0.1, -1).normalized();
  const auto s = test::MakeScene(plane, 3, 8, 160, 120, 150, 1.0, 50);
  FloatMap depth = s.gt_depth[1];
  FloatMap normal = FloatMap::Filled(160, 120, 3, 0.5f);
  std::mt19937 rng(3);
  std::vector<std::pair<int, int>> outliers;
  for (int k = 0; k < 200; ++k) {
    const int r = 20 + rng() % 80, c = 20 + rng() % 120;
    depth.at(r, c) *= (k % 2 ? 1.05f : 0.93f);
    outliers.push_back({r, c});
  }
  const int zeroed = FilterByGeometricConsistency(
      s.posed[1], {s.posed[0], s.posed[2]}, {&s.gt_depth[0], &s.gt_depth[2]}, {}, &depth, &normal);
  for (const auto& [r, c] : outliers) {
    EXPECT_EQ(depth.at(r, c), 0);
    EXPECT_EQ(normal.at(r, c, 2), 0);
  }
  int kept = 0, total = 0;
  for (int r = 20; r < 100; ++r)
    for (int c = 30; c < 130; ++c, ++total) kept += depth.at(r, c) > 0;
  EXPECT_GT(kept, 0.9 * (total - 200)) << zeroed << " zeroed";
}

long CountValidPixels(const FloatMap& depth) {
  return std::count_if(depth.data.begin(), depth.data.end(), [](float d) { return d > 0; });
}

// The world points of the given views' GT depth maps.
std::vector<std::vector<Eigen::Vector3f>> GtPoints(const test::SyntheticScene& s,
                                                   const std::vector<int>& views) {
  std::vector<std::vector<Eigen::Vector3f>> points;
  for (int v : views) points.push_back(WorldPoints(s.posed[v], s.gt_depth[v]));
  return points;
}

std::vector<const std::vector<Eigen::Vector3f>*> Pointers(
    const std::vector<std::vector<Eigen::Vector3f>>& points) {
  std::vector<const std::vector<Eigen::Vector3f>*> out;
  for (const auto& p : points) out.push_back(&p);
  return out;
}

TEST(FreeSpaceFilter, DropsADepthBehindTheSurfaceTheOtherViewsSee) {
  test::Surface plane;
  plane.normal = Eigen::Vector3d(0.2, 0.1, -1).normalized();
  const auto s = test::MakeScene(plane, 4, 8, 160, 120, 150, 1.0, 50);
  FloatMap depth = s.gt_depth[1];
  // A highlight's mirror image: a patch matched 2 % behind the surface.
  for (int r = 50; r < 70; ++r)
    for (int c = 70; c < 90; ++c) depth.at(r, c) *= 1.02f;
  const auto others = GtPoints(s, {0, 2, 3});
  const int zeroed = RemoveFreeSpaceViolations(s.posed[1], Pointers(others), {}, &depth, nullptr);
  int patch_zeroed = 0, rest_kept = 0, rest = 0;
  for (int r = 0; r < 120; ++r) {
    for (int c = 0; c < 160; ++c) {
      const bool in_patch = r >= 50 && r < 70 && c >= 70 && c < 90;
      if (in_patch) patch_zeroed += depth.at(r, c) == 0;
      if (!in_patch && s.gt_depth[1].at(r, c) > 0) ++rest, rest_kept += depth.at(r, c) > 0;
    }
  }
  // The patch's rim may be seen by fewer than two other views (the edge of their images).
  EXPECT_GE(patch_zeroed, 380) << "of 400";
  EXPECT_EQ(rest_kept, rest) << zeroed << " zeroed";
}

TEST(FreeSpaceFilter, OneDissentingViewIsNotEnough) {
  test::Surface plane;
  const auto s = test::MakeScene(plane, 3, 8, 160, 120, 150, 1.0, 50);
  FloatMap depth = s.gt_depth[1];
  for (int r = 50; r < 70; ++r)
    for (int c = 70; c < 90; ++c) depth.at(r, c) *= 1.02f;
  const auto others = GtPoints(s, {0});
  EXPECT_EQ(RemoveFreeSpaceViolations(s.posed[1], Pointers(others), {}, &depth, nullptr), 0);
  FreeSpaceOptions one;
  one.min_violations = 1;
  EXPECT_GT(RemoveFreeSpaceViolations(s.posed[1], Pointers(others), one, &depth, nullptr), 300);
}

TEST(FreeSpaceFilter, ADepthThatMoreViewsAgreeWithIsKept) {
  // The same cameras see the plane (2 views) or a plane 2 % farther (the others, and the
  // reference): two contradicting views against 3 agreeing remove the reference's depths,
  // against 5 they do not (2 <= 0.5 x 5).
  test::Surface near_plane, far_plane;
  far_plane.centre = Eigen::Vector3d(0, 0, 1.02);
  const auto near_scene = test::MakeScene(near_plane, 8, 5, 160, 120, 150, 1.0, 50);
  const auto far_scene = test::MakeScene(far_plane, 8, 5, 160, 120, 150, 1.0, 50);
  const auto contradicting = GtPoints(near_scene, {0, 1});
  const auto agreeing = GtPoints(far_scene, {3, 4, 5, 6, 7});
  const auto zeroed_with = [&](int num_agreeing) {
    std::vector<const std::vector<Eigen::Vector3f>*> others = Pointers(contradicting);
    for (int a = 0; a < num_agreeing; ++a) others.push_back(&agreeing[a]);
    FloatMap depth = far_scene.gt_depth[2];
    return RemoveFreeSpaceViolations(far_scene.posed[2], others, {}, &depth, nullptr);
  };
  // Another view's points do not land in every pixel, so a pixel's counts vary around these.
  EXPECT_GT(zeroed_with(3), 0.8 * 160 * 120);
  EXPECT_LT(zeroed_with(5), 0.25 * 160 * 120);
}

TEST(FreeSpaceFilter, RunsOverEveryViewWithMapsAndEmitsThemFiltered) {
  test::Surface plane;
  const auto s = test::MakeScene(plane, 4, 8, 160, 120, 150, 1.0, 50);
  std::map<std::string, FloatMap> maps;
  for (size_t v = 0; v < 3; ++v) maps[s.scene.views[v].name] = s.gt_depth[v];  // view 3: none
  FloatMap& deep = maps[s.scene.views[1].name];
  for (int r = 50; r < 70; ++r)
    for (int c = 70; c < 90; ++c) deep.at(r, c) *= 1.02f;
  const auto load = [&](const std::string& name, MapKind kind, FloatMap* depth, FloatMap* normal) {
    if (kind != MapKind::kGeometric || !maps.count(name)) return false;
    *depth = maps[name];
    if (normal) *normal = FloatMap::Filled(depth->width, depth->height, 3, 0.5f);
    return true;
  };
  std::map<std::string, MvsViewResult> emitted;
  const FreeSpaceSummary summary =
      FilterFreeSpaceViolations(s.scene, MvsOptions{}, MapKind::kGeometric, load,
                                [&](const MvsViewResult& r) { emitted[r.name] = r; });
  ASSERT_EQ(emitted.size(), 3u);
  const MvsViewResult& filtered = emitted.at(s.scene.views[1].name);
  EXPECT_EQ(filtered.kind, MapKind::kGeometric);
  EXPECT_EQ(filtered.depth.at(60, 80), 0);
  EXPECT_EQ(filtered.normal.at(60, 80, 2), 0);
  EXPECT_GT(filtered.depth.at(60, 40), 0);
  long valid = 0;
  for (const auto& [name, depth] : maps) valid += CountValidPixels(depth);
  EXPECT_EQ(summary.pixels_valid, valid);
  EXPECT_GE(summary.pixels_zeroed, 380);
  EXPECT_LE(summary.pixels_zeroed, 400);
}

TEST(FreeSpaceFilter, ASurfaceHiddenFromTheReferenceIsNoViolation) {
  // A ball in front of a wall: the other views see parts of the wall that the ball hides from
  // the reference, behind the reference's depths.
  test::Surface wall, ball;
  ball.shape = test::Surface::Shape::kSphere;
  ball.centre = Eigen::Vector3d(0, 0, 0.8);
  ball.radius = 0.06;
  const auto s = test::MakeScene(test::Layers{{wall, ball}}, 5, 8, 160, 120, 150, 1.0, 50);
  FloatMap depth = s.gt_depth[2], normal = FloatMap::Filled(160, 120, 3, 0.5f);
  const auto others = GtPoints(s, {0, 1, 3, 4});
  const int zeroed = RemoveFreeSpaceViolations(s.posed[2], Pointers(others), {}, &depth, &normal);
  // Only pixels on the ball's outline, where a pixel's two neighbours differ by the whole step,
  // may be hit by a point of the ball seen past its edge.
  EXPECT_LT(zeroed, 60) << "of 19200";
}

// A near square (depth 1) on a far background (depth 2, plus a gentle slope that is no edge).
FloatMap SquareOnBackground() {
  FloatMap d = FloatMap::Filled(20, 20, 1, 0);
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 20; ++c) d.at(r, c) = 2 + 0.001f * c;
  for (int r = 8; r < 12; ++r)
    for (int c = 8; c < 12; ++c) d.at(r, c) = 1;
  return d;
}

TEST(EdgeFilter, FarSideRimGoesNearSideStaysAndViceVersa) {
  FloatMap d = SquareOnBackground();
  FloatMap n = FloatMap::Filled(20, 20, 3, 0.5f);
  // Far side, radius 1: the background ring one pixel around the square (6x6 - 4x4 = 20 px).
  EXPECT_EQ(RemoveOcclusionRims({1, 0, 0.02}, &d, &n), 20);
  EXPECT_EQ(d.at(7, 7), 0);
  EXPECT_EQ(n.at(7, 7, 2), 0);
  EXPECT_EQ(d.at(6, 7), 2 + 0.001f * 7);  // two pixels away: kept
  EXPECT_EQ(d.at(9, 9), 1);               // the square itself: kept
  EXPECT_EQ(n.at(6, 7, 0), 0.5f);
  // Near side, radius 1, on a fresh map: the square's 12 border pixels (its 2x2 core stays).
  d = SquareOnBackground();
  EXPECT_EQ(RemoveOcclusionRims({0, 1, 0.02}, &d, nullptr), 12);
  EXPECT_EQ(d.at(8, 8), 0);
  EXPECT_EQ(d.at(9, 9), 1);
  // Invalid pixels are neither edges nor removed; a jump below the threshold is no edge.
  d = SquareOnBackground();
  EXPECT_EQ(RemoveOcclusionRims({1, 1, 1.5}, &d, nullptr), 0);
  EXPECT_EQ(RemoveOcclusionRims({0, 0, 0.02}, &d, nullptr), 0);
}

TEST(SpeckleFilter, SmallSegmentsGoLargeOnesStay) {
  FloatMap d = SquareOnBackground();  // a 16-pixel square in a 384-pixel background
  d.at(0, 0) = 5;                     // a one-pixel speckle
  EXPECT_EQ(RemoveSmallSegments(20, 0.01, &d, nullptr), 17);
  EXPECT_EQ(d.at(9, 9), 0);
  EXPECT_EQ(d.at(0, 0), 0);
  EXPECT_GT(d.at(0, 1), 0);
  // The slope (0.05 % per pixel) stays one segment; 16 pixels pass a limit of 16.
  d = SquareOnBackground();
  EXPECT_EQ(RemoveSmallSegments(16, 0.01, &d, nullptr), 0);
}

// Two views' hand boxes give the hand's sparse points; a third view without a box gets the box
// of their projections, inside its image and around where the boxed region projects.
TEST(HandBoxes, ViewWithoutABoxGetsOneFromTheOthers) {
  test::Surface plane;
  const auto s = test::MakeScene(plane, 3, 10);  // 160 x 120, image ids 1..3
  const std::map<uint32_t, PixelBox> boxes = {{2, {60, 40, 100, 80}}, {3, {60, 40, 100, 80}}};
  const std::vector<uint64_t> hand = HandPointsFromBoxes(s.scene.sparse, boxes);
  ASSERT_GE(hand.size(), kMinHandBoxPoints);
  EXPECT_LT(hand.size(), s.scene.sparse.points.size() / 2);
  const PixelBox box = HandBoxFromPoints(s.scene.sparse, 1, hand);
  ASSERT_FALSE(box.empty());
  EXPECT_GT(box.area(), 20 * 20);
  EXPECT_LT(box.area(), 60 * 60);
  EXPECT_GE(box.x0, 30);
  EXPECT_LE(box.x1, 130);
  // One box is not enough: a point must lie in the boxes of two views.
  EXPECT_TRUE(HandPointsFromBoxes(s.scene.sparse, {{2, {60, 40, 100, 80}}}).empty());
  EXPECT_TRUE(HandBoxFromPoints(s.scene.sparse, 1, {}).empty());
}

}  // namespace
}  // namespace handrig
