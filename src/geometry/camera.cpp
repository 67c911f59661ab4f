#include "handrig/geometry/camera.h"

#include <algorithm>
#include <cmath>

#include "handrig/core/error.h"

namespace handrig {

Rigid3d Rigid3d::operator*(const Rigid3d& a_from_c) const {
  Rigid3d b_from_c;
  b_from_c.rotation = (rotation * a_from_c.rotation).normalized();
  b_from_c.translation = rotation * a_from_c.translation + translation;
  return b_from_c;
}

Rigid3d Rigid3d::Inverse() const {
  Rigid3d inverse;
  inverse.rotation = rotation.conjugate();
  inverse.translation = -(inverse.rotation * translation);
  return inverse;
}

Eigen::Matrix<double, 3, 4> Rigid3d::ToMatrix() const {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = rotation.toRotationMatrix();
  m.col(3) = translation;
  return m;
}

Eigen::Vector3d CameraCenter(const Rigid3d& cam_from_world) {
  return -(cam_from_world.rotation.conjugate() * cam_from_world.translation);
}

Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
               const Eigen::Vector3d& world_up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x_unnormalised = z.cross(world_up);  // image right = forward x up
  HR_CHECK(x_unnormalised.norm() > 1e-9 * world_up.norm(), "LookAt: view direction parallel to up");
  const Eigen::Vector3d x = x_unnormalised.normalized();
  const Eigen::Vector3d y = z.cross(x);  // image down
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, y, z;
  Rigid3d cam_from_world;
  cam_from_world.rotation = Eigen::Quaterniond(world_from_cam.transpose()).normalized();
  cam_from_world.translation = -(cam_from_world.rotation * eye);
  return cam_from_world;
}

namespace {

// Indices of fx, fy, cx, cy and the first distortion coefficient in Camera::params.
struct ParamLayout {
  int fx, fy, cx, cy, distortion;
};

ParamLayout LayoutOf(CameraModel model) {
  switch (model) {
    case CameraModel::kSimplePinhole:
    case CameraModel::kSimpleRadial:
    case CameraModel::kRadial:
      return {0, 0, 1, 2, 3};
    case CameraModel::kPinhole:
    case CameraModel::kOpenCV:
      return {0, 1, 2, 3, 4};
  }
  HR_CHECK(false, "unknown camera model");
}

void CheckParams(const Camera& camera) {
  HR_CHECK(static_cast<int>(camera.params.size()) == NumCameraParams(camera.model),
           "camera has the wrong number of parameters for its model");
}

// The distortion offset (du, dv) of COLMAP's models at normalised coordinates (u, v).
Eigen::Vector2d DistortionOffset(const Camera& camera, const Eigen::Vector2d& uv) {
  const double* k = camera.params.data() + LayoutOf(camera.model).distortion;
  const double u = uv.x(), v = uv.y();
  const double r2 = u * u + v * v;
  switch (camera.model) {
    case CameraModel::kSimplePinhole:
    case CameraModel::kPinhole:
      return Eigen::Vector2d::Zero();
    case CameraModel::kSimpleRadial:
      return uv * (k[0] * r2);
    case CameraModel::kRadial:
      return uv * (k[0] * r2 + k[1] * r2 * r2);
    case CameraModel::kOpenCV: {
      const double radial = k[0] * r2 + k[1] * r2 * r2;
      const double p1 = k[2], p2 = k[3];
      return {u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u * u),
              v * radial + 2 * p2 * u * v + p1 * (r2 + 2 * v * v)};
    }
  }
  HR_CHECK(false, "unknown camera model");
}

}  // namespace

Camera MakeCamera(CameraModel model, int width, int height, double focal,
                  const Eigen::Vector2d& principal, const std::vector<double>& distortion) {
  Camera camera;
  camera.model = model;
  camera.width = width;
  camera.height = height;
  camera.params.assign(NumCameraParams(model), 0.0);
  const ParamLayout layout = LayoutOf(model);
  camera.params[layout.fx] = focal;
  camera.params[layout.fy] = focal;
  camera.params[layout.cx] = principal.x();
  camera.params[layout.cy] = principal.y();
  const size_t num_distortion = camera.params.size() - layout.distortion;
  HR_CHECK(distortion.size() <= num_distortion, "too many distortion coefficients for the model");
  for (size_t i = 0; i < distortion.size(); ++i)
    camera.params[layout.distortion + i] = distortion[i];
  return camera;
}

double FocalLengthX(const Camera& camera) {
  CheckParams(camera);
  return camera.params[LayoutOf(camera.model).fx];
}

double FocalLengthY(const Camera& camera) {
  CheckParams(camera);
  return camera.params[LayoutOf(camera.model).fy];
}

Eigen::Vector2d PrincipalPoint(const Camera& camera) {
  CheckParams(camera);
  const ParamLayout layout = LayoutOf(camera.model);
  return {camera.params[layout.cx], camera.params[layout.cy]};
}

Eigen::Vector2d Distort(const Camera& camera, const Eigen::Vector2d& undistorted) {
  CheckParams(camera);
  return undistorted + DistortionOffset(camera, undistorted);
}

Eigen::Vector2d Undistort(const Camera& camera, const Eigen::Vector2d& distorted) {
  CheckParams(camera);
  const auto first_distortion = camera.params.begin() + LayoutOf(camera.model).distortion;
  if (std::all_of(first_distortion, camera.params.end(), [](double k) { return k == 0; }))
    return distorted;
  constexpr int kMaxIterations = 100;
  constexpr double kStep = 1e-7;  // for the numeric Jacobian, normalised units
  constexpr double kTolerance = 1e-14;
  Eigen::Vector2d uv = distorted;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    const Eigen::Vector2d residual = Distort(camera, uv) - distorted;
    if (residual.squaredNorm() < kTolerance * kTolerance) break;
    Eigen::Matrix2d jacobian;
    for (int c = 0; c < 2; ++c) {
      Eigen::Vector2d step = Eigen::Vector2d::Zero();
      step[c] = kStep;
      jacobian.col(c) = (Distort(camera, uv + step) - Distort(camera, uv - step)) / (2 * kStep);
    }
    uv -= jacobian.inverse() * residual;
  }
  return uv;
}

Eigen::Vector2d ImageFromCamera(const Camera& camera, const Eigen::Vector3d& point_in_camera) {
  HR_CHECK(point_in_camera.z() > 0, "ImageFromCamera: point behind the camera");
  const Eigen::Vector2d distorted = Distort(camera, point_in_camera.hnormalized());
  return {FocalLengthX(camera) * distorted.x() + PrincipalPoint(camera).x(),
          FocalLengthY(camera) * distorted.y() + PrincipalPoint(camera).y()};
}

Eigen::Vector2d NormalizedFromImage(const Camera& camera, const Eigen::Vector2d& pixel) {
  const Eigen::Vector2d principal = PrincipalPoint(camera);
  const Eigen::Vector2d distorted((pixel.x() - principal.x()) / FocalLengthX(camera),
                                  (pixel.y() - principal.y()) / FocalLengthY(camera));
  return Undistort(camera, distorted);
}

Eigen::Vector3d CameraRayFromImage(const Camera& camera, const Eigen::Vector2d& pixel) {
  return NormalizedFromImage(camera, pixel).homogeneous();
}

bool ProjectWorldPoint(const Camera& camera, const Rigid3d& cam_from_world,
                       const Eigen::Vector3d& world_point, Eigen::Vector2d* pixel, double* depth) {
  const Eigen::Vector3d in_camera = cam_from_world * world_point;
  if (depth) *depth = in_camera.z();
  if (in_camera.z() <= 0) return false;
  *pixel = ImageFromCamera(camera, in_camera);
  return true;
}

PointProjector::PointProjector(const Camera& camera, const Rigid3d& cam_from_world)
    : camera_(camera),
      rotation_(cam_from_world.rotation.toRotationMatrix()),
      translation_(cam_from_world.translation) {
  CheckParams(camera);
  const ParamLayout layout = LayoutOf(camera.model);
  fx_ = camera.params[layout.fx];
  fy_ = camera.params[layout.fy];
  cx_ = camera.params[layout.cx];
  cy_ = camera.params[layout.cy];
  distorted_ = std::any_of(camera.params.begin() + layout.distortion, camera.params.end(),
                           [](double k) { return k != 0; });
}

bool PointProjector::Project(const Eigen::Vector3d& world_point, Eigen::Vector2d* pixel,
                             double* depth) const {
  const Eigen::Vector3d in_camera = rotation_ * world_point + translation_;
  if (depth) *depth = in_camera.z();
  if (in_camera.z() <= 0) return false;
  Eigen::Vector2d uv = in_camera.hnormalized();
  if (distorted_) uv += DistortionOffset(camera_, uv);
  *pixel = {fx_ * uv.x() + cx_, fy_ * uv.y() + cy_};
  return true;
}

}  // namespace handrig
