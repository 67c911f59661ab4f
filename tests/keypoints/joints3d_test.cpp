// 3D joints from 2D keypoints, against the ground truth of the bundled synthetic sample
// (samples/hand24/gt: 24 cameras, the hand mesh and its 21 joints, metres).
#include "handrig/keypoints/joints3d.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "handrig/geometry/raycast.h"
#include "handrig/io/colmap_model.h"
#include "handrig/io/ply.h"
#include "handrig/keypoints/hand_detector.h"

namespace handrig {
namespace {

const std::filesystem::path kGt = std::filesystem::path(HANDRIG_SOURCE_DIR) / "samples/hand24/gt";

struct GroundTruth {
  SparseModel model;
  std::array<Eigen::Vector3d, kNumHandJoints> joints;
};

const GroundTruth& Gt() {
  static const GroundTruth gt = [] {
    GroundTruth g;
    g.model = ReadSparseModel(kGt);
    const auto json = nlohmann::json::parse(std::ifstream(kGt / "joints.json"));
    for (const auto& j : json["joints"]) {
      const auto& p = j["position"];
      g.joints[j["index"].get<int>()] = {p[0].get<double>(), p[1].get<double>(),
                                         p[2].get<double>()};
    }
    return g;
  }();
  return gt;
}

Rigid3d PoseOf(const Image& image) {
  return {image.cam_from_world_rotation, image.cam_from_world_translation};
}

// Every GT view with the GT joints projected, plus Gaussian pixel noise.
std::vector<JointView> ProjectedViews(double noise_px, uint32_t seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<JointView> views;
  for (const auto& [id, image] : Gt().model.images) {
    JointView view{image.name, Gt().model.cameras.at(image.camera_id), PoseOf(image), {}, {}};
    HandObservation hand;
    for (int j = 0; j < kNumHandJoints; ++j) {
      EXPECT_TRUE(
          ProjectWorldPoint(view.camera, view.cam_from_world, Gt().joints[j], &hand.points[j]));
      hand.points[j] += Eigen::Vector2d(noise(rng), noise(rng));
      hand.confidence[j] = 0.9;
    }
    hand.presence = 0.95;
    hand.handedness = Handedness::kRight;
    hand.handedness_score = 0.9;
    view.hands.push_back(hand);
    views.push_back(std::move(view));
  }
  return views;
}

double MeanJointError(const Joints3dResult& result, std::array<double, kNumHandJoints>* each) {
  double sum = 0;
  for (int j = 0; j < kNumHandJoints; ++j) {
    (*each)[j] = (result.joints[j].position - Gt().joints[j]).norm();
    sum += (*each)[j];
  }
  return sum / kNumHandJoints;
}

TEST(TriangulatePoint, ExactFromNoiseFreeViews) {
  const auto views = ProjectedViews(0);
  std::vector<const Camera*> cameras;
  std::vector<const Rigid3d*> poses;
  std::vector<Eigen::Vector2d> pixels;
  for (int v : {0, 7, 15}) {
    cameras.push_back(&views[v].camera);
    poses.push_back(&views[v].cam_from_world);
    pixels.push_back(views[v].hands[0].points[8]);
  }
  Eigen::Vector3d x;
  ASSERT_TRUE(TriangulatePoint(cameras, poses, pixels, &x));
  EXPECT_LT((x - Gt().joints[8]).norm(), 1e-9);
}

TEST(EstimateJoints3d, RecoversJointsFromNoisyKeypoints) {
  const Joints3dResult result = EstimateJoints3d(ProjectedViews(1.5), {});
  std::array<double, kNumHandJoints> errors;
  const double mpjpe = MeanJointError(result, &errors);
  EXPECT_LT(mpjpe, 0.001) << "MPJPE in metres";
  for (int j = 0; j < kNumHandJoints; ++j) {
    EXPECT_LT(errors[j], 0.002) << HandJointName(j);
    EXPECT_EQ(result.joints[j].source, JointSource::kTriangulated);
    EXPECT_GE(result.joints[j].views.size(), 20u);
    EXPECT_LT(result.joints[j].reprojection_rms_px, 4);
  }
  EXPECT_EQ(result.handedness, Handedness::kRight);
  // The synthetic hand is metric with a middle finger chain of about 185 mm.
  EXPECT_NEAR(result.metres_per_unit, 1, 0.05);
  EXPECT_EQ(result.views_used.size(), 24u);
  EXPECT_TRUE(result.views_rejected.empty());
}

// Views without a hand get the joints triangulated from the others, projected: within a few
// pixels of the GT joints (the proportions move the bases of this GT hand by under a
// millimetre). Views with a hand get none, and with one view left there is nothing to triangulate.
TEST(TrackStartsFromOtherViews, ProjectsTheOtherViewsJointsIntoViewsWithoutAHand) {
  auto views = ProjectedViews(1.5);
  const std::vector<JointView> truth = ProjectedViews(0);
  views[3].hands.clear();
  views[11].hands.clear();
  const std::vector<TrackStart> starts = TrackStartsFromOtherViews(views);
  ASSERT_EQ(starts.size(), 2u);
  EXPECT_EQ(starts[0].image, 3);
  EXPECT_EQ(starts[1].image, 11);
  for (const TrackStart& start : starts)
    for (int j = 0; j < kNumHandJoints; ++j)
      EXPECT_LT((start.expected[j] - truth[start.image].hands[0].points[j]).norm(), 4.0)
          << HandJointName(j) << " in view " << start.image;
  for (size_t v = 1; v < views.size(); ++v) views[v].hands.clear();
  EXPECT_TRUE(TrackStartsFromOtherViews(views).empty());
}

TEST(EstimateJoints3d, IgnoresSecondHandsSwappedFingersAndWrongLabels) {
  auto views = ProjectedViews(1.5);
  // Views 0-3: a second, more confident right hand 12 cm to the side.
  for (int v = 0; v < 4; ++v) {
    HandObservation other = views[v].hands[0];
    for (int j = 0; j < kNumHandJoints; ++j)
      ProjectWorldPoint(views[v].camera, views[v].cam_from_world,
                        Gt().joints[j] + Eigen::Vector3d(0.12, 0.02, 0), &other.points[j]);
    other.presence = 0.99;
    views[v].hands.insert(views[v].hands.begin(), other);
  }
  // Views 5-7: index and ring fingers swapped (the only hand in the view). Adjacent fingers
  // swapped can project within the inlier limit of each other: harmless, so not tested here.
  for (int v = 5; v < 8; ++v)
    for (int k = 0; k < 4; ++k)
      std::swap(views[v].hands[0].points[5 + k], views[v].hands[0].points[13 + k]);
  // Views 10-11: labelled as a left hand.
  for (int v = 10; v < 12; ++v) views[v].hands[0].handedness = Handedness::kLeft;
  // View 13: a detection somewhere else entirely.
  for (auto& p : views[13].hands[0].points) p += Eigen::Vector2d(300, -150);

  const Joints3dResult result = EstimateJoints3d(views, {});
  std::array<double, kNumHandJoints> errors;
  EXPECT_LT(MeanJointError(result, &errors), 0.0012);
  for (int j = 0; j < kNumHandJoints; ++j) EXPECT_LT(errors[j], 0.003) << HandJointName(j);
  EXPECT_EQ(result.handedness, Handedness::kRight);
  const auto& rejected = result.views_rejected;
  for (int v : {5, 6, 7, 13})
    EXPECT_NE(std::find(rejected.begin(), rejected.end(), views[v].name), rejected.end())
        << views[v].name << " should be rejected";
  for (int v : {0, 1, 10, 11})
    EXPECT_NE(std::find(result.views_used.begin(), result.views_used.end(), views[v].name),
              result.views_used.end())
        << views[v].name << " should be used (the right candidate of the view)";
}

TEST(EstimateJoints3d, MajorityHandednessOfALeftHand) {
  auto views = ProjectedViews(1.0);
  for (size_t v = 0; v < views.size(); ++v)
    views[v].hands[0].handedness = v % 5 == 0 ? Handedness::kRight : Handedness::kLeft;
  const Joints3dResult result = EstimateJoints3d(views, {});
  EXPECT_EQ(result.handedness, Handedness::kLeft);
  EXPECT_NEAR(result.handedness_agreement, 0.79, 0.03);
}

// GT depth maps (quarter size) by ray casting the GT hand mesh.
FloatMap RenderDepth(const RayCaster& caster, const JointView& view, int scale_down) {
  const int w = view.camera.width / scale_down, h = view.camera.height / scale_down;
  FloatMap depth = FloatMap::Filled(w, h, 1, 0);
  const Rigid3d world_from_cam = view.cam_from_world.Inverse();
  const Eigen::Vector3f centre = CameraCenter(view.cam_from_world).cast<float>();
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const Eigen::Vector2d pixel((c + 0.5) * scale_down, (r + 0.5) * scale_down);
      const Eigen::Vector3d ray = CameraRayFromImage(view.camera, pixel);
      Ray world_ray;
      world_ray.origin = centre;
      world_ray.direction = (world_from_cam.rotation * ray).cast<float>();
      const RayHit hit = caster.Intersect(world_ray);  // t = z-depth, since ray has z = 1
      if (hit.hit()) depth.at(r, c) = hit.distance;
    }
  return depth;
}

TEST(EstimateJoints3d, JointSeenOnceIsPlacedFromTheDepthMap) {
  const TriangleMesh mesh = ReadPlyMesh(kGt / "hand_mesh.ply");
  const RayCaster caster(mesh.vertices, mesh.faces);
  auto views = ProjectedViews(1.0);
  for (auto& view : views) view.depth = RenderDepth(caster, view, 4);
  // INDEX_TIP confident in the first view only.
  for (size_t v = 1; v < views.size(); ++v) views[v].hands[0].confidence[8] = 0.1;
  const Joints3dResult result = EstimateJoints3d(views, {});
  const Joint3d& tip = result.joints[8];
  EXPECT_EQ(tip.source, JointSource::kDepth);
  EXPECT_LT((tip.position - Gt().joints[8]).norm(), 0.006);
  EXPECT_FALSE(result.warnings.empty());
  // Triangulated joints lie behind the visible skin, by less than a finger's thickness.
  for (int j : {6, 10, 14}) {
    EXPECT_GT(result.joints[j].skin_offset, 0.001) << HandJointName(j);
    EXPECT_LT(result.joints[j].skin_offset, 0.015) << HandJointName(j);
  }
}

TEST(EstimateJoints3d, NoHandAnywhereIsAClearError) {
  auto views = ProjectedViews(1.0);
  for (auto& view : views) view.hands.clear();
  views[3] = ProjectedViews(1.0)[3];
  try {
    EstimateJoints3d(views, {});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fewer than two photos"), std::string::npos);
  }
}

TEST(SampleDepth, BilinearAndHoleSearch) {
  Camera camera = MakeCamera(CameraModel::kPinhole, 40, 20, 50, {20, 10});
  FloatMap depth = FloatMap::Filled(20, 10, 1, 0);  // half the image size
  for (int r = 0; r < 10; ++r)
    for (int c = 0; c < 20; ++c) depth.at(r, c) = 1 + 0.1 * c;
  // Image pixel (11, 5) is map position (5.5, 2.5): the centre of map pixel (col 5, row 2).
  EXPECT_NEAR(SampleDepth(depth, camera, {11, 5}, 0), 1.5, 1e-6);
  EXPECT_NEAR(SampleDepth(depth, camera, {12, 5}, 0), 1.55, 1e-6);
  for (int r = 0; r < 10; ++r)
    for (int c = 4; c < 8; ++c) depth.at(r, c) = 0;
  EXPECT_EQ(SampleDepth(depth, camera, {12, 5}, 1), 0);
  EXPECT_NEAR(SampleDepth(depth, camera, {12, 5}, 2), 1.8, 1e-6);  // column 8
  EXPECT_EQ(SampleDepth(FloatMap{}, camera, {12, 5}, 2), 0);
}

}  // namespace
}  // namespace handrig
