#include "handrig/eval/mask_metrics.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace handrig {
namespace {

// A square quad 0.5 m in front of a camera at the origin, filling the middle of the view.
TriangleMesh QuadFacingCamera() {
  TriangleMesh quad;
  quad.vertices = {{-0.1f, -0.1f, 0.5f}, {0.1f, -0.1f, 0.5f}, {0.1f, 0.1f, 0.5f}, {-0.1f, 0.1f, 0.5f}};
  quad.faces = {{0, 2, 1}, {0, 3, 2}};
  return quad;
}

const Camera kCamera{1, CameraModel::kPinhole, 80, 60, {100, 100, 40, 30}};

// The quad covers columns 20..59 and rows 10..49 (x, y in [-0.1, 0.1] at z = 0.5, f = 100).
cv::Mat QuadMask() {
  cv::Mat mask(60, 80, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(20, 10, 40, 40)).setTo(255);
  return mask;
}

TEST(MaskMetrics, PixelsProximalToTheWristCutAreFound) {
  const TriangleMesh quad = QuadFacingCamera();
  const PosedCamera gt{kCamera, Rigid3d{}};
  // Hand side: x >= 0.05, i.e. columns 50..59 of the quad (x = (col + 0.5 - 40) / 100 * 0.5).
  const GtWristCut cut{&quad, Eigen::Vector3d::UnitX(), 0.05};
  const cv::Mat proximal = ProximalHandPixels(QuadMask(), gt, cut);
  EXPECT_EQ(cv::countNonZero(proximal), 30 * 40);
  EXPECT_EQ(proximal.at<uint8_t>(30, 49), 255);
  EXPECT_EQ(proximal.at<uint8_t>(30, 50), 0);
  EXPECT_EQ(proximal.at<uint8_t>(5, 10), 0);  // outside the GT mask: never proximal hand
}

TEST(MaskMetrics, IgnoredPixelsCountNeitherWay) {
  const PosedCamera gt{kCamera, Rigid3d{}};
  const cv::Mat gt_mask = QuadMask();
  // The reconstruction found only the hand side of the quad (a mask cut at the wrist).
  cv::Mat rec_mask(60, 80, CV_8UC1, cv::Scalar(0));
  rec_mask(cv::Rect(50, 10, 10, 40)).setTo(255);
  const MaskScore plain = CompareMasks(rec_mask, gt, gt_mask, FloatMap{}, gt, Sim3{});
  EXPECT_NEAR(plain.iou, 0.25, 1e-12);
  const TriangleMesh quad = QuadFacingCamera();
  const cv::Mat ignore = ProximalHandPixels(gt_mask, gt, {&quad, Eigen::Vector3d::UnitX(), 0.05});
  const MaskScore cut = CompareMasks(rec_mask, gt, gt_mask, FloatMap{}, gt, Sim3{}, ignore);
  EXPECT_NEAR(cut.iou, 1.0, 1e-12);
  EXPECT_EQ(cut.gt_pixels, 10 * 40);
  EXPECT_EQ(cut.rec_pixels, 10 * 40);
}

}  // namespace
}  // namespace handrig
