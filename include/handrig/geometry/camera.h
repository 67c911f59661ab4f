#pragma once
// Camera poses and COLMAP camera models: projection, distortion and its inverse.
//
// Frames (as COLMAP): a pose is cam_from_world, x_cam = rotation * x_world + translation, with
// the camera frame x right, y down, z forward. Pixel coordinates put the centre of the top-left
// pixel at (0.5, 0.5), so pixel (col, row) covers [col, col+1) x [row, row+1).
// "Normalised" coordinates are (x/z, y/z) of a camera-frame point, before distortion.
// The camera models and their parameter order are those of io/colmap_model.h.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "handrig/io/colmap_model.h"

namespace handrig {

// A rigid transform b_from_a: x_b = rotation * x_a + translation (metres when the scene is metric).
struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  Rigid3d operator*(const Rigid3d& a_from_c) const;  // (b_from_a * a_from_c) = b_from_c
  Rigid3d Inverse() const;
  Eigen::Matrix<double, 3, 4> ToMatrix() const;  // [R | t]
};

// The camera centre in world coordinates of a cam_from_world pose: -R^T t.
Eigen::Vector3d CameraCenter(const Rigid3d& cam_from_world);

// cam_from_world of a camera at `eye` looking at `target` (its +z axis), rolled so that image
// "up" (-y) is as close as possible to `world_up`. HR_CHECKs that the view direction is not
// parallel to world_up.
Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
               const Eigen::Vector3d& world_up);

// A camera of `model` with focal length(s) `focal` px, principal point `principal` px and the
// distortion coefficients in COLMAP's order (k / k1 k2 / k1 k2 p1 p2; missing ones are zero).
Camera MakeCamera(CameraModel model, int width, int height, double focal,
                  const Eigen::Vector2d& principal, const std::vector<double>& distortion = {});

double FocalLengthX(const Camera& camera);             // px
double FocalLengthY(const Camera& camera);             // px
Eigen::Vector2d PrincipalPoint(const Camera& camera);  // px

// Applies the model's lens distortion to normalised coordinates.
Eigen::Vector2d Distort(const Camera& camera, const Eigen::Vector2d& undistorted);
// Inverse of Distort by Newton's method (converges for the mild distortion of real lenses);
// returns the last iterate when it does not converge within the iteration limit.
Eigen::Vector2d Undistort(const Camera& camera, const Eigen::Vector2d& distorted);

// Pixel of a camera-frame point (z > 0; HR_CHECKed).
Eigen::Vector2d ImageFromCamera(const Camera& camera, const Eigen::Vector3d& point_in_camera);
// Normalised coordinates of a pixel (distortion removed).
Eigen::Vector2d NormalizedFromImage(const Camera& camera, const Eigen::Vector2d& pixel);
// The viewing ray of a pixel in the camera frame as (x, y, 1): the points at z-depth d are d * ray.
Eigen::Vector3d CameraRayFromImage(const Camera& camera, const Eigen::Vector2d& pixel);

// Pixel of a world point seen by a camera with pose cam_from_world; returns false when the point
// is behind the camera (z <= 0).
bool ProjectWorldPoint(const Camera& camera, const Rigid3d& cam_from_world,
                       const Eigen::Vector3d& world_point, Eigen::Vector2d* pixel,
                       double* depth = nullptr);

// ProjectWorldPoint for many points through one camera (the mesher asks every view about every
// grid point): the pose's rotation as a matrix and the intrinsics unpacked once. The same pixels
// as ProjectWorldPoint up to rounding (the rotation is applied as a matrix, not a quaternion).
class PointProjector {
 public:
  PointProjector(const Camera& camera, const Rigid3d& cam_from_world);
  bool Project(const Eigen::Vector3d& world_point, Eigen::Vector2d* pixel, double* depth) const;

 private:
  Camera camera_;  // for the distortion, when the model has any
  bool distorted_ = false;
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d translation_;
  double fx_ = 1, fy_ = 1, cx_ = 0, cy_ = 0;
};

}  // namespace handrig
