#pragma once
/// \file gap_samples.hpp
/// The pixels along a 3D gap between two contour points (assembly/relations.hpp, GapOcclusion),
/// eight steps at a time: each step's point A + (t / steps)(B − A), its projection and its pixel
/// rounded as std::lround rounds, in vectors of four doubles (one AVX2 register in the x86-64-v3
/// clone where the CPU has AVX2, two SSE2 halves on the baseline). Not contracted into fused
/// multiply-adds, and divisions are IEEE's, so every clone gives the scalar code's pixels and depths.
#include <cstring>

#include "gestalt/core/intrinsics.hpp"
#include "gestalt/core/target_clones.hpp"

// 32-byte vector-extension types are only passed between inline functions of this file, so the
// ABI note GCC and Clang give for them without AVX does not concern users.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace gestalt::detail {

/// Steps computed together.
constexpr int kGapBatch = 8;

typedef double gap_v4d __attribute__((vector_size(32)));
typedef long long gap_v4l __attribute__((vector_size(32)));
typedef int gap_v4i __attribute__((vector_size(16)));

/// Four doubles rounded as lround_inline rounds them (half away from zero), −1 where one is not
/// below 2^30 in magnitude.
inline __attribute__((always_inline)) gap_v4i gap_round(const gap_v4d& x) {
  const gap_v4d none = {-1.0, -1.0, -1.0, -1.0};
  const gap_v4l inside = (x < 1073741824.0) & (x > -1073741824.0);
  const gap_v4d y = inside ? x : none;
  const gap_v4i t = __builtin_convertvector(y, gap_v4i);                                                              // towards zero
  const gap_v4d f = y - __builtin_convertvector(t, gap_v4d);                                                          // exact
  const gap_v4i up = __builtin_convertvector(f >= 0.5, gap_v4i), down = __builtin_convertvector(f <= -0.5, gap_v4i);  // −1 where true
  return t - up + down;
}

/// For t = t0 … t0 + kGapBatch − 1: z[l] the depth of X = A + w (B − A), w = t / steps (metres),
/// and (u[l], v[l]) the pixel of X: K.project(X) rounded half away from zero, or −1 where a
/// coordinate is not below 2^30 in magnitude (no image is that large). a and d hold A and B − A.
inline __attribute__((always_inline)) void gap_samples_impl(const double* a, const double* d, int steps, int t0, const Intrinsics& K, int* u, int* v,
                                                            double* z) {
  const double ns = steps;
  for (int h = 0; h < kGapBatch; h += 4) {
    const double b = double(t0 + h);
    const gap_v4d w = gap_v4d{b, b + 1, b + 2, b + 3} / ns;
    const gap_v4d x = a[0] + w * d[0], y = a[1] + w * d[1], zz = a[2] + w * d[2];
    const gap_v4i pu = gap_round(K.fx * x / zz + K.cx), pv = gap_round(K.fy * y / zz + K.cy);
    std::memcpy(u + h, &pu, sizeof pu);
    std::memcpy(v + h, &pv, sizeof pv);
    std::memcpy(z + h, &zz, sizeof zz);
  }
}

#if defined(GESTALT_TARGET_CLONES)
/// gap_samples_impl with AVX2 where the CPU has it.
__attribute__((target_clones("arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline void gap_samples(const double* a, const double* d,
                                                                                                                 int steps, int t0,
                                                                                                                 const Intrinsics& K, int* u, int* v,
                                                                                                                 double* z) {
  gap_samples_impl(a, d, steps, t0, K, u, v, z);
}
#else
/// gap_samples_impl, built for the compiler's target.
inline void gap_samples(const double* a, const double* d, int steps, int t0, const Intrinsics& K, int* u, int* v, double* z) {
  gap_samples_impl(a, d, steps, t0, K, u, v, z);
}
#endif

}  // namespace gestalt::detail

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
