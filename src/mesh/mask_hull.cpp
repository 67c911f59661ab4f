#include "mask_hull.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <opencv2/imgproc.hpp>
#include <string>

#include "handrig/core/error.h"

namespace handrig::mesh_internal {
namespace {

// Signed Euclidean distance to the mask border in pixels: > 0 outside, < 0 inside.
std::vector<float> SignedDistancePx(const cv::Mat& mask) {
  cv::Mat inside = mask > 127, outside = mask <= 127;
  cv::Mat to_inside, to_outside;  // distance to the nearest zero pixel
  cv::distanceTransform(outside, to_inside, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::distanceTransform(inside, to_outside, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  std::vector<float> sdf(static_cast<size_t>(mask.rows) * mask.cols);
  for (int r = 0; r < mask.rows; ++r) {
    const float* a = to_inside.ptr<float>(r);   // > 0 on outside pixels
    const float* b = to_outside.ptr<float>(r);  // > 0 on inside pixels
    // The border lies half a pixel between an inside and an outside pixel centre.
    for (int c = 0; c < mask.cols; ++c)
      sdf[static_cast<size_t>(r) * mask.cols + c] = a[c] > 0 ? a[c] - 0.5f : 0.5f - b[c];
  }
  return sdf;
}

}  // namespace

MaskHull::MaskHull(const std::vector<MeshView>& views, int min_views, const WristSection* forearm,
                   double forearm_margin)
    : min_views_(min_views), forearm_(forearm), forearm_margin_(forearm_margin) {
  HR_CHECK(min_views >= 1);
  for (const MeshView& in : views) {
    if (in.mask.empty()) continue;  // no mask for this view (it may carry a depth map only)
    if (in.mask.type() != CV_8UC1 || in.mask.cols != in.camera.width ||
        in.mask.rows != in.camera.height)
      throw Error("mesh: a hand mask does not fit its camera",
                  "mask " + std::to_string(in.mask.cols) + "x" + std::to_string(in.mask.rows) +
                      " (type " + std::to_string(in.mask.type()) + "), camera " +
                      std::to_string(in.camera.width) + "x" + std::to_string(in.camera.height),
                  "re-run the segment stage");
    if (cv::countNonZero(in.mask) == 0) continue;  // no hand in this view: it carves nothing
    views_.push_back({PointProjector(in.camera, in.cam_from_world),
                      0.5 * (FocalLengthX(in.camera) + FocalLengthY(in.camera)), in.mask.cols,
                      in.mask.rows, SignedDistancePx(in.mask), CameraCenter(in.cam_from_world)});
  }
}

double MaskHull::ViewDistance(const View& v, const Eigen::Vector3d& p, bool* seen) const {
  Eigen::Vector2d px;
  double depth = 0;
  *seen = false;
  if (!v.projector.Project(p, &px, &depth)) return 0;
  // Bilinear between pixel centres (at +0.5).
  const double x = px.x() - 0.5, y = px.y() - 0.5;
  if (!(x >= 0 && y >= 0 && x <= v.width - 1 && y <= v.height - 1)) return 0;
  const int x0 = std::min(static_cast<int>(x), v.width - 2),
            y0 = std::min(static_cast<int>(y), v.height - 2);
  const double fx = x - x0, fy = y - y0;
  const float* row0 = &v.sdf[static_cast<size_t>(y0) * v.width + x0];
  const float* row1 = row0 + v.width;
  const double d =
      (1 - fy) * ((1 - fx) * row0[0] + fx * row0[1]) + fy * ((1 - fx) * row1[0] + fx * row1[1]);
  // Outside the mask, but in the forearm's shadow: the mask cannot tell (mask_hull.h).
  if (d > 0 && forearm_ && forearm_->ForearmHides(p, v.centre, forearm_margin_)) return 0;
  *seen = true;
  return d * depth / v.focal;
}

double MaskHull::SignedDistance(const Eigen::Vector3d& p) const {
  // The k largest view distances, kept sorted descending (k is small).
  double top[16];
  const int k = std::min(min_views_, 16);
  int n = 0;
  for (const View& v : views_) {
    bool seen = false;
    const double d = ViewDistance(v, p, &seen);
    if (!seen) continue;
    int i = std::min(n, k - 1);
    if (n >= k && d <= top[k - 1]) continue;
    while (i > 0 && top[i - 1] < d) {
      top[i] = top[i - 1];
      --i;
    }
    top[i] = d;
    n = std::min(n + 1, k);
  }
  return n < k ? kNotCarved : top[k - 1];
}

}  // namespace handrig::mesh_internal
