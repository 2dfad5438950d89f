#pragma once
/// \file target_clones.hpp
/// Whether gestalt's kernels get run-time clones for wider vector units (GESTALT_TARGET_CLONES):
/// GCC on x86-64 building for the baseline, outside the sanitizers. Users' compile flags are
/// untouched; each cloned kernel says whether its clones give the baseline's values bit for bit.

// Not under the sanitizers: a clone's resolver runs while the program is relocated, before the
// sanitizer's runtime is up, and instrumented it crashes there. A build that already targets
// AVX2 (-mavx2, -march=native) gets no clones: it needs none, and GCC 12 fails with an internal
// error on clones on top of it. GESTALT_NO_TARGET_CLONES turns them off.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__) && \
    !defined(__AVX2__) && !defined(GESTALT_NO_TARGET_CLONES)
#define GESTALT_TARGET_CLONES 1
#endif

#if defined(GESTALT_TARGET_CLONES)
namespace gestalt::detail {
/// Whether this CPU runs x86-64-v4 code (AVX-512 F, BW, DQ, VL, CD with AVX2 and FMA): the
/// kernels written for it are called only then.
inline bool cpu_has_x86_64_v4() {
  static const bool has = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq") &&
                          __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx2") &&
                          __builtin_cpu_supports("fma");
  return has;
}
}  // namespace gestalt::detail
#endif
