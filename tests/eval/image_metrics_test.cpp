#include "handrig/eval/image_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace handrig {
namespace {

cv::Mat RandomImage(int rows, int cols, uint64_t seed) {
  cv::Mat image(rows, cols, CV_8UC3);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> value(10, 245);
  for (auto it = image.begin<cv::Vec3b>(); it != image.end<cv::Vec3b>(); ++it) {
    *it = cv::Vec3b(value(rng), value(rng), value(rng));
  }
  return image;
}

cv::Mat LeftHalfMask(int rows, int cols) {
  cv::Mat mask = cv::Mat::zeros(rows, cols, CV_8UC1);
  mask(cv::Rect(0, 0, cols / 2, rows)).setTo(255);
  return mask;
}

TEST(MaskedPsnr, MatchesTheFormulaForKnownNoise) {
  const cv::Mat a = RandomImage(40, 60, 1);
  cv::Mat b = a.clone();
  std::mt19937_64 rng(2);
  for (int r = 0; r < b.rows; ++r) {
    for (int c = 0; c < b.cols; ++c) {
      for (int ch = 0; ch < 3; ++ch) {
        // +-3 on the masked half (MSE 9), +-100 elsewhere (must not count).
        const int amplitude = c < b.cols / 2 ? 3 : 100;
        const int sign = rng() % 2 ? 1 : -1;
        b.at<cv::Vec3b>(r, c)[ch] =
            cv::saturate_cast<uint8_t>(a.at<cv::Vec3b>(r, c)[ch] + sign * amplitude);
      }
    }
  }
  const cv::Mat mask = LeftHalfMask(40, 60);
  EXPECT_NEAR(MaskedPsnr(a, b, mask), 10 * std::log10(255.0 * 255.0 / 9), 1e-9);
  EXPECT_TRUE(std::isinf(MaskedPsnr(a, a, mask)));
  EXPECT_TRUE(std::isnan(MaskedPsnr(a, b, cv::Mat::zeros(40, 60, CV_8UC1))));
}

TEST(MaskedSsim, IdenticalIsOneAndConstantImagesFollowTheFormula) {
  const cv::Mat a = RandomImage(40, 60, 3);
  const cv::Mat mask = LeftHalfMask(40, 60);
  EXPECT_NEAR(MaskedSsim(a, a, mask), 1, 1e-12);
  // Constant images: the variances vanish, SSIM = (2 mu_a mu_b + C1) / (mu_a^2 + mu_b^2 + C1).
  const cv::Mat grey100(40, 60, CV_8UC1, cv::Scalar(100)),
      grey120(40, 60, CV_8UC1, cv::Scalar(120));
  const double c1 = (0.01 * 255) * (0.01 * 255);
  EXPECT_NEAR(MaskedSsim(grey100, grey120, mask),
              (2 * 100 * 120 + c1) / (100 * 100 + 120 * 120 + c1), 1e-9);
  cv::Mat noisy;
  cv::add(a, cv::Scalar::all(0), noisy);
  cv::randn(noisy, cv::Scalar::all(0), cv::Scalar::all(20));
  cv::Mat sum;
  cv::add(a, noisy, sum);
  const double ssim = MaskedSsim(a, sum, mask);
  EXPECT_LT(ssim, 0.99);
  EXPECT_GT(ssim, 0);
}

}  // namespace
}  // namespace handrig
