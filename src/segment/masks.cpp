#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "handrig/segment/segment.h"
#include "kdtree.h"

namespace handrig {

struct HandMasker::Impl {
  explicit Impl(const PointCloud& cloud) : points(cloud.positions), tree(points) {}
  std::vector<Eigen::Vector3f> points;
  segment_internal::KdTree tree;
  double spacing = 0;  // median nearest-neighbour distance, model units
  SegmentOptions options;
  std::vector<Plane3> planes;
  std::optional<Plane3> wrist_cut;
  double mm = 1e-3;
};

namespace {

// Pixels of `mask` connected to a keypoint (within 3 px), else the largest component.
cv::Mat KeepHandComponents(const cv::Mat& mask, const std::vector<Eigen::Vector2d>& keypoints,
                           bool* used_keypoints) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  std::vector<char> keep(n, 0);
  *used_keypoints = false;
  for (const auto& k : keypoints) {
    const int c0 = static_cast<int>(std::floor(k.x())), r0 = static_cast<int>(std::floor(k.y()));
    for (int dr = -3; dr <= 3; ++dr)
      for (int dc = -3; dc <= 3; ++dc) {
        const int r = r0 + dr, c = c0 + dc;
        if (r < 0 || c < 0 || r >= mask.rows || c >= mask.cols) continue;
        const int l = labels.at<int>(r, c);
        if (l > 0) {
          keep[l] = 1;
          *used_keypoints = true;
        }
      }
  }
  if (!*used_keypoints) {
    int best = 0, best_area = 0;
    for (int l = 1; l < n; ++l)
      if (stats.at<int>(l, cv::CC_STAT_AREA) > best_area) {
        best_area = stats.at<int>(l, cv::CC_STAT_AREA);
        best = l;
      }
    if (best > 0) keep[best] = 1;
  }
  cv::Mat out = cv::Mat::zeros(mask.size(), CV_8UC1);
  for (int r = 0; r < mask.rows; ++r)
    for (int c = 0; c < mask.cols; ++c)
      if (keep[labels.at<int>(r, c)]) out.at<uint8_t>(r, c) = 255;
  return out;
}

// Background not reachable from the image border becomes foreground.
void FillHoles(cv::Mat* mask) {
  cv::Mat padded;
  cv::copyMakeBorder(*mask, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  cv::floodFill(padded, cv::Point(0, 0), 128);
  for (int r = 0; r < mask->rows; ++r)
    for (int c = 0; c < mask->cols; ++c)
      if (padded.at<uint8_t>(r + 1, c + 1) == 0) mask->at<uint8_t>(r, c) = 255;
}

cv::Mat Disc(int radius) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
}

}  // namespace

HandMasker::HandMasker(const SegmentResult& segmented, const SegmentOptions& options,
                       double metres_per_unit)
    : impl_(std::make_unique<Impl>(segmented.hand_points)) {
  impl_->planes = segmented.planes;
  impl_->wrist_cut = segmented.wrist_cut;
  options.Check();
  HR_CHECK(metres_per_unit > 0);
  impl_->options = options;
  impl_->mm = 1e-3 / metres_per_unit;
  // Median nearest-neighbour spacing over a subsample: the splat size of a point.
  std::vector<double> nn;
  std::vector<std::pair<uint32_t, float>> matches;
  const size_t step = std::max<size_t>(1, impl_->points.size() / 2000);
  for (size_t i = 0; i < impl_->points.size(); i += step) {
    impl_->tree.Radius(impl_->points[i], static_cast<float>(5 * impl_->mm), &matches);
    float best = std::numeric_limits<float>::infinity();
    for (const auto& [j, d2] : matches)
      if (j != i) best = std::min(best, d2);
    if (std::isfinite(best)) nn.push_back(std::sqrt(best));
  }
  if (!nn.empty()) {
    std::nth_element(nn.begin(), nn.begin() + nn.size() / 2, nn.end());
    impl_->spacing = nn[nn.size() / 2];
  } else {
    impl_->spacing = impl_->mm;
  }
}

HandMasker::~HandMasker() = default;

HandMask HandMasker::Mask(const SegmentView& view, const cv::Mat& image, const FloatMap& depth,
                          const std::vector<Eigen::Vector2d>& keypoints_px) const {
  const Impl& m = *impl_;
  const SegmentOptions& o = m.options;
  const int w = view.camera.width, h = view.camera.height;
  HR_CHECK(image.empty() || (image.cols == w && image.rows == h && image.type() == CV_8UC3),
           "image must be CV_8UC3 of the camera's size");
  const bool has_depth = !depth.data.empty();
  HR_CHECK(!has_depth || (depth.width == w && depth.height == h && depth.channels == 1),
           "depth map must be 1 channel of the camera's size");
  HandMask out;
  out.stats.name = view.name;
  out.stats.used_depth = has_depth;
  cv::Mat mask = cv::Mat::zeros(h, w, CV_8UC1);
  cv::Mat seen = cv::Mat::zeros(h, w, CV_8UC1);  // pixels with a hand point and a depth
  const double tol = o.mask_point_distance_mm * m.mm;
  const double plane_band = o.plane_distance_mm * m.mm;
  const double f = FocalLengthX(view.camera);

  // 1. Splat the visible hand points.
  for (const auto& p : m.points) {
    Eigen::Vector2d px;
    double z = 0;
    if (!ProjectWorldPoint(view.camera, view.cam_from_world, p.cast<double>(), &px, &z)) continue;
    const int c = static_cast<int>(std::floor(px.x())), r = static_cast<int>(std::floor(px.y()));
    if (r < 0 || c < 0 || r >= h || c >= w) continue;
    if (has_depth) {
      // Where the depth map has a value, step 2 decides (pixel-exact silhouettes); splats only
      // fill its holes and give the region to look at.
      const float d = depth.at(r, c);
      if (d > 0) {
        seen.at<uint8_t>(r, c) = 255;
        continue;
      }
    }
    const int radius = std::clamp(static_cast<int>(std::lround(0.75 * f * m.spacing / z)), 0, 6);
    cv::circle(mask, cv::Point(c, r), radius, 255, -1);
  }
  // 2. Depth pixels on the hand (only near the splats: the hand's box, widened).
  if (has_depth && cv::countNonZero(seen) > 0) {
    cv::Rect box = cv::boundingRect(seen);
    const int pad = std::max(box.width, box.height) / 10 + 5;
    box = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) &
          cv::Rect(0, 0, w, h);
    const Eigen::Matrix3d world_from_cam =
        view.cam_from_world.rotation.inverse().toRotationMatrix();
    const Eigen::Vector3d centre = CameraCenter(view.cam_from_world);
    for (int r = box.y; r < box.y + box.height; ++r)
      for (int c = box.x; c < box.x + box.width; ++c) {
        const float d = depth.at(r, c);
        if (d <= 0) continue;
        const Eigen::Vector3d ray = CameraRayFromImage(view.camera, {c + 0.5, r + 0.5});
        const Eigen::Vector3d x = centre + world_from_cam * (d * ray);
        if (m.wrist_cut && m.wrist_cut->SignedDistance(x) < 0) continue;
        bool on_plane = false;
        for (const Plane3& plane : m.planes)
          on_plane = on_plane || plane.SignedDistance(x) < plane_band;
        if (!on_plane && m.tree.NearestDistance(x.cast<float>()) <= tol)
          mask.at<uint8_t>(r, c) = 255;
      }
  }
  // 3. Components, closing, holes.
  if (o.mask_close_px > 0) cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, Disc(o.mask_close_px));
  mask = KeepHandComponents(mask, keypoints_px, &out.stats.used_keypoints);
  FillHoles(&mask);
  // 4. GrabCut in a band around the border.
  const bool refine =
      o.grabcut == MaskRefine::kAlways || (o.grabcut == MaskRefine::kWithoutDepth && !has_depth);
  if (!image.empty() && refine && cv::countNonZero(mask) > 0) {
    cv::Mat inner, outer;
    cv::erode(mask, inner, Disc(o.grabcut_band_px));
    cv::dilate(mask, outer, Disc(o.grabcut_band_px));
    if (has_depth && o.grabcut_unseen_band_px > o.grabcut_band_px) {
      // Where the depth shows the table beside the hand, the border is known; where it shows
      // nothing, GrabCut may grow the hand further.
      cv::Mat wide;
      cv::dilate(mask, wide, Disc(o.grabcut_unseen_band_px));
      const cv::Mat depth_px(h, w, CV_32FC1, const_cast<float*>(depth.data.data()));
      outer |= wide & (depth_px <= 0);
    }
    cv::Rect roi = cv::boundingRect(outer);
    const int pad = 4 * o.grabcut_band_px;
    roi = cv::Rect(roi.x - pad, roi.y - pad, roi.width + 2 * pad, roi.height + 2 * pad) &
          cv::Rect(0, 0, w, h);
    cv::Mat gc(roi.size(), CV_8UC1, cv::Scalar(cv::GC_BGD));
    for (int r = 0; r < roi.height; ++r)
      for (int c = 0; c < roi.width; ++c) {
        const int R = r + roi.y, C = c + roi.x;
        uint8_t& g = gc.at<uint8_t>(r, c);
        if (inner.at<uint8_t>(R, C))
          g = cv::GC_FGD;
        else if (mask.at<uint8_t>(R, C))
          g = cv::GC_PR_FGD;
        else if (outer.at<uint8_t>(R, C))
          g = cv::GC_PR_BGD;
      }
    const bool has_fg = cv::countNonZero(inner(roi)) > 0;
    if (has_fg) {
      cv::Mat bgd, fgd;
      // GrabCut seeds its colour models by k-means with OpenCV's per-thread RNG, whose state
      // depends on which views the thread did before: a fixed seed per mask makes the masks the
      // same in every run.
      cv::theRNG() = cv::RNG(0x9E3779B9u);
      cv::grabCut(image(roi), gc, cv::Rect(), bgd, fgd, o.grabcut_iterations,
                  cv::GC_INIT_WITH_MASK);
      for (int r = 0; r < roi.height; ++r)
        for (int c = 0; c < roi.width; ++c) {
          const uint8_t g = gc.at<uint8_t>(r, c);
          mask.at<uint8_t>(r + roi.y, c + roi.x) =
              (g == cv::GC_FGD || g == cv::GC_PR_FGD) ? 255 : 0;
        }
      bool dummy = false;
      mask = KeepHandComponents(mask, keypoints_px, &dummy);
      FillHoles(&mask);
      out.stats.refined = true;
    }
  }
  out.stats.area_px = cv::countNonZero(mask);
  out.stats.fraction = static_cast<double>(out.stats.area_px) / (static_cast<double>(w) * h);
  out.mask = mask;
  return out;
}

}  // namespace handrig
