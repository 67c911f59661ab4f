#include "handrig/eval/depth_metrics.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace handrig {
namespace {

Sim3 GtFromRec() {
  Sim3 rec_from_gt;
  rec_from_gt.scale = 0.37;
  rec_from_gt.rotation =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  rec_from_gt.translation = {0.2, 0.1, -0.3};
  return rec_from_gt.Inverse();
}

// A fronto-parallel plane 0.5 m in front of a GT camera at the origin; the reconstruction sees it
// 1.5 mm farther, in a half-resolution map whose left half is empty.
TEST(DepthMetrics, ConstantOffsetOnAPlaneAtHalfResolution) {
  const Sim3 gt_from_rec = GtFromRec();
  const Camera camera{1, CameraModel::kPinhole, 80, 60, {70, 70, 40, 30}};
  const PosedCamera gt{camera, Rigid3d{}};
  const PosedCamera rec{camera, TransformCamFromWorld(gt_from_rec.Inverse(), Rigid3d{})};
  const FloatMap gt_depth = FloatMap::Filled(80, 60, 1, 0.5f);
  cv::Mat mask(60, 80, CV_8UC1, cv::Scalar(255));
  mask.row(0).setTo(0);  // a non-hand row does not count
  FloatMap rec_depth = FloatMap::Filled(40, 30, 1, static_cast<float>(0.37 * 0.5015));
  for (int row = 0; row < 30; ++row) {
    for (int col = 0; col < 20; ++col) rec_depth.at(row, col) = 0;
  }
  DepthErrors errors;
  AccumulateDepthErrors(rec_depth, rec, gt_depth, mask, gt, gt_from_rec, &errors);
  const DepthMetrics m = SummariseDepthErrors(errors);
  EXPECT_EQ(m.num_images, 1);
  EXPECT_EQ(m.hand_pixels, 80u * 59);
  EXPECT_NEAR(m.completeness, 0.5, 1e-12);
  EXPECT_NEAR(m.abs_error_m.median, 0.0015, 1e-7);
  EXPECT_NEAR(m.abs_error_m.max, 0.0015, 1e-7);
  EXPECT_EQ(m.within_1mm, 0);
  EXPECT_EQ(m.within_2mm, 1);
  EXPECT_NEAR(ToJson(m)["abs_error_mm"]["median_mm"].get<double>(), 1.5, 1e-4);
}

TEST(DepthMetrics, NoReconstructedMapMeansZeroCompleteness) {
  const Camera camera{1, CameraModel::kPinhole, 8, 6, {7, 7, 4, 3}};
  DepthErrors errors;
  AccumulateDepthErrors(FloatMap{}, {camera, Rigid3d{}}, FloatMap::Filled(8, 6, 1, 1.0f),
                        cv::Mat(6, 8, CV_8UC1, cv::Scalar(255)), {camera, Rigid3d{}}, Sim3{},
                        &errors);
  const DepthMetrics m = SummariseDepthErrors(errors);
  EXPECT_EQ(m.hand_pixels, 48u);
  EXPECT_EQ(m.completeness, 0);
  EXPECT_EQ(m.abs_error_m.count, 0u);
  EXPECT_EQ(m.off_by_more_than_5mm, 0);
}

// Issue 4's outlier measure: of 8 valid pixels, 2 are off by more than 5 mm (one at exactly 5 mm
// is not); the pixels without depth do not count.
TEST(DepthMetrics, FractionOffByMoreThanFiveMillimetres) {
  DepthErrors errors;
  errors.num_images = 1;
  errors.hand_pixels = 10;
  errors.errors_m = {0.0001, -0.0003, 0.0009, 0.002, -0.004, 0.005, 0.0051, -0.03};
  const DepthMetrics m = SummariseDepthErrors(errors);
  EXPECT_NEAR(m.completeness, 0.8, 1e-12);
  EXPECT_NEAR(m.off_by_more_than_5mm, 0.25, 1e-12);
  EXPECT_NEAR(m.within_1mm, 3.0 / 8, 1e-12);
}

}  // namespace
}  // namespace handrig
