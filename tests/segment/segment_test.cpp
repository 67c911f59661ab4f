#include "handrig/segment/segment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <opencv2/imgcodecs.hpp>

#include "hand_scene.h"
#include "handrig/io/exif.h"
#include "handrig/io/image.h"

namespace handrig {
namespace {

using test::HandScene;

const HandScene& Scene() {
  static const HandScene scene = test::MakeHandScene();
  return scene;
}

std::vector<SegmentView> Views(const HandScene& s) {
  std::vector<SegmentView> views;
  for (const auto& c : s.cameras) views.push_back({c.name, c.camera, c.cam_from_world});
  return views;
}

HandJoints3d Joints(const HandScene& s, const Eigen::Vector3d& shift = Eigen::Vector3d::Zero()) {
  HandJoints3d j;
  for (int i = 0; i < kNumHandJoints; ++i) {
    j.position[i] = s.joints[i] + shift;
    j.confidence[i] = 1;
  }
  return j;
}

struct Counts {
  size_t expected = 0, kept_expected = 0, kept = 0, kept_other = 0;
};

// expected: hand points distal to the wrist cut (if any).
Counts Count(const HandScene& s, const SegmentResult& r, const std::optional<Plane3>& cut) {
  std::vector<char> kept(s.cloud.size(), 0);
  for (uint32_t i : r.hand_indices) kept[i] = 1;
  Counts c;
  for (size_t i = 0; i < s.cloud.size(); ++i) {
    const bool expected =
        s.is_hand[i] && (!cut || cut->SignedDistance(s.cloud.positions[i].cast<double>()) > 0.001);
    c.expected += expected;
    c.kept_expected += expected && kept[i];
    c.kept += kept[i];
    c.kept_other += kept[i] && !s.is_hand[i];
  }
  return c;
}

TEST(SegmentOptions, DefaultsDescribeAndCheck) {
  SegmentOptions o;
  EXPECT_NO_THROW(o.Check());
  EXPECT_EQ(o.wrist_cut_mm, 30);
  bool found = false;
  for (auto& f : FieldsOf(o))
    if (f.name == "wrist_cut_mm") {
      found = true;
      f.set("25");
    }
  EXPECT_TRUE(found);
  EXPECT_EQ(o.wrist_cut_mm, 25);
  o.cluster_radius_mm = 0;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(WristCutPlane, IsProximalToTheWristAlongTheHandAxis) {
  const HandScene& s = Scene();
  const Plane3 cut = WristCutPlane(Joints(s), 30, 1);
  EXPECT_NEAR(cut.SignedDistance(s.joints[0]), 0.030, 1e-9);
  EXPECT_GT(cut.normal.dot(s.joints[9] - s.joints[0]), 0);
  // Model units of 1 cm: the same cut is 3 units.
  EXPECT_NEAR(WristCutPlane(Joints(s), 30, 0.01).SignedDistance(s.joints[0]), 3.0, 1e-9);
}

TEST(SegmentHandPoints, KeepsTheHandAndRemovesTableBackdropOutliersAndForearm) {
  const HandScene& s = Scene();
  const auto views = Views(s);
  SegmentOptions o;
  const SegmentResult r = SegmentHandPoints({s.cloud, s.visibility, views, Joints(s), 1}, o);
  ASSERT_TRUE(r.wrist_cut);
  const Counts c = Count(s, r, r.wrist_cut);
  const double kept = static_cast<double>(c.kept_expected) / c.expected;
  const double impurity = static_cast<double>(c.kept_other) / c.kept;
  RecordProperty("kept_fraction", std::to_string(kept));
  std::printf(
      "hand points %zu of %zu expected kept (%.4f), non-hand in output %zu (%.4f), %.2f s\n",
      c.kept_expected, c.expected, kept, c.kept_other, impurity, r.summary.seconds);
  {  // Where the lost hand points are: height above the table.
    std::vector<char> k(s.cloud.size(), 0);
    for (uint32_t i : r.hand_indices) k[i] = 1;
    int hist[6] = {0, 0, 0, 0, 0, 0};
    for (size_t i = 0; i < s.num_hand; ++i)
      if (!k[i] && r.wrist_cut->SignedDistance(s.cloud.positions[i].cast<double>()) > 0.001)
        ++hist[std::min(5, static_cast<int>(s.cloud.positions[i].z() / 0.001))];
    std::printf("lost hand points by height: <1mm %d, 1-2 %d, 2-3 %d, 3-4 %d, 4-5 %d, >5 %d\n",
                hist[0], hist[1], hist[2], hist[3], hist[4], hist[5]);
  }
  EXPECT_GE(kept, 0.97);
  EXPECT_LE(impurity, 0.005);
  // Nothing proximal to the cut survives.
  for (uint32_t i : r.hand_indices)
    EXPECT_GE(r.wrist_cut->SignedDistance(s.cloud.positions[i].cast<double>()), 0);
  // The table is the first plane, z = 0 with the normal up (toward the cameras).
  ASSERT_GE(r.planes.size(), 1u);
  EXPECT_GT(r.planes[0].normal.z(), 0.999);
  EXPECT_NEAR(r.planes[0].offset, 0, 0.0005);
  EXPECT_GE(r.summary.behind_plane_points, 2900u);  // the points under the table
  EXPECT_TRUE(r.summary.used_joints);
  EXPECT_EQ(r.summary.hand_points, r.hand_points.size());
  EXPECT_EQ(r.hand_visibility.size(), r.hand_points.size());
  EXPECT_EQ(r.hand_points.normals.size(), r.hand_points.size());
  EXPECT_TRUE(ToJson(r.summary).contains("hand_points"));
}

// The wrist is wider than a finger bone's reach: its sides, between the wrist joint and the cut,
// lie farther than max_grow_mm from every bone and are kept through wrist_grow_mm.
TEST(SegmentHandPoints, KeepsTheSidesOfTheWristUpToTheCut) {
  const HandScene& s = Scene();
  const auto views = Views(s);
  const Eigen::Vector3d wrist = s.joints[0], axis = (s.joints[9] - s.joints[0]).normalized();
  SegmentOptions o;
  std::vector<size_t> sides;  // hand points next to the cut, off the axis by > max_grow_mm
  for (size_t i = 0; i < s.num_hand; ++i) {
    const Eigen::Vector3d d = s.cloud.positions[i].cast<double>() - wrist;
    const double along = d.dot(axis);
    if (along > -0.001 || along < -0.001 * (o.wrist_cut_mm - 1)) continue;
    if ((d - along * axis).norm() > 0.001 * o.max_grow_mm) sides.push_back(i);
  }
  ASSERT_GE(sides.size(), 50u) << "the scene's wrist is narrower than the test assumes";
  auto kept_sides = [&](const SegmentOptions& options) {
    const SegmentResult r =
        SegmentHandPoints({s.cloud, s.visibility, views, Joints(s), 1}, options);
    std::vector<char> kept(s.cloud.size(), 0);
    for (uint32_t i : r.hand_indices) kept[i] = 1;
    size_t n = 0;
    for (size_t i : sides) n += kept[i];
    return static_cast<double>(n) / sides.size();
  };
  const double with_reach = kept_sides(o);
  SegmentOptions finger_reach = o;
  finger_reach.wrist_grow_mm = o.max_grow_mm;
  const double without = kept_sides(finger_reach);
  std::printf("%zu wrist side points: kept %.3f (wrist_grow_mm %.0f), %.3f (%.0f)\n", sides.size(),
              with_reach, o.wrist_grow_mm, without, finger_reach.wrist_grow_mm);
  EXPECT_GE(with_reach, 0.95);
  EXPECT_LT(without, 0.5);
}

TEST(SegmentHandPoints, WithoutJointsFallsBackToTheLargestNonPlanarComponent) {
  const HandScene& s = Scene();
  const auto views = Views(s);
  const SegmentResult r = SegmentHandPoints({s.cloud, s.visibility, views, std::nullopt, 1}, {});
  const Counts c = Count(s, r, std::nullopt);
  EXPECT_FALSE(r.summary.used_joints);
  EXPECT_FALSE(r.wrist_cut);
  EXPECT_FALSE(r.summary.warnings.empty());
  EXPECT_GE(static_cast<double>(c.kept_expected) / c.expected, 0.95);
  EXPECT_LE(static_cast<double>(c.kept_other) / c.kept, 0.01);
}

TEST(SegmentHandPoints, LowConfidenceJointsAreIgnored) {
  const HandScene& s = Scene();
  HandJoints3d j = Joints(s, Eigen::Vector3d(0.3, 0, 0));  // wrong place ...
  j.confidence.fill(0.1);                                  // ... but not trusted
  const SegmentResult r = SegmentHandPoints({s.cloud, s.visibility, {}, j, 1}, {});
  EXPECT_FALSE(r.summary.used_joints);
  EXPECT_GE(static_cast<double>(Count(s, r, std::nullopt).kept_expected) / s.num_hand, 0.95);
}

TEST(SegmentHandPoints, BadInputFailsClearly) {
  const HandScene& s = Scene();
  const PointCloud empty;
  const std::vector<std::vector<uint32_t>> no_vis;
  const std::vector<SegmentView> no_views;
  EXPECT_THROW(SegmentHandPoints({empty, no_vis, no_views, Joints(s), 1}, {}), Error);
  // Joints a metre away from every point: no hand points.
  EXPECT_THROW(SegmentHandPoints(
                   {s.cloud, s.visibility, no_views, Joints(s, Eigen::Vector3d(1, 1, 1)), 1}, {}),
               Error);
}

// Depth map of a view by ray casting the GT hand, the table and the backdrop.
FloatMap RenderDepth(const RayCaster& scene, const test::SceneCamera& c) {
  const int w = c.camera.width, h = c.camera.height;
  FloatMap depth = FloatMap::Filled(w, h, 1, 0);
  std::vector<Ray> rays(static_cast<size_t>(w) * h);
  std::vector<float> zscale(rays.size());
  const Eigen::Matrix3d world_from_cam = c.cam_from_world.rotation.inverse().toRotationMatrix();
  const Eigen::Vector3f centre = CameraCenter(c.cam_from_world).cast<float>();
  for (int r = 0; r < h; ++r)
    for (int col = 0; col < w; ++col) {
      const Eigen::Vector3d ray = CameraRayFromImage(c.camera, {col + 0.5, r + 0.5});
      Ray& q = rays[static_cast<size_t>(r) * w + col];
      q.origin = centre;
      q.direction = (world_from_cam * ray.normalized()).cast<float>();
      zscale[static_cast<size_t>(r) * w + col] = static_cast<float>(1.0 / ray.norm());
    }
  std::vector<RayHit> hits(rays.size());
  scene.IntersectBatch(rays, hits);
  for (int r = 0; r < h; ++r)
    for (int col = 0; col < w; ++col) {
      const size_t i = static_cast<size_t>(r) * w + col;
      if (hits[i].hit()) depth.at(r, col) = hits[i].distance * zscale[i];
    }
  return depth;
}

double IoU(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat i, u;
  cv::bitwise_and(a > 0, b > 0, i);
  cv::bitwise_or(a > 0, b > 0, u);
  return static_cast<double>(cv::countNonZero(i)) / std::max(1, cv::countNonZero(u));
}

// The scene to render depth from: the GT hand, the table (z = 0) and the backdrop wall.
RayCaster SceneCaster(const HandScene& s) {
  std::vector<Eigen::Vector3f> verts = s.gt.vertices;
  std::vector<Eigen::Vector3i> faces = s.gt.faces;
  auto quad = [&](std::array<Eigen::Vector3f, 4> q) {
    const int b = static_cast<int>(verts.size());
    for (const auto& v : q) verts.push_back(v);
    faces.emplace_back(b, b + 1, b + 2);
    faces.emplace_back(b, b + 2, b + 3);
  };
  quad({Eigen::Vector3f(-1, -1, 0), {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}});
  quad({Eigen::Vector3f(-1, 0.6f, 0), {1, 0.6f, 0}, {1, 0.6f, 1}, {-1, 0.6f, 1}});
  return RayCaster(verts, faces);
}

// The world point of depth pixel (row, col).
Eigen::Vector3d PixelPoint(const SegmentView& view, const FloatMap& depth, int row, int col) {
  const Eigen::Matrix3d world_from_cam = view.cam_from_world.rotation.inverse().toRotationMatrix();
  return CameraCenter(view.cam_from_world) +
         world_from_cam *
             (depth.at(row, col) * CameraRayFromImage(view.camera, {col + 0.5, row + 0.5}));
}

cv::Mat SampleImage(const SegmentView& view) {
  const auto path = std::filesystem::path(HANDRIG_SOURCE_DIR) / "samples/hand24/images" / view.name;
  return ApplyExifOrientation(ReadImage(path), ReadExif(path).orientation);
}

// The GT mask of a view distal to the wrist cut (the GT masks show the forearm stub up to the
// sleeve; ours stop at the cut). depth: the view's exact depth.
cv::Mat GtMaskDistalToCut(const SegmentView& view, const FloatMap& depth, const Plane3& cut) {
  cv::Mat gt = cv::imread(
      (test::Hand24Gt() / "masks" / (std::filesystem::path(view.name).stem().string() + ".png"))
          .string(),
      cv::IMREAD_GRAYSCALE);
  HR_CHECK(!gt.empty());
  for (int row = 0; row < gt.rows; ++row)
    for (int col = 0; col < gt.cols; ++col)
      if (gt.at<uint8_t>(row, col) && cut.SignedDistance(PixelPoint(view, depth, row, col)) < 0)
        gt.at<uint8_t>(row, col) = 0;
  return gt;
}

// 2D keypoints: the joints projected.
std::vector<Eigen::Vector2d> ProjectedJoints(const HandScene& s, const SegmentView& view) {
  std::vector<Eigen::Vector2d> kps;
  for (const auto& j : s.joints) {
    Eigen::Vector2d px;
    if (ProjectWorldPoint(view.camera, view.cam_from_world, j, &px)) kps.push_back(px);
  }
  return kps;
}

double Median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  return x[x.size() / 2];
}

TEST(HandMasker, MasksMatchTheGroundTruthMasks) {
  const HandScene& s = Scene();
  const auto views = Views(s);
  SegmentOptions o;
  const SegmentResult r = SegmentHandPoints({s.cloud, s.visibility, views, Joints(s), 1}, o);
  const RayCaster caster = SceneCaster(s);
  // Variants: depth silhouette alone, depth + GrabCut (the default), splats + GrabCut (no depth),
  // splats alone. This depth is exact, so GrabCut (drawn by shadows) can only lose here; on MVS
  // depth, which bleeds across silhouettes, it wins (see MaskRefine).
  SegmentOptions never = o;
  never.grabcut = MaskRefine::kNever;
  const HandMasker standard(r, o, 1);
  const HandMasker without(r, never, 1);
  std::vector<double> iou[4];
  for (size_t v = 0; v < views.size(); v += 4) {
    const cv::Mat image = SampleImage(views[v]);
    ASSERT_EQ(image.cols, views[v].camera.width);
    const FloatMap depth = RenderDepth(caster, s.cameras[v]);
    const cv::Mat gt = GtMaskDistalToCut(views[v], depth, *r.wrist_cut);
    const std::vector<Eigen::Vector2d> kps = ProjectedJoints(s, views[v]);
    const HandMask masks[4] = {without.Mask(views[v], image, depth, kps),
                               standard.Mask(views[v], image, depth, kps),
                               standard.Mask(views[v], image, FloatMap(), kps),
                               without.Mask(views[v], image, FloatMap(), kps)};
    EXPECT_FALSE(masks[0].stats.refined);
    EXPECT_TRUE(masks[1].stats.refined);
    EXPECT_TRUE(masks[2].stats.refined);
    EXPECT_TRUE(masks[0].stats.used_keypoints);
    for (int k = 0; k < 4; ++k) iou[k].push_back(IoU(masks[k].mask, gt));
    std::printf("%s: IoU depth %.4f, depth+GrabCut %.4f, splats+GrabCut %.4f, splats %.4f\n",
                views[v].name.c_str(), iou[0].back(), iou[1].back(), iou[2].back(), iou[3].back());
    if (std::getenv("HANDRIG_DUMP_MASKS")) {
      for (int k = 0; k < 4; ++k) {
        cv::Mat vis(gt.size(), CV_8UC3, cv::Scalar(0, 0, 0));
        vis.setTo(cv::Scalar(0, 0, 255), (gt > 0) & (masks[k].mask == 0));  // missed: red
        vis.setTo(cv::Scalar(0, 255, 0), (gt == 0) & (masks[k].mask > 0));  // extra: green
        vis.setTo(cv::Scalar(255, 255, 255), (gt > 0) & (masks[k].mask > 0));
        cv::imwrite("/tmp/mask" + std::to_string(k) + "_" + views[v].name + ".png", vis);
      }
    }
  }
  EXPECT_GE(Median(iou[0]), 0.97);  // the issue asks for 0.95
  EXPECT_GE(Median(iou[1]), 0.93);
  EXPECT_GE(Median(iou[2]), 0.90);
  EXPECT_GE(Median(iou[3]), 0.85);
}

// MVS finds no depth on the lower sides of the fingers and the palm, which the cameras above the
// table see only at grazing angles, and the fused cloud has no points there: here the hand's
// depth pixels and points within 10 mm of the table (the lower half of a finger lying on it) are
// taken away; the table keeps its depth. GrabCut then has to find the skin's border by colour
// beyond its usual band.
// SegmentHandPoints on the scene's cloud less the hand points lower than `height` above the
// table: what fusion leaves of the sides that the cameras above see only at grazing angles.
SegmentResult SegmentWithoutLowHandPoints(const HandScene& s, double height) {
  PointCloud cloud;
  std::vector<std::vector<uint32_t>> visibility;
  for (size_t i = 0; i < s.cloud.size(); ++i)
    if (!s.is_hand[i] || s.cloud.positions[i].z() > height) {
      cloud.positions.push_back(s.cloud.positions[i]);
      if (s.cloud.HasNormals()) cloud.normals.push_back(s.cloud.normals[i]);
      if (s.cloud.HasColors()) cloud.colors.push_back(s.cloud.colors[i]);
      visibility.push_back(s.visibility[i]);
    }
  return SegmentHandPoints({cloud, visibility, Views(s), Joints(s), 1}, SegmentOptions());
}

double Mean(const std::vector<double>& x) {
  return std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
}

// The sides have depth but no fused points within 3 mm: their depth pixels count as hand when
// they lie within mask_point_distance_mm of the points above them.
TEST(HandMasker, DepthOfTheSidesCountsWithoutFusedPointsOnThem) {
  const HandScene& s = Scene();
  const auto views = Views(s);
  const SegmentResult r = SegmentWithoutLowHandPoints(s, 0.010);
  SegmentOptions tight, tolerant;  // the depth step alone: no GrabCut
  tight.grabcut = tolerant.grabcut = MaskRefine::kNever;
  tight.mask_point_distance_mm = 3;
  tolerant.mask_point_distance_mm = 6;
  const HandMasker tight_masker(r, tight, 1);
  const HandMasker tolerant_masker(r, tolerant, 1);
  const RayCaster caster = SceneCaster(s);
  std::vector<double> iou_tight, iou_tolerant;
  for (size_t v = 0; v < views.size(); v += 4) {
    const FloatMap depth = RenderDepth(caster, s.cameras[v]);
    const cv::Mat gt = GtMaskDistalToCut(views[v], depth, *r.wrist_cut);
    const std::vector<Eigen::Vector2d> kps = ProjectedJoints(s, views[v]);
    iou_tight.push_back(IoU(tight_masker.Mask(views[v], cv::Mat(), depth, kps).mask, gt));
    iou_tolerant.push_back(IoU(tolerant_masker.Mask(views[v], cv::Mat(), depth, kps).mask, gt));
    std::printf("%s: IoU within 3 mm %.4f, within 6 mm %.4f\n", views[v].name.c_str(),
                iou_tight.back(), iou_tolerant.back());
  }
  std::printf("IoU mean: within 3 mm %.4f, within 6 mm %.4f\n", Mean(iou_tight),
              Mean(iou_tolerant));
  EXPECT_GT(Mean(iou_tolerant), Mean(iou_tight) + 0.005);
  for (size_t k = 0; k < iou_tight.size(); ++k) EXPECT_GT(iou_tolerant[k], iou_tight[k] - 0.002);
}

TEST(HandMasker, ColourFindsTheLowerSidesThatHaveNoDepth) {
  const HandScene& s = Scene();
  const auto views = Views(s);
  constexpr double kUnseenHeight = 0.010;
  SegmentOptions band_only;
  band_only.grabcut_unseen_band_px = 0;
  SegmentOptions unseen_band;
  unseen_band.grabcut_unseen_band_px = 10;
  const SegmentResult r = SegmentWithoutLowHandPoints(s, kUnseenHeight);
  const HandMasker narrow(r, band_only, 1);
  const HandMasker wide(r, unseen_band, 1);
  const RayCaster caster = SceneCaster(s);
  std::vector<double> iou_narrow, iou_wide;
  for (size_t v = 0; v < views.size(); v += 4) {
    const FloatMap exact = RenderDepth(caster, s.cameras[v]);
    const cv::Mat gt = GtMaskDistalToCut(views[v], exact, *r.wrist_cut);
    FloatMap depth = exact;
    for (int row = 0; row < depth.height; ++row)
      for (int col = 0; col < depth.width; ++col)
        if (gt.at<uint8_t>(row, col) && PixelPoint(views[v], exact, row, col).z() < kUnseenHeight)
          depth.at(row, col) = 0;
    const cv::Mat image = SampleImage(views[v]);
    const std::vector<Eigen::Vector2d> kps = ProjectedJoints(s, views[v]);
    iou_narrow.push_back(IoU(narrow.Mask(views[v], image, depth, kps).mask, gt));
    iou_wide.push_back(IoU(wide.Mask(views[v], image, depth, kps).mask, gt));
    std::printf("%s: IoU band only %.4f, with the unseen band %.4f\n", views[v].name.c_str(),
                iou_narrow.back(), iou_wide.back());
  }
  const double worst_narrow = *std::min_element(iou_narrow.begin(), iou_narrow.end());
  const double worst_wide = *std::min_element(iou_wide.begin(), iou_wide.end());
  std::printf("IoU mean / worst: band only %.4f / %.4f, with the unseen band %.4f / %.4f\n",
              Mean(iou_narrow), worst_narrow, Mean(iou_wide), worst_wide);
  // Measured: band only 0.9547 / 0.9369, with the unseen band 0.9641 / 0.9594. The side views
  // gain (view_000 0.942 -> 0.971), the views from above lose nothing: where the depth shows the
  // table, the border stays.
  EXPECT_GT(Mean(iou_wide), Mean(iou_narrow) + 0.005);
  EXPECT_GT(worst_wide, worst_narrow + 0.01);
  for (size_t k = 0; k < iou_narrow.size(); ++k) EXPECT_GT(iou_wide[k], iou_narrow[k] - 0.002);
}

// GrabCut's k-means draws from OpenCV's per-thread RNG: a view's mask must not depend on which
// views the same thread refined before it (the stage masks the views in parallel).
TEST(HandMasker, AViewsMaskDoesNotDependOnTheViewsBefore) {
  const HandScene& s = Scene();
  const auto views = Views(s);
  const SegmentResult r =
      SegmentHandPoints({s.cloud, s.visibility, views, Joints(s), 1}, SegmentOptions());
  const HandMasker masker(r, SegmentOptions(), 1);
  auto mask = [&](size_t v) {
    const auto path =
        std::filesystem::path(HANDRIG_SOURCE_DIR) / "samples/hand24/images" / views[v].name;
    const cv::Mat image = ApplyExifOrientation(ReadImage(path), ReadExif(path).orientation);
    const HandMask m = masker.Mask(views[v], image, FloatMap(), {});
    EXPECT_TRUE(m.stats.refined);
    return m.mask;
  };
  const cv::Mat first = mask(0);
  mask(4);
  mask(8);
  const cv::Mat again = mask(0);
  EXPECT_EQ(cv::countNonZero(first != again), 0);
}

}  // namespace
}  // namespace handrig

namespace handrig {
namespace {

// Speed on a large cloud (on demand: --gtest_also_run_disabled_tests --gtest_filter=*Bench*).
TEST(SegmentBench, DISABLED_LargeCloud) {
  test::SceneOptions o;
  o.hand_samples = 800000;
  o.table_samples = 400000;
  o.backdrop_samples = 100000;
  o.outliers = 10000;
  const HandScene s = test::MakeHandScene(o);
  const auto views = Views(s);
  const SegmentResult r = SegmentHandPoints({s.cloud, s.visibility, views, Joints(s), 1}, {});
  std::printf("segment: %zu points -> %zu hand points in %.1f s\n", s.cloud.size(),
              r.hand_points.size(), r.summary.seconds);
}

}  // namespace
}  // namespace handrig
