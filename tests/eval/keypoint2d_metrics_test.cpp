#include "handrig/eval/keypoint2d_metrics.h"

#include <gtest/gtest.h>

namespace handrig {
namespace {

// f = 100 px, 200 x 200 px, the principal point in the middle; the camera at the origin.
const Camera kCamera{1, CameraModel::kPinhole, 200, 200, {100, 100, 100, 100}};

// 21 joints on a plane 1 m in front of the camera: the wrist at the centre, joint j at
// (0.02 j, 0.03 j) m to the side, so pixel (100 + 2 j, 100 + 3 j). The middle MCP (9) is distal.
std::array<Eigen::Vector3d, kNumHandJoints> PlaneJoints() {
  std::array<Eigen::Vector3d, kNumHandJoints> joints;
  for (int j = 0; j < kNumHandJoints; ++j) joints[j] = {0.02 * j, 0.03 * j, 1.0};
  return joints;
}

// A hand mesh: two vertices distal to the wrist, at pixels (110, 95) and (150, 170), and one
// proximal to it at (20, 10) (the forearm, left out of the box).
TriangleMesh HandMesh() {
  TriangleMesh mesh;
  mesh.vertices = {{0.1f, -0.05f, 1.0f}, {0.5f, 0.7f, 1.0f}, {-0.8f, -0.9f, 1.0f}};
  mesh.faces = {{0, 1, 2}};
  return mesh;
}

TEST(Keypoint2dMetrics, TheBoxIsTheHandsDistalToTheWrist) {
  const auto gt = ProjectGtHand(PlaneJoints(), HandMesh(), kCamera, Rigid3d{});
  ASSERT_TRUE(gt.has_value());
  EXPECT_NEAR((gt->joints[4] - Eigen::Vector2d(108, 112)).norm(), 0, 1e-9);
  // The distal vertices and the joints ((100, 100) .. (140, 160)) span (100, 95) .. (150, 170).
  EXPECT_NEAR(gt->hand_diagonal_px, std::hypot(50.0, 75.0), 1e-4);  // float vertices
}

TEST(Keypoint2dMetrics, AHandCutByTheImageBorderIsNotFullyVisible) {
  auto joints = PlaneJoints();
  joints[20].x() = 1.2;  // pixel x 220: outside the 200 px image
  EXPECT_FALSE(ProjectGtHand(joints, HandMesh(), kCamera, Rigid3d{}).has_value());
  joints = PlaneJoints();
  joints[8].z() = -0.5;  // behind the camera
  EXPECT_FALSE(ProjectGtHand(joints, HandMesh(), kCamera, Rigid3d{}).has_value());
}

TEST(Keypoint2dMetrics, TheCandidateNearestTheGroundTruthIsScored) {
  const auto gt = ProjectGtHand(PlaneJoints(), HandMesh(), kCamera, Rigid3d{});
  ASSERT_TRUE(gt.has_value());
  DetectedHand2d near, far;
  for (int j = 0; j < kNumHandJoints; ++j) {
    near.points[j] = gt->joints[j] + Eigen::Vector2d(3, 4);  // 5 px off
    far.points[j] = gt->joints[j] + Eigen::Vector2d(60, 0);
  }
  near.side = Handedness::kLeft;
  far.side = Handedness::kRight;
  const Keypoint2dView view = ScoreKeypoints2d("a.jpg", *gt, {far, near}, Handedness::kLeft);
  EXPECT_TRUE(view.detected);
  EXPECT_TRUE(view.handedness_correct);
  for (double e : view.error_fraction) EXPECT_NEAR(e, 5 / gt->hand_diagonal_px, 1e-12);
  EXPECT_FALSE(ScoreKeypoints2d("b.jpg", *gt, {}, Handedness::kLeft).detected);
}

TEST(Keypoint2dMetrics, DetectionRateAndMedianErrorOverTheFullyVisibleViews) {
  Keypoint2dView a, b, missed;
  a.name = "a.jpg";
  b.name = "b.jpg";
  missed.name = "c.jpg";
  a.detected = b.detected = true;
  a.handedness_correct = true;
  for (int j = 0; j < kNumHandJoints; ++j) {
    a.error_fraction[j] = 0.01;
    b.error_fraction[j] = j < 11 ? 0.03 : 0.05;  // b's median is 0.03
  }
  const nlohmann::json json = Keypoints2dToJson({a, b, missed}, 5);
  EXPECT_EQ(json["num_views"], 5);
  EXPECT_EQ(json["num_fully_visible"], 3);
  EXPECT_EQ(json["num_detected"], 2);
  EXPECT_NEAR(json["detected_fraction"].get<double>(), 2.0 / 3, 1e-12);
  // 42 points: 21 at 0.01, 11 at 0.03, 10 at 0.05; the median is between the 21st and 22nd.
  EXPECT_NEAR(json["median_error_fraction"].get<double>(), 0.02, 1e-12);
  EXPECT_NEAR(json["handedness_correct_fraction"].get<double>(), 0.5, 1e-12);
  EXPECT_EQ(json["worst_view"], "b.jpg");
  EXPECT_TRUE(json["per_view"]["c.jpg"].is_null());
  EXPECT_NEAR(json["per_view"]["b.jpg"].get<double>(), 0.03, 1e-12);
  EXPECT_TRUE(Keypoints2dToJson({}, 4).contains("missing"));
}

}  // namespace
}  // namespace handrig
