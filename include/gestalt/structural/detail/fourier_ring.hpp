#pragma once
/// \file fourier_ring.hpp
/// The Fourier texture descriptor's per-pixel step: |DFT| of the 8 grey values on a pixel's
/// 8-neighbour ring, coefficients 0..4, each put in one of 8 bins (coefficient 0 over [0, 2040],
/// the others over [0, 255]). One arithmetic (fourier_ring_bins) serves both the per-sample path
/// and the per-pixel code image, so that the two agree bit for bit; the AVX-512 form of the code
/// image repeats its operations lane by lane.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "gestalt/signal/detail/normals_dispatch.hpp"
#include "gestalt/core/target_clones.hpp"
#if defined(__x86_64__)
#include <immintrin.h>
#endif

// 64-byte vector types are only passed between inline functions of this file, so the ABI note
// GCC gives for them without AVX-512 does not concern users.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
// GCC 12 flags the intrinsics' own undefined vectors (_mm512_undefined_pd) as maybe uninitialized.
#if !defined(__clang__)  // a GCC warning Clang does not know
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#endif

namespace gestalt::detail {

/// Bins per coefficient and coefficients of the Fourier descriptor.
constexpr int kFourierRingBins = 8, kFourierRingCoefficients = 5;
/// The code of a pixel whose ring leaves the image (no sample).
constexpr std::uint16_t kNoFourierCode = 0xffff;

/// The five coefficients' bins of the ring r0..r7 (from the right neighbour, clockwise in image
/// coordinates, v down). The DFT of eight values is written out (the twiddle factors are 0, ±1 and
/// ±√½), which gives the coefficients of the plain sum Σ ring_t·e^(−2πi·c·t/8) up to the last bits
/// of a double.
inline __attribute__((always_inline)) void fourier_ring_bins(double r0, double r1, double r2, double r3, double r4, double r5, double r6, double r7,
                                                             int bins[kFourierRingCoefficients]) {
  constexpr double h = 0.70710678118654752440;  // √½
  constexpr double scale0 = kFourierRingBins / 2040.0, scale = kFourierRingBins / 255.0;
  const double a04 = r0 - r4, a15 = r1 - r5, a26 = r2 - r6, a37 = r3 - r7;  // odd coefficients
  const double s04 = r0 + r4, s15 = r1 + r5, s26 = r2 + r6, s37 = r3 + r7;  // even coefficients
  const double p = h * (a15 - a37), m = h * (a15 + a37);
  const double c0 = (s04 + s26) + (s15 + s37);
  const double c4 = std::abs((s04 + s26) - (s15 + s37));
  const double c2 = std::sqrt((s04 - s26) * (s04 - s26) + (s15 - s37) * (s15 - s37));
  const double c1 = std::sqrt((a04 + p) * (a04 + p) + (a26 + m) * (a26 + m));
  const double c3 = std::sqrt((a04 - p) * (a04 - p) + (m - a26) * (m - a26));
  auto bin = [](double mag, double sc) { return std::min(int(mag * sc), kFourierRingBins - 1); };
  bins[0] = bin(c0, scale0);
  bins[1] = bin(c1, scale);
  bins[2] = bin(c2, scale);
  bins[3] = bin(c3, scale);
  bins[4] = bin(c4, scale);
}

/// Codes of pixels [1, W − 1) of the grey row `mid` (rows `up` and `down` above and below), the
/// five bins three bits each (coefficient c in bits 3c..3c+2); out[0] and out[W − 1] get
/// kNoFourierCode.
inline __attribute__((always_inline)) void fourier_code_row_impl(const float* up, const float* mid, const float* down, int W, std::uint16_t* out) {
  if (W <= 0) return;
  out[0] = out[W - 1] = kNoFourierCode;
  for (int u = 1; u + 1 < W; ++u) {
    int b[kFourierRingCoefficients];
    fourier_ring_bins(mid[u + 1], down[u + 1], down[u], down[u - 1], mid[u - 1], up[u - 1], up[u], up[u + 1], b);
    out[u] = std::uint16_t(b[0] | (b[1] << 3) | (b[2] << 6) | (b[3] << 9) | (b[4] << 12));
  }
}
#if defined(GESTALT_TARGET_CLONES)
/// fourier_code_row_impl with AVX-512, eight pixels at a time: the same operations on each lane in
/// the same order, uncontracted (the square roots are IEEE's, the bins truncations), so the codes
/// are the portable loop's. The compiler does not vectorise that loop itself: its square roots
/// keep errno.
__attribute__((target("arch=x86-64-v4"), optimize("fp-contract=off"))) inline void fourier_code_row_v4(const float* up, const float* mid,
                                                                                                       const float* down, int W, std::uint16_t* out) {
  if (W <= 0) return;
  out[0] = out[W - 1] = kNoFourierCode;
  const __m512d h = _mm512_set1_pd(0.70710678118654752440);
  const __m512d scale0 = _mm512_set1_pd(kFourierRingBins / 2040.0), scale = _mm512_set1_pd(kFourierRingBins / 255.0);
  const __m256i top = _mm256_set1_epi32(kFourierRingBins - 1);
  auto at = [](const float* row, int u) { return _mm512_cvtps_pd(_mm256_loadu_ps(row + u)); };
  auto bin = [&](__m512d mag, __m512d sc) { return _mm256_min_epi32(_mm512_cvttpd_epi32(_mm512_mul_pd(mag, sc)), top); };
  int u = 1;
  for (; u + 8 < W; u += 8) {
    const __m512d r0 = at(mid, u + 1), r1 = at(down, u + 1), r2 = at(down, u), r3 = at(down, u - 1);
    const __m512d r4 = at(mid, u - 1), r5 = at(up, u - 1), r6 = at(up, u), r7 = at(up, u + 1);
    const __m512d a04 = _mm512_sub_pd(r0, r4), a15 = _mm512_sub_pd(r1, r5), a26 = _mm512_sub_pd(r2, r6), a37 = _mm512_sub_pd(r3, r7);
    const __m512d s04 = _mm512_add_pd(r0, r4), s15 = _mm512_add_pd(r1, r5), s26 = _mm512_add_pd(r2, r6), s37 = _mm512_add_pd(r3, r7);
    const __m512d p = _mm512_mul_pd(h, _mm512_sub_pd(a15, a37)), m = _mm512_mul_pd(h, _mm512_add_pd(a15, a37));
    const __m512d e0 = _mm512_add_pd(s04, s26), e1 = _mm512_add_pd(s15, s37);
    const __m512d c0 = _mm512_add_pd(e0, e1);
    const __m512d c4 = _mm512_abs_pd(_mm512_sub_pd(e0, e1));
    auto norm = [](__m512d x, __m512d y) { return _mm512_sqrt_pd(_mm512_add_pd(_mm512_mul_pd(x, x), _mm512_mul_pd(y, y))); };
    const __m512d c2 = norm(_mm512_sub_pd(s04, s26), _mm512_sub_pd(s15, s37));
    const __m512d c1 = norm(_mm512_add_pd(a04, p), _mm512_add_pd(a26, m));
    const __m512d c3 = norm(_mm512_sub_pd(a04, p), _mm512_sub_pd(m, a26));
    __m256i code = bin(c0, scale0);
    code = _mm256_or_si256(code, _mm256_slli_epi32(bin(c1, scale), 3));
    code = _mm256_or_si256(code, _mm256_slli_epi32(bin(c2, scale), 6));
    code = _mm256_or_si256(code, _mm256_slli_epi32(bin(c3, scale), 9));
    code = _mm256_or_si256(code, _mm256_slli_epi32(bin(c4, scale), 12));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + u), _mm256_cvtepi32_epi16(code));
  }
  for (; u + 1 < W; ++u) {
    int b[kFourierRingCoefficients];
    fourier_ring_bins(mid[u + 1], down[u + 1], down[u], down[u - 1], mid[u - 1], up[u - 1], up[u], up[u + 1], b);
    out[u] = std::uint16_t(b[0] | (b[1] << 3) | (b[2] << 6) | (b[3] << 9) | (b[4] << 12));
  }
}
#endif
/// Whether fourier_code_row runs vectorised on this CPU (its AVX-512 form). Then a code image of
/// every pixel costs less than the surfaces' samples computed one by one.
inline bool fourier_codes_cheap() {
#if defined(GESTALT_TARGET_CLONES)
  return cpu_has_x86_64_v4();
#else
  return false;
#endif
}
/// The codes of one row (see fourier_code_row_impl), by the fastest form this CPU runs.
inline void fourier_code_row(const float* up, const float* mid, const float* down, int W, std::uint16_t* out) {
#if defined(GESTALT_TARGET_CLONES)
  if (cpu_has_x86_64_v4()) return fourier_code_row_v4(up, mid, down, W, out);
#endif
  fourier_code_row_impl(up, mid, down, W, out);
}

}  // namespace gestalt::detail

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
