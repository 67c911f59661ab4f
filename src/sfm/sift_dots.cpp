#include "sift_dots.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define HANDRIG_SIFT_AVX2 1
#endif

namespace handrig::sfm_detail {

namespace {

int32_t Dot(const int16_t* x, const int16_t* y) {
  int32_t s = 0;
  for (int k = 0; k < kSiftDims; ++k) s += x[k] * y[k];
  return s;
}

const int16_t* Row(const int16_t* rows, int r) { return rows + static_cast<size_t>(r) * kSiftDims; }

}  // namespace

void SiftDotsScalar(const int16_t* a, int na, const int16_t* b, int nb, int32_t* dots) {
  for (int j = 0; j < nb; ++j)
    for (int i = 0; i < na; ++i) dots[static_cast<size_t>(j) * na + i] = Dot(Row(a, i), Row(b, j));
}

#ifdef HANDRIG_SIFT_AVX2
namespace {

// The sums of the 8 lanes of each of four vectors.
__attribute__((target("avx2"))) __m128i Sum4(__m256i a0, __m256i a1, __m256i a2, __m256i a3) {
  const __m256i s = _mm256_hadd_epi32(_mm256_hadd_epi32(a0, a1), _mm256_hadd_epi32(a2, a3));
  return _mm_add_epi32(_mm256_castsi256_si128(s), _mm256_extracti128_si256(s, 1));
}

// Four rows of a against two rows of b per step: eight accumulators, six loads per eight
// multiply-adds (one row of b against one of a was 1.3x slower; Eigen's float product 2.4x).
__attribute__((target("avx2"))) void SiftDotsAvx2(const int16_t* a, int na, const int16_t* b,
                                                  int nb, int32_t* dots) {
  const int nb2 = nb / 2 * 2, na4 = na / 4 * 4;
  for (int j = 0; j < nb2; j += 2) {
    const auto* b0 = reinterpret_cast<const __m256i*>(b + static_cast<size_t>(j) * kSiftDims);
    const __m256i* b1 = b0 + kSiftDims / 16;
    for (int i = 0; i < na4; i += 4) {
      const auto* r = reinterpret_cast<const __m256i*>(a + static_cast<size_t>(i) * kSiftDims);
      __m256i c[8];
      for (__m256i& x : c) x = _mm256_setzero_si256();
      for (int k = 0; k < kSiftDims / 16; ++k) {
        const __m256i x0 = _mm256_loadu_si256(b0 + k), x1 = _mm256_loadu_si256(b1 + k);
        for (int row = 0; row < 4; ++row) {
          const __m256i y = _mm256_loadu_si256(r + row * (kSiftDims / 16) + k);
          c[row] = _mm256_add_epi32(c[row], _mm256_madd_epi16(y, x0));
          c[4 + row] = _mm256_add_epi32(c[4 + row], _mm256_madd_epi16(y, x1));
        }
      }
      _mm_storeu_si128(reinterpret_cast<__m128i*>(dots + static_cast<size_t>(j) * na + i),
                       Sum4(c[0], c[1], c[2], c[3]));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(dots + static_cast<size_t>(j + 1) * na + i),
                       Sum4(c[4], c[5], c[6], c[7]));
    }
  }
  // The rows left over: the last of an odd b, the last na % 4 of a.
  for (int j = 0; j < nb; ++j)
    for (int i = j < nb2 ? na4 : 0; i < na; ++i)
      dots[static_cast<size_t>(j) * na + i] = Dot(Row(a, i), Row(b, j));
}

}  // namespace

void SiftDots(const int16_t* a, int na, const int16_t* b, int nb, int32_t* dots) {
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) return SiftDotsAvx2(a, na, b, nb, dots);
  SiftDotsScalar(a, na, b, nb, dots);
}
#else
void SiftDots(const int16_t* a, int na, const int16_t* b, int nb, int32_t* dots) {
  SiftDotsScalar(a, na, b, nb, dots);
}
#endif

}  // namespace handrig::sfm_detail
