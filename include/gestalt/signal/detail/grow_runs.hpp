#pragma once
/// \file grow_runs.hpp
/// On AVX-512 (x86-64-v4), NormalsClusterer's region growing test (§4.5.2; the serial form is its
/// accept() in normals_clustering.hpp) for eight pixels of a row at once, for a run extended to
/// the right. Each pixel gets the region's running sums it would have after the pixels before it
/// were taken, each sum by the same additions in the same order as the serial form, uncontracted;
/// the pixels up to the first refused are taken, as the serial loop does. Both therefore take the
/// same pixels with the same sums, bit for bit.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "gestalt/signal/detail/normals_dispatch.hpp"
#include "gestalt/core/target_clones.hpp"

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#if !defined(__clang__)  // a GCC warning Clang does not know
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#endif

namespace gestalt::detail {

/// A growing region: its label, the sums of its normals and points, |Σn|², and its pixels
/// (queue[0, tail)).
struct GrowRegion {
  float n[3];
  float p[3];
  float nsq;
  std::int32_t label;
  std::uint32_t* queue;
  std::size_t tail;
};

/// What the test reads: labels (in place), points and normals (three floats each, 12 bytes apart:
/// pixel j at 3·j), the cos γ(z) table in 1 cm steps, and the distance limits.
struct GrowInput {
  std::int32_t* labels;
  const float* points;
  const float* normals;
  const float* cos_lut;
  int lut_size;
  float dist_floor, dist_offset, dist_gain;
  std::int32_t left_label;  ///< the labels that may join are left_label and left_label + 1 (free)
};

/// a·b in the order Eigen's fixed-size redux sums three terms, a_x·b_x + (a_y·b_y + a_z·b_z); with b = a,
/// |a|² as `squaredNorm()` gives it.
inline float grow_dot3(float ax, float ay, float az, float bx, float by, float bz) { return ax * bx + (ay * by + az * bz); }

#if defined(GESTALT_TARGET_CLONES)
/// Extends a run of region R to the right from column b (pixel index j_b, the run's last pixel
/// taken) while eight pixels at a time fit before `end` (one past the row's last pixel index) and
/// all eight are taken. Returns the number of pixels taken and sets *stopped when a pixel was
/// refused (the run ends there); otherwise fewer than eight pixels remain for the serial test.
__attribute__((target("arch=x86-64-v4"), optimize("fp-contract=off"))) inline std::size_t grow_right_v4(const GrowInput& in, GrowRegion& R,
                                                                                                        std::uint32_t jb, std::uint32_t end,
                                                                                                        bool* stopped) {
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m512i ix = _mm512_setr_epi32(0, 3, 6, 9, 12, 15, 18, 21, 0, 0, 0, 0, 0, 0, 0, 0);
  const __m512i iy = _mm512_setr_epi32(1, 4, 7, 10, 13, 16, 19, 22, 0, 0, 0, 0, 0, 0, 0, 0);
  const __m512i iz = _mm512_setr_epi32(2, 5, 8, 11, 14, 17, 20, 23, 0, 0, 0, 0, 0, 0, 0, 0);
  const __m256 zero = _mm256_setzero_ps(), hundred = _mm256_set1_ps(100.0f), half = _mm256_set1_ps(0.5f);
  const __m256 dfloor = _mm256_set1_ps(in.dist_floor), doff = _mm256_set1_ps(in.dist_offset), dgain = _mm256_set1_ps(in.dist_gain);
  const __m256i lut_max = _mm256_set1_epi32(in.lut_size - 1), izero = _mm256_setzero_si256();
  const __m256i left = _mm256_set1_epi32(in.left_label), one = _mm256_set1_epi32(1);
  const __m256i seven = _mm256_set1_epi32(7);
  // The region's sums in every lane, carried from block to block in registers.
  __m256 bx = _mm256_set1_ps(R.n[0]), by = _mm256_set1_ps(R.n[1]), bz = _mm256_set1_ps(R.n[2]);
  __m256 cx = _mm256_set1_ps(R.p[0]), cy = _mm256_set1_ps(R.p[1]), cz = _mm256_set1_ps(R.p[2]);
  std::size_t taken = 0;
  std::uint32_t j0 = jb + 1;
  *stopped = false;
  while (j0 + 8 <= end) {
    // The eight pixels' labels first: most runs end on a pixel of another region.
    const __m256i lab = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(in.labels + j0));
    const __mmask8 lab_ok = _mm256_cmple_epu32_mask(_mm256_sub_epi32(lab, left), one);
    // Points and normals of the eight, as x, y, z vectors (24 consecutive floats each).
    const float* P = in.points + 3 * std::size_t(j0);
    const float* N = in.normals + 3 * std::size_t(j0);
    const __m512 plo = _mm512_loadu_ps(P), phi = _mm512_castps256_ps512(_mm256_loadu_ps(P + 16));
    const __m512 nlo = _mm512_loadu_ps(N), nhi = _mm512_castps256_ps512(_mm256_loadu_ps(N + 16));
    const __m256 px = _mm512_castps512_ps256(_mm512_permutex2var_ps(plo, ix, phi));
    const __m256 py = _mm512_castps512_ps256(_mm512_permutex2var_ps(plo, iy, phi));
    const __m256 pz = _mm512_castps512_ps256(_mm512_permutex2var_ps(plo, iz, phi));
    const __m256 nx = _mm512_castps512_ps256(_mm512_permutex2var_ps(nlo, ix, nhi));
    const __m256 ny = _mm512_castps512_ps256(_mm512_permutex2var_ps(nlo, iy, nhi));
    const __m256 nz = _mm512_castps512_ps256(_mm512_permutex2var_ps(nlo, iz, nhi));
    // Lane k: the region's sums before pixel k, i.e. after pixels 0..k−1 were added one by one.
    __m256 Sx = bx, Sy = by, Sz = bz, Tx = cx, Ty = cy, Tz = cz;
    for (int i = 0; i < 7; ++i) {
      const __mmask8 after = __mmask8(0xFEu << i);  // lanes k > i
      Sx = _mm256_mask_add_ps(Sx, after, Sx, _mm256_set1_ps(N[3 * i]));
      Sy = _mm256_mask_add_ps(Sy, after, Sy, _mm256_set1_ps(N[3 * i + 1]));
      Sz = _mm256_mask_add_ps(Sz, after, Sz, _mm256_set1_ps(N[3 * i + 2]));
      Tx = _mm256_mask_add_ps(Tx, after, Tx, _mm256_set1_ps(P[3 * i]));
      Ty = _mm256_mask_add_ps(Ty, after, Ty, _mm256_set1_ps(P[3 * i + 1]));
      Tz = _mm256_mask_add_ps(Tz, after, Tz, _mm256_set1_ps(P[3 * i + 2]));
    }
    const __m256 nsq = _mm256_add_ps(_mm256_mul_ps(Sx, Sx), _mm256_add_ps(_mm256_mul_ps(Sy, Sy), _mm256_mul_ps(Sz, Sz)));
    // n_j·nsum > cos γ(z)·|nsum|, as NormalsClusterer's serial test.
    const __m256i li = _mm256_min_epi32(lut_max, _mm256_max_epi32(izero, _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(pz, hundred), half))));
    const __m256 c = _mm256_i32gather_ps(in.cos_lut, li, 4);
    const __m256 dn = _mm256_add_ps(_mm256_mul_ps(nx, Sx), _mm256_add_ps(_mm256_mul_ps(ny, Sy), _mm256_mul_ps(nz, Sz)));
    const __m256 r2 = _mm256_mul_ps(_mm256_mul_ps(c, c), nsq), dn2 = _mm256_mul_ps(dn, dn);
    const __mmask8 c_ge = _mm256_cmp_ps_mask(c, zero, _CMP_GE_OQ), dn_pos = _mm256_cmp_ps_mask(dn, zero, _CMP_GT_OQ);
    const __mmask8 gt = _mm256_cmp_ps_mask(dn2, r2, _CMP_GT_OQ), lt = _mm256_cmp_ps_mask(dn2, r2, _CMP_LT_OQ);
    const __mmask8 angle_ok = __mmask8((c_ge & dn_pos & gt) | (~c_ge & (dn_pos | lt)));
    // |(p_j − psum/t)·nsum| < d(z)·|nsum|, times t.
    const __m256 t = _mm256_cvtepi32_ps(_mm256_add_epi32(_mm256_set1_epi32(int(R.tail)), iota));
    const __m256 d1 = _mm256_add_ps(_mm256_mul_ps(px, Sx), _mm256_add_ps(_mm256_mul_ps(py, Sy), _mm256_mul_ps(pz, Sz)));
    const __m256 d2 = _mm256_add_ps(_mm256_mul_ps(Tx, Sx), _mm256_add_ps(_mm256_mul_ps(Ty, Sy), _mm256_mul_ps(Tz, Sz)));
    const __m256 dist = _mm256_sub_ps(_mm256_mul_ps(t, d1), d2);
    const __m256 dz = _mm256_add_ps(doff, _mm256_mul_ps(dgain, pz));
    const __m256 lim = _mm256_mul_ps(_mm256_mask_blend_ps(_mm256_cmp_ps_mask(dfloor, dz, _CMP_LT_OQ), dfloor, dz), t);
    const __mmask8 far = _mm256_cmp_ps_mask(_mm256_mul_ps(dist, dist), _mm256_mul_ps(_mm256_mul_ps(lim, lim), nsq), _CMP_GE_OQ);
    const unsigned ok = unsigned(lab_ok & angle_ok & ~far) & 0xFFu;
    const unsigned m = unsigned(__builtin_ctz(~ok));  // pixels taken before the first refused (8: all)
    const __mmask8 take = __mmask8((1u << m) - 1u);
    _mm256_mask_storeu_epi32(in.labels + j0, take, _mm256_set1_epi32(R.label));
    _mm256_mask_storeu_epi32(R.queue + R.tail, take, _mm256_add_epi32(_mm256_set1_epi32(int(j0)), iota));
    R.tail += m;
    taken += m;
    if (m < 8) {
      alignas(32) float s[6][8];
      _mm256_store_ps(s[0], Sx), _mm256_store_ps(s[1], Sy), _mm256_store_ps(s[2], Sz);
      _mm256_store_ps(s[3], Tx), _mm256_store_ps(s[4], Ty), _mm256_store_ps(s[5], Tz);
      for (int k = 0; k < 3; ++k) R.n[k] = s[k][m], R.p[k] = s[3 + k][m];
      R.nsq = grow_dot3(R.n[0], R.n[1], R.n[2], R.n[0], R.n[1], R.n[2]);
      *stopped = true;
      return taken;
    }
    // All eight taken: the sums after the eighth, lane 7's plus the eighth pixel's.
    bx = _mm256_add_ps(_mm256_permutexvar_ps(seven, Sx), _mm256_set1_ps(N[21]));
    by = _mm256_add_ps(_mm256_permutexvar_ps(seven, Sy), _mm256_set1_ps(N[22]));
    bz = _mm256_add_ps(_mm256_permutexvar_ps(seven, Sz), _mm256_set1_ps(N[23]));
    cx = _mm256_add_ps(_mm256_permutexvar_ps(seven, Tx), _mm256_set1_ps(P[21]));
    cy = _mm256_add_ps(_mm256_permutexvar_ps(seven, Ty), _mm256_set1_ps(P[22]));
    cz = _mm256_add_ps(_mm256_permutexvar_ps(seven, Tz), _mm256_set1_ps(P[23]));
    j0 += 8;
  }
  R.n[0] = _mm256_cvtss_f32(bx), R.n[1] = _mm256_cvtss_f32(by), R.n[2] = _mm256_cvtss_f32(bz);
  R.p[0] = _mm256_cvtss_f32(cx), R.p[1] = _mm256_cvtss_f32(cy), R.p[2] = _mm256_cvtss_f32(cz);
  R.nsq = grow_dot3(R.n[0], R.n[1], R.n[2], R.n[0], R.n[1], R.n[2]);
  return taken;
}
#endif

}  // namespace gestalt::detail

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
