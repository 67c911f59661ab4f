#include "handrig/synth/render.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "handrig/core/threads.h"
#include "handrig/synth/textures.h"

namespace handrig {

namespace {

uint8_t EncodeSrgb(float linear, float noise) {
  const float c = std::clamp(linear, 0.0f, 1.0f);
  const float srgb = c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1 / 2.4f) - 0.055f;
  return static_cast<uint8_t>(std::clamp(std::lround(255 * srgb + noise), 0L, 255L));
}

// A world-space ray through `pixel`, and the factor from ray distance to z-depth.
Ray PixelRay(const Camera& camera, const Rigid3d& cam_from_world, const Eigen::Vector3d& centre,
             const Eigen::Vector2d& pixel, float* depth_per_distance) {
  const Eigen::Vector3d in_camera = CameraRayFromImage(camera, pixel);
  const double norm = in_camera.norm();
  if (depth_per_distance) *depth_per_distance = static_cast<float>(1 / norm);
  Ray ray;
  ray.origin = centre.cast<float>();
  ray.direction = (cam_from_world.rotation.conjugate() * (in_camera / norm)).cast<float>();
  return ray;
}

// Roughly Gaussian noise (sum of 3 uniforms), unit variance.
float PixelNoise(uint32_t h) {
  const float sum =
      HashToUnit(h) + HashToUnit(h * 747796405u + 1) + HashToUnit(h * 2891336453u + 7);
  return (sum - 1.5f) * 2.0f;
}

}  // namespace

RenderedView RenderView(const SynthScene& scene, const Camera& camera,
                        const Rigid3d& cam_from_world, const RenderOptions& options,
                        uint32_t view_seed) {
  const int width = camera.width, height = camera.height, a = std::max(1, options.antialias);
  RenderedView view;
  view.bgr = cv::Mat(height, width, CV_8UC3);
  view.mask = cv::Mat(height, width, CV_8UC1);
  view.depth = FloatMap::Filled(width, height, 1, 0);
  const Eigen::Vector3d centre = CameraCenter(cam_from_world);
  const float exposure = static_cast<float>(options.exposure);
  ParallelFor(0, height, [&](int row) {
    const int samples = a * a;
    std::vector<Ray> rays(size_t(width) * (samples + 1));
    std::vector<uint32_t> sample_hashes(rays.size());
    std::vector<float> depth_factor(width);
    for (int col = 0; col < width; ++col) {
      Ray* pixel_rays = &rays[size_t(col) * (samples + 1)];
      uint32_t* pixel_hashes = &sample_hashes[size_t(col) * (samples + 1)];
      for (int s = 0; s < samples; ++s) {
        const uint32_t h = HashInts(view_seed, col, row, s);
        const Eigen::Vector2d offset((s % a + HashToUnit(h)) / a,
                                     (s / a + HashToUnit(h ^ 0x5bd1e995u)) / a);
        pixel_rays[s] =
            PixelRay(camera, cam_from_world, centre, Eigen::Vector2d(col, row) + offset, nullptr);
        pixel_hashes[s] = h;
      }
      pixel_rays[samples] = PixelRay(camera, cam_from_world, centre,
                                     Eigen::Vector2d(col + 0.5, row + 0.5), &depth_factor[col]);
    }
    std::vector<RayHit> hits(rays.size());
    scene.caster().IntersectBatch(rays, hits);
    for (int col = 0; col < width; ++col) {
      const size_t base = size_t(col) * (samples + 1);
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      for (int s = 0; s < samples; ++s)
        if (hits[base + s].hit())
          sum +=
              scene.Shade(rays[base + s], hits[base + s], sample_hashes[base + s], options.shadows);
      const Eigen::Vector3f colour = exposure * sum / samples;
      const float noise_scale = static_cast<float>(options.sensor_noise);
      const uint32_t h = HashInts(view_seed, col, row, 0xC0FFEEu);
      cv::Vec3b& bgr = view.bgr.at<cv::Vec3b>(row, col);
      for (int c = 0; c < 3; ++c)
        bgr[2 - c] = EncodeSrgb(colour[c], noise_scale * PixelNoise(HashInts(h, c)));
      const RayHit& centre_hit = hits[base + samples];
      view.depth.at(row, col) = centre_hit.hit() ? centre_hit.distance * depth_factor[col] : 0.0f;
      view.mask.at<uint8_t>(row, col) =
          centre_hit.hit() && centre_hit.geometry_id == static_cast<uint32_t>(SceneSurface::kHand)
              ? 255
              : 0;
    }
  });
  return view;
}

}  // namespace handrig
