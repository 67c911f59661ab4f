#include "handrig/mvs/patch_match.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <tuple>
#include <utility>

#include "handrig/mvs/mvs.h"
#include "synthetic_scene.h"

namespace handrig {
namespace {

struct Collected {
  std::map<std::string, MvsViewResult> photometric, geometric;
  std::map<std::string, std::vector<MvsViewResult>> unfiltered;  // per geometric pass
};

MvsViewCallback Collect(Collected* out) {
  return [out](const MvsViewResult& r) {
    if (r.kind == MapKind::kGeometricUnfiltered)
      out->unfiltered[r.name].push_back(r);
    else
      (r.kind == MapKind::kPhotometric ? out->photometric : out->geometric)[r.name] = r;
  };
}

struct DepthScore {
  double median_rel = 1;
  double completeness = 0;  // of the GT pixels, fraction with a depth
  double outliers = 1;      // of the depths, fraction off by more than 2 %
};

DepthScore Score(const FloatMap& depth, const FloatMap& gt, int border = 8) {
  std::vector<double> rel;
  size_t gt_pixels = 0, bad = 0;
  for (int r = border; r < gt.height - border; ++r)
    for (int c = border; c < gt.width - border; ++c) {
      if (gt.at(r, c) <= 0) continue;
      ++gt_pixels;
      if (depth.at(r, c) <= 0) continue;
      rel.push_back(std::abs(depth.at(r, c) - gt.at(r, c)) / gt.at(r, c));
      bad += rel.back() > 0.02;
    }
  DepthScore s;
  if (rel.empty()) return s;
  std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
  s.median_rel = rel[rel.size() / 2];
  s.completeness = static_cast<double>(rel.size()) / gt_pixels;
  s.outliers = static_cast<double>(bad) / rel.size();
  return s;
}

MvsOptions TestOptions() {
  MvsOptions o;
  o.num_iterations = 3;
  o.num_source_views = 4;
  o.num_best_views = 2;
  return o;
}

TEST(PatchMatch, RecoversASlantedTexturedPlane) {
  test::Surface plane;
  plane.normal = Eigen::Vector3d(0.3, -0.2, -1).normalized();
  const auto s = test::MakeScene(plane, 3, 10);
  Collected out;
  const MvsSummary summary = RunMvs(s.scene, TestOptions(), Collect(&out));
  EXPECT_TRUE(summary.warnings.empty());
  EXPECT_EQ(summary.fusion_input_type, "geometric");
  ASSERT_EQ(out.photometric.size(), 3u);
  ASSERT_EQ(out.geometric.size(), 3u);
  const std::string ref = s.scene.views[1].name;
  const DepthScore photo = Score(out.photometric[ref].depth, s.gt_depth[1]);
  const DepthScore geo = Score(out.geometric[ref].depth, s.gt_depth[1]);
  EXPECT_LT(photo.median_rel, 0.005);
  EXPECT_GT(photo.completeness, 0.8);
  EXPECT_LT(geo.median_rel, 0.005);
  EXPECT_GT(geo.completeness, 0.7);
  EXPECT_LT(geo.outliers, 0.01);
  // Normals: unit, facing the camera, close to the plane's normal in the camera frame.
  const Eigen::Vector3d n_cam = s.posed[1].cam_from_world.rotation * plane.normal;
  const FloatMap& nm = out.geometric[ref].normal;
  std::vector<double> angles;
  for (int r = 10; r < 110; r += 5)
    for (int c = 10; c < 150; c += 5) {
      if (out.geometric[ref].depth.at(r, c) <= 0) continue;
      const Eigen::Vector3d n(nm.at(r, c, 0), nm.at(r, c, 1), nm.at(r, c, 2));
      EXPECT_NEAR(n.norm(), 1, 1e-4);
      angles.push_back(std::acos(std::clamp(n.dot(n_cam), -1.0, 1.0)) * 180 / M_PI);
    }
  ASSERT_FALSE(angles.empty());
  std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
  EXPECT_LT(angles[angles.size() / 2], 5);
  EXPECT_EQ(summary.views[1].source_names.size(), 2u);
  EXPECT_GT(summary.views[1].valid_geometric, 0);
}

TEST(PatchMatch, RecoversASphereCoarseToFine) {
  test::Surface sphere;
  sphere.shape = test::Surface::Shape::kSphere;
  sphere.centre = Eigen::Vector3d(0, 0, 1);
  sphere.radius = 0.25;
  const auto s = test::MakeScene(sphere, 3, 10, 192, 144, 180, 0.8);
  MvsOptions o = TestOptions();
  o.num_scales = 2;
  Collected out;
  RunMvs(s.scene, o, Collect(&out));
  const std::string ref = s.scene.views[1].name;
  const DepthScore photo = Score(out.photometric[ref].depth, s.gt_depth[1]);
  const DepthScore geo = Score(out.geometric[ref].depth, s.gt_depth[1]);
  EXPECT_LT(photo.median_rel, 0.005);
  EXPECT_LT(geo.median_rel, 0.005);
  EXPECT_GT(geo.completeness, 0.6);
  EXPECT_LT(geo.outliers, 0.02);
  // The background (no surface) more than a window away from the sphere gets no depth.
  auto near_sphere = [&](int r, int c) {
    for (int dr = -7; dr <= 7; ++dr)
      for (int dc = -7; dc <= 7; ++dc) {
        const int rr = std::clamp(r + dr, 0, 143), cc = std::clamp(c + dc, 0, 191);
        if (s.gt_depth[1].at(rr, cc) > 0) return true;
      }
    return false;
  };
  int background_depths = 0, background = 0;
  for (int r = 0; r < 144; ++r)
    for (int c = 0; c < 192; ++c)
      if (!near_sphere(r, c)) {
        ++background;
        background_depths += out.geometric[ref].depth.at(r, c) > 0;
      }
  EXPECT_LT(background_depths, 0.02 * background);
}

// A faint cylinder (a finger) lying on a bright, strongly textured plane (a printed table):
// windows on the finger's rim hold both, and NCC, normalised by variance, follows the textured
// part unless the bilateral weights drop it.
// A textured cylinder (axis along world y, at z = cylinder_z) in front of a textured plane
// facing the cameras at z = plane_z; greys as {low, high}.
test::Layers CylinderBeforeAPlane(double radius, double cylinder_z, std::pair<float, float> grey,
                                  double plane_z, std::pair<float, float> plane_grey) {
  test::Surface cylinder, plane;
  cylinder.shape = test::Surface::Shape::kCylinder;
  cylinder.radius = radius;
  cylinder.centre = Eigen::Vector3d(0, 0, cylinder_z);
  std::tie(cylinder.grey_low, cylinder.grey_high) = grey;
  plane.centre = Eigen::Vector3d(0, 0, plane_z);
  std::tie(plane.grey_low, plane.grey_high) = plane_grey;
  return test::Layers{{cylinder, plane}};
}

test::SyntheticScene FingerOnATable() {
  return test::MakeScene(CylinderBeforeAPlane(0.1, 1.1, {0.30f, 0.38f}, 1.2, {0.6f, 1.0f}), 3, 10);
}

// The share of the finger's rim pixels (within 5 px of the table, middle view) whose geometric
// depth is off by more than 1 %.
double RimPixelsWithAWrongDepth(const test::SyntheticScene& s, double sigma_colour) {
  MvsOptions o = TestOptions();
  o.ncc_sigma_colour = sigma_colour;
  Collected out;
  RunMvs(s.scene, o, Collect(&out));
  const FloatMap& gt = s.gt_depth[1];
  const FloatMap& depth = out.geometric[s.scene.views[1].name].depth;
  auto on_finger = [&](int r, int c) { return gt.at(r, c) > 0 && gt.at(r, c) < 1.19; };
  int rim = 0, wrong = 0;
  for (int r = 8; r < gt.height - 8; ++r)
    for (int c = 8; c < gt.width - 8; ++c) {
      if (!on_finger(r, c) || (on_finger(r, c - 5) && on_finger(r, c + 5))) continue;
      ++rim;
      wrong += depth.at(r, c) > 0 && std::abs(depth.at(r, c) - gt.at(r, c)) > 0.01 * gt.at(r, c);
    }
  return rim > 0 ? static_cast<double>(wrong) / rim : 1;
}

TEST(PatchMatch, TheRimOfAFaintFingerOnATexturedTableIsNotPulledOntoTheTable) {
  const test::SyntheticScene scene = FingerOnATable();
  const double sigma_default = MvsOptions{}.ncc_sigma_colour;
  const double with_default = RimPixelsWithAWrongDepth(scene, sigma_default);
  const double with_wide = RimPixelsWithAWrongDepth(scene, 0.1);  // the default before session 11
  std::printf("rim pixels with a wrong depth: sigma %.2f %.3f, sigma 0.10 %.3f\n", sigma_default,
              with_default, with_wide);
  EXPECT_LT(with_default, 0.05);
  EXPECT_LT(with_default, 0.5 * with_wide);
}

// A post (a finger) stands in front of a textured plane (the table); cameras on an arc. The post
// hides a different strip of the plane from each view, so beside its silhouette in the middle
// view the plane is hidden from one of that view's two sources: with the filter checking only
// the sources, those pixels lack a second consistent view; checking more views keeps them.
struct BandScore {
  int band_pixels = 0, with_depth = 0, wrong = 0;  // wrong: off by more than 1 %
};
BandScore PlaneBesideThePost(int filter_views) {
  const test::SyntheticScene s =
      test::MakeScene(CylinderBeforeAPlane(0.03, 0.8, {0.1f, 0.5f}, 1.0, {0.5f, 1.0f}), 7, 10);
  MvsOptions o = TestOptions();
  o.num_source_views = 2;
  o.num_best_views = 1;
  o.filter_num_source_views = filter_views;
  o.max_cached_views = 8;
  o.roi = MvsRoi::kFull;  // the hand ROI would be the post's box
  Collected out;
  RunMvs(s.scene, o, Collect(&out));
  const FloatMap& gt = s.gt_depth[3];
  const FloatMap& depth = out.geometric.at(s.scene.views[3].name).depth;
  const auto on_plane = [&](int r, int c) { return gt.at(r, c) > 0.95; };
  BandScore score;
  for (int r = 8; r < gt.height - 8; ++r)
    for (int c = 8; c < gt.width - 8; ++c) {
      if (!on_plane(r, c)) continue;
      bool near_post = false;  // within 20 px of the post's silhouette, along the row
      for (int dc = -20; dc <= 20 && !near_post; ++dc)
        near_post = c + dc >= 0 && c + dc < gt.width && !on_plane(r, c + dc);
      if (!near_post) continue;
      ++score.band_pixels;
      if (depth.at(r, c) <= 0) continue;
      ++score.with_depth;
      score.wrong += std::abs(depth.at(r, c) - gt.at(r, c)) > 0.01 * gt.at(r, c);
    }
  return score;
}

TEST(PatchMatch, TheGeometricFilterChecksViewsBeyondTheSources) {
  const BandScore sources_only = PlaneBesideThePost(2);
  const BandScore more = PlaneBesideThePost(6);
  std::printf(
      "plane beside the post: %d px; with depth %d (2 views checked), %d (6); wrong %d, %d\n",
      sources_only.band_pixels, sources_only.with_depth, more.with_depth, sources_only.wrong,
      more.wrong);
  ASSERT_GT(sources_only.band_pixels, 500);
  EXPECT_GT(more.with_depth, sources_only.with_depth + sources_only.band_pixels / 10);
  EXPECT_LT(more.wrong, 0.02 * more.with_depth);
}

// A faintly textured sphere in noisy images: the photometric maps of the views disagree here
// and there, so a geometric pass that matches against them keeps some of that; a second pass,
// matching against the first pass's maps, agrees better with the truth. Both runs do the same
// number of geometric sweeps.
struct PassesScore {
  DepthScore final;
  size_t unfiltered_per_view = 0;
};
PassesScore NoisySphereWithPasses(int passes) {
  test::Surface sphere;
  sphere.shape = test::Surface::Shape::kSphere;
  sphere.centre = Eigen::Vector3d(0, 0, 1);
  sphere.radius = 0.25;
  sphere.grey_low = 0.42f, sphere.grey_high = 0.58f;
  auto s = test::MakeScene(sphere, 5, 8, 192, 144, 180, 0.8);
  cv::RNG rng(7);
  for (DenseView& v : s.scene.views) {
    cv::Mat noise(v.grey.size(), CV_32FC1);
    rng.fill(noise, cv::RNG::NORMAL, 0, 0.02);
    v.grey += noise;
  }
  MvsOptions o = TestOptions();
  o.num_scales = 2;
  o.num_geom_passes = passes;
  o.num_geom_iterations = 2 / passes;
  Collected out;
  RunMvs(s.scene, o, Collect(&out));
  const std::string ref = s.scene.views[2].name;
  PassesScore score;
  score.final = Score(out.geometric.at(ref).depth, s.gt_depth[2]);
  if (out.unfiltered.count(ref)) score.unfiltered_per_view = out.unfiltered.at(ref).size();
  return score;
}

TEST(PatchMatch, ASecondGeometricPassAgreesBetterWithTheTruth) {
  const PassesScore one = NoisySphereWithPasses(1);
  const PassesScore two = NoisySphereWithPasses(2);
  std::printf(
      "noisy sphere, final maps: 1 pass median %.5f outliers %.4f completeness %.3f; 2 passes "
      "%.5f %.4f %.3f\n",
      one.final.median_rel, one.final.outliers, one.final.completeness, two.final.median_rel,
      two.final.outliers, two.final.completeness);
  EXPECT_EQ(one.unfiltered_per_view, 0u);
  EXPECT_EQ(two.unfiltered_per_view, 1u);  // one per pass but the last
  EXPECT_LT(two.final.outliers, one.final.outliers);
  EXPECT_LT(two.final.median_rel, one.final.median_rel);
  EXPECT_GT(two.final.completeness, 0.6);
}

TEST(PatchMatch, ViewWithoutSparsePointsGetsEmptyMapsAndAWarning) {
  test::Surface plane;
  auto s = test::MakeScene(plane, 5, 8, 128, 96, 120);
  // View 0 loses its sparse points.
  Image& bare = s.scene.sparse.images.at(s.scene.views[0].image_id);
  for (uint64_t& id : bare.point3d_ids) id = kNoPoint3D;
  for (auto& [id, p] : s.scene.sparse.points)
    std::erase_if(p.track, [&](const TrackElement& t) { return t.image_id == bare.id; });
  // View 4's image is missing. Views 1..3 keep two sources each (filter_min_consistent_views).
  s.scene.views[4].grey = cv::Mat();
  Collected out;
  MvsSummary summary;
  ASSERT_NO_THROW(summary = RunMvs(s.scene, TestOptions(), Collect(&out)));
  EXPECT_EQ(summary.warnings.size(), 2u) << ::testing::PrintToString(summary.warnings);
  const std::string v0 = s.scene.views[0].name;
  ASSERT_TRUE(out.photometric.count(v0));
  EXPECT_EQ(out.photometric[v0].num_valid, 0);
  EXPECT_EQ(out.photometric[v0].depth.width, 128);
  EXPECT_EQ(out.geometric[v0].num_valid, 0);
  EXPECT_FALSE(out.photometric.count(s.scene.views[4].name));
  EXPECT_FALSE(summary.views[4].has_maps);
  // The other views still work.
  EXPECT_GT(out.geometric[s.scene.views[2].name].num_valid, 5000);
}

// A view's own ROI (the 2D hand box) is widened by roi_margin and is the only region with depth;
// the cost scales with it (roi_pixels). A view without one falls back to the sparse-point ROI.
TEST(PatchMatch, ViewRoiFromTheHandBoxLimitsTheProcessedRegion) {
  test::Surface plane;
  plane.normal = Eigen::Vector3d(0.2, -0.1, -1).normalized();
  auto s = test::MakeScene(plane, 3, 10);
  s.scene.views[1].roi = cv::Rect(40, 30, 50, 40);  // of 160 x 120
  MvsOptions o = TestOptions();
  o.roi = MvsRoi::kHand;
  o.roi_margin = 0.1;
  Collected out;
  const MvsSummary summary = RunMvs(s.scene, o, Collect(&out));
  EXPECT_EQ(summary.views[1].roi_pixels, 60 * 48);  // [35, 95) x [26, 74)
  const FloatMap& d = out.geometric[s.scene.views[1].name].depth;
  int inside = 0, outside = 0;
  for (int r = 0; r < d.height; ++r)
    for (int c = 0; c < d.width; ++c) {
      const bool in = c >= 35 && c < 95 && r >= 26 && r < 74;
      (in ? inside : outside) += d.at(r, c) > 0;
    }
  EXPECT_EQ(outside, 0);
  EXPECT_GT(inside, 0.6 * 60 * 48);
  const DepthScore geo = Score(d, s.gt_depth[1]);
  EXPECT_LT(geo.median_rel, 0.005);
  // Views 0 and 2 have no box: the sparse-point ROI (here the whole image, no table plane).
  EXPECT_EQ(summary.views[0].roi_pixels, 160 * 120);
  // roi = full ignores the boxes.
  o.roi = MvsRoi::kFull;
  const MvsSummary full = RunMvs(s.scene, o, {});
  EXPECT_EQ(full.views[1].roi_pixels, 160 * 120);
}

// A plane slanted away across the image; view 1's own box holds its left third, views 0 and 2
// have boxes over the whole image. View 1 processes its own box alone either way, but its depth
// range also takes in the hand points the other views' boxes give, which reach the far side.
TEST(PatchMatch, TheDepthRangeTakesInTheHandPointsBeyondTheViewsOwnBox) {
  test::Surface plane;
  plane.normal = Eigen::Vector3d(0.6, 0, -1).normalized();
  auto s = test::MakeScene(plane, 3, 10);
  s.scene.views[1].roi = cv::Rect(0, 0, 50, 120);  // of 160 x 120
  MvsOptions o = TestOptions();
  o.roi = MvsRoi::kHand;
  o.roi_margin = 0.1;
  o.depth_range_margin = 0.02;
  const MvsViewStats alone = RunMvs(s.scene, o, {}).views[1];
  s.scene.views[0].roi = s.scene.views[2].roi = cv::Rect(0, 0, 160, 120);
  const MvsViewStats with_points = RunMvs(s.scene, o, {}).views[1];
  std::vector<float> gt;
  for (float d : s.gt_depth[1].data)
    if (d > 0) gt.push_back(d);
  std::sort(gt.begin(), gt.end());
  const double near = gt[gt.size() / 10], middle = gt[gt.size() / 2], far = gt[gt.size() * 9 / 10];
  std::printf(
      "depth range: own box %.3f..%.3f, with the hand points %.3f..%.3f; truth p10 %.3f p50 %.3f "
      "p90 %.3f\n",
      alone.depth_min, alone.depth_max, with_points.depth_min, with_points.depth_max, near, middle,
      far);
  EXPECT_EQ(with_points.roi_pixels, alone.roi_pixels);  // [0, 55) x [0, 120)
  EXPECT_EQ(alone.roi_pixels, 55 * 120);
  EXPECT_LT(alone.depth_max, middle);  // the own box holds the near side
  EXPECT_LE(with_points.depth_min, near);
  EXPECT_GE(with_points.depth_max, far);
}

// Images loaded on demand and photometric and unfiltered geometric maps read back through the
// loader, with the smallest cache (the reference and its sources): the same maps as with
// everything in memory, and every view's maps reloaded for the geometric passes.
TEST(PatchMatch, BoundedCacheGivesTheSameMapsAsEverythingInMemory) {
  test::Surface plane;
  plane.normal = Eigen::Vector3d(0.2, -0.1, -1).normalized();
  auto s = test::MakeScene(plane, 6, 10, 128, 96, 120);
  MvsOptions o = TestOptions();
  o.num_source_views = 2;
  o.num_best_views = 1;
  o.filter_min_consistent_views = 1;
  o.max_cached_views = 3;
  o.num_geom_passes = 2;
  Collected eager;
  RunMvs(s.scene, o, Collect(&eager));
  int loads = 0;
  for (DenseView& v : s.scene.views) {
    v.load_grey = [grey = v.grey, &loads] {
      ++loads;
      return grey;
    };
    v.grey = cv::Mat();
  }
  Collected lazy;
  int reloads = 0, depth_only = 0;
  int unfiltered_reloads = 0;
  const MvsMapLoader reload = [&](const std::string& name, MapKind kind, FloatMap* depth,
                                  FloatMap* normal) {
    ++reloads;
    const MvsViewResult* maps = nullptr;
    if (kind == MapKind::kPhotometric && lazy.photometric.count(name))
      maps = &lazy.photometric.at(name);
    if (kind == MapKind::kGeometricUnfiltered && lazy.unfiltered.count(name)) {
      maps = &lazy.unfiltered.at(name).back();  // the latest pass's
      ++unfiltered_reloads;
    }
    if (!maps) return false;
    *depth = maps->depth;
    if (normal)
      *normal = maps->normal;
    else
      ++depth_only;
    return true;
  };
  const MvsSummary lazy_summary = RunMvs(s.scene, o, Collect(&lazy), reload);
  EXPECT_GT(loads, 6);  // evicted pyramids were rebuilt
  EXPECT_EQ(lazy_summary.image_loads, loads);
  EXPECT_GE(reloads, 6);
  EXPECT_GT(depth_only, 0);  // a source view's normals are not read back
  EXPECT_GT(unfiltered_reloads, 0);  // the second geometric pass read the first one's back
  ASSERT_EQ(lazy.geometric.size(), 6u);
  for (const auto& [name, r] : eager.geometric) {
    const FloatMap& d = lazy.geometric.at(name).depth;
    int same = 0;
    for (size_t i = 0; i < d.data.size(); ++i) same += d.data[i] == r.depth.data[i];
    EXPECT_GT(same, 0.99 * d.data.size()) << name;
    EXPECT_GT(r.num_valid, 3000) << name;
  }
  // A loader that fails: that view gets no maps and a warning, the others still work.
  s.scene.views[5].load_grey = [] { return cv::Mat(); };
  Collected partial;
  const MvsSummary summary = RunMvs(s.scene, o, Collect(&partial), reload);
  EXPECT_FALSE(summary.views[5].has_maps);
  EXPECT_GT(partial.geometric.at(s.scene.views[2].name).num_valid, 3000);
}

TEST(PatchMatch, NoUsableViewIsAnError) {
  test::Surface plane;
  auto s = test::MakeScene(plane, 2, 8, 96, 72, 90);
  for (auto& v : s.scene.views) v.grey = cv::Mat();
  EXPECT_THROW(RunMvs(s.scene, TestOptions(), {}), Error);
}

}  // namespace
}  // namespace handrig
