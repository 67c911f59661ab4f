#include "handrig/synth/render.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "handrig/core/threads.h"
#include "handrig/synth/textures.h"

namespace handrig {

namespace {

// sRGB encoding of linear values in [0, 1] through a table (pow per channel is too slow).
class SrgbEncoder {
 public:
  SrgbEncoder() {
    for (int i = 0; i < kSize; ++i) {
      const float c = (i + 0.5f) / kSize;
      table_[i] = 255 * (c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1 / 2.4f) - 0.055f);
    }
  }
  uint8_t operator()(float linear, float noise) const {
    const int i = std::clamp(static_cast<int>(linear * kSize), 0, kSize - 1);
    return static_cast<uint8_t>(std::clamp(std::lround(table_[i] + noise), 0L, 255L));
  }

 private:
  static constexpr int kSize = 8192;
  float table_[kSize];
};

// World-space rays through pixels of one camera pose.
class PixelRays {
 public:
  PixelRays(const Camera& camera, const Rigid3d& cam_from_world)
      : camera_(camera),
        world_from_camera_(cam_from_world.rotation.conjugate().toRotationMatrix().cast<float>()),
        centre_(CameraCenter(cam_from_world).cast<float>()),
        focal_(FocalLengthX(camera), FocalLengthY(camera)),
        principal_(PrincipalPoint(camera)),
        undistorted_(Undistort(camera, {0.3, 0.2}) == Eigen::Vector2d(0.3, 0.2)) {}

  // The unit-direction ray through `pixel`; *depth_per_distance converts its distances to z-depth.
  Ray Through(const Eigen::Vector2d& pixel, float* depth_per_distance = nullptr) const {
    Eigen::Vector2d normalized = (pixel - principal_).cwiseQuotient(focal_);
    if (!undistorted_) normalized = Undistort(camera_, normalized);
    const Eigen::Vector3f in_camera = normalized.homogeneous().cast<float>();
    const float norm = in_camera.norm();
    if (depth_per_distance) *depth_per_distance = 1 / norm;
    Ray ray;
    ray.origin = centre_;
    ray.direction = world_from_camera_ * (in_camera / norm);
    return ray;
  }

 private:
  const Camera& camera_;
  Eigen::Matrix3f world_from_camera_;
  Eigen::Vector3f centre_;
  Eigen::Vector2d focal_, principal_;
  bool undistorted_;  // the lens has no distortion
};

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
  const PixelRays pixel_rays_of(camera, cam_from_world);
  static const SrgbEncoder encode;
  const float exposure = static_cast<float>(options.exposure);
  ParallelFor(0, height, [&](int row) {
    const int samples = a * a;
    thread_local std::vector<Ray> rays;
    thread_local std::vector<uint32_t> sample_hashes;
    thread_local std::vector<float> depth_factor;
    thread_local std::vector<RayHit> hits;
    rays.resize(size_t(width) * (samples + 1));
    sample_hashes.resize(rays.size());
    depth_factor.resize(width);
    hits.resize(rays.size());
    for (int col = 0; col < width; ++col) {
      Ray* pixel_rays = &rays[size_t(col) * (samples + 1)];
      uint32_t* pixel_hashes = &sample_hashes[size_t(col) * (samples + 1)];
      for (int s = 0; s < samples; ++s) {
        const uint32_t h = HashInts(view_seed, col, row, s);
        const Eigen::Vector2d offset((s % a + HashToUnit(h)) / a,
                                     (s / a + HashToUnit(h ^ 0x5bd1e995u)) / a);
        pixel_rays[s] = pixel_rays_of.Through(Eigen::Vector2d(col, row) + offset);
        pixel_hashes[s] = h;
      }
      pixel_rays[samples] =
          pixel_rays_of.Through(Eigen::Vector2d(col + 0.5, row + 0.5), &depth_factor[col]);
    }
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
        bgr[2 - c] = encode(colour[c], noise_scale * PixelNoise(HashInts(h, c)));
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
