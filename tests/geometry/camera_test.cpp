#include "handrig/geometry/camera.h"

#include <gtest/gtest.h>

#include <cmath>

namespace handrig {
namespace {

std::vector<Camera> TestCameras() {
  const Eigen::Vector2d principal(330.5, 241.25);
  return {MakeCamera(CameraModel::kSimplePinhole, 640, 480, 500, principal),
          MakeCamera(CameraModel::kPinhole, 640, 480, 500, principal),
          MakeCamera(CameraModel::kSimpleRadial, 640, 480, 500, principal, {-0.08}),
          MakeCamera(CameraModel::kRadial, 640, 480, 500, principal, {0.05, -0.02}),
          MakeCamera(CameraModel::kOpenCV, 640, 480, 500, principal, {-0.1, 0.02, 0.001, -0.002})};
}

TEST(Camera, PinholeProjectionByHand) {
  const Camera camera = MakeCamera(CameraModel::kSimplePinhole, 640, 480, 500, {320, 240});
  // x/z = 0.1, y/z = -0.2 -> (320 + 50, 240 - 100).
  const Eigen::Vector2d pixel = ImageFromCamera(camera, {0.2, -0.4, 2.0});
  EXPECT_NEAR(pixel.x(), 370, 1e-12);
  EXPECT_NEAR(pixel.y(), 140, 1e-12);
}

TEST(Camera, SimpleRadialDistortionByHand) {
  const Camera camera = MakeCamera(CameraModel::kSimpleRadial, 640, 480, 100, {0, 0}, {0.5});
  // u = (0.2, 0): r^2 = 0.04, distorted u = 0.2 * (1 + 0.02) = 0.204.
  const Eigen::Vector2d d = Distort(camera, {0.2, 0});
  EXPECT_NEAR(d.x(), 0.204, 1e-15);
  EXPECT_NEAR(d.y(), 0, 1e-15);
}

TEST(Camera, ProjectUnprojectRoundTripForEveryModel) {
  for (const Camera& camera : TestCameras()) {
    for (double x = -0.6; x <= 0.6; x += 0.15) {
      for (double y = -0.45; y <= 0.45; y += 0.15) {
        const Eigen::Vector3d point(x * 3, y * 3, 3);
        const Eigen::Vector2d pixel = ImageFromCamera(camera, point);
        const Eigen::Vector3d ray = CameraRayFromImage(camera, pixel);
        EXPECT_NEAR(ray.z(), 1, 0);
        EXPECT_NEAR((ray * 3 - point).norm(), 0, 1e-9) << CameraModelName(camera.model);
      }
    }
  }
}

TEST(Camera, UndistortInvertsDistort) {
  for (const Camera& camera : TestCameras()) {
    const Eigen::Vector2d undistorted(0.31, -0.22);
    EXPECT_NEAR((Undistort(camera, Distort(camera, undistorted)) - undistorted).norm(), 0, 1e-12);
  }
}

TEST(Camera, LookAtPutsTargetOnTheOpticalAxisAndUpUp) {
  const Eigen::Vector3d eye(0.3, -0.2, 0.4), target(0, 0.05, 0.02), up = Eigen::Vector3d::UnitZ();
  const Rigid3d cam_from_world = LookAt(eye, target, up);
  EXPECT_NEAR((CameraCenter(cam_from_world) - eye).norm(), 0, 1e-12);
  const Eigen::Vector3d target_in_camera = cam_from_world * target;
  EXPECT_NEAR(target_in_camera.x(), 0, 1e-12);
  EXPECT_NEAR(target_in_camera.y(), 0, 1e-12);
  EXPECT_NEAR(target_in_camera.z(), (target - eye).norm(), 1e-12);
  // A point above the target appears above it in the image (smaller y).
  const Eigen::Vector3d above_in_camera = cam_from_world * (target + 0.01 * up);
  EXPECT_LT(above_in_camera.y(), 0);
  EXPECT_NEAR(above_in_camera.x(), 0, 1e-12);
}

TEST(Camera, RigidInverseAndComposition) {
  Rigid3d a;
  a.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  a.translation = {0.1, -2, 3};
  const Eigen::Vector3d x(0.4, 0.5, -0.6);
  EXPECT_NEAR((a.Inverse() * (a * x) - x).norm(), 0, 1e-12);
  EXPECT_NEAR(((a * a.Inverse()) * x - x).norm(), 0, 1e-12);
  EXPECT_NEAR((a.ToMatrix() * x.homogeneous() - a * x).norm(), 0, 1e-12);
}

TEST(Camera, ProjectWorldPointRejectsPointsBehind) {
  const Camera camera = MakeCamera(CameraModel::kSimplePinhole, 640, 480, 500, {320, 240});
  Eigen::Vector2d pixel;
  double depth = 0;
  EXPECT_FALSE(ProjectWorldPoint(camera, Rigid3d{}, {0, 0, -1}, &pixel, &depth));
  EXPECT_EQ(depth, -1);
  EXPECT_TRUE(ProjectWorldPoint(camera, Rigid3d{}, {0, 0, 2}, &pixel, &depth));
  EXPECT_NEAR(pixel.x(), 320, 1e-12);
}

TEST(Camera, PointProjectorGivesProjectWorldPointsPixelsForEveryModel) {
  const Eigen::Vector3d eye(0.3, -0.8, 0.5), target(0.02, 0.05, 0);
  const Rigid3d cam_from_world = LookAt(eye, target, Eigen::Vector3d::UnitZ());
  std::vector<Eigen::Vector3d> points = {eye + (eye - target), eye - Eigen::Vector3d(0, 0, 2)};
  for (double x = -0.1; x <= 0.1; x += 0.05)
    for (double y = -0.1; y <= 0.1; y += 0.05) points.emplace_back(x, y, 0.04);
  for (const Camera& camera : TestCameras()) {
    const PointProjector projector(camera, cam_from_world);
    int behind = 0;
    for (const Eigen::Vector3d& p : points) {
      Eigen::Vector2d expected, pixel;
      double expected_depth = 0, depth = 0;
      const bool in_front =
          ProjectWorldPoint(camera, cam_from_world, p, &expected, &expected_depth);
      ASSERT_EQ(projector.Project(p, &pixel, &depth), in_front);
      EXPECT_NEAR(depth, expected_depth, 1e-12);
      behind += !in_front;
      if (in_front) {
        EXPECT_NEAR((pixel - expected).norm(), 0, 1e-9) << CameraModelName(camera.model);
      }
    }
    EXPECT_EQ(behind, 1);  // the point behind the eye; the one below it is in view
  }
}

}  // namespace
}  // namespace handrig
