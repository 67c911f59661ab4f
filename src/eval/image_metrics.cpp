#include "handrig/eval/image_metrics.h"

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"

namespace handrig {

namespace {

void CheckInputs(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  HR_CHECK(a.type() == b.type() && (a.type() == CV_8UC1 || a.type() == CV_8UC3),
           "masked image metrics need two CV_8UC1 or CV_8UC3 images of the same type");
  HR_CHECK(a.size() == b.size() && mask.size() == a.size() && mask.type() == CV_8UC1,
           "masked image metrics need equal sizes and a CV_8UC1 mask");
}

// Mean over the masked pixels and all channels of a CV_64FC(n) map; NaN for an empty mask.
double MaskedMean(const cv::Mat& map, const cv::Mat& mask) {
  const int pixels = cv::countNonZero(mask);
  if (pixels == 0) return std::numeric_limits<double>::quiet_NaN();
  const cv::Scalar masked = cv::mean(map, mask);  // per-channel mean over the mask
  double total = 0;
  for (int c = 0; c < map.channels(); ++c) total += masked[c];
  return total / map.channels();
}

}  // namespace

double MaskedPsnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  CheckInputs(a, b, mask);
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  diff.convertTo(diff, CV_64F);
  const double mse = MaskedMean(diff.mul(diff), mask);
  if (std::isnan(mse)) return mse;
  if (mse == 0) return std::numeric_limits<double>::infinity();
  return 10 * std::log10(255.0 * 255.0 / mse);
}

double MaskedSsim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  CheckInputs(a, b, mask);
  constexpr double kC1 = (0.01 * 255) * (0.01 * 255), kC2 = (0.03 * 255) * (0.03 * 255);
  cv::Mat x, y;
  a.convertTo(x, CV_64F);
  b.convertTo(y, CV_64F);
  auto blur = [](const cv::Mat& m) {
    cv::Mat out;
    cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5, 1.5, cv::BORDER_REFLECT);
    return out;
  };
  const cv::Mat mu_x = blur(x), mu_y = blur(y);
  const cv::Mat mu_xx = mu_x.mul(mu_x), mu_yy = mu_y.mul(mu_y), mu_xy = mu_x.mul(mu_y);
  const cv::Mat var_x = blur(x.mul(x)) - mu_xx, var_y = blur(y.mul(y)) - mu_yy;
  const cv::Mat cov = blur(x.mul(y)) - mu_xy;
  const cv::Mat numerator = (2 * mu_xy + kC1).mul(2 * cov + kC2);
  const cv::Mat denominator = (mu_xx + mu_yy + kC1).mul(var_x + var_y + kC2);
  cv::Mat ssim;
  cv::divide(numerator, denominator, ssim);
  return MaskedMean(ssim, mask);
}

}  // namespace handrig
