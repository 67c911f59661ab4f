#pragma once
// The inner loop of SIFT matching: exact dot products of descriptor rows widened to int16.
// Internal to src/sfm (not a public header).
#include <cstdint>

namespace handrig::sfm_detail {

inline constexpr int kSiftDims = 128;

// dots[j * na + i] = a_i . b_j for the na rows of a and the nb rows of b (kSiftDims int16 values
// each, row-major; values up to 255, so every sum is exact in int32). Uses AVX2 when the CPU
// has it; the result is the same either way.
void SiftDots(const int16_t* a, int na, const int16_t* b, int nb, int32_t* dots);
void SiftDotsScalar(const int16_t* a, int na, const int16_t* b, int nb, int32_t* dots);

}  // namespace handrig::sfm_detail
