#pragma once
/// \file gabor_kernel.hpp
/// The Gabor bank's responses at one sample of the half-resolution grey image (structural/
/// features.hpp): the six orientations of a size are the lanes of one 8-float vector per tap, so
/// a tap is one multiply and one add of eight lanes. Where GCC can build clones and the CPU has
/// AVX2, those are 256-bit instructions (core/target_clones.hpp says when); the
/// baseline splits them into two 4-float halves. Products and sums are not contracted into fused
/// multiply-adds in either, so both give the same responses, bit for bit. A build that targets
/// AVX2 itself (-march=native) has no clones, and its own flags decide about contraction.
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
  int r[5] = {};                ///< per size: the kernel's radius
};

/// Samples whose responses are taken together: each has its own chain of sums, so the adds of
/// one tap do not wait for each other (one chain is bound by the add's latency).
constexpr int kGaborBatch = 4;

/// out[s][size][orientation]: the responses at half-image pixels (u[s], v[s]), s < kGaborBatch;
/// each sample's sums run over the taps in the same order as for a sample alone.
inline __attribute__((always_inline)) void gabor_responses_impl(const GaborKernelInput& in, const int* u, const int* v, float (*out)[5][8]) {
  for (int si = 0; si < 5; ++si) {
    const int rad = in.r[si], side = 2 * rad + 1;
    const gabor_v8f* w = in.w[si];
    gabor_v8f a0{0, 0, 0, 0, 0, 0, 0, 0}, a1 = a0, a2 = a0, a3 = a0;
    const float* row[kGaborBatch];
    for (int s = 0; s < kGaborBatch; ++s) row[s] = in.half + std::size_t(v[s] + in.pad - rad) * in.stride + std::size_t(u[s] + in.pad - rad);
    for (int y = 0; y < side; ++y) {
      for (int x = 0; x < side; ++x, ++w) {
        // An unaligned load: a std::vector of these need not be 32-byte aligned.
        gabor_v8f t;
        std::memcpy(&t, w, sizeof t);
        a0 += t * row[0][x];
        a1 += t * row[1][x];
        a2 += t * row[2][x];
        a3 += t * row[3][x];
      }
      for (int s = 0; s < kGaborBatch; ++s) row[s] += in.stride;
    }
    for (int o = 0; o < 8; ++o) {
      out[0][si][o] = a0[o];
      out[1][si][o] = a1[o];
      out[2][si][o] = a2[o];
      out[3][si][o] = a3[o];
    }
  }
}

#if defined(GESTALT_TARGET_CLONES)
/// gabor_responses_impl: AVX2 where the CPU has it, the baseline otherwise.
__attribute__((target_clones("arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline void gabor_responses(const GaborKernelInput& in,
                                                                                                                     const int* u, const int* v,
                                                                                                                     float (*out)[5][8]) {
  gabor_responses_impl(in, u, v, out);
}
#else
/// gabor_responses_impl, built for the compiler's target.
inline void gabor_responses(const GaborKernelInput& in, const int* u, const int* v, float (*out)[5][8]) { gabor_responses_impl(in, u, v, out); }
#endif

}  // namespace gestalt::detail

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
