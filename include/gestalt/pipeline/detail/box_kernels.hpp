#pragma once
/// \file box_kernels.hpp
/// The two passes of ObjectBoxes (pipeline/object_boxes.hpp) over a chunk of an object's points,
/// eight points at a time in vectors of eight doubles: one AVX-512 register in the x86-64-v4
/// clone where the CPU has it, two AVX2 or four SSE2 halves elsewhere. Each lane sums its own
/// points and the lanes are joined in a fixed order; not contracted into fused multiply-adds, so
/// every clone gives the baseline's sums bit for bit.
#include <cstddef>
#include <cstring>

#include "gestalt/core/target_clones.hpp"

// 64-byte vector-extension types are only passed between inline functions of this file, so the
// ABI note GCC and Clang give for them without AVX-512 does not concern users.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace gestalt::detail {

typedef double box_v8d __attribute__((vector_size(64)));
typedef float box_v8f __attribute__((vector_size(32)));

/// Eight floats from p, as doubles (exact), into out.
inline __attribute__((always_inline)) void box_load(const float* p, box_v8d& out) {
  box_v8f v;
  std::memcpy(&v, p, sizeof v);
  out = __builtin_convertvector(v, box_v8d);
}

/// The eight lanes of v added pairwise, in a fixed order.
inline __attribute__((always_inline)) double box_lanes_sum(const box_v8d& v) {
  return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
}

/// out[0..9): Σd_x, Σd_y, Σd_z, Σd_x², Σd_x d_y, Σd_x d_z, Σd_y², Σd_y d_z, Σd_z² over the n
/// points (n a multiple of 8), d = p − r.
inline __attribute__((always_inline)) void box_moments_impl(const float* x, const float* y, const float* z, std::size_t n, const double* r,
                                                            double* out) {
  box_v8d s[9] = {};
  for (std::size_t i = 0; i < n; i += 8) {
    box_v8d dx, dy, dz;
    box_load(x + i, dx), box_load(y + i, dy), box_load(z + i, dz);
    dx -= r[0], dy -= r[1], dz -= r[2];
    s[0] += dx, s[1] += dy, s[2] += dz;
    s[3] += dx * dx, s[4] += dx * dy, s[5] += dx * dz, s[6] += dy * dy, s[7] += dy * dz, s[8] += dz * dz;
  }
  for (int k = 0; k < 9; ++k) out[k] = box_lanes_sum(s[k]);
}

/// lo[j], hi[j]: the least and greatest of a_j·(p − m) over the n points (n a multiple of 8),
/// a_j = (at[3j], at[3j + 1], at[3j + 2]).
inline __attribute__((always_inline)) void box_extents_impl(const float* x, const float* y, const float* z, std::size_t n, const double* m,
                                                            const double* at, double* lo, double* hi) {
  box_v8d l[3], h[3];
  for (int j = 0; j < 3; ++j) l[j] = box_v8d{} + 1e30, h[j] = box_v8d{} - 1e30;
  for (std::size_t i = 0; i < n; i += 8) {
    box_v8d dx, dy, dz;
    box_load(x + i, dx), box_load(y + i, dy), box_load(z + i, dz);
    dx -= m[0], dy -= m[1], dz -= m[2];
    for (int j = 0; j < 3; ++j) {
      const box_v8d q = (at[3 * j] * dx + at[3 * j + 1] * dy) + at[3 * j + 2] * dz;
      l[j] = q < l[j] ? q : l[j];
      h[j] = q > h[j] ? q : h[j];
    }
  }
  for (int j = 0; j < 3; ++j) {
    lo[j] = l[j][0], hi[j] = h[j][0];
    for (int k = 1; k < 8; ++k) {
      lo[j] = l[j][k] < lo[j] ? l[j][k] : lo[j];
      hi[j] = h[j][k] > hi[j] ? h[j][k] : hi[j];
    }
  }
}

#if defined(GESTALT_TARGET_CLONES)
/// box_moments_impl with AVX-512 or AVX2 where the CPU has them.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline void box_moments(
    const float* x, const float* y, const float* z, std::size_t n, const double* r, double* out) {
  box_moments_impl(x, y, z, n, r, out);
}
/// box_extents_impl with AVX-512 or AVX2 where the CPU has them.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline void box_extents(
    const float* x, const float* y, const float* z, std::size_t n, const double* m, const double* at, double* lo, double* hi) {
  box_extents_impl(x, y, z, n, m, at, lo, hi);
}
#else
/// box_moments_impl, built for the compiler's target.
inline void box_moments(const float* x, const float* y, const float* z, std::size_t n, const double* r, double* out) {
  box_moments_impl(x, y, z, n, r, out);
}
/// box_extents_impl, built for the compiler's target.
inline void box_extents(const float* x, const float* y, const float* z, std::size_t n, const double* m, const double* at, double* lo, double* hi) {
  box_extents_impl(x, y, z, n, m, at, lo, hi);
}
#endif

}  // namespace gestalt::detail

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
