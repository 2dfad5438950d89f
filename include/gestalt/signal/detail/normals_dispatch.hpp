#pragma once
/// \file normals_dispatch.hpp
/// Run-time choice of the normals kernel: x86-64-v4 (AVX-512, 16 lanes) or x86-64-v3 (AVX2 + FMA,
/// 8 lanes) clones where GCC can build them and the CPU has them, the portable 8-lane kernel
/// otherwise (GESTALT_NORMALS_DISPATCH says which).
#include <cstddef>
#include <cstdint>

#include "gestalt/signal/detail/normals_kernel.hpp"
#include "gestalt/core/target_clones.hpp"

// 32- and 64-byte vector-extension types are only passed between inline functions of these
// files, so the ABI note GCC and Clang give for them without AVX does not concern users.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace gestalt::detail {

#if defined(GESTALT_TARGET_CLONES)
#define GESTALT_NORMALS_DISPATCH 1
// The fast paths contract a·b + c, so their output differs from the SSE2 path's in the last bits;
// on one machine the output is the same for any thread count.
/// AVX-512 (x86-64-v4): sixteen centres per block.
__attribute__((target("arch=x86-64-v4"), optimize("fp-contract=fast", "no-math-errno"))) inline void normals_rows_v4(
    const NormalsKernel<16, true>::Input& in, NormalMap& out, int v0, int v1) {
  NormalsKernel<16, true>::rows(in, out, v0, v1);
}
/// AVX2 + FMA (x86-64-v3) or the SSE2 baseline: eight centres per block.
__attribute__((target_clones("arch=x86-64-v3", "default"), optimize("fp-contract=fast", "no-math-errno"))) inline void normals_rows_v3(
    const NormalsKernel<8>::Input& in, NormalMap& out, int v0, int v1) {
  NormalsKernel<8>::rows(in, out, v0, v1);
}
__attribute__((target("arch=x86-64-v4"))) inline void normals_fill_v4(const float* src0, std::ptrdiff_t src_row, const std::uint8_t* valid,
                                                                      float* dst, std::size_t PW, int W, int H, float kappa) {
  normals_fill_rows(src0, src_row, valid, dst, PW, W, H, kappa);
}
__attribute__((target_clones("arch=x86-64-v3", "default"))) inline void normals_fill_v3(const float* src0, std::ptrdiff_t src_row,
                                                                                        const std::uint8_t* valid, float* dst, std::size_t PW, int W,
                                                                                        int H, float kappa) {
  normals_fill_rows(src0, src_row, valid, dst, PW, W, H, kappa);
}
inline void normals_fill(const float* src0, std::ptrdiff_t src_row, const std::uint8_t* valid, float* dst, std::size_t PW, int W, int H,
                         float kappa) {
  if (cpu_has_x86_64_v4())
    normals_fill_v4(src0, src_row, valid, dst, PW, W, H, kappa);
  else
    normals_fill_v3(src0, src_row, valid, dst, PW, W, H, kappa);
}
#else
inline void normals_fill(const float* src0, std::ptrdiff_t src_row, const std::uint8_t* valid, float* dst, std::size_t PW, int W, int H,
                         float kappa) {
  normals_fill_rows(src0, src_row, valid, dst, PW, W, H, kappa);
}
#endif

}  // namespace gestalt::detail

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
