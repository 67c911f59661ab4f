#include "ncc_kernel.h"

#include <algorithm>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define HANDRIG_MVS_AVX2 1
#endif

namespace handrig::mvs_detail {

WindowSums SampleWindowScalar(const SourceImage& src, const float p0[3], const float hx[3],
                              const float hy[3], const float* ox, const float* oy, const float* w,
                              const float* ref_centred, int n) {
  const float max_x = static_cast<float>(src.width) - 1.001f;
  const float max_y = static_cast<float>(src.height) - 1.001f;
  float s1 = 0, s2 = 0, s3 = 0;
  for (int i = 0; i < n; ++i) {
    const float qx = p0[0] + ox[i] * hx[0] + oy[i] * hy[0];
    const float qy = p0[1] + ox[i] * hx[1] + oy[i] * hy[1];
    const float qz = p0[2] + ox[i] * hx[2] + oy[i] * hy[2];
    const float inv = 1.0f / qz;
    const float x = std::clamp(qx * inv - 0.5f, 0.0f, max_x);
    const float y = std::clamp(qy * inv - 0.5f, 0.0f, max_y);
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
    const float* p = src.grey + static_cast<size_t>(y0) * src.width + x0;
    const float top = p[0] + fx * (p[1] - p[0]);
    const float bottom = p[src.width] + fx * (p[src.width + 1] - p[src.width]);
    const float g = top + fy * (bottom - top);
    const float wg = w[i] * g;
    s1 += wg;
    s2 += wg * g;
    s3 += ref_centred[i] * wg;
  }
  return {s1, s2, s3};
}

#ifdef HANDRIG_MVS_AVX2
namespace {

__attribute__((target("avx2,fma"))) float HorizontalSum(__m256 v) {
  const __m128 lo = _mm256_castps256_ps128(v), hi = _mm256_extractf128_ps(v, 1);
  __m128 s = _mm_add_ps(lo, hi);
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 1));
  return _mm_cvtss_f32(s);
}

// The bilinear pair (p[k], p[k+1]) of samples k0 and k1 in one register: p[k0] p[k0+1] p[k1]
// p[k1+1].
__attribute__((target("avx2,fma"))) __m128 LoadPairs(const float* p, int k0, int k1) {
  const __m128d lo = _mm_load_sd(reinterpret_cast<const double*>(p + k0));
  return _mm_castpd_ps(_mm_loadh_pd(lo, reinterpret_cast<const double*>(p + k1)));
}

__attribute__((target("avx2,fma"))) WindowSums SampleWindowAvx2(
    const SourceImage& src, const float p0[3], const float hx[3], const float hy[3],
    const float* ox, const float* oy, const float* w, const float* ref_centred, int n) {
  const __m256 max_x = _mm256_set1_ps(static_cast<float>(src.width) - 1.001f);
  const __m256 max_y = _mm256_set1_ps(static_cast<float>(src.height) - 1.001f);
  const __m256 zero = _mm256_setzero_ps(), half = _mm256_set1_ps(0.5f), one = _mm256_set1_ps(1);
  const __m256 p0x = _mm256_set1_ps(p0[0]), p0y = _mm256_set1_ps(p0[1]),
               p0z = _mm256_set1_ps(p0[2]);
  const __m256 hxx = _mm256_set1_ps(hx[0]), hxy = _mm256_set1_ps(hx[1]),
               hxz = _mm256_set1_ps(hx[2]);
  const __m256 hyx = _mm256_set1_ps(hy[0]), hyy = _mm256_set1_ps(hy[1]),
               hyz = _mm256_set1_ps(hy[2]);
  const __m256i stride = _mm256_set1_epi32(src.width);
  const float* below = src.grey + src.width;
  __m256 s1 = zero, s2 = zero, s3 = zero;
  alignas(32) int k[kLanes];
  for (int i = 0; i < n; i += kLanes) {
    const __m256 vx = _mm256_loadu_ps(ox + i), vy = _mm256_loadu_ps(oy + i);
    const __m256 qx = _mm256_fmadd_ps(vy, hyx, _mm256_fmadd_ps(vx, hxx, p0x));
    const __m256 qy = _mm256_fmadd_ps(vy, hyy, _mm256_fmadd_ps(vx, hxy, p0y));
    const __m256 qz = _mm256_fmadd_ps(vy, hyz, _mm256_fmadd_ps(vx, hxz, p0z));
    const __m256 inv = _mm256_div_ps(one, qz);
    const __m256 x = _mm256_min_ps(_mm256_max_ps(_mm256_fmsub_ps(qx, inv, half), zero), max_x);
    const __m256 y = _mm256_min_ps(_mm256_max_ps(_mm256_fmsub_ps(qy, inv, half), zero), max_y);
    const __m256i xi = _mm256_cvttps_epi32(x), yi = _mm256_cvttps_epi32(y);
    const __m256 fx = _mm256_sub_ps(x, _mm256_cvtepi32_ps(xi));
    const __m256 fy = _mm256_sub_ps(y, _mm256_cvtepi32_ps(yi));
    _mm256_store_si256(reinterpret_cast<__m256i*>(k),
                       _mm256_add_epi32(_mm256_mullo_epi32(yi, stride), xi));
    // Each bilinear row is a pair of adjacent floats, loaded as one 64-bit element: AVX2's
    // gathers were 15 % slower than these loads (Zen 5). The pairs go in the sample order
    // 0 1 4 5 | 2 3 6 7 so that the in-lane shuffles below deinterleave them into order 0..7.
    const __m256 t0 =
        _mm256_set_m128(LoadPairs(src.grey, k[4], k[5]), LoadPairs(src.grey, k[0], k[1]));
    const __m256 t1 =
        _mm256_set_m128(LoadPairs(src.grey, k[6], k[7]), LoadPairs(src.grey, k[2], k[3]));
    const __m256 u0 = _mm256_set_m128(LoadPairs(below, k[4], k[5]), LoadPairs(below, k[0], k[1]));
    const __m256 u1 = _mm256_set_m128(LoadPairs(below, k[6], k[7]), LoadPairs(below, k[2], k[3]));
    const __m256 a = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(2, 0, 2, 0));
    const __m256 b = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 1, 3, 1));
    const __m256 c = _mm256_shuffle_ps(u0, u1, _MM_SHUFFLE(2, 0, 2, 0));
    const __m256 d = _mm256_shuffle_ps(u0, u1, _MM_SHUFFLE(3, 1, 3, 1));
    const __m256 top = _mm256_fmadd_ps(fx, _mm256_sub_ps(b, a), a);
    const __m256 bottom = _mm256_fmadd_ps(fx, _mm256_sub_ps(d, c), c);
    const __m256 g = _mm256_fmadd_ps(fy, _mm256_sub_ps(bottom, top), top);
    const __m256 wg = _mm256_mul_ps(_mm256_loadu_ps(w + i), g);
    s1 = _mm256_add_ps(s1, wg);
    s2 = _mm256_fmadd_ps(wg, g, s2);
    s3 = _mm256_fmadd_ps(_mm256_loadu_ps(ref_centred + i), wg, s3);
  }
  return {HorizontalSum(s1), HorizontalSum(s2), HorizontalSum(s3)};
}

}  // namespace

bool HasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
}

WindowSums SampleWindow(const SourceImage& src, const float p0[3], const float hx[3],
                        const float hy[3], const float* ox, const float* oy, const float* w,
                        const float* ref_centred, int n) {
  if (HasAvx2()) return SampleWindowAvx2(src, p0, hx, hy, ox, oy, w, ref_centred, n);
  return SampleWindowScalar(src, p0, hx, hy, ox, oy, w, ref_centred, n);
}
#else
bool HasAvx2() { return false; }

WindowSums SampleWindow(const SourceImage& src, const float p0[3], const float hx[3],
                        const float hy[3], const float* ox, const float* oy, const float* w,
                        const float* ref_centred, int n) {
  return SampleWindowScalar(src, p0, hx, hy, ox, oy, w, ref_centred, n);
}
#endif

}  // namespace handrig::mvs_detail
