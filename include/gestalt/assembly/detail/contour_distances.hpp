#pragma once
/// \file contour_distances.hpp
/// Every squared 3D distance between the contour points of two surfaces, sixteen at a time, for
/// the assembly level's candidate pairs (assembly/candidates.hpp): the smallest per point of
/// either contour, and the first point of a contour at a given distance. Each distance is
/// ((dx² + dy²) + dz²) with d the difference of the coordinates, products and sums not
/// contracted into fused multiply-adds, so every clone (AVX-512, AVX2, SSE2) gives the same
/// values bit for bit; a smallest value is exact whatever order the lanes took.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/target_clones.hpp"

// 64-byte vector-extension types are only passed between inline functions of this file, so the
// ABI note GCC and Clang give for them without AVX-512 does not concern users.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

// Without clones (Clang, the sanitizers, a build for AVX2 or later) the kernels are not
// contracted either, so that they give the clones' values under any flags.
#if defined(__clang__)
#define GESTALT_CONTOUR_NO_CONTRACT
#define GESTALT_CONTOUR_NO_CONTRACT_BODY _Pragma("clang fp contract(off)")
#else
#define GESTALT_CONTOUR_NO_CONTRACT __attribute__((optimize("fp-contract=off")))
#define GESTALT_CONTOUR_NO_CONTRACT_BODY
#endif

namespace gestalt::detail {

/// Points taken together: one AVX-512 register of floats.
constexpr std::size_t kContourLanes = 16;

typedef float contour_v16f __attribute__((vector_size(64)));
typedef std::int32_t contour_v16i __attribute__((vector_size(64)));

/// One surface's contour points with their coordinates apart (x, y, z each an array), so that
/// sixteen consecutive points fill a vector. The arrays hold `padded` entries, n rounded up to
/// kContourLanes, the entries past n at +∞: their distance to any finite point is +∞ (or NaN, if
/// a coordinate were infinite), which no smallest distance takes and no finite distance equals.
struct ContourColumns {
  const float* x = nullptr;  ///< the points' x (metres), padded
  const float* y = nullptr;  ///< their y
  const float* z = nullptr;  ///< their z
  std::size_t n = 0;         ///< the points
  std::size_t padded = 0;    ///< n rounded up to kContourLanes
};

/// Columns of several point sets in one allocation: set k's columns start at begin[k].
struct ContourColumnStore {
  std::vector<float> x, y, z;
  std::vector<std::size_t> begin, count;

  /// Empties the store.
  void clear() {
    x.clear();
    y.clear();
    z.clear();
    begin.clear();
    count.clear();
  }
  /// Appends a set of n points, point i at get(i) (anything with x(), y(), z() as floats); returns
  /// its index.
  template <class Get>
  std::size_t add(std::size_t n, Get&& get) {
    const std::size_t at = x.size(), padded = (n + kContourLanes - 1) / kContourLanes * kContourLanes;
    constexpr float far = std::numeric_limits<float>::infinity();
    x.resize(at + padded, far);
    y.resize(at + padded, far);
    z.resize(at + padded, far);
    for (std::size_t i = 0; i < n; ++i) {
      const auto& p = get(i);
      x[at + i] = p.x();
      y[at + i] = p.y();
      z[at + i] = p.z();
    }
    begin.push_back(at);
    count.push_back(n);
    return begin.size() - 1;
  }
  /// Appends the points index[0, n) of p as a set; returns its index.
  std::size_t add_points(const ContourColumns& p, const std::uint32_t* index, std::size_t n) {
    return add(n, [&](std::size_t i) { return Eigen::Vector3f(p.x[index[i]], p.y[index[i]], p.z[index[i]]); });
  }
  /// Set k's columns (valid until the next add()).
  ContourColumns columns(std::size_t k) const {
    const std::size_t at = begin[k], n = count[k];
    return {x.data() + at, y.data() + at, z.data() + at, n, (n + kContourLanes - 1) / kContourLanes * kContourLanes};
  }
};

/// d = the squared distance of (ax, ay, az) to the sixteen points (bx, by, bz)[0, 16). (Vectors
/// pass by reference: a 64-byte vector returned by value has an ABI that differs with AVX-512.)
inline __attribute__((always_inline)) void contour_d2_lanes(float ax, float ay, float az, const float* bx, const float* by, const float* bz,
                                                            contour_v16f& d) {
  GESTALT_CONTOUR_NO_CONTRACT_BODY
  contour_v16f x, y, z;
  std::memcpy(&x, bx, sizeof x);
  std::memcpy(&y, by, sizeof y);
  std::memcpy(&z, bz, sizeof z);
  const contour_v16f dx = ax - x, dy = ay - y, dz = az - z;
  d = dx * dx + dy * dy + dz * dz;
}

/// m = the smaller of d and m per lane (exact; a NaN lane of d keeps m's).
inline __attribute__((always_inline)) void contour_min_lanes(const contour_v16f& d, contour_v16f& m) { m = d < m ? d : m; }

/// The smallest of sixteen lanes.
inline __attribute__((always_inline)) float contour_min_of(const contour_v16f& v) {
  float m = v[0];
  for (int l = 1; l < 16; ++l) m = v[l] < m ? v[l] : m;
  return m;
}

/// For rows [i0, i1) of a: row_min[i] = the smallest squared distance of point i of a to b; and
/// col_min[j] = min(col_min[j], the smallest squared distance of point j of b to those rows) for
/// j < b.padded (the caller sets col_min to +∞ before the first rows). b.n > 0. Four rows share
/// each load of b's points.
inline __attribute__((always_inline)) void contour_minima_impl(const ContourColumns& a, std::size_t i0, std::size_t i1, const ContourColumns& b,
                                                               float* __restrict row_min, float* __restrict col_min) {
  constexpr float inf = std::numeric_limits<float>::infinity();
  const contour_v16f none = contour_v16f{} + inf;
  const float* const __restrict bx = b.x, * const __restrict by = b.y, * const __restrict bz = b.z;
  const std::size_t nb = b.padded;
  std::size_t i = i0;
  for (; i + 4 <= i1; i += 4) {
    const float x0 = a.x[i], x1 = a.x[i + 1], x2 = a.x[i + 2], x3 = a.x[i + 3];
    const float y0 = a.y[i], y1 = a.y[i + 1], y2 = a.y[i + 2], y3 = a.y[i + 3];
    const float z0 = a.z[i], z1 = a.z[i + 1], z2 = a.z[i + 2], z3 = a.z[i + 3];
    contour_v16f r0 = none, r1 = none, r2 = none, r3 = none;
    for (std::size_t j = 0; j < nb; j += kContourLanes) {
      contour_v16f d0, d1, d2, d3, c;
      contour_d2_lanes(x0, y0, z0, bx + j, by + j, bz + j, d0);
      contour_d2_lanes(x1, y1, z1, bx + j, by + j, bz + j, d1);
      contour_d2_lanes(x2, y2, z2, bx + j, by + j, bz + j, d2);
      contour_d2_lanes(x3, y3, z3, bx + j, by + j, bz + j, d3);
      contour_min_lanes(d0, r0);
      contour_min_lanes(d1, r1);
      contour_min_lanes(d2, r2);
      contour_min_lanes(d3, r3);
      contour_min_lanes(d1, d0);  // d0: the smallest of the four rows
      contour_min_lanes(d3, d2);
      contour_min_lanes(d2, d0);
      std::memcpy(&c, col_min + j, sizeof c);
      contour_min_lanes(d0, c);
      std::memcpy(col_min + j, &c, sizeof c);
    }
    row_min[i] = contour_min_of(r0);
    row_min[i + 1] = contour_min_of(r1);
    row_min[i + 2] = contour_min_of(r2);
    row_min[i + 3] = contour_min_of(r3);
  }
  for (; i < i1; ++i) {
    const float x0 = a.x[i], y0 = a.y[i], z0 = a.z[i];
    contour_v16f r = none;
    for (std::size_t j = 0; j < nb; j += kContourLanes) {
      contour_v16f d, c;
      contour_d2_lanes(x0, y0, z0, bx + j, by + j, bz + j, d);
      contour_min_lanes(d, r);
      std::memcpy(&c, col_min + j, sizeof c);
      contour_min_lanes(d, c);
      std::memcpy(col_min + j, &c, sizeof c);
    }
    row_min[i] = contour_min_of(r);
  }
}

/// The first point of b (index below b.n) whose squared distance to (ax, ay, az) is d2, or b.n
/// if none is.
inline __attribute__((always_inline)) std::size_t contour_first_at_impl(float ax, float ay, float az, const ContourColumns& b, float d2) {
  for (std::size_t j = 0; j < b.padded; j += kContourLanes) {
    contour_v16f d;
    contour_d2_lanes(ax, ay, az, b.x + j, b.y + j, b.z + j, d);
    const contour_v16i eq = d == d2;
    std::uint64_t w[8];
    std::memcpy(w, &eq, sizeof w);
    if ((w[0] | w[1] | w[2] | w[3] | w[4] | w[5] | w[6] | w[7]) == 0) continue;
    for (std::size_t l = 0; l < kContourLanes; ++l)
      if (eq[l] != 0) return j + l < b.n ? j + l : b.n;
  }
  return b.n;
}

/// The first of the points of b (b.n > 0) nearest to (ax, ay, az), and its squared distance: what
/// contour_first_at finds for the smallest distance that contour_minima gave. A build whose own
/// flags contract the distance differently in the two places would miss it there; this finds
/// the nearest again in one pass.
GESTALT_CONTOUR_NO_CONTRACT inline std::pair<std::size_t, float> contour_nearest(float ax, float ay, float az, const ContourColumns& b) {
  std::size_t best = 0;
  float m = std::numeric_limits<float>::infinity();
  for (std::size_t j = 0; j < b.padded; j += kContourLanes) {
    contour_v16f d;
    contour_d2_lanes(ax, ay, az, b.x + j, b.y + j, b.z + j, d);
    for (std::size_t l = 0; l < kContourLanes && j + l < b.n; ++l)
      if (d[l] < m) {
        m = d[l];
        best = j + l;
      }
  }
  return {best, m};
}

/// The points of p whose squared distance to the box [lo, hi] (a lower bound of their
/// squared distance to anything in it) is below r2: their indices, ascending, into `out` (room
/// for p.padded); returns how many. Each bound is (gx² + gy²) + gz², g the gap along an axis.
inline __attribute__((always_inline)) std::size_t contour_near_box_impl(const ContourColumns& p, const float* lo, const float* hi, float r2,
                                                                        std::uint32_t* __restrict out) {
  GESTALT_CONTOUR_NO_CONTRACT_BODY
  std::size_t k = 0;
  const contour_v16f zero{};
  for (std::size_t j = 0; j < p.padded; j += kContourLanes) {
    contour_v16f x, y, z;
    std::memcpy(&x, p.x + j, sizeof x);
    std::memcpy(&y, p.y + j, sizeof y);
    std::memcpy(&z, p.z + j, sizeof z);
    contour_v16f gx = lo[0] - x, gy = lo[1] - y, gz = lo[2] - z;
    const contour_v16f ux = x - hi[0], uy = y - hi[1], uz = z - hi[2];
    gx = gx < ux ? ux : gx;
    gy = gy < uy ? uy : gy;
    gz = gz < uz ? uz : gz;
    gx = gx < zero ? zero : gx;
    gy = gy < zero ? zero : gy;
    gz = gz < zero ? zero : gz;
    const contour_v16i in = gx * gx + gy * gy + gz * gz < r2;
    std::int32_t m[16];
    std::memcpy(m, &in, sizeof m);
    for (std::size_t l = 0; l < kContourLanes; ++l) {
      out[k] = std::uint32_t(j + l);
      k += std::size_t(m[l] & 1);
    }
  }
  return k;
}

#if defined(GESTALT_TARGET_CLONES)
/// contour_minima_impl with AVX-512 or AVX2 where the CPU has them; the same values.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline void contour_minima(
    const ContourColumns& a, std::size_t i0, std::size_t i1, const ContourColumns& b, float* row_min, float* col_min) {
  contour_minima_impl(a, i0, i1, b, row_min, col_min);
}
/// contour_near_box_impl with AVX-512 or AVX2 where the CPU has them; the same points.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline std::size_t contour_near_box(
    const ContourColumns& p, const float* lo, const float* hi, float r2, std::uint32_t* out) {
  return contour_near_box_impl(p, lo, hi, r2, out);
}
/// contour_first_at_impl with AVX-512 or AVX2 where the CPU has them; the same point.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline std::size_t contour_first_at(
    float ax, float ay, float az, const ContourColumns& b, float d2) {
  return contour_first_at_impl(ax, ay, az, b, d2);
}
#else
/// contour_minima_impl, built for the compiler's target.
GESTALT_CONTOUR_NO_CONTRACT inline void contour_minima(const ContourColumns& a, std::size_t i0, std::size_t i1, const ContourColumns& b,
                                                       float* row_min, float* col_min) {
  contour_minima_impl(a, i0, i1, b, row_min, col_min);
}
/// contour_near_box_impl, built for the compiler's target.
GESTALT_CONTOUR_NO_CONTRACT inline std::size_t contour_near_box(const ContourColumns& p, const float* lo, const float* hi, float r2,
                                                                std::uint32_t* out) {
  return contour_near_box_impl(p, lo, hi, r2, out);
}
/// contour_first_at_impl, built for the compiler's target.
GESTALT_CONTOUR_NO_CONTRACT inline std::size_t contour_first_at(float ax, float ay, float az, const ContourColumns& b, float d2) {
  return contour_first_at_impl(ax, ay, az, b, d2);
}
#endif

}  // namespace gestalt::detail

#undef GESTALT_CONTOUR_NO_CONTRACT
#undef GESTALT_CONTOUR_NO_CONTRACT_BODY

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
