#pragma once
/// \file image_filters.hpp
/// The image filters the core needs, written on plain buffers: grey conversion, separable
/// Gaussian blur, Sobel gradients and the Canny edge detector (non-maximum suppression and
/// hysteresis on the L2 gradient magnitude, as cv::Canny with L2gradient = true).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/core/thread_pool.hpp"
#include "gestalt/core/target_clones.hpp"

// 32-byte vector-extension types are only passed between inline functions of this file, so the
// ABI note GCC and Clang give for them without AVX does not concern users.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
// GCC 12 flags the intrinsics' own undefined vectors (_mm512_undefined_ps) as maybe uninitialized.
#if !defined(__clang__)  // a GCC warning Clang does not know
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#endif

namespace gestalt {

namespace detail {
/// Eight floats, as two SSE2 halves on the baseline and one AVX register in the clones.
typedef float filter_v8f __attribute__((vector_size(32)));

/// out[u] = Σ_i k[i] · p[i][u] for u in [u0, u1), the sum started at 0 and taken over i = 0 … n − 1
/// in that order; eight pixels at a time, their sums in a register.
inline __attribute__((always_inline)) void weighted_rows_impl(const float* const* p, const float* k, int n, float* out, int u0, int u1) {
  int u = u0;
  for (; u + 8 <= u1; u += 8) {
    filter_v8f acc{0, 0, 0, 0, 0, 0, 0, 0};
    for (int i = 0; i < n; ++i) {
      filter_v8f x;
      std::memcpy(&x, p[i] + u, sizeof x);
      acc += k[i] * x;
    }
    std::memcpy(out + u, &acc, sizeof acc);
  }
  for (; u < u1; ++u) {
    float s = 0;
    for (int i = 0; i < n; ++i) s += k[i] * p[i][u];
    out[u] = s;
  }
}
#if defined(GESTALT_TARGET_CLONES)
/// weighted_rows_impl with AVX2 where the CPU has it. Products and sums are not contracted into
/// fused multiply-adds, so every clone gives the baseline's values, bit for bit.
__attribute__((target_clones("arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline void weighted_rows_v3(const float* const* p,
                                                                                                                      const float* k, int n,
                                                                                                                      float* out, int u0, int u1) {
  weighted_rows_impl(p, k, n, out, u0, u1);
}
typedef float filter_v16f __attribute__((vector_size(64)));
/// The pixels of [u0, u1) that make whole blocks of sixteen with AVX-512, each sum as in
/// weighted_rows_impl (from 0, i ascending, product then sum); returns where it stopped.
__attribute__((target("arch=x86-64-v4"), optimize("fp-contract=off"))) inline int weighted_rows_v4(const float* const* p, const float* k, int n,
                                                                                                   float* out, int u0, int u1) {
  int u = u0;
  for (; u + 16 <= u1; u += 16) {
    filter_v16f acc{};
    for (int i = 0; i < n; ++i) {
      filter_v16f x;
      std::memcpy(&x, p[i] + u, sizeof x);
      acc += k[i] * x;
    }
    std::memcpy(out + u, &acc, sizeof acc);
  }
  return u;
}
/// out[u] = Σ_i k[i] · p[i][u] for u in [u0, u1) (weighted_rows_impl): sixteen pixels at a time
/// where the CPU has AVX-512, the rest by the clones of weighted_rows_v3; the same values.
inline void weighted_rows(const float* const* p, const float* k, int n, float* out, int u0, int u1) {
  if (cpu_has_x86_64_v4()) u0 = weighted_rows_v4(p, k, n, out, u0, u1);
  if (u0 < u1) weighted_rows_v3(p, k, n, out, u0, u1);
}
#else
/// weighted_rows_impl, built for the compiler's target.
inline void weighted_rows(const float* const* p, const float* k, int n, float* out, int u0, int u1) { weighted_rows_impl(p, k, n, out, u0, u1); }
#endif
/// Rows [v0, v1) of grey_image (out already sized): per row over the colour bytes, each channel's
/// offset fixed, so that the loop vectorises for the packed layouts; the sum is the same in every
/// layout.
inline __attribute__((always_inline)) void grey_rows_impl(const std::uint8_t* c0, std::ptrdiff_t row_step, std::ptrdiff_t step, bool bgr, float* o0,
                                                          std::ptrdiff_t out_row, int W, int rows) {
  const int ir = bgr ? 2 : 0, ib = 2 - ir;
  for (int v = 0; v < rows; ++v) {
    const std::uint8_t* const c = c0 + v * row_step;
    float* const o = o0 + v * out_row;
    if (step == 3 && !bgr) {
      for (int u = 0; u < W; ++u) o[u] = 0.299f * c[3 * u] + 0.587f * c[3 * u + 1] + 0.114f * c[3 * u + 2];
    } else if (step == 3) {
      for (int u = 0; u < W; ++u) o[u] = 0.299f * c[3 * u + 2] + 0.587f * c[3 * u + 1] + 0.114f * c[3 * u];
    } else {
      for (int u = 0; u < W; ++u) o[u] = 0.299f * c[step * u + ir] + 0.587f * c[step * u + 1] + 0.114f * c[step * u + ib];
    }
  }
}
#if defined(GESTALT_TARGET_CLONES)
/// grey_rows_impl with AVX-512 or AVX2 where the CPU has them; not contracted into fused
/// multiply-adds, so every clone gives the baseline's values, bit for bit.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline void grey_rows_kernel(
    const std::uint8_t* c0, std::ptrdiff_t row_step, std::ptrdiff_t step, bool bgr, float* o0, std::ptrdiff_t out_row, int W, int rows) {
  grey_rows_impl(c0, row_step, step, bgr, o0, out_row, W, rows);
}
#else
/// grey_rows_impl, built for the compiler's target.
inline void grey_rows_kernel(const std::uint8_t* c0, std::ptrdiff_t row_step, std::ptrdiff_t step, bool bgr, float* o0, std::ptrdiff_t out_row, int W,
                             int rows) {
  grey_rows_impl(c0, row_step, step, bgr, o0, out_row, W, rows);
}
#endif
/// Rows [v0, v1) of grey_image (out already sized).
inline void grey_rows(const RgbdFrame& f, Image<float>& out, int v0, int v1) {
  if (v1 <= v0) return;
  const std::ptrdiff_t row_step = v1 - v0 > 1 ? f.color_ptr(0, v0 + 1) - f.color_ptr(0, v0) : 0;
  const std::ptrdiff_t out_row = v1 - v0 > 1 ? &out(0, v0 + 1) - &out(0, v0) : 0;
  grey_rows_kernel(f.color_ptr(0, v0), row_step, f.color_stride(), f.color_is_bgr(), &out(0, v0), out_row, f.width(), v1 - v0);
}
/// Rows per item when a filter runs on a ThreadPool.
constexpr int kFilterBandRows = 32;
/// fn(v0, v1) over bands of kFilterBandRows rows of [0, H), on pool's threads when given (each
/// thread starting on its own run of bands: parallel_for_rows).
template <class Fn>
void for_row_bands(ThreadPool* pool, int H, Fn&& fn) {
  const std::size_t bands = std::size_t((H + kFilterBandRows - 1) / kFilterBandRows);
  parallel_for_rows(pool, bands, [&](std::size_t b) {
    const int v0 = int(b) * kFilterBandRows;
    fn(v0, std::min(H, v0 + kFilterBandRows));
  });
}
}  // namespace detail

/// Luma 0.299 R + 0.587 G + 0.114 B in [0, 255] (0 for a depth-only frame); by bands of rows on
/// pool's threads when one is given, with the same values.
inline void grey_image(const RgbdFrame& f, Image<float>& out, ThreadPool* pool = nullptr) {
  out.resize_no_fill(f.width(), f.height());
  if (!f.has_color()) {
    out.fill(0.f);
    return;
  }
  detail::for_row_bands(pool, f.height(), [&](int v0, int v1) { detail::grey_rows(f, out, v0, v1); });
}

/// Separable Gaussian blur with standard deviation sigma (pixels), kernel radius ceil(3σ),
/// borders replicated; tmp holds the horizontal pass (reused across calls). Rows are the items on
/// pool's threads when one is given (each output pixel is computed alike either way).
inline void gaussian_blur(const Image<float>& in, Image<float>& out, double sigma, Image<float>& tmp, ThreadPool* pool = nullptr) {
  detail::require(sigma > 0 && sigma < 100, "gaussian_blur: sigma must be in (0, 100) pixels");
  const int r = int(std::ceil(3 * sigma));
  std::vector<float> k(std::size_t(2 * r + 1));
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += k[std::size_t(i + r)] = float(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (auto& x : k) x = float(x / sum);
  const int W = in.width(), H = in.height();
  tmp.resize_no_fill(W, H);
  out.resize_no_fill(W, H);
  if (W == 0 || H == 0) return;
  // Each output is Σ_i k_i · x_{u+i} summed with i ascending from 0, coordinates clamped to the
  // image: weighted_rows over the shifted row (horizontal) or the 2r + 1 rows around (vertical).
  const int n = 2 * r + 1, lo = std::min(r, W), hi = std::max(lo, W - r);  // columns [lo, hi) need no clamping
  detail::for_row_bands(pool, H, [&](int v0, int v1) {
    std::vector<const float*> p(std::size_t(n), nullptr);
    for (int v = v0; v < v1; ++v) {
      const float* const row = &in(0, v);
      float* const t = &tmp(0, v);
      for (int i = 0; i < n; ++i) p[std::size_t(i)] = row + i;
      if (lo < hi) detail::weighted_rows(p.data(), k.data(), n, t + r, lo - r, hi - r);  // t[u] from row[u − r + i]
      auto edge = [&](int u) {
        float s = 0;
        for (int i = -r; i <= r; ++i) s += k[std::size_t(i + r)] * row[std::clamp(u + i, 0, W - 1)];
        t[u] = s;
      };
      for (int u = 0; u < lo; ++u) edge(u);
      for (int u = hi; u < W; ++u) edge(u);
    }
  });
  detail::for_row_bands(pool, H, [&](int v0, int v1) {
    std::vector<const float*> p(std::size_t(n), nullptr);
    for (int v = v0; v < v1; ++v) {
      for (int i = 0; i < n; ++i) p[std::size_t(i)] = &tmp(0, std::clamp(v + i - r, 0, H - 1));
      detail::weighted_rows(p.data(), k.data(), n, &out(0, v), 0, W);
    }
  });
}

/// Separable Gaussian blur with standard deviation sigma (pixels), kernel radius ceil(3σ),
/// borders replicated.
inline void gaussian_blur(const Image<float>& in, Image<float>& out, double sigma) {
  Image<float> tmp;
  gaussian_blur(in, out, sigma, tmp);
}

/// Canny thresholds on the L2 magnitude of the 3×3 Sobel gradient of a [0, 255] image.
struct CannyParams {
  double low = 50;          ///< hysteresis: weak edges above this join strong ones
  double high = 100;        ///< strong edges: magnitude above this
  double blur_sigma = 1.0;  ///< Gaussian pre-blur (0 = none)
};

/// Buffers of the Canny detector, reused across calls (a long-lived owner keeps one).
struct CannyScratch {
  ///@{
  /// Scratch kept only for its allocations: contents are not part of the API.
  Image<float> blurred, tmp, mag;
  Image<std::uint8_t> sector, cls;
  std::vector<std::size_t> stack;
  std::vector<std::vector<std::size_t>> band_stacks;
  std::vector<std::size_t> band_counts;
  ///@}
};

namespace detail {

/// Sector of a gradient direction: 0 horizontal, 1 diagonal /, 2 vertical, 3 diagonal \ .
inline std::uint8_t gradient_sector(float gx, float gy) {
  const float ax = std::abs(gx), ay = std::abs(gy);
  if (ay <= ax * 0.41421356f) return 0;
  if (ay >= ax * 2.41421356f) return 2;
  return (gx > 0) == (gy > 0) ? 3 : 1;
}

#if defined(GESTALT_TARGET_CLONES)
/// sobel_row's pixels from 1 on, sixteen at a time with AVX-512 while sixteen fit before W − 1:
/// the SSE2 form's operations on each lane, uncontracted (the square root is IEEE's), so the same
/// values. Returns the first pixel it left.
__attribute__((target("arch=x86-64-v4"), optimize("fp-contract=off"))) inline int sobel_row_v4(const float* __restrict a, const float* __restrict b,
                                                                                               const float* __restrict c, float* __restrict m,
                                                                                               std::uint8_t* __restrict s, int W) {
  int u = 1;
  const __m512 two = _mm512_set1_ps(2.f), t0 = _mm512_set1_ps(0.41421356f), t2 = _mm512_set1_ps(2.41421356f), zero = _mm512_setzero_ps();
  for (; u + 16 <= W - 1; u += 16) {
    const __m512 a0 = _mm512_loadu_ps(a + u - 1), a1 = _mm512_loadu_ps(a + u), a2 = _mm512_loadu_ps(a + u + 1);
    const __m512 b0 = _mm512_loadu_ps(b + u - 1), b2 = _mm512_loadu_ps(b + u + 1);
    const __m512 c0 = _mm512_loadu_ps(c + u - 1), c1 = _mm512_loadu_ps(c + u), c2 = _mm512_loadu_ps(c + u + 1);
    const __m512 gx =
        _mm512_sub_ps(_mm512_add_ps(_mm512_add_ps(a2, _mm512_mul_ps(two, b2)), c2), _mm512_add_ps(_mm512_add_ps(a0, _mm512_mul_ps(two, b0)), c0));
    const __m512 gy =
        _mm512_sub_ps(_mm512_add_ps(_mm512_add_ps(c0, _mm512_mul_ps(two, c1)), c2), _mm512_add_ps(_mm512_add_ps(a0, _mm512_mul_ps(two, a1)), a2));
    _mm512_storeu_ps(m + u, _mm512_sqrt_ps(_mm512_add_ps(_mm512_mul_ps(gx, gx), _mm512_mul_ps(gy, gy))));
    const __m512 ax = _mm512_abs_ps(gx), ay = _mm512_abs_ps(gy);
    const __mmask16 horizontal = _mm512_cmp_ps_mask(ay, _mm512_mul_ps(ax, t0), _CMP_LE_OQ);
    const __mmask16 vertical = _mm512_cmp_ps_mask(ay, _mm512_mul_ps(ax, t2), _CMP_GE_OQ);
    const __mmask16 differ = _kxor_mask16(_mm512_cmp_ps_mask(gx, zero, _CMP_GT_OQ), _mm512_cmp_ps_mask(gy, zero, _CMP_GT_OQ));
    // 3 where (gx > 0) == (gy > 0), else 1; 2 where vertical; 0 where horizontal.
    __m128i k = _mm_mask_mov_epi8(_mm_set1_epi8(3), differ, _mm_set1_epi8(1));
    k = _mm_mask_mov_epi8(k, vertical, _mm_set1_epi8(2));
    k = _mm_maskz_mov_epi8(_knot_mask16(horizontal), k);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(s + u), k);
  }
  return u;
}
#endif

/// L2 magnitude (m) and gradient_sector (s) of the 3×3 Sobel gradient at pixels [1, W − 1) of the
/// row b (a above, c below), with sobel_at's terms in its order: the same values. Sixteen pixels
/// at a time with AVX-512 where the CPU has it (in builds with kernel clones), four with SSE2
/// where there is SSE2 (sqrtps rounds as sqrtss, the comparisons are gradient_sector's), the rest
/// one at a time.
inline void sobel_row(const float* __restrict a, const float* __restrict b, const float* __restrict c, float* __restrict m,
                      std::uint8_t* __restrict s, int W) {
  int u = 1;
#if defined(GESTALT_TARGET_CLONES)
  if (cpu_has_x86_64_v4()) u = sobel_row_v4(a, b, c, m, s, W);
#endif
#if defined(__SSE2__)
  const __m128 two = _mm_set1_ps(2.f), t0 = _mm_set1_ps(0.41421356f), t2 = _mm_set1_ps(2.41421356f), zero = _mm_setzero_ps();
  const __m128 sign = _mm_set1_ps(-0.f);
  const __m128i i1 = _mm_set1_epi32(1), i2 = _mm_set1_epi32(2);
  for (; u + 4 <= W - 1; u += 4) {
    const __m128 a0 = _mm_loadu_ps(a + u - 1), a1 = _mm_loadu_ps(a + u), a2 = _mm_loadu_ps(a + u + 1);
    const __m128 b0 = _mm_loadu_ps(b + u - 1), b2 = _mm_loadu_ps(b + u + 1);
    const __m128 c0 = _mm_loadu_ps(c + u - 1), c1 = _mm_loadu_ps(c + u), c2 = _mm_loadu_ps(c + u + 1);
    const __m128 gx = _mm_sub_ps(_mm_add_ps(_mm_add_ps(a2, _mm_mul_ps(two, b2)), c2), _mm_add_ps(_mm_add_ps(a0, _mm_mul_ps(two, b0)), c0));
    const __m128 gy = _mm_sub_ps(_mm_add_ps(_mm_add_ps(c0, _mm_mul_ps(two, c1)), c2), _mm_add_ps(_mm_add_ps(a0, _mm_mul_ps(two, a1)), a2));
    _mm_storeu_ps(m + u, _mm_sqrt_ps(_mm_add_ps(_mm_mul_ps(gx, gx), _mm_mul_ps(gy, gy))));
    const __m128 ax = _mm_andnot_ps(sign, gx), ay = _mm_andnot_ps(sign, gy);
    const __m128i horizontal = _mm_castps_si128(_mm_cmple_ps(ay, _mm_mul_ps(ax, t0)));
    const __m128i vertical = _mm_castps_si128(_mm_cmpge_ps(ay, _mm_mul_ps(ax, t2)));
    const __m128i same = _mm_castps_si128(_mm_xor_ps(_mm_cmpgt_ps(gx, zero), _mm_cmpgt_ps(gy, zero)));  // all ones where the signs differ
    const __m128i diagonal = _mm_add_epi32(i1, _mm_andnot_si128(same, i2));                             // 3 where (gx > 0) == (gy > 0), else 1
    const __m128i k = _mm_andnot_si128(horizontal, _mm_or_si128(_mm_and_si128(vertical, i2), _mm_andnot_si128(vertical, diagonal)));
    const int packed = _mm_cvtsi128_si32(_mm_packus_epi16(_mm_packs_epi32(k, k), _mm_setzero_si128()));
    std::memcpy(s + u, &packed, 4);
  }
#endif
  for (; u < W - 1; ++u) {
    const float gx = (a[u + 1] + 2 * b[u + 1] + c[u + 1]) - (a[u - 1] + 2 * b[u - 1] + c[u - 1]);
    const float gy = (c[u - 1] + 2 * c[u] + c[u + 1]) - (a[u - 1] + 2 * a[u] + a[u + 1]);
    m[u] = std::sqrt(gx * gx + gy * gy);
    s[u] = gradient_sector(gx, gy);
  }
}

/// 3×3 Sobel gradient of g at an interior pixel.
inline void sobel_at(const Image<float>& g, int u, int v, float& gx, float& gy) {
  gx = (g(u + 1, v - 1) + 2 * g(u + 1, v) + g(u + 1, v + 1)) - (g(u - 1, v - 1) + 2 * g(u - 1, v) + g(u - 1, v + 1));
  gy = (g(u - 1, v + 1) + 2 * g(u, v + 1) + g(u + 1, v + 1)) - (g(u - 1, v - 1) + 2 * g(u, v - 1) + g(u + 1, v - 1));
}

/// The largest float not above x, so that for every float m, m > float_at_most(x) exactly when
/// m > x in double.
inline float float_at_most(double x) {
  float f = float(x);
  if (double(f) > x) f = std::nextafter(f, -INFINITY);
  return f;
}

#if defined(GESTALT_TARGET_CLONES)
/// suppress_row's pixels from 1 on, sixteen at a time with AVX-512 while sixteen fit before
/// W − 1: each lane's two neighbours across the edge by masked loads, then the SSE2 form's
/// comparisons. Returns the first pixel it left.
__attribute__((target("arch=x86-64-v4"))) inline int suppress_row_v4(const float* __restrict above, const float* __restrict row,
                                                                     const float* __restrict below, const std::uint8_t* __restrict s,
                                                                     std::uint8_t* __restrict c, int W, float low, float high) {
  int u = 1;
  const __m512 lo = _mm512_set1_ps(low), hi = _mm512_set1_ps(high);
  const __m128i one = _mm_set1_epi8(1);
  for (; u + 16 <= W - 1; u += 16) {
    const __m128i k = _mm_loadu_si128(reinterpret_cast<const __m128i*>(s + u));
    const __mmask16 k0 = _mm_cmpeq_epi8_mask(k, _mm_setzero_si128()), k1 = _mm_cmpeq_epi8_mask(k, one), k2 = _mm_cmpeq_epi8_mask(k, _mm_set1_epi8(2));
    const __m512 m = _mm512_loadu_ps(row + u);
    // Sector 3 (and above) first, then the others over it.
    __m512 a = _mm512_loadu_ps(above + u - 1), b = _mm512_loadu_ps(below + u + 1);
    a = _mm512_mask_loadu_ps(a, k0, row + u - 1);
    b = _mm512_mask_loadu_ps(b, k0, row + u + 1);
    a = _mm512_mask_loadu_ps(a, k2, above + u);
    b = _mm512_mask_loadu_ps(b, k2, below + u);
    a = _mm512_mask_loadu_ps(a, k1, below + u - 1);
    b = _mm512_mask_loadu_ps(b, k1, above + u + 1);
    const __mmask16 keep =
        _kand_mask16(_kand_mask16(_mm512_cmp_ps_mask(m, lo, _CMP_GT_OQ), _mm512_cmp_ps_mask(m, a, _CMP_GT_OQ)), _mm512_cmp_ps_mask(m, b, _CMP_GE_OQ));
    const __mmask16 strong = _kand_mask16(keep, _mm512_cmp_ps_mask(m, hi, _CMP_GT_OQ));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(c + u), _mm_add_epi8(_mm_maskz_mov_epi8(keep, one), _mm_maskz_mov_epi8(strong, one)));
  }
  return u;
}
#endif

/// Non-maximum suppression of the row (above, below its neighbours) at pixels [1, W − 1): c is 2
/// where the magnitude is a maximum along its sector s and above high, 1 where it is one and
/// above only low, 0 elsewhere. Sixteen pixels at a time with AVX-512 where the CPU has it (in
/// builds with kernel clones), four without branches with SSE2 where there is SSE2, the rest one
/// at a time.
inline void suppress_row(const float* __restrict above, const float* __restrict row, const float* __restrict below, const std::uint8_t* __restrict s,
                         std::uint8_t* __restrict c, int W, float low, float high) {
  int u = 1;
#if defined(GESTALT_TARGET_CLONES)
  if (cpu_has_x86_64_v4()) u = suppress_row_v4(above, row, below, s, c, W, low, high);
#endif
#if defined(__SSE2__)
  const __m128 lo = _mm_set1_ps(low), hi = _mm_set1_ps(high);
  const __m128i i0 = _mm_setzero_si128(), i1 = _mm_set1_epi32(1), i2 = _mm_set1_epi32(2), one = i1;
  for (; u + 4 <= W - 1; u += 4) {
    int packed;
    std::memcpy(&packed, s + u, 4);
    const __m128i k = _mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(packed), i0), i0);
    const __m128 k0 = _mm_castsi128_ps(_mm_cmpeq_epi32(k, i0)), k1 = _mm_castsi128_ps(_mm_cmpeq_epi32(k, i1)),
                 k2 = _mm_castsi128_ps(_mm_cmpeq_epi32(k, i2));
    const __m128 k3 = _mm_andnot_ps(_mm_or_ps(_mm_or_ps(k0, k1), k2), _mm_castsi128_ps(_mm_cmpeq_epi32(i0, i0)));
    const __m128 m = _mm_loadu_ps(row + u);
    const __m128 a = _mm_or_ps(_mm_or_ps(_mm_and_ps(k0, _mm_loadu_ps(row + u - 1)), _mm_and_ps(k2, _mm_loadu_ps(above + u))),
                               _mm_or_ps(_mm_and_ps(k1, _mm_loadu_ps(below + u - 1)), _mm_and_ps(k3, _mm_loadu_ps(above + u - 1))));
    const __m128 b = _mm_or_ps(_mm_or_ps(_mm_and_ps(k0, _mm_loadu_ps(row + u + 1)), _mm_and_ps(k2, _mm_loadu_ps(below + u))),
                               _mm_or_ps(_mm_and_ps(k1, _mm_loadu_ps(above + u + 1)), _mm_and_ps(k3, _mm_loadu_ps(below + u + 1))));
    const __m128 keep = _mm_and_ps(_mm_and_ps(_mm_cmpgt_ps(m, lo), _mm_cmpgt_ps(m, a)), _mm_cmpge_ps(m, b));
    const __m128 strong = _mm_and_ps(keep, _mm_cmpgt_ps(m, hi));
    const __m128i cls = _mm_add_epi32(_mm_and_si128(_mm_castps_si128(keep), one), _mm_and_si128(_mm_castps_si128(strong), one));
    packed = _mm_cvtsi128_si32(_mm_packus_epi16(_mm_packs_epi32(cls, cls), i0));
    std::memcpy(c + u, &packed, 4);
  }
#endif
  for (; u < W - 1; ++u) {
    const float m = row[u];
    float a, b;
    switch (s[u]) {
      case 0:
        a = row[u - 1];
        b = row[u + 1];
        break;
      case 2:
        a = above[u];
        b = below[u];
        break;
      case 1:
        a = below[u - 1];
        b = above[u + 1];
        break;
      default:
        a = above[u - 1];
        b = below[u + 1];
        break;
    }
    c[u] = std::uint8_t(m > low && m > a && m >= b ? (m > high ? 2 : 1) : 0);
  }
}

/// v[n++] = i, with v's size as its capacity: it grows (doubling) only past the longest use so
/// far, and nothing is cleared between uses.
inline void push_index(std::vector<std::size_t>& v, std::size_t& n, std::size_t i) {
  if (n == v.size()) v.resize(std::max<std::size_t>(256, 2 * n));
  v[n++] = i;
}

/// Canny's non-maximum suppression along the gradient sectors (sector: one per pixel), then
/// hysteresis from strong pixels over 8-connected weak ones. out must be W × H and zero; mag's
/// one-pixel border zero. The suppression runs by bands of rows on pool's threads when one is
/// given; the edges are the same (hysteresis keeps every weak pixel connected to a strong one,
/// whatever the order it starts from).
inline void canny_suppress(const Image<float>& mag, const Image<std::uint8_t>& sector, Image<std::uint8_t>& out, const CannyParams& p,
                           CannyScratch& sc, ThreadPool* pool = nullptr) {
  const int W = mag.width(), H = mag.height();
  Image<std::uint8_t>& cls = sc.cls;  // 0 none, 1 weak, 2 strong; the one-pixel border stays 0
  cls.resize(W, H, 0);
  if (W < 3 || H < 3) return;
  const float low = float_at_most(p.low), high = float_at_most(p.high);
  const int band_rows = pool ? kFilterBandRows : std::max(H, 1);
  const std::size_t bands = std::size_t((H + band_rows - 1) / band_rows);
  if (sc.band_stacks.size() < bands) sc.band_stacks.resize(bands);
  sc.band_counts.assign(bands, 0);
  parallel_for_rows(pool, bands, [&](std::size_t band) {
    std::vector<std::size_t>& strong = sc.band_stacks[band];
    std::size_t count = 0;
    const int v0 = std::max(1, int(band) * band_rows), v1 = std::min(H - 1, (int(band) + 1) * band_rows);
    for (int v = v0; v < v1; ++v) {
      std::uint8_t* const c = &cls(0, v);
      suppress_row(&mag(0, v - 1), &mag(0, v), &mag(0, v + 1), &sector(0, v), c, W, low, high);
      // Strong pixels, eight classes at a time (bit 1 is set only in 2), in column order.
      const std::size_t row = cls.index(0, v);
      for (int u = 1; u < W - 1; u += 8) {
        std::uint64_t w = 0;
        std::memcpy(&w, c + u, std::size_t(std::min(8, W - 1 - u)));
        for (std::uint64_t m = w & 0x0202020202020202ull; m; m &= m - 1)
          push_index(strong, count, row + std::size_t(u) + std::size_t(__builtin_ctzll(m) / 8));
      }
    }
    sc.band_counts[band] = count;
  });
  // Hysteresis, marking a pixel when it is stacked. Every stacked pixel is interior (the border's
  // class is 0), so its eight neighbours are in the image.
  std::vector<std::size_t>& stack = sc.stack;
  std::size_t top = 0;
  const std::ptrdiff_t w = W;
  const std::ptrdiff_t around[8] = {-w - 1, -w, -w + 1, -1, 1, w - 1, w, w + 1};
  for (std::size_t b = 0; b < bands; ++b)
    for (std::size_t s = 0; s < sc.band_counts[b]; ++s) {
      const std::size_t i = sc.band_stacks[b][s];
      if (out[i]) continue;
      out[i] = 1;
      push_index(stack, top, i);
      while (top > 0) {
        const std::size_t j = stack[--top];
        for (const std::ptrdiff_t d : around) {
          const std::size_t n = std::size_t(std::ptrdiff_t(j) + d);
          if (cls[n] && !out[n]) {
            out[n] = 1;
            push_index(stack, top, n);
          }
        }
      }
    }
}

}  // namespace detail

/// Canny edges of a grey image: out is 1 on edge pixels, 0 elsewhere. The one-pixel border is
/// never an edge (as in OpenCV). sc holds the intermediate images (reused across calls). On pool's
/// threads when one is given, with the same edges.
inline void canny(const Image<float>& grey, Image<std::uint8_t>& out, const CannyParams& p, CannyScratch& sc, ThreadPool* pool = nullptr) {
  detail::require(p.low >= 0 && p.high >= p.low, "CannyParams: need 0 <= low <= high");
  const int W = grey.width(), H = grey.height();
  out.resize(W, H, 0);
  if (W < 3 || H < 3) return;
  const Image<float>* src = &grey;
  if (p.blur_sigma > 0) {
    gaussian_blur(grey, sc.blurred, p.blur_sigma, sc.tmp, pool);
    src = &sc.blurred;
  }
  sc.mag.resize_no_fill(W, H);
  sc.sector.resize_no_fill(W, H);
  // Row by row over plain pointers, with the terms of sobel_at in its order, so the loop
  // vectorises and every value is what sobel_at gives.
  std::fill_n(&sc.mag(0, 0), W, 0.f);
  std::fill_n(&sc.mag(0, H - 1), W, 0.f);
  detail::for_row_bands(pool, H, [&](int v0, int v1) {
    for (int v = std::max(1, v0); v < std::min(H - 1, v1); ++v) {
      float* const m = &sc.mag(0, v);
      m[0] = m[W - 1] = 0.f;
      detail::sobel_row(&(*src)(0, v - 1), &(*src)(0, v), &(*src)(0, v + 1), m, &sc.sector(0, v), W);
    }
  });
  detail::canny_suppress(sc.mag, sc.sector, out, p, sc, pool);
}

/// As above with buffers of its own (allocates per call).
inline void canny(const Image<float>& grey, Image<std::uint8_t>& out, const CannyParams& p = {}) {
  CannyScratch sc;
  canny(grey, out, p, sc);
}

/// Canny edges of a colour image: at each pixel the gradient of the channel (R, G or B) with the
/// largest magnitude is used, so edges between colours of equal brightness are kept (a red box
/// in front of a green one); thresholds as for canny on [0, 255] channels.
inline void canny_color(const Image<Rgb8>& rgb, Image<std::uint8_t>& out, const CannyParams& p = {}) {
  detail::require(p.low >= 0 && p.high >= p.low, "CannyParams: need 0 <= low <= high");
  const int W = rgb.width(), H = rgb.height();
  out.resize(W, H, 0);
  if (W < 3 || H < 3) return;
  Image<float> ch[3], tmp;
  for (int c = 0; c < 3; ++c) {
    ch[c].resize(W, H);
    for (std::size_t i = 0; i < rgb.size(); ++i) ch[c][i] = c == 0 ? rgb[i].r : c == 1 ? rgb[i].g : rgb[i].b;
    if (p.blur_sigma > 0) {
      gaussian_blur(ch[c], tmp, p.blur_sigma);
      std::swap(ch[c], tmp);
    }
  }
  Image<float> mag(W, H, 0.f);
  Image<std::uint8_t> dir(W, H, 0);
  for (int v = 1; v < H - 1; ++v)
    for (int u = 1; u < W - 1; ++u) {
      float bx = 0, by = 0, bm = -1;
      for (int c = 0; c < 3; ++c) {
        float gx, gy;
        detail::sobel_at(ch[c], u, v, gx, gy);
        const float m = gx * gx + gy * gy;
        if (m > bm) bm = m, bx = gx, by = gy;
      }
      mag(u, v) = std::sqrt(bm);
      dir(u, v) = detail::gradient_sector(bx, by);
    }
  CannyScratch sc;
  detail::canny_suppress(mag, dir, out, p, sc);
}

}  // namespace gestalt

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
