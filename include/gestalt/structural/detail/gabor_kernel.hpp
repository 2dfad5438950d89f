#pragma once
/// \file gabor_kernel.hpp
/// The Gabor bank's responses at samples of the half-resolution grey image (structural/
/// features.hpp): the six orientations of a size are the lanes of one 8-float vector per tap, so
/// a tap is one multiply and one add of eight lanes per sample. Where GCC can build clones, the
/// CPU's widest form runs: AVX-512 takes two samples per 16-float vector (gabor_responses_v4),
/// AVX2 one per 256-bit vector, the baseline splits it into two 4-float halves. Products and sums
/// are not contracted into fused multiply-adds in any, and every lane sums over the taps in the
/// same order, so all give the same responses, bit for bit. A build that targets AVX2 itself
/// (-march=native) has no clones, and its own flags decide about contraction.
#include <cstddef>
#include <cstring>

#include "gestalt/core/target_clones.hpp"

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace gestalt::detail {

/// Eight floats: lanes 0–5 the orientations, 6–7 zero.
typedef float gabor_v8f __attribute__((vector_size(32)));

/// Where the responses of one sample are taken: the padded half-resolution image and the bank.
struct GaborKernelInput {
  const float* half = nullptr;  ///< padded half-resolution grey, row by row
  std::size_t stride = 0;       ///< floats per padded row
  int pad = 0;                  ///< border columns and rows of the padding
  const gabor_v8f* w[5] = {};   ///< per size: one vector per tap, taps row by row
  const float* w2[5] = {};      ///< per size: w's lanes each twice (16 floats per tap), for the x86-64-v4 kernel; null: not used
  int r[5] = {};                ///< per size: the kernel's radius, at most kGaborMaxRadius
};

/// The largest radius the kernels take (the bank's largest size is 19 half-image pixels).
constexpr int kGaborMaxRadius = 9;

/// Samples per call of gabor_responses: each has its own chain of sums, so the adds of one tap do
/// not wait for each other (one chain is bound by the add's latency).
constexpr int kGaborBatch = 16;

/// out[s][size][orientation]: the responses at half-image pixels (u[s], v[s]) for the G samples
/// s < G; each sample's sums run over the taps in the same order as for a sample alone.
template <int G>
inline __attribute__((always_inline)) void gabor_group(const GaborKernelInput& in, const int* u, const int* v, float (*out)[5][8]) {
  for (int si = 0; si < 5; ++si) {
    const int rad = in.r[si], side = 2 * rad + 1;
    const gabor_v8f* w = in.w[si];
    gabor_v8f a[G];
    const float* row[G];
    for (int s = 0; s < G; ++s) {
      a[s] = gabor_v8f{0, 0, 0, 0, 0, 0, 0, 0};
      row[s] = in.half + std::size_t(v[s] + in.pad - rad) * in.stride + std::size_t(u[s] + in.pad - rad);
    }
    for (int y = 0; y < side; ++y) {
      for (int x = 0; x < side; ++x, ++w) {
        // An unaligned load: a std::vector of these need not be 32-byte aligned.
        gabor_v8f t;
        std::memcpy(&t, w, sizeof t);
        for (int s = 0; s < G; ++s) a[s] += t * row[s][x];
      }
      for (int s = 0; s < G; ++s) row[s] += in.stride;
    }
    for (int s = 0; s < G; ++s)
      for (int o = 0; o < 8; ++o) out[s][si][o] = a[s][o];
  }
}

/// The responses of the first n <= kGaborBatch samples, four at a time (a group short of four
/// repeats its first sample, not written out).
inline __attribute__((always_inline)) void gabor_responses_impl(const GaborKernelInput& in, const int* u, const int* v, int n, float (*out)[5][8]) {
  for (int s0 = 0; s0 < n; s0 += 4) {
    int gu[4], gv[4];
    for (int s = 0; s < 4; ++s) {
      gu[s] = u[s0 + (s0 + s < n ? s : 0)];
      gv[s] = v[s0 + (s0 + s < n ? s : 0)];
    }
    float g[4][5][8];
    gabor_group<4>(in, gu, gv, g);
    for (int s = 0; s < 4 && s0 + s < n; ++s) std::memcpy(out[s0 + s], g[s], sizeof g[s]);
  }
}

#if defined(GESTALT_TARGET_CLONES)
/// gabor_responses_impl: AVX2 where the CPU has it, the baseline otherwise.
__attribute__((target_clones("arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline void gabor_responses_v3(const GaborKernelInput& in,
                                                                                                                        const int* u, const int* v,
                                                                                                                        int n, float (*out)[5][8]) {
  gabor_responses_impl(in, u, v, n, out);
}

typedef float gabor_v16f __attribute__((vector_size(64)));
typedef double gabor_v8d __attribute__((vector_size(64)));

/// The responses of P pairs of samples with AVX-512, two samples per 16-float vector: their
/// pixels are first laid out in pairs (sample 2p's, then 2p + 1's, per window pixel), so that one
/// 8-byte broadcast puts sample 2p in the even lanes and 2p + 1 in the odd ones, and one multiply
/// and one add against the tap's doubled weights (w2) advance both samples' six sums. Every
/// lane's sum runs over the taps in the same order, product then sum, as in gabor_group: the same
/// bits.
template <int P>
inline __attribute__((always_inline)) void gabor_pairs(const GaborKernelInput& in, const int* u, const int* v, float (*out)[5][8]) {
  constexpr int R = kGaborMaxRadius, side = 2 * R + 1;
  alignas(64) float pairs[P][side * side * 2];
  for (int p = 0; p < P; ++p) {
    const float* a = in.half + std::size_t(v[2 * p] + in.pad - R) * in.stride + std::size_t(u[2 * p] + in.pad - R);
    const float* b = in.half + std::size_t(v[2 * p + 1] + in.pad - R) * in.stride + std::size_t(u[2 * p + 1] + in.pad - R);
    float* d = pairs[p];
    for (int y = 0; y < side; ++y, a += in.stride, b += in.stride, d += 2 * side)
      for (int x = 0; x < side; ++x) {
        d[2 * x] = a[x];
        d[2 * x + 1] = b[x];
      }
  }
  for (int si = 0; si < 5; ++si) {
    const int rad = in.r[si], n = 2 * rad + 1, off = R - rad;
    const float* w = in.w2[si];
    gabor_v16f acc[P];
    for (int p = 0; p < P; ++p) acc[p] = gabor_v16f{};
    for (int y = 0; y < n; ++y) {
      const std::size_t at = std::size_t((y + off) * side + off) * 2;
      for (int x = 0; x < n; ++x, w += 16) {
        gabor_v16f t;
        std::memcpy(&t, w, sizeof t);
        for (int p = 0; p < P; ++p) {
          double q;
          std::memcpy(&q, &pairs[p][at + std::size_t(2 * x)], sizeof q);
          const gabor_v8d qq = {q, q, q, q, q, q, q, q};  // a broadcast, no arithmetic on the bits
          acc[p] += t * (gabor_v16f)qq;                   // the same 64 bytes as 16 floats
        }
      }
    }
    for (int p = 0; p < P; ++p)
      for (int o = 0; o < 8; ++o) {
        out[2 * p][si][o] = acc[p][2 * o];
        out[2 * p + 1][si][o] = acc[p][2 * o + 1];
      }
  }
}

/// gabor_pairs for the first n <= kGaborBatch samples: eight pairs where there are more than
/// eight samples, else four, two or one (a pair short of its second sample repeats the first,
/// not written out).
__attribute__((target("arch=x86-64-v4"), optimize("fp-contract=off"))) inline void gabor_responses_v4(const GaborKernelInput& in, const int* u,
                                                                                                      const int* v, int n, float (*out)[5][8]) {
  static_assert(kGaborBatch == 16, "up to eight pairs");
  int pu[kGaborBatch], pv[kGaborBatch];
  for (int s = 0; s < kGaborBatch; ++s) {
    pu[s] = u[s < n ? s : 0];
    pv[s] = v[s < n ? s : 0];
  }
  float g[kGaborBatch][5][8];
  if (n > 8)
    gabor_pairs<8>(in, pu, pv, g);
  else if (n > 4)
    gabor_pairs<4>(in, pu, pv, g);
  else if (n > 2)
    gabor_pairs<2>(in, pu, pv, g);
  else
    gabor_pairs<1>(in, pu, pv, g);
  std::memcpy(out, g, std::size_t(n) * sizeof g[0]);
}

/// The responses of the first n <= kGaborBatch samples: gabor_responses_v4 where the CPU has
/// AVX-512 and the doubled weights are given, else gabor_responses_impl's clones.
inline void gabor_responses(const GaborKernelInput& in, const int* u, const int* v, int n, float (*out)[5][8]) {
  if (in.w2[0] && cpu_has_x86_64_v4())
    gabor_responses_v4(in, u, v, n, out);
  else
    gabor_responses_v3(in, u, v, n, out);
}
#else
/// gabor_responses_impl, built for the compiler's target.
inline void gabor_responses(const GaborKernelInput& in, const int* u, const int* v, int n, float (*out)[5][8]) {
  gabor_responses_impl(in, u, v, n, out);
}
#endif

}  // namespace gestalt::detail

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
