#pragma once
/// \file rbf_sum.hpp
/// The RBF decision sum Σ coef_i exp(−γ‖sv_i − x‖²) of SvmModel over support vectors stored in
/// blocks of eight, feature by feature, so that eight kernel terms are computed side by side;
/// with an exponential of its own (exp_nonpositive), written in plain IEEE operations, that
/// vectorises with them. In the clones every operation is rounded as written (uncontracted, no
/// reassociation), so the sum is the same to the bit on every CPU: the baseline, AVX2 and AVX-512
/// clones, scalar or vectorised. A build that targets AVX2 itself (-march=native) has no clones,
/// and its own flags decide about contraction.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "gestalt/core/target_clones.hpp"

// 64-byte vector-extension types are only passed between inline functions of this file, so the
// ABI note GCC and Clang give for them without AVX-512 does not concern users.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace gestalt::detail {

/// 1/k! for the Taylor polynomial of exp on [−ln2/2, ln2/2], each the double nearest the true
/// value (k! is exact in double for k ≤ 18, and the division is correctly rounded).
constexpr double inv_factorial(int k) {
  double f = 1;
  for (int i = 2; i <= k; ++i) f *= i;
  return 1.0 / f;
}

/// Eight doubles (and their bits) as one GCC/Clang vector: each operation on it is the same
/// IEEE operation lane by lane, in whatever registers the target has (two SSE2 halves, ..., one
/// AVX-512 register).
typedef double RbfLanes __attribute__((vector_size(64)));
typedef std::uint64_t RbfBits __attribute__((vector_size(64)));
typedef std::int64_t RbfMask __attribute__((vector_size(64)));

/// e = e^x lane by lane for x ≤ 0 (the RBF kernel's argument), within 2 ulp of the true value; 0
/// below −708, where e^x < 3.3e−308 (subnormal results are not formed). Range reduction
/// x = k·ln2 + r with |r| ≤ ln2/2 (ln2 split in a high part with 20 trailing zero bits, so
/// k·ln2_hi is exact for |k| < 2^20) and e^r from its Taylor polynomial to degree 13
/// (truncation below 5e−18), then 2^k from the exponent bits.
inline __attribute__((always_inline)) void exp_nonpositive(const RbfLanes& x, RbfLanes& e) {
  constexpr double log2e = 1.4426950408889634074;   // 1/ln 2
  constexpr double ln2_hi = 0x1.62e42fee00000p-1;   // ln 2, its high 33 bits
  constexpr double ln2_lo = 0x1.a39ef35793c76p-33;  // ln 2 − ln2_hi
  constexpr double round_shift = 0x1.8p52;          // adding it rounds to an integer in the low bits
  RbfLanes kd = x * log2e + round_shift;
  RbfBits kbits;
  std::memcpy(&kbits, &kd, sizeof kbits);
  kd -= round_shift;
  const RbfLanes r = (x - kd * ln2_hi) - kd * ln2_lo;
  RbfLanes p = r * inv_factorial(13) + inv_factorial(12);
  p = p * r + inv_factorial(11);
  p = p * r + inv_factorial(10);
  p = p * r + inv_factorial(9);
  p = p * r + inv_factorial(8);
  p = p * r + inv_factorial(7);
  p = p * r + inv_factorial(6);
  p = p * r + inv_factorial(5);
  p = p * r + inv_factorial(4);
  p = p * r + inv_factorial(3);
  p = p * r + inv_factorial(2);
  p = p * r + 1.0;
  p = p * r + 1.0;
  // The low bits of kbits hold k (two's complement); k + 1023 in [2, 1023] for x ≥ −708 is the
  // biased exponent of 2^k.
  const RbfBits sbits = (kbits + 1023u) << 52;
  RbfLanes scale;
  std::memcpy(&scale, &sbits, sizeof scale);
  const RbfLanes y = p * scale;
  const RbfMask keep = x >= -708.0;  // all ones where x ≥ −708
  RbfMask out;
  std::memcpy(&out, &y, sizeof out);
  out &= keep;
  std::memcpy(&e, &out, sizeof e);
}

/// Support vectors per block of rbf_blocks_sum.
constexpr std::size_t kRbfBlock = 8;

/// Adds to acc[l] (l < 8) the terms coef_i · e^(neg_gamma · ‖sv_i − x‖²) of the support vectors
/// i ≡ l (mod 8). sv: nblocks blocks of dim × 8 values, value k of vector 8b + l at
/// b·8·dim + 8k + l; coef: 8·nblocks values (padding vectors have coef 0). ‖sv_i − x‖² is
/// summed over k in order, as one loop over the features would.
inline __attribute__((always_inline)) void rbf_blocks_sum_impl(const double* sv, const double* coef, std::size_t nblocks, const double* x,
                                                               std::size_t dim, double neg_gamma, double* acc) {
  RbfLanes a;
  std::memcpy(&a, acc, sizeof a);
  for (std::size_t b = 0; b < nblocks; ++b) {
    const double* B = sv + b * kRbfBlock * dim;
    RbfLanes d = {};
    for (std::size_t k = 0; k < dim; ++k) {
      RbfLanes v;
      std::memcpy(&v, B + k * kRbfBlock, sizeof v);
      const RbfLanes t = v - x[k];
      d += t * t;
    }
    RbfLanes c;
    std::memcpy(&c, coef + b * kRbfBlock, sizeof c);
    RbfLanes e;
    exp_nonpositive(neg_gamma * d, e);
    a += c * e;
  }
  std::memcpy(acc, &a, sizeof a);
}

#if defined(GESTALT_TARGET_CLONES)
/// rbf_blocks_sum_impl with AVX-512 or AVX2 where the CPU has them.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline void rbf_blocks_sum(
    const double* sv, const double* coef, std::size_t nblocks, const double* x, std::size_t dim, double neg_gamma, double* acc) {
  rbf_blocks_sum_impl(sv, coef, nblocks, x, dim, neg_gamma, acc);
}
#else
/// rbf_blocks_sum_impl, built for the compiler's target.
inline void rbf_blocks_sum(const double* sv, const double* coef, std::size_t nblocks, const double* x, std::size_t dim, double neg_gamma,
                           double* acc) {
  rbf_blocks_sum_impl(sv, coef, nblocks, x, dim, neg_gamma, acc);
}
#endif

/// e^x of one x ≤ 0 as exp_nonpositive computes it (for tests and scalar callers).
inline double exp_nonpositive(double x) {
  const RbfLanes v = {x, x, x, x, x, x, x, x};
  RbfLanes e;
  exp_nonpositive(v, e);
  return e[0];
}

}  // namespace gestalt::detail

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
