#pragma once
// Casting one ray per pixel centre of a camera into a mesh (eval-internal).
#include <opencv2/core.hpp>
#include <vector>

#include "handrig/geometry/camera.h"
#include "handrig/geometry/raycast.h"

namespace handrig::eval_internal {

// Calls fn(col, row, hit) for the pixels of `region` (CV_8UC1, nonzero = cast; all when empty),
// rays from the camera centre through the pixel centres, in the caster's (world) frame.
template <class Fn>
void CastRegion(const RayCaster& caster, const Camera& camera, const Rigid3d& cam_from_world,
                const cv::Mat& region, Fn&& fn) {
  const Eigen::Matrix3d world_from_cam = cam_from_world.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3f centre = CameraCenter(cam_from_world).cast<float>();
  std::vector<Ray> rays;
  std::vector<Eigen::Vector2i> pixels;
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x) {
      if (!region.empty() && region.at<uint8_t>(y, x) == 0) continue;
      Ray ray;
      ray.origin = centre;
      ray.direction =
          (world_from_cam * CameraRayFromImage(camera, {x + 0.5, y + 0.5})).cast<float>();
      rays.push_back(ray);
      pixels.emplace_back(x, y);
    }
  std::vector<RayHit> hits(rays.size());
  caster.IntersectBatch(rays, hits);
  for (size_t i = 0; i < hits.size(); ++i) fn(pixels[i].x(), pixels[i].y(), hits[i]);
}

}  // namespace handrig::eval_internal
