#pragma once
// Rendering one view of the synthetic scene: colour image, depth map and hand mask, all in the
// camera's (display) orientation.
#include <cstdint>
#include <opencv2/core.hpp>

#include "handrig/geometry/camera.h"
#include "handrig/io/depth_map.h"
#include "handrig/synth/scene.h"

namespace handrig {

struct RenderOptions {
  int antialias = 2;          // a x a stratified samples per pixel
  bool shadows = true;        // soft key-light shadows (one shadow ray per sample)
  double sensor_noise = 1.2;  // standard deviation of the added noise, 8-bit levels
  double exposure = 1.0;      // multiplies the linear radiance before sRGB encoding
};

struct RenderedView {
  cv::Mat bgr;     // CV_8UC3, camera.height x camera.width, sRGB
  FloatMap depth;  // 1 channel, z-depth in metres of the ray through the pixel centre
  cv::Mat mask;    // CV_8UC1: 255 where the pixel centre's first hit is the hand, else 0
};

// Ray casts the scene for a camera with pose cam_from_world (pixel (c, r) covers [c, c+1) x
// [r, r+1); its centre (c+0.5, r+0.5) is the depth/mask sample). Deterministic: every sample's
// jitter is a hash of (view_seed, pixel, sample), independent of threads. Rows run in parallel.
RenderedView RenderView(const SynthScene& scene, const Camera& camera,
                        const Rigid3d& cam_from_world, const RenderOptions& options,
                        uint32_t view_seed);

}  // namespace handrig
