#pragma once
/// \file normals_kernel.hpp
/// The kernel of DepthAdaptiveNormals (signal/normals.hpp): blocks of 8 or 16 centres of one row
/// in GCC/Clang vector extensions, and the branch-free fill of the point planes it reads.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "gestalt/core/normal_map.hpp"
#include "gestalt/signal/detail/eigen3.hpp"

#if defined(__SSE__)
#include <xmmintrin.h>
#endif

// 32- and 64-byte vector-extension types are only passed between inline functions of these
// files, so the ABI note GCC and Clang give for them without AVX does not concern users.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace gestalt::detail {

/// The normals kernel on blocks of N centres of one row, vectorised with GCC/Clang vector
/// extensions: N = 8 as SSE2 pairs by default or AVX2 + FMA, N = 16 with AVX-512 (kMerge: the
/// inlier mask merges the additions). For each window offset the N neighbours are contiguous in
/// memory, the inlier test becomes a lane mask, and the ten moment sums stay in registers. Each
/// centre keeps the semantics of its own kernel radius through r <= kr(u).
template <int N, bool kMerge = false>
struct NormalsKernel {
  typedef float vf __attribute__((vector_size(4 * N)));
  typedef int vi __attribute__((vector_size(4 * N)));
  static constexpr int kNewtonSteps = 10;
  static constexpr int kSolve = 4;       ///< blocks solved together
  static constexpr int kMaxRadius = 20;  ///< base_radius (<= 16) + radius_steps (4)

  /// What the kernel reads: the scratch planes and the estimator's parameters.
  struct Input {
    const float* X;
    const float* Y;
    const float* Z;
    const float* K2;
    std::size_t RS;  ///< stride of one row of the interleaved planes
    int W;
    int P;  ///< border width (largest kernel radius)
    float base_radius;
    const float* steps;
    int nsteps;
    float min_inliers;
  };
  struct Sums {
    vi cnt;
    vf sx, sy, sz, sxx, sxy, sxz, syy, syz, szz;
  };
  /// N centres of one row: their sums, points, kernel radii and where their output goes.
  struct Block {
    Sums S;
    vf cx, cy, cz;
    alignas(4 * N) float krf[N];
    std::size_t i0;
    int lanes;
  };

  /// Keeps the compiler from folding a 1/0 flag vector back into the comparisons it came from
  /// (see below): it is then a plain vector, tested by one comparison where used.
  static inline __attribute__((always_inline)) void opaque(vf& v) {
#if defined(__GNUC__) && defined(__x86_64__)
    if constexpr (N == 16) __asm__("" : "+v"(v));
#else
    (void)v;
#endif
  }
  /// The largest (kLargest) or smallest of the M floats at p (M a power of two), halves compared
  /// until one is left.
  template <int M, bool kLargest>
  static inline __attribute__((always_inline)) float extreme_lane(const float* p) {
    if constexpr (M <= 2) {
      return M == 1 || (kLargest ? p[0] > p[1] : p[0] < p[1]) ? p[0] : p[1];
    } else {
      typedef float half __attribute__((vector_size(2 * M)));
      half a, b;
      std::memcpy(&a, p, sizeof a);
      std::memcpy(&b, p + M / 2, sizeof b);
      const half m = kLargest ? (a > b ? a : b) : (a < b ? a : b);
      alignas(2 * M) float t[M / 2];
      std::memcpy(t, &m, sizeof t);
      return extreme_lane<M / 2, kLargest>(t);
    }
  }
  /// Lane-wise square roots of non-negative x (correctly rounded, as std::sqrt): four lanes per
  /// SSE instruction on x86-64, which every x86-64 target has; a loop of std::sqrt elsewhere.
  static inline __attribute__((always_inline)) vf sqrt_lanes(const vf& x) {
    alignas(4 * N) float t[N];
    std::memcpy(t, &x, sizeof t);
#if defined(__SSE__)
    for (int k = 0; k < N; k += 4) _mm_store_ps(t + k, _mm_sqrt_ps(_mm_load_ps(t + k)));
#else
    for (int k = 0; k < N; ++k) t[k] = std::sqrt(t[k]);
#endif
    vf r;
    std::memcpy(&r, t, sizeof r);
    return r;
  }
  static inline __attribute__((always_inline)) vf zero() {
    vf z;
    std::memset(&z, 0, sizeof z);
    return z;
  }
  // Every lane-wise choice is written `comparison ? a : b` with the comparison itself as the
  // condition, and flags that outlive one expression are kept as float vectors of 1 or 0 (tested
  // again with `> 0.5f`). Comparison results used as values (stored, combined with &) are AVX-512
  // mask registers for 64-byte vectors, and GCC 12 lowers those lane by lane to scalar code in a
  // function whose AVX-512 comes from a target attribute (the file itself compiled without it),
  // which made that path several times slower.

  // Accumulates the inliers of the window offsets within radius R around the N centres.
  // kRing: some centre has a smaller kernel than R, so offsets beyond its radius are masked.
  // Two sets of sums take alternate columns, so that consecutive additions to one sum do not
  // wait for each other (the loop is bound by the latency of the additions otherwise). The sums
  // are plain locals so that they stay in registers. The centre itself (r = 0) never passes
  // d² < 0 and adds nothing.
  template <bool kRing>
  static inline __attribute__((always_inline)) void accumulate(const Input& in, std::size_t c, int R, const vf& cx, const vf& cy, const vf& cz,
                                                               const vf& kv, Sums& S) {
    const float* const X = in.X;
    const float* const Y = in.Y;
    const float* const Z = in.Z;
    const float* const K2 = in.K2;
    const vf z0v = zero();
    vi n0 = (vi)z0v, n1 = (vi)z0v;
    vf x0 = z0v, y0 = z0v, z0 = z0v, xx0 = z0v, xy0 = z0v, xz0 = z0v, yy0 = z0v, yz0 = z0v, zz0 = z0v;
    vf x1 = z0v, y1 = z0v, z1 = z0v, xx1 = z0v, xy1 = z0v, xz1 = z0v, yy1 = z0v, yz1 = z0v, zz1 = z0v;
    // kRing: ring[r] is 1 in lanes whose kernel reaches ring r, else 0 (scales the threshold).
    vf ring[kMaxRadius + 1];
    if (kRing)
      for (int r = 0; r <= R; ++r) ring[r] = kv >= float(r) ? z0v + 1.0f : z0v;
#define GESTALT_NORMALS_ADD(DU, NN, SX, SY, SZ, SXX, SXY, SXZ, SYY, SYZ, SZZ)                                                   \
  do {                                                                                                                          \
    const int adu_ = (DU) < 0 ? -(DU) : (DU);                                                                                   \
    const float r_ = float(adu_ > adv ? adu_ : adv);                                                                            \
    const std::size_t q_ = std::size_t(std::ptrdiff_t(qrow) + (DU));                                                            \
    vf qx_, qy_, qz_, qk_;                                                                                                      \
    std::memcpy(&qx_, X + q_, sizeof qx_);                                                                                      \
    std::memcpy(&qy_, Y + q_, sizeof qy_);                                                                                      \
    std::memcpy(&qz_, Z + q_, sizeof qz_);                                                                                      \
    std::memcpy(&qk_, K2 + q_, sizeof qk_);                                                                                     \
    const vf dx_ = qx_ - cx, dy_ = qy_ - cy, dz_ = qz_ - cz;                                                                    \
    vf thr_ = (r_ * r_) * qk_;                                                                                                  \
    if (kRing) thr_ *= ring[adu_ > adv ? adu_ : adv];        /* 0 beyond a centre's own radius */                               \
    const vi in_ = dx_ * dx_ + dy_ * dy_ + dz_ * dz_ < thr_; /* ‖p − q‖ < κ·r·z_q, squared */                          \
    if (kMerge) {                                            /* AVX-512: the mask merges the additions, one instruction each */ \
      NN = in_ ? NN + 1 : NN;                                                                                                   \
      SX = in_ ? SX + dx_ : SX;                                                                                                 \
      SXX = in_ ? SXX + dx_ * dx_ : SXX;                                                                                        \
      SXY = in_ ? SXY + dx_ * dy_ : SXY;                                                                                        \
      SXZ = in_ ? SXZ + dx_ * dz_ : SXZ;                                                                                        \
      SY = in_ ? SY + dy_ : SY;                                                                                                 \
      SYY = in_ ? SYY + dy_ * dy_ : SYY;                                                                                        \
      SYZ = in_ ? SYZ + dy_ * dz_ : SYZ;                                                                                        \
      SZ = in_ ? SZ + dz_ : SZ;                                                                                                 \
      SZZ = in_ ? SZZ + dz_ * dz_ : SZZ;                                                                                        \
    } else {                                                                                                                    \
      NN -= in_; /* lanes of in_ are −1 where true */                                                                         \
      const vf mx_ = (vf)(in_ & (vi)dx_);                                                                                       \
      SX += mx_;                                                                                                                \
      SXX += mx_ * dx_;                                                                                                         \
      SXY += mx_ * dy_;                                                                                                         \
      SXZ += mx_ * dz_;                                                                                                         \
      const vf my_ = (vf)(in_ & (vi)dy_);                                                                                       \
      SY += my_;                                                                                                                \
      SYY += my_ * dy_;                                                                                                         \
      SYZ += my_ * dz_;                                                                                                         \
      const vf mz_ = (vf)(in_ & (vi)dz_);                                                                                       \
      SZ += mz_;                                                                                                                \
      SZZ += mz_ * dz_;                                                                                                         \
    }                                                                                                                           \
  } while (0)
    for (int dv = -R; dv <= R; ++dv) {
      const std::size_t qrow = std::size_t(std::ptrdiff_t(c) + std::ptrdiff_t(dv) * std::ptrdiff_t(in.RS));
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
    S.sx = x0 + x1;
    S.sy = y0 + y1;
    S.sz = z0 + z1;
    S.sxx = xx0 + xx1;
    S.sxy = xy0 + xy1;
    S.sxz = xz0 + xz1;
    S.syy = yy0 + yy1;
    S.syz = yz0 + yz1;
    S.szz = zz0 + zz1;
  }

  /// Normals of rows [v0, v1).
  static inline __attribute__((always_inline)) void rows(const Input& in, NormalMap& out, int v0, int v1) {
    const int W = in.W;
    // Blocks are solved kSolve at a time: the Newton iterations of different blocks are
    // independent, so the latency of one overlaps with the others.
    Block blk[kSolve];
    int pending = 0;
    const vf zv = zero();
    alignas(4 * N) float lanef[N];
    for (int k = 0; k < N; ++k) lanef[k] = float(k);
    vf lane;
    std::memcpy(&lane, lanef, sizeof lane);
    for (int v = v0; v < v1; ++v) {
      const std::size_t crow = std::size_t(v + in.P) * in.RS + std::size_t(in.P);
      for (int u0 = 0; u0 < W; u0 += N) {
        Block& B = blk[pending];
        // Kernel radii of the N centres at once; invalid centres (k2 < 0) and lanes past the
        // row get 0.
        vf kz, kk;
        std::memcpy(&kz, in.Z + crow + std::size_t(u0), sizeof kz);
        std::memcpy(&kk, in.K2 + crow + std::size_t(u0), sizeof kk);
        vf kr = zv + in.base_radius;
        for (int k = 0; k < in.nsteps; ++k) kr = kz >= in.steps[k] ? kr + 1.0f : kr;
        // opaque: kr stays a plain vector between the selects, which GCC 12 otherwise lowers to
        // a comparison per lane (see above). Only a row's last block has lanes past the row.
        opaque(kr);
        kr = kk >= 0.0f ? kr : zv;
        opaque(kr);
        if (W - u0 < N) kr = lane < float(W - u0) ? kr : zv;
        std::memcpy(B.krf, &kr, sizeof kr);
        const int R = int(extreme_lane<N, true>(B.krf));
        const vf kpos = kr > 0.0f ? kr : zv + 1e9f;
        alignas(4 * N) float kposf[N];
        std::memcpy(kposf, &kpos, sizeof kposf);
        const int Rmin = int(extreme_lane<N, false>(kposf));
        if (R == 0) {
          for (int u = u0; u < std::min(W, u0 + N); ++u) mark_invalid(out, std::size_t(v) * std::size_t(W) + std::size_t(u));
          continue;
        }
        std::memcpy(&B.cx, in.X + crow + std::size_t(u0), sizeof B.cx);
        std::memcpy(&B.cy, in.Y + crow + std::size_t(u0), sizeof B.cy);
        std::memcpy(&B.cz, in.Z + crow + std::size_t(u0), sizeof B.cz);
        // Lanes without a valid centre (kr = 0) are discarded later, so only the valid ones
        // decide whether the ring mask is needed.
        if (Rmin == R)
          accumulate<false>(in, crow + std::size_t(u0), R, B.cx, B.cy, B.cz, kr, B.S);
        else
          accumulate<true>(in, crow + std::size_t(u0), R, B.cx, B.cy, B.cz, kr, B.S);
        B.i0 = std::size_t(v) * std::size_t(W) + std::size_t(u0);
        B.lanes = std::min(N, W - u0);
        if (++pending == kSolve) {
          solve<kSolve>(in, out, blk);
          pending = 0;
        }
      }
      // Groups never span rows, and the blocks left at the end of a row are solved beside empty
      // ones by the same code: which slot of which code a block is solved in then depends only on
      // its row, never on where a thread's range of rows starts (the fast paths contract a·b + c,
      // and different slots need not round alike), so any thread count gives the same bits.
      if (pending > 0) {
        for (int e = pending; e < kSolve; ++e) {
          Block& E = blk[e];
          std::memset(&E.S, 0, sizeof E.S);
          E.cx = E.cy = E.cz = zv;
          std::fill(std::begin(E.krf), std::end(E.krf), 0.0f);
          E.i0 = 0;
          E.lanes = 0;  // writes nothing
        }
        solve<kSolve>(in, out, blk);
        pending = 0;
      }
    }
  }

  // Smallest eigenpair of the N covariances at once, in float, on the covariance scaled by its
  // trace: entries are O(1), the scaled λ0 is the curvature itself, and the characteristic cubic
  // is λ³ − λ² + c1·λ − c0. Newton from 0 climbs monotonically to λ0 (the cubic is increasing and
  // concave there), lane-wise, until every lane's step is small (below) or after kNewtonSteps.
  // Convergence is quadratic for planar neighbourhoods (λ0 ≪ λ1: 2–3 steps) and slows only where
  // λ0 ≈ λ1 (corners).
  template <int NB>
  static inline __attribute__((always_inline)) void solve(const Input& in, NormalMap& out, const Block* blk) {
    const vf zv = zero();
    const vf one = zv + 1.0f;
    vf cnt1[NB], trace[NB], a00[NB], a01[NB], a02[NB], a11[NB], a12[NB], a22[NB], c0[NB], c1[NB], l[NB];
    for (int b = 0; b < NB; ++b) {
      const Sums& S = blk[b].S;
      cnt1[b] = __builtin_convertvector(S.cnt, vf) + 1.0f;  // centre included
      const vf inv = one / cnt1[b];
      const vf mx = S.sx * inv, my = S.sy * inv, mz = S.sz * inv;
      a00[b] = S.sxx * inv - mx * mx;
      a01[b] = S.sxy * inv - mx * my;
      a02[b] = S.sxz * inv - mx * mz;
      a11[b] = S.syy * inv - my * my;
      a12[b] = S.syz * inv - my * mz;
      a22[b] = S.szz * inv - mz * mz;
      trace[b] = a00[b] + a11[b] + a22[b];
      const vf tpos = trace[b] > 0.0f ? trace[b] : one;
      const vf invt = one / tpos;
      a00[b] *= invt;
      a01[b] *= invt;
      a02[b] *= invt;
      a11[b] *= invt;
      a12[b] *= invt;
      a22[b] *= invt;
      c1[b] = a00[b] * a11[b] + a00[b] * a22[b] + a11[b] * a22[b] - a01[b] * a01[b] - a02[b] * a02[b] - a12[b] * a12[b];
      c0[b] =
          a00[b] * (a11[b] * a22[b] - a12[b] * a12[b]) - a01[b] * (a01[b] * a22[b] - a12[b] * a02[b]) + a02[b] * (a01[b] * a12[b] - a11[b] * a02[b]);
      l[b] = zv;
    }
    // A lane stops once its step is below 1e-6 of λ: convergence is quadratic there, so the
    // value is then as exact as float allows (rounding makes many lanes alternate between two
    // neighbouring floats rather than reach a fixed point). Each lane's result depends on its
    // own sums alone, never on the other lanes of its block.
    vf act[NB];  // 1 while a lane is still iterating
    for (int b = 0; b < NB; ++b) {
      act[b] = c0[b] > 0.0f ? one : zv;
      opaque(act[b]);
    }
    const vi abs_mask = (vi)zv + 0x7fffffff;
    for (int it = 0; it < kNewtonSteps; ++it) {
      std::uint64_t any = 0;
      for (int b = 0; b < NB; ++b) {
        const vf fl = ((l[b] - 1.0f) * l[b] + c1[b]) * l[b] - c0[b];
        const vf df = (3.0f * l[b] - 2.0f) * l[b] + c1[b];
        act[b] = df > 0.0f ? act[b] : zv;
        opaque(act[b]);
        const vf step = act[b] > 0.5f ? fl / (act[b] > 0.5f ? df : one) : zv;
        const vf ln = l[b] - step;
        l[b] = ln;
        act[b] = (vf)((vi)step & abs_mask) > 1e-6f * ln ? act[b] : zv;
        opaque(act[b]);
        std::uint64_t w[N / 2];
        std::memcpy(w, &act[b], sizeof w);
        for (int k = 0; k < N / 2; ++k) any |= w[k];
      }
      if (any == 0) break;
    }
    for (int b = 0; b < NB; ++b) {
      const Block& B = blk[b];
      const vf lb = l[b] > 0.0f ? l[b] : zv;
      // Eigenvector: the longest cross product of two rows of A − λ0·I.
      const vf b00 = a00[b] - lb, b11 = a11[b] - lb, b22 = a22[b] - lb;
      const vf A01 = a01[b], A02 = a02[b], A12 = a12[b];
      const vf x01x = A01 * A12 - A02 * b11, x01y = A02 * A01 - b00 * A12, x01z = b00 * b11 - A01 * A01;
      const vf x02x = A01 * b22 - A02 * A12, x02y = A02 * A02 - b00 * b22, x02z = b00 * A12 - A01 * A02;
      const vf x12x = b11 * b22 - A12 * A12, x12y = A12 * A02 - A01 * b22, x12z = A01 * A12 - b11 * A02;
      const vf d01 = x01x * x01x + x01y * x01y + x01z * x01z;
      const vf d02 = x02x * x02x + x02y * x02y + x02z * x02z;
      const vf d12 = x12x * x12x + x12y * x12y + x12z * x12z;
      vf nx = d02 > d01 ? x02x : x01x, ny = d02 > d01 ? x02y : x01y, nz = d02 > d01 ? x02z : x01z;
      const vf dm0 = d02 > d01 ? d02 : d01;
      nx = d12 > dm0 ? x12x : nx;
      ny = d12 > dm0 ? x12y : ny;
      nz = d12 > dm0 ? x12z : nz;
      const vf dm = d12 > dm0 ? d12 : dm0;
      // Rows that span no plane (λ0 of multiplicity > 1: collinear or identical points) leave
      // the normal undefined.
      vf kv;
      std::memcpy(&kv, B.krf, sizeof kv);
      vf ok = kv > 0.0f ? one : zv;  // 1 where the normal is defined
      opaque(ok);
      ok = cnt1[b] >= in.min_inliers ? ok : zv;
      opaque(ok);
      ok = trace[b] > 0.0f ? ok : zv;
      opaque(ok);
      ok = dm > 1e-10f ? ok : zv;
      opaque(ok);
      const vf len = ok > 0.5f ? dm : one;
      const vf sq = sqrt_lanes(len);
      const vf isq = one / sq;
      nx *= isq;
      ny *= isq;
      nz *= isq;
      const vf facing = nx * B.cx + ny * B.cy + nz * B.cz;  // > 0: away from the camera at the origin
      nx = facing > 0.0f ? -nx : nx;
      ny = facing > 0.0f ? -ny : ny;
      nz = facing > 0.0f ? -nz : nz;
      nx = ok > 0.5f ? nx : zv;
      ny = ok > 0.5f ? ny : zv;
      nz = ok > 0.5f ? nz : zv;
      const vf third = zv + 1.0f / 3.0f;
      const vf curv = ok > 0.5f ? (lb < third ? lb : third) : zv;
      alignas(4 * N) float bx[N], by[N], bz[N], bc[N];
      alignas(4 * N) int bok[N];
      std::memcpy(bx, &nx, sizeof bx);
      std::memcpy(by, &ny, sizeof by);
      std::memcpy(bz, &nz, sizeof bz);
      std::memcpy(bc, &curv, sizeof bc);
      std::memcpy(bok, &ok, sizeof bok);
      for (int k = 0; k < B.lanes; ++k) {
        const std::size_t i = B.i0 + std::size_t(k);
        out.normals[i] = Eigen::Vector3f(bx[k], by[k], bz[k]);
        out.curvature[i] = bc[k];
        out.valid[i] = bok[k] ? 1 : 0;
      }
    }
  }

  static void mark_invalid(NormalMap& out, std::size_t i) {
    out.valid[i] = 0;
    out.curvature[i] = 0;
    out.normals[i].setZero();
  }
};

/// Fills the scratch planes from rows of packed x, y, z floats: a branch-free loop the compiler
/// vectorises (dst points at row 0, column 0 of the x plane; the y, z and k2 planes follow at
/// PW, 2·PW and 3·PW, and rows are 4·PW apart).
inline __attribute__((always_inline)) void normals_fill_rows(const float* src0, std::ptrdiff_t src_row, const std::uint8_t* valid, float* dst,
                                                             std::size_t PW, int W, int H, float kappa) {
  for (int v = 0; v < H; ++v) {
    const float* const src = reinterpret_cast<const float*>(reinterpret_cast<const char*>(src0) + v * src_row);
    const std::uint8_t* const ok = valid + std::size_t(v) * std::size_t(W);
    float* const bx = dst + std::size_t(v) * 4 * PW;
    float* const by = bx + PW;
    float* const bz = by + PW;
    float* const bk = bz + PW;
    for (int u = 0; u < W; ++u) {
      const float x = src[3 * u], y = src[3 * u + 1], z = src[3 * u + 2];
      const bool m = ok[u] != 0;
      const float t = kappa * z;
      bx[u] = m ? x : 0.0f;
      by[u] = m ? y : 0.0f;
      bz[u] = m ? z : 0.0f;
      bk[u] = m ? t * t : -1.0f;  // −1 marks an invalid centre; fails every inlier test as well
    }
  }
}

}  // namespace gestalt::detail

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
