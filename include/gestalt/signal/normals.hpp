#pragma once
/// \file normals.hpp
/// Depth-adaptive surface normals on an organized frame (Richtsfeld's thesis §4.5.1).
///
/// For every valid pixel p the kernel radius kr(z) is 3 px for z < 2.0 m, 4 for 2.0–2.5, 5 for
/// 2.5–3.0, 6 for 3.0–3.5 and 7 beyond. A neighbour q in the (2kr+1)² window counts only when
/// ‖p − q‖ < κ·r·z_q, with r = max(|Δu|, |Δv|) its ring index and κ = 0.005125. The normal is the
/// eigenvector of the smallest eigenvalue of the inliers' covariance (closed form), oriented
/// towards the camera; curvature = λ0 / (λ0 + λ1 + λ2). Fewer than 4 inliers (p included) → invalid.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <thread>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/signal/detail/eigen3.hpp"

// 32-byte vector-extension types are only passed between inline functions of this file, so the
// ABI note GCC gives for them without AVX does not concern users.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace gestalt {

/// Normal estimator with the depth-adaptive kernel and inlier distance of §4.5.1.
struct DepthAdaptiveNormals {
  struct Params {
    double kappa = 0.005125;  ///< inlier distance factor: ‖p − q‖ < κ·r·z_q (metres per pixel ring per metre)
    /// Depth limits (metres) above which the kernel radius grows by one pixel, from 3 px.
    std::array<float, 4> radius_steps{2.0f, 2.5f, 3.0f, 3.5f};
    int base_radius = 3;  ///< kernel radius below radius_steps[0]
    int min_inliers = 4;  ///< fewer inliers (centre included) → invalid normal
    int threads = 1;      ///< worker threads; 0 = hardware concurrency. Output is bit-identical for any value.
  };
  Params params;

  /// Kernel radius in pixels for a point at depth z (metres).
  int radius_for_depth(float z) const noexcept {
    int r = params.base_radius;
    for (float s : params.radius_steps) r += z >= s ? 1 : 0;
    return r;
  }

  /// Computes normals of every valid pixel of f into out (buffers reused across calls).
  void compute(const RgbdFrame& f, NormalMap& out) const {
    detail::require(params.kappa > 0 && std::isfinite(params.kappa), "DepthAdaptiveNormals::Params::kappa must be finite and > 0");
    detail::require(params.base_radius >= 1 && params.base_radius <= 16, "DepthAdaptiveNormals::Params::base_radius must be in [1, 16]");
    detail::require(params.min_inliers >= 3, "DepthAdaptiveNormals::Params::min_inliers must be >= 3");
    detail::require(params.threads >= 0, "DepthAdaptiveNormals::Params::threads must be >= 0");
    const int W = f.width(), H = f.height();
    out.resize(W, H);
    const int P = max_radius();
    // One buffer, the four planes interleaved by rows (row y of plane c at (4·y + c)·PW): the
    // four loads of a neighbour are PW floats apart, never 4 KiB apart as separate allocations of
    // equal size would be (which makes them compete for the same L1 sets).
    const std::size_t PW = padded_width(W);
    const std::size_t RS = 4 * PW;
    out.scratch.assign(RS * std::size_t(H + 2 * P), 0.0f);
    // Planes x, y, z and k2 = (κ·z)². Invalid points have k2 = −1 and the border k2 = 0, so the
    // inlier test d² < r²·k2 fails for both, and being zero (finite) their coordinates contribute
    // exact zeros to the masked sums (no NaN propagation, no bounds checks, no branches).
    float* const B = out.scratch.data();
    const float kappa = float(params.kappa);
    for (int v = 0; v < H; ++v) {
      const std::size_t jrow = std::size_t(v + P) * RS + std::size_t(P);
      for (int u = 0; u < W; ++u) {
        const std::size_t j = jrow + std::size_t(u);
        if (!f.valid(u, v)) {
          B[j + 3 * PW] = -1.0f;  // marks an invalid centre; fails every inlier test as well
          continue;
        }
        const float* p = f.point_ptr(u, v);
        const float t = kappa * p[2];
        B[j] = p[0]; B[j + PW] = p[1]; B[j + 2 * PW] = p[2]; B[j + 3 * PW] = t * t;
      }
    }
    int threads = params.threads == 0 ? int(std::max(1u, std::thread::hardware_concurrency())) : params.threads;
    threads = std::max(1, std::min(threads, H / 8 + 1));
    if (threads == 1) {
      rows(f, out, 0, H);
    } else {
      std::vector<std::thread> pool;
      pool.reserve(std::size_t(threads));
      for (int t = 0; t < threads; ++t)
        pool.emplace_back([&, t] { rows(f, out, H * t / threads, H * (t + 1) / threads); });
      for (auto& th : pool) th.join();
    }
  }

  /// Largest kernel radius these parameters can use (pixels).
  int max_radius() const noexcept { return params.base_radius + int(params.radius_steps.size()); }

private:
  // Eight centres of one row at a time, vectorised with GCC/Clang vector extensions (SSE2 pairs
  // by default, AVX2 + FMA or AVX-512 where the CPU has them): for each window offset the eight neighbours
  // are contiguous in memory, the inlier test becomes a lane mask, and the ten moment sums stay in
  // registers. Each centre keeps the semantics of its own kernel radius through r <= kr(u).
  static constexpr int kNewtonSteps = 10;
  using v8f = float __attribute__((vector_size(32)));
  using v8i = int __attribute__((vector_size(32)));

  struct Sums {
    v8i cnt;
    v8f sx, sy, sz, sxx, sxy, sxz, syy, syz, szz;
  };
  /// Eight centres of one row: their sums, points, kernel radii and where their output goes.
  struct Block {
    Sums S;
    v8f cx, cy, cz;
    alignas(32) float krf[8];
    std::size_t i0;
    int lanes;
  };
  // Accumulates the inliers of the window offsets within radius R around the eight centres.
  // kRing: some centre has a smaller kernel than R, so offsets beyond its radius are masked.
  // Two sets of sums take alternate columns, so that consecutive additions to one sum do not
  // wait for each other (the loop is bound by the latency of the additions otherwise). The sums
  // are plain locals so that they stay in registers. The centre itself (r = 0) never passes
  // d² < 0 and adds nothing.
  template <bool kRing>
  static inline __attribute__((always_inline)) void accumulate(const float* X, const float* Y, const float* Z, const float* K2,
                                                               std::size_t RS, std::size_t c, int R, const v8f& cx, const v8f& cy, const v8f& cz, const v8f& kv,
                                                               Sums& S) {
    v8f zero;
    std::memset(&zero, 0, sizeof zero);
    v8i n0 = (v8i)zero, n1 = (v8i)zero;
    v8f x0 = zero, y0 = zero, z0 = zero, xx0 = zero, xy0 = zero, xz0 = zero, yy0 = zero, yz0 = zero, zz0 = zero;
    v8f x1 = zero, y1 = zero, z1 = zero, xx1 = zero, xy1 = zero, xz1 = zero, yy1 = zero, yz1 = zero, zz1 = zero;
#define GESTALT_NORMALS_ADD(DU, N, SX, SY, SZ, SXX, SXY, SXZ, SYY, SYZ, SZZ)                     \
  do {                                                                                         \
    const int adu_ = (DU) < 0 ? -(DU) : (DU);                                                  \
    const float r_ = float(adu_ > adv ? adu_ : adv);                                           \
    const std::size_t q_ = std::size_t(std::ptrdiff_t(qrow) + (DU));                           \
    v8f qx_, qy_, qz_, qk_;                                                                    \
    std::memcpy(&qx_, X + q_, sizeof qx_);                                                     \
    std::memcpy(&qy_, Y + q_, sizeof qy_);                                                     \
    std::memcpy(&qz_, Z + q_, sizeof qz_);                                                     \
    std::memcpy(&qk_, K2 + q_, sizeof qk_);                                                    \
    const v8f dx_ = qx_ - cx, dy_ = qy_ - cy, dz_ = qz_ - cz;                                  \
    v8i in_ = dx_ * dx_ + dy_ * dy_ + dz_ * dz_ < (r_ * r_) * qk_; /* ‖p − q‖ < κ·r·z_q, squared */ \
    if (kRing) in_ &= kv >= r_;                                                                \
    N -= in_; /* lanes of in_ are −1 where true */                                             \
    const v8f mx_ = (v8f)(in_ & (v8i)dx_);                                                     \
    SX += mx_; SXX += mx_ * dx_; SXY += mx_ * dy_; SXZ += mx_ * dz_;                           \
    const v8f my_ = (v8f)(in_ & (v8i)dy_);                                                     \
    SY += my_; SYY += my_ * dy_; SYZ += my_ * dz_;                                             \
    const v8f mz_ = (v8f)(in_ & (v8i)dz_);                                                     \
    SZ += mz_; SZZ += mz_ * dz_;                                                               \
  } while (0)
    for (int dv = -R; dv <= R; ++dv) {
      const std::size_t qrow = std::size_t(std::ptrdiff_t(c) + std::ptrdiff_t(dv) * std::ptrdiff_t(RS));
      const int adv = dv < 0 ? -dv : dv;
      int du = -R;
      for (; du < R; du += 2) {
        GESTALT_NORMALS_ADD(du, n0, x0, y0, z0, xx0, xy0, xz0, yy0, yz0, zz0);
        GESTALT_NORMALS_ADD(du + 1, n1, x1, y1, z1, xx1, xy1, xz1, yy1, yz1, zz1);
      }
      GESTALT_NORMALS_ADD(du, n0, x0, y0, z0, xx0, xy0, xz0, yy0, yz0, zz0);  // du = R (2R + 1 columns)
    }
#undef GESTALT_NORMALS_ADD
    S.cnt = n0 + n1;
    S.sx = x0 + x1; S.sy = y0 + y1; S.sz = z0 + z1;
    S.sxx = xx0 + xx1; S.sxy = xy0 + xy1; S.sxz = xz0 + xz1; S.syy = yy0 + yy1; S.syz = yz0 + yz1; S.szz = zz0 + zz1;
  }

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__) && !defined(__AVX2__) && \
    !defined(GESTALT_NO_TARGET_CLONES)
  // Runtime dispatch to AVX-512 (x86-64-v4: 32 vector registers) or AVX2 + FMA (x86-64-v3) where
  // the CPU has them; users' compile flags are untouched. These clones contract a·b + c, so their
  // output differs from the SSE2 clone's in the last bits; on one machine the output is the same
  // for any thread count. A build that already targets AVX2 (-mavx2, -march=native) gets no
  // clones: it needs none, and GCC 12 fails with an internal error on clones on top of it.
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), optimize("fp-contract=fast")))
#endif
  void rows(const RgbdFrame& f, NormalMap& out, int v0, int v1) const {
    const int W = f.width();
    const int P = max_radius();
    const std::size_t PW = padded_width(W), RS = 4 * PW;
    const float* X = out.scratch.data();
    const float* Y = X + PW;
    const float* Z = X + 2 * PW;
    const float* K2 = X + 3 * PW;
    // Blocks are solved two at a time: the Newton iterations of two blocks are independent, so
    // the latency of one overlaps with the other.
    Block blk[2];
    int pending = 0;
    v8f zero;
    std::memset(&zero, 0, sizeof zero);
    const v8f one = zero + 1.0f;
    const v8f lane = {0, 1, 2, 3, 4, 5, 6, 7};
    for (int v = v0; v < v1; ++v) {
      const std::size_t crow = std::size_t(v + P) * RS + std::size_t(P);
      for (int u0 = 0; u0 < W; u0 += 8) {
        Block& B = blk[pending];
        // Kernel radii of the eight centres at once; invalid centres (k2 < 0) and lanes past
        // the row get 0.
        v8f kz, kk;
        std::memcpy(&kz, Z + crow + std::size_t(u0), sizeof kz);
        std::memcpy(&kk, K2 + crow + std::size_t(u0), sizeof kk);
        v8f kr = zero + float(params.base_radius);
        for (float step : params.radius_steps) kr += (v8f)((v8i)one & (kz >= step));
        const v8i live = (kk >= 0.0f) & (lane < float(W - u0));
        kr = (v8f)((v8i)kr & live);
        std::memcpy(B.krf, &kr, sizeof kr);
        float Rf = 0, Rminf = 1e9f;
        for (int k = 0; k < 8; ++k) {
          Rf = std::max(Rf, B.krf[k]);
          Rminf = B.krf[k] > 0 ? std::min(Rminf, B.krf[k]) : Rminf;
        }
        const int R = int(Rf), Rmin = int(Rminf);
        if (R == 0) {
          for (int u = u0; u < std::min(W, u0 + 8); ++u) mark_invalid(out, std::size_t(v) * std::size_t(W) + std::size_t(u));
          continue;
        }
        v8f kv;
        std::memcpy(&kv, B.krf, sizeof kv);
        std::memcpy(&B.cx, X + crow + std::size_t(u0), sizeof B.cx);
        std::memcpy(&B.cy, Y + crow + std::size_t(u0), sizeof B.cy);
        std::memcpy(&B.cz, Z + crow + std::size_t(u0), sizeof B.cz);
        // Lanes without a valid centre (kr = 0) are discarded later, so only the valid ones
        // decide whether the ring mask is needed.
        if (Rmin == R)
          accumulate<false>(X, Y, Z, K2, RS, crow + std::size_t(u0), R, B.cx, B.cy, B.cz, kv, B.S);
        else
          accumulate<true>(X, Y, Z, K2, RS, crow + std::size_t(u0), R, B.cx, B.cy, B.cz, kv, B.S);
        B.i0 = std::size_t(v) * std::size_t(W) + std::size_t(u0);
        B.lanes = std::min(8, W - u0);
        if (++pending == 2) {
          solve<2>(out, blk);
          pending = 0;
        }
      }
      // Pairs never span rows, and a block left alone is solved beside an empty one by the same
      // code: which slot of which code a block is solved in then depends only on its row, never
      // on where a thread's range of rows starts (the clones contract a·b + c, and solve<1>
      // and either slot of solve<2> need not round alike), so any thread count gives the same bits.
      if (pending == 1) {
        Block& E = blk[1];
        std::memset(&E.S, 0, sizeof E.S);
        E.cx = E.cy = E.cz = zero;
        std::fill(std::begin(E.krf), std::end(E.krf), 0.0f);
        E.i0 = 0;
        E.lanes = 0;  // writes nothing
        solve<2>(out, blk);
        pending = 0;
      }
    }
  }

  // Smallest eigenpair of the eight covariances at once, in float, on the covariance scaled by
  // its trace: entries are O(1), the scaled λ0 is the curvature itself, and the characteristic
  // cubic is λ³ − λ² + c1·λ − c0. Newton from 0 climbs monotonically to λ0 (the cubic is
  // increasing and concave there), lane-wise, until no lane moves or after kNewtonSteps.
  // Convergence is quadratic for planar neighbourhoods (λ0 ≪ λ1: 2–3 steps) and slows only where
  // λ0 ≈ λ1 (corners).
  template <int NB>
  inline __attribute__((always_inline)) void solve(NormalMap& out, const Block* blk) const {
    v8f zero;
    std::memset(&zero, 0, sizeof zero);
    const v8f one = zero + 1.0f;
    v8f cnt1[NB], trace[NB], a00[NB], a01[NB], a02[NB], a11[NB], a12[NB], a22[NB], c0[NB], c1[NB], l[NB];
    for (int b = 0; b < NB; ++b) {
      const Sums& S = blk[b].S;
      cnt1[b] = __builtin_convertvector(S.cnt, v8f) + 1.0f;  // centre included
      const v8f inv = one / cnt1[b];
      const v8f mx = S.sx * inv, my = S.sy * inv, mz = S.sz * inv;
      a00[b] = S.sxx * inv - mx * mx; a01[b] = S.sxy * inv - mx * my; a02[b] = S.sxz * inv - mx * mz;
      a11[b] = S.syy * inv - my * my; a12[b] = S.syz * inv - my * mz; a22[b] = S.szz * inv - mz * mz;
      trace[b] = a00[b] + a11[b] + a22[b];
      const v8f tpos = trace[b] > 0.0f ? trace[b] : one;
      const v8f invt = one / tpos;
      a00[b] *= invt; a01[b] *= invt; a02[b] *= invt; a11[b] *= invt; a12[b] *= invt; a22[b] *= invt;
      c1[b] = a00[b] * a11[b] + a00[b] * a22[b] + a11[b] * a22[b] - a01[b] * a01[b] - a02[b] * a02[b] - a12[b] * a12[b];
      c0[b] = a00[b] * (a11[b] * a22[b] - a12[b] * a12[b]) - a01[b] * (a01[b] * a22[b] - a12[b] * a02[b]) +
              a02[b] * (a01[b] * a12[b] - a11[b] * a02[b]);
      l[b] = zero;
    }
    for (int it = 0; it < kNewtonSteps; ++it) {
      std::uint64_t any = 0;
      for (int b = 0; b < NB; ++b) {
        const v8f fl = ((l[b] - 1.0f) * l[b] + c1[b]) * l[b] - c0[b];
        const v8f df = (3.0f * l[b] - 2.0f) * l[b] + c1[b];
        const v8f dfs = df > 0.0f ? df : one;
        const v8f ln = (df > 0.0f && c0[b] > 0.0f) ? l[b] - fl / dfs : l[b];
        // The step is a function of l alone, so a lane that did not move never moves again:
        // stopping when none moved gives the same bits as running all steps.
        const v8i moved = ln != l[b];
        l[b] = ln;
        std::uint64_t w[4];
        std::memcpy(w, &moved, sizeof w);
        any |= w[0] | w[1] | w[2] | w[3];
      }
      if (any == 0) break;
    }
    for (int b = 0; b < NB; ++b) {
      const Block& B = blk[b];
      const v8f lb = l[b] > 0.0f ? l[b] : zero;
      // Eigenvector: the longest cross product of two rows of A − λ0·I.
      const v8f b00 = a00[b] - lb, b11 = a11[b] - lb, b22 = a22[b] - lb;
      const v8f A01 = a01[b], A02 = a02[b], A12 = a12[b];
      const v8f x01x = A01 * A12 - A02 * b11, x01y = A02 * A01 - b00 * A12, x01z = b00 * b11 - A01 * A01;
      const v8f x02x = A01 * b22 - A02 * A12, x02y = A02 * A02 - b00 * b22, x02z = b00 * A12 - A01 * A02;
      const v8f x12x = b11 * b22 - A12 * A12, x12y = A12 * A02 - A01 * b22, x12z = A01 * A12 - b11 * A02;
      const v8f d01 = x01x * x01x + x01y * x01y + x01z * x01z;
      const v8f d02 = x02x * x02x + x02y * x02y + x02z * x02z;
      const v8f d12 = x12x * x12x + x12y * x12y + x12z * x12z;
      const v8i use02 = d02 > d01;
      v8f nx = use02 ? x02x : x01x, ny = use02 ? x02y : x01y, nz = use02 ? x02z : x01z, dm = use02 ? d02 : d01;
      const v8i use12 = d12 > dm;
      nx = use12 ? x12x : nx; ny = use12 ? x12y : ny; nz = use12 ? x12z : nz; dm = use12 ? d12 : dm;
      // Rows that span no plane (λ0 of multiplicity > 1: collinear or identical points) leave
      // the normal undefined.
      v8f kv;
      std::memcpy(&kv, B.krf, sizeof kv);
      const v8i ok = (kv > 0.0f) & (cnt1[b] >= float(params.min_inliers)) & (trace[b] > 0.0f) & (dm > 1e-10f);
      const v8f len = ok ? dm : one;
      const v8f sq = {std::sqrt(len[0]), std::sqrt(len[1]), std::sqrt(len[2]), std::sqrt(len[3]),
                      std::sqrt(len[4]), std::sqrt(len[5]), std::sqrt(len[6]), std::sqrt(len[7])};
      nx /= sq; ny /= sq; nz /= sq;
      const v8i away = nx * B.cx + ny * B.cy + nz * B.cz > 0.0f;  // orient towards the camera at the origin
      nx = away ? -nx : nx; ny = away ? -ny : ny; nz = away ? -nz : nz;
      nx = ok ? nx : zero; ny = ok ? ny : zero; nz = ok ? nz : zero;
      const v8f third = zero + 1.0f / 3.0f;
      const v8f curv = ok ? (lb < third ? lb : third) : zero;
      alignas(32) float bx[8], by[8], bz[8], bc[8];
      std::memcpy(bx, &nx, sizeof bx); std::memcpy(by, &ny, sizeof by); std::memcpy(bz, &nz, sizeof bz);
      std::memcpy(bc, &curv, sizeof bc);
      for (int k = 0; k < B.lanes; ++k) {
        const std::size_t i = B.i0 + std::size_t(k);
        out.normals[i] = Eigen::Vector3f(bx[k], by[k], bz[k]);
        out.curvature[i] = bc[k];
        out.valid[i] = ok[k] ? 1 : 0;
      }
    }
  }

  /// Row length of the padded planes: P border columns left, P + 8 right (the last block of
  /// eight centres may run past the image).
  std::size_t padded_width(int W) const noexcept { return std::size_t(W + 2 * max_radius() + 8); }
  static void mark_invalid(NormalMap& out, std::size_t i) {
    out.valid[i] = 0;
    out.curvature[i] = 0;
    out.normals[i].setZero();
  }
};

}  // namespace gestalt

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
