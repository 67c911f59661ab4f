#pragma once
// Image similarity restricted to a mask (texture evaluation: a re-rendering against a photo).
// Images are CV_8UC1 or CV_8UC3 of equal size and type; the mask is CV_8UC1 of the same size,
// non-zero = evaluated. HR_CHECKs sizes and types.
#include <opencv2/core.hpp>

namespace handrig {

// 10 log10(255^2 / MSE), the MSE over all channels of the masked pixels, in dB. +infinity for
// identical images, NaN for an empty mask.
double MaskedPsnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);

// Mean SSIM (Wang et al. 2004: 11x11 Gaussian window, sigma 1.5, K1 = 0.01, K2 = 0.03, L = 255)
// of the per-pixel SSIM map over the masked pixels and all channels; 1 for identical images,
// NaN for an empty mask. The windows near the mask's border see unmasked pixels too.
double MaskedSsim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);

}  // namespace handrig
