#pragma once
// Test scenes rendered in a few lines: textured surfaces (plane, sphere, cylinder; a ray sees
// the nearest one it hits) seen by PINHOLE cameras, with a sparse model of points sampled
// on them and the ground-truth depth maps.

#include <cmath>
#include <cstdint>
#include <optional>
#include <random>
#include <vector>

#include "handrig/geometry/camera.h"
#include "handrig/mvs/mvs.h"
#include "handrig/mvs/patch_match.h"

namespace handrig::test {

// Smooth random texture on world points: trilinear value noise on a lattice of `cell` units.
inline float Texture(const Eigen::Vector3d& x, double cell = 0.012) {
  auto hash = [](int64_t i, int64_t j, int64_t k) {
    uint64_t h = static_cast<uint64_t>(i) * 73856093u ^ static_cast<uint64_t>(j) * 19349663u ^
                 static_cast<uint64_t>(k) * 83492791u;
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdull;
    h ^= h >> 33;
    return static_cast<float>(h & 0xffff) / 65535.0f;
  };
  const Eigen::Vector3d p = x / cell;
  const int64_t i = static_cast<int64_t>(std::floor(p.x())),
                j = static_cast<int64_t>(std::floor(p.y())),
                k = static_cast<int64_t>(std::floor(p.z()));
  const double fx = p.x() - i, fy = p.y() - j, fz = p.z() - k;
  float v = 0;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      for (int c = 0; c < 2; ++c)
        v += static_cast<float>((a ? fx : 1 - fx) * (b ? fy : 1 - fy) * (c ? fz : 1 - fz)) *
             hash(i + a, j + b, k + c);
  return v;
}

// A surface: ray (origin, unit direction) -> distance along the ray, if hit.
struct Surface {
  enum class Shape { kPlane, kSphere, kCylinder };  // the cylinder's axis: world y
  Shape shape = Shape::kPlane;
  Eigen::Vector3d centre{0, 0, 1};  // sphere centre, a point of the plane or of the axis
  double radius = 0.3;
  Eigen::Vector3d normal{0, 0, -1};   // plane normal
  float grey_low = 0, grey_high = 1;  // the texture's grey range
  float Grey(const Eigen::Vector3d& x) const {
    return grey_low + (grey_high - grey_low) * Texture(x);
  }
  std::optional<double> Hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    if (shape == Shape::kCylinder) {
      const Eigen::Vector2d oc(o.x() - centre.x(), o.z() - centre.z()), dd(d.x(), d.z());
      const double a = dd.squaredNorm(), b = oc.dot(dd), c = oc.squaredNorm() - radius * radius;
      const double disc = b * b - a * c;
      if (a < 1e-12 || disc < 0) return std::nullopt;
      const double s = (-b - std::sqrt(disc)) / a;
      return s > 0 ? std::optional<double>(s) : std::nullopt;
    }
    if (shape == Shape::kPlane) {
      const double den = normal.dot(d);
      if (std::abs(den) < 1e-9) return std::nullopt;
      const double s = normal.dot(centre - o) / den;
      return s > 0 ? std::optional<double>(s) : std::nullopt;
    }
    const Eigen::Vector3d oc = o - centre;
    const double b = oc.dot(d), c = oc.squaredNorm() - radius * radius, disc = b * b - c;
    if (disc < 0) return std::nullopt;
    const double s = -b - std::sqrt(disc);
    return s > 0 ? std::optional<double>(s) : std::nullopt;
  }
};

// Several surfaces: a ray sees the nearest one it hits.
struct Layers {
  std::vector<Surface> surfaces;
  struct Seen {
    double distance;
    const Surface* surface;
  };
  std::optional<Seen> Hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    std::optional<Seen> best;
    for (const Surface& s : surfaces)
      if (const auto t = s.Hit(o, d); t && (!best || *t < best->distance)) best = Seen{*t, &s};
    return best;
  }
};

struct SyntheticScene {
  DenseScene scene;
  std::vector<FloatMap> gt_depth;  // per view, z-depth; 0 where the surface is missed
  std::vector<PosedView> posed;
};

// Cameras on a horizontal arc at distance `distance` from `target`, `step_deg` apart.
inline SyntheticScene MakeScene(const Layers& layers, int num_views, double step_deg,
                                int width = 160, int height = 120, double focal = 150,
                                double distance = 1.0, int num_points = 300) {
  SyntheticScene out;
  SparseModel& model = out.scene.sparse;
  const Camera camera{
      1, CameraModel::kPinhole, width, height, {focal, focal, width / 2.0, height / 2.0}};
  model.cameras[1] = camera;
  const Eigen::Vector3d target(0, 0, 1);
  for (int v = 0; v < num_views; ++v) {
    const double a = (v - (num_views - 1) / 2.0) * step_deg * M_PI / 180;
    const Eigen::Vector3d eye =
        target + distance * Eigen::Vector3d(std::sin(a), 0.05 * v, -std::cos(a));
    const Rigid3d pose = LookAt(eye, target, Eigen::Vector3d(0, -1, 0));
    Image image;
    image.id = v + 1;
    image.camera_id = 1;
    image.name = "view" + std::to_string(v) + ".png";
    image.cam_from_world_rotation = pose.rotation;
    image.cam_from_world_translation = pose.translation;
    model.images[image.id] = image;
    cv::Mat grey(height, width, CV_32FC1);
    FloatMap depth = FloatMap::Filled(width, height, 1, 0);
    const Rigid3d world_from_cam = pose.Inverse();
    for (int r = 0; r < height; ++r)
      for (int c = 0; c < width; ++c) {
        // 2x2 supersampling of the texture, depth through the pixel centre.
        float sum = 0;
        for (int s = 0; s < 4; ++s) {
          const Eigen::Vector2d px(c + 0.25 + 0.5 * (s % 2), r + 0.25 + 0.5 * (s / 2));
          const Eigen::Vector3d dir =
              world_from_cam.rotation * CameraRayFromImage(camera, px).normalized();
          const auto seen = layers.Hit(eye, dir);
          sum += seen ? seen->surface->Grey(eye + seen->distance * dir) : 0.0f;
        }
        grey.at<float>(r, c) = sum / 4;
        const Eigen::Vector3d ray = CameraRayFromImage(camera, {c + 0.5, r + 0.5});
        const Eigen::Vector3d dir = world_from_cam.rotation * ray.normalized();
        if (const auto seen = layers.Hit(eye, dir))
          depth.at(r, c) = static_cast<float>((pose * (eye + seen->distance * dir)).z());
      }
    out.scene.views.push_back({image.id, image.name, grey});
    out.gt_depth.push_back(depth);
    out.posed.push_back({camera, pose});
  }
  // Sparse points: surface points seen (in front, inside the image) by every view.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  uint64_t next_id = 1;
  const Image& ref = model.images.at(1);
  const Rigid3d ref_pose{ref.cam_from_world_rotation, ref.cam_from_world_translation};
  for (int k = 0; k < num_points * 4 && static_cast<int>(model.points.size()) < num_points; ++k) {
    const Eigen::Vector2d px(u(rng) * width, u(rng) * height);
    const Eigen::Vector3d eye = ref_pose.Inverse().translation;
    const Eigen::Vector3d dir =
        ref_pose.Inverse().rotation * CameraRayFromImage(camera, px).normalized();
    const auto seen = layers.Hit(eye, dir);
    if (!seen) continue;
    const Eigen::Vector3d x = eye + seen->distance * dir;
    Point3D p;
    p.id = next_id;
    p.xyz = x;
    bool all = true;
    std::vector<Eigen::Vector2d> obs;
    for (const auto& [id, image] : model.images) {
      Eigen::Vector2d q;
      const Rigid3d pose{image.cam_from_world_rotation, image.cam_from_world_translation};
      if (!ProjectWorldPoint(camera, pose, x, &q) || q.x() < 0 || q.y() < 0 || q.x() >= width ||
          q.y() >= height)
        all = false;
      obs.push_back(q);
    }
    if (!all) continue;
    int v = 0;
    for (auto& [id, image] : model.images) {
      p.track.push_back({id, static_cast<uint32_t>(image.points2d.size())});
      image.points2d.push_back(obs[v++]);
      image.point3d_ids.push_back(p.id);
    }
    model.points[p.id] = p;
    ++next_id;
  }
  return out;
}

inline SyntheticScene MakeScene(const Surface& surface, int num_views, double step_deg,
                                int width = 160, int height = 120, double focal = 150,
                                double distance = 1.0, int num_points = 300) {
  return MakeScene(Layers{{surface}}, num_views, step_deg, width, height, focal, distance,
                   num_points);
}

}  // namespace handrig::test
