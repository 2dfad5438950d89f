#pragma once
/// \file label_rows.hpp
/// Where a label image changes, a row segment at a time: the kernel behind the scans over patch
/// labels (border pairs, runs of equal labels). Most pixels lie inside a patch, so a scan first
/// marks, in a loop the compiler vectorises, the few pixels whose label differs from their right
/// or lower neighbour, and then visits only those. Integer compares only: every clone gives the
/// same marks.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "gestalt/core/target_clones.hpp"

namespace gestalt::detail {

/// Pixels per segment of a row that label_changes marks at once (its marks fit on the stack).
constexpr int kLabelSegment = 512;

/// out[k] = 1 where pixel u0 + k (k < n) of the row `cur` (W labels) differs from its right
/// neighbour (none past the row's end) or, when `below` is given, from the pixel below; else 0.
inline __attribute__((always_inline)) void label_changes_impl(const std::int32_t* cur, const std::int32_t* below, int W, int u0, int n,
                                                              std::uint8_t* out) {
  // The last pixel of the row has no right neighbour: the plain loop stops before it.
  const int m = u0 + n == W ? n - 1 : n;
  const std::int32_t* const c = cur + u0;
  if (below) {
    const std::int32_t* const b = below + u0;
    for (int k = 0; k < m; ++k) out[k] = std::uint8_t((c[k] != c[k + 1]) | (c[k] != b[k]));
    if (m < n) out[m] = std::uint8_t(c[m] != b[m]);
  } else {
    for (int k = 0; k < m; ++k) out[k] = std::uint8_t(c[k] != c[k + 1]);
    if (m < n) out[m] = 0;
  }
}
#if defined(GESTALT_TARGET_CLONES)
/// label_changes_impl with AVX-512 or AVX2 where the CPU has them (the same marks).
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) inline void label_changes(const std::int32_t* cur,
                                                                                                        const std::int32_t* below, int W, int u0,
                                                                                                        int n, std::uint8_t* out) {
  label_changes_impl(cur, below, W, u0, n, out);
}
#else
/// label_changes_impl, built for the compiler's target.
inline void label_changes(const std::int32_t* cur, const std::int32_t* below, int W, int u0, int n, std::uint8_t* out) {
  label_changes_impl(cur, below, W, u0, n, out);
}
#endif

/// out[u] = 1 for the pixels u in [1, W − 1) of row `cur` that are one pixel wide inside their
/// label, horizontally (both side neighbours differ) or vertically (the pixels of rows `up` and
/// `down` differ); the thin clean-up's candidates.
inline __attribute__((always_inline)) void thin_marks_impl(const std::int32_t* cur, const std::int32_t* up, const std::int32_t* down, int W,
                                                           std::uint8_t* out) {
  for (int u = 1; u + 1 < W; ++u) {
    const std::int32_t a = cur[u];
    out[u] = std::uint8_t(((cur[u - 1] != a) & (cur[u + 1] != a)) | ((up[u] != a) & (down[u] != a)));
  }
}
#if defined(GESTALT_TARGET_CLONES)
/// thin_marks_impl with AVX-512 or AVX2 where the CPU has them (the same marks).
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) inline void thin_marks(const std::int32_t* cur, const std::int32_t* up,
                                                                                                     const std::int32_t* down, int W,
                                                                                                     std::uint8_t* out) {
  thin_marks_impl(cur, up, down, W, out);
}
#else
/// thin_marks_impl, built for the compiler's target.
inline void thin_marks(const std::int32_t* cur, const std::int32_t* up, const std::int32_t* down, int W, std::uint8_t* out) {
  thin_marks_impl(cur, up, down, W, out);
}
#endif

/// out[k] = 1 where pixel u0 + k (k < n) of the row `cur` (W labels) has a label >= 0 and a
/// 4-neighbour of another label or outside the image (rows `up` and `down` null at the image's
/// top and bottom); else 0. The contour pixels of every label at once.
inline __attribute__((always_inline)) void contour_marks_impl(const std::int32_t* cur, const std::int32_t* up, const std::int32_t* down, int W,
                                                              int u0, int n, std::uint8_t* out) {
  if (!up || !down) {
    for (int k = 0; k < n; ++k) out[k] = std::uint8_t(cur[u0 + k] >= 0);
    return;
  }
  // The row's first and last pixels have a neighbour outside; the others are tested in a loop
  // without branches.
  const int kb = u0 == 0 ? 1 : 0, ke = u0 + n == W ? n - 1 : n;
  if (kb == 1 && n > 0) out[0] = std::uint8_t(cur[0] >= 0);
  if (ke == n - 1 && ke >= kb) out[n - 1] = std::uint8_t(cur[W - 1] >= 0);
  for (int k = kb; k < ke; ++k) {
    const int u = u0 + k;
    const std::int32_t a = cur[u];
    out[k] = std::uint8_t((a >= 0) & ((cur[u - 1] != a) | (cur[u + 1] != a) | (up[u] != a) | (down[u] != a)));
  }
}
#if defined(GESTALT_TARGET_CLONES)
/// contour_marks_impl with AVX-512 or AVX2 where the CPU has them (the same marks).
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) inline void contour_marks(const std::int32_t* cur,
                                                                                                        const std::int32_t* up,
                                                                                                        const std::int32_t* down, int W, int u0,
                                                                                                        int n, std::uint8_t* out) {
  contour_marks_impl(cur, up, down, W, u0, n, out);
}
#else
/// contour_marks_impl, built for the compiler's target.
inline void contour_marks(const std::int32_t* cur, const std::int32_t* up, const std::int32_t* down, int W, int u0, int n, std::uint8_t* out) {
  contour_marks_impl(cur, up, down, W, u0, n, out);
}
#endif

/// The first i in [s, n) with labels[i] < t, or n: a scan that skips sixteen labels at a time.
inline __attribute__((always_inline)) std::size_t first_label_below_impl(const std::int32_t* labels, std::size_t s, std::size_t n, std::int32_t t) {
  for (; s + 16 <= n; s += 16) {
    int any = 0;
    for (std::size_t k = 0; k < 16; ++k) any |= labels[s + k] < t;
    if (any) break;
  }
  for (; s < n; ++s)
    if (labels[s] < t) return s;
  return n;
}
#if defined(GESTALT_TARGET_CLONES)
/// first_label_below_impl with AVX-512 or AVX2 where the CPU has them (the same index).
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) inline std::size_t first_label_below(const std::int32_t* labels,
                                                                                                                   std::size_t s, std::size_t n,
                                                                                                                   std::int32_t t) {
  return first_label_below_impl(labels, s, n, t);
}
#else
/// first_label_below_impl, built for the compiler's target.
inline std::size_t first_label_below(const std::int32_t* labels, std::size_t s, std::size_t n, std::int32_t t) {
  return first_label_below_impl(labels, s, n, t);
}
#endif

/// Calls fn(k) for every k < n with marks[k] != 0, in increasing k; eight marks at a time are
/// skipped while they are all zero.
template <class Fn>
inline void for_each_mark(const std::uint8_t* marks, int n, Fn&& fn) {
  int k = 0;
#if defined(__GNUC__) && defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  for (; k + 8 <= n; k += 8) {
    std::uint64_t w;
    std::memcpy(&w, marks + k, sizeof w);
    while (w != 0) {
      // Little-endian: the lowest set byte is the first mark.
      const int t = __builtin_ctzll(w) >> 3;
      fn(k + t);
      w &= ~(std::uint64_t(0xff) << (8 * t));
    }
  }
#endif
  for (; k < n; ++k)
    if (marks[k]) fn(k);
}

}  // namespace gestalt::detail
