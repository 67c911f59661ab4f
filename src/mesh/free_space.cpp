#include "free_space.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "handrig/core/error.h"
#include "handrig/core/threads.h"
#include "mask_hull.h"

namespace handrig::mesh_internal {
namespace {

bool HasValidDepth(const FloatMap& depth) {
  return std::any_of(depth.data.begin(), depth.data.end(), [](float d) { return d > 0; });
}

// Map coordinates (pixel centres at integers) of a world point, and its z-depth.
bool ToMap(const PointProjector& projector, double sx, double sy, const Eigen::Vector3d& p,
           Eigen::Vector2d* xy, double* z) {
  Eigen::Vector2d px;
  if (!projector.Project(p, &px, z)) return false;
  *xy = {px.x() * sx - 0.5, px.y() * sy - 0.5};
  return true;
}

// Discs of `radius` (model units) at the samples, nearest depth wins (a z-buffer of the hand).
void SplatSamples(const std::vector<Eigen::Vector3d>& samples, double radius, const Camera& camera,
                  const PointProjector& projector, double sx, double sy, FloatMap* depth) {
  const double focal = 0.5 * (FocalLengthX(camera) * sx + FocalLengthY(camera) * sy);
  for (const Eigen::Vector3d& p : samples) {
    Eigen::Vector2d xy;
    double z = 0;
    if (!ToMap(projector, sx, sy, p, &xy, &z)) continue;
    const double r = std::max(0.5, radius * focal / z);
    const int c0 = std::max(0, static_cast<int>(std::ceil(xy.x() - r))),
              c1 = std::min(depth->width - 1, static_cast<int>(std::floor(xy.x() + r))),
              r0 = std::max(0, static_cast<int>(std::ceil(xy.y() - r))),
              r1 = std::min(depth->height - 1, static_cast<int>(std::floor(xy.y() + r)));
    for (int row = r0; row <= r1; ++row)
      for (int col = c0; col <= c1; ++col) {
        if ((Eigen::Vector2d(col, row) - xy).squaredNorm() > r * r) continue;
        float& d = depth->data[depth->Index(row, col)];
        if (d <= 0 || z < d) d = static_cast<float>(z);
      }
  }
}

}  // namespace

FreeSpace::FreeSpace(const std::vector<MeshView>& views,
                     const std::vector<Eigen::Vector3d>& samples, double splat_radius,
                     int min_views, double margin)
    : min_views_(min_views), margin_(margin) {
  HR_CHECK(min_views >= 1 && min_views <= 16);
  std::vector<const Camera*> cameras;
  for (const MeshView& in : views) {
    if (in.depth.width == 0 || in.depth.height == 0) continue;
    HR_CHECK(in.depth.channels == 1);
    if (!HasValidDepth(in.depth)) continue;
    cameras.push_back(&in.camera);
    views_.push_back({PointProjector(in.camera, in.cam_from_world), in.depth,
                      static_cast<double>(in.depth.width) / in.camera.width,
                      static_cast<double>(in.depth.height) / in.camera.height});
  }
  ParallelFor(0, static_cast<int>(views_.size()), [&](int i) {
    View& v = views_[i];
    SplatSamples(samples, splat_radius, *cameras[i], v.projector, v.scale_x, v.scale_y, &v.depth);
  });
}

bool FreeSpace::ViewEvidence(const View& v, const Eigen::Vector3d& p, double* evidence) const {
  Eigen::Vector2d xy;
  double z = 0;
  if (!ToMap(v.projector, v.scale_x, v.scale_y, p, &xy, &z)) return false;
  // The 2x2 map pixels around p's position.
  const double x = xy.x(), y = xy.y();
  const FloatMap& map = v.depth;
  if (!(x >= -0.5 && y >= -0.5 && x < map.width - 0.5 && y < map.height - 0.5)) return false;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  float nearest = std::numeric_limits<float>::infinity();
  for (int r = std::max(y0, 0); r <= std::min(y0 + 1, map.height - 1); ++r)
    for (int c = std::max(x0, 0); c <= std::min(x0 + 1, map.width - 1); ++c) {
      const float d = map.data[map.Index(r, c)];
      if (d > 0) nearest = std::min(nearest, d);
    }
  if (!std::isfinite(nearest)) return false;  // no depth here: this view says nothing
  *evidence = nearest - z - margin_;
  return true;
}

double FreeSpace::SignedDistance(const Eigen::Vector3d& p) const {
  // The k largest pieces of evidence, sorted descending (k <= 16).
  double top[16];
  const int k = min_views_;
  int n = 0;
  for (const View& v : views_) {
    double e = 0;
    if (!ViewEvidence(v, p, &e)) continue;
    if (n == k && e <= top[k - 1]) continue;
    int i = std::min(n, k - 1);
    while (i > 0 && top[i - 1] < e) {
      top[i] = top[i - 1];
      --i;
    }
    top[i] = e;
    n = std::min(n + 1, k);
  }
  return n < k ? kNotCarved : top[k - 1];
}

}  // namespace handrig::mesh_internal
