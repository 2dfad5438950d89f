#pragma once
/// \file run_moments.hpp
/// The sums finalize_patch_map takes over one run of a patch's pixels along a row: the points'
/// offsets from the patch's reference point, their second moments, and the valid normals. The
/// portable form sums in pairs of doubles; on AVX-512 (x86-64-v4) eight of the nine point sums
/// are one vector. Both give every sum the same operations in the same order as one double (or
/// float) each would, uncontracted, so they agree bit for bit.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include <Eigen/Core>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "gestalt/signal/detail/normals_dispatch.hpp"
#include "gestalt/core/target_clones.hpp"

#if defined(__GNUC__)
// 64-byte vector types are only passed between inline functions of this file, so the ABI note
// GCC gives for them without AVX-512 does not concern users.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
// GCC 12 flags the intrinsics' own undefined vectors (_mm512_undefined_pd) as maybe uninitialized.
#if !defined(__clang__)  // a GCC warning Clang does not know
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#endif

namespace gestalt::detail {

/// What run_moments sums over a run: with d = p − r per point, d[0..2] = Σ d, m = Σ of the
/// products (xx, xy, xz, yy, yz, zz), n = Σ of the valid normals (float, as the plain sum).
struct RunMoments {
  double d[3];
  double m[6];
  float n[3];
};

/// run_moments in pairs of doubles: (x, y), (xx, xy), (xz, yz), (yy, zz), and z alone.
/// p: the run's first point (three floats), `step` bytes between points; normals / valid: the
/// run's first normal and its flag (valid null: no normals).
inline void run_moments_pairs(const unsigned char* p, std::ptrdiff_t step, const Eigen::Vector3f* normals, const std::uint8_t* valid, int len,
                              const double r[3], RunMoments& out) {
  typedef double v2d __attribute__((vector_size(16)));
  typedef float v2f __attribute__((vector_size(8)));
  const v2d r01 = {r[0], r[1]};
  v2d p01 = {0, 0}, xx_xy = {0, 0}, xz_yz = {0, 0}, yy_zz = {0, 0};
  double pz = 0;
  float nx = 0, ny = 0, nz = 0;
  for (int x = 0; x < len; ++x, p += step) {
    v2f q;
    std::memcpy(&q, p, sizeof q);
    float z;
    std::memcpy(&z, p + 2 * sizeof(float), sizeof z);
    const v2d d01 = __builtin_convertvector(q, v2d) - r01;  // (dx, dy)
    const double dz = double(z) - r[2];
    p01 += d01;
    pz += dz;
    const v2d dxx = {d01[0], d01[0]}, dzz = {dz, dz}, dyz = {d01[1], dz};
    xx_xy += dxx * d01;
    xz_yz += d01 * dzz;
    yy_zz += dyz * dyz;
    if (valid && valid[x]) {
      nx += normals[x].x();
      ny += normals[x].y();
      nz += normals[x].z();
    }
  }
  out.d[0] = p01[0], out.d[1] = p01[1], out.d[2] = pz;
  out.m[0] = xx_xy[0], out.m[1] = xx_xy[1], out.m[2] = xz_yz[0];
  out.m[3] = yy_zz[0], out.m[4] = xz_yz[1], out.m[5] = yy_zz[1];
  out.n[0] = nx, out.n[1] = ny, out.n[2] = nz;
}

#if defined(GESTALT_TARGET_CLONES)
/// run_moments with AVX-512: (dx, dy, dz, xx, xy, xz, yy, yz) as one vector of eight doubles,
/// each pixel adding (1, 1, 1, dx, dx, dx, dy, dy) · (dx, dy, dz, dx, dy, dz, dy, dz), and zz
/// alone (1·d is d exactly).
__attribute__((target("arch=x86-64-v4"), optimize("fp-contract=off"))) inline void run_moments_v4(const unsigned char* p, std::ptrdiff_t step,
                                                                                                  const Eigen::Vector3f* normals,
                                                                                                  const std::uint8_t* valid, int len,
                                                                                                  const double r[3], RunMoments& out) {
  const __m256d r4 = _mm256_setr_pd(r[0], r[1], r[2], 0.0);
  const __m512d ones = _mm512_set1_pd(1.0);
  // Lanes of (d, ones) and of d for the two factors.
  const __m512i ia = _mm512_setr_epi64(8, 8, 8, 0, 0, 0, 1, 1), ib = _mm512_setr_epi64(0, 1, 2, 0, 1, 2, 1, 2);
  __m512d acc = _mm512_setzero_pd();
  __m128d zz = _mm_setzero_pd();
  __m128 nacc = _mm_setzero_ps();
  // Three floats as (x, y, z, 0): eight bytes and four, never past the third float.
  auto load3 = [](const void* q) {
    const __m128 xy = _mm_castpd_ps(_mm_load_sd(static_cast<const double*>(q)));
    return _mm_insert_ps(xy, _mm_load_ss(static_cast<const float*>(q) + 2), 0x20);
  };
  for (int x = 0; x < len; ++x, p += step) {
    const __m256d d = _mm256_sub_pd(_mm256_cvtps_pd(load3(p)), r4);  // (dx, dy, dz, 0)
    const __m512d d8 = _mm512_castpd256_pd512(d);
    const __m512d a = _mm512_permutex2var_pd(d8, ia, ones), b = _mm512_permutexvar_pd(ib, d8);
    acc = _mm512_add_pd(acc, _mm512_mul_pd(a, b));
    const __m128d dz = _mm256_extractf128_pd(d, 1);
    zz = _mm_add_sd(zz, _mm_mul_sd(dz, dz));
    if (valid && valid[x]) nacc = _mm_add_ps(nacc, load3(normals[x].data()));
  }
  alignas(64) double a8[8];
  _mm512_store_pd(a8, acc);
  alignas(16) float n4[4];
  _mm_store_ps(n4, nacc);
  for (int k = 0; k < 3; ++k) out.d[k] = a8[k];
  for (int k = 0; k < 5; ++k) out.m[k] = a8[3 + k];
  out.m[5] = _mm_cvtsd_f64(zz);
  for (int k = 0; k < 3; ++k) out.n[k] = n4[k];
}
#endif

/// The sums of one run (see RunMoments), by the fastest form this CPU runs.
inline void run_moments(const unsigned char* p, std::ptrdiff_t step, const Eigen::Vector3f* normals, const std::uint8_t* valid, int len,
                        const double r[3], RunMoments& out) {
#if defined(GESTALT_TARGET_CLONES)
  if (cpu_has_x86_64_v4()) return run_moments_v4(p, step, normals, valid, len, r, out);
#endif
  run_moments_pairs(p, step, normals, valid, len, r, out);
}

}  // namespace gestalt::detail

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
