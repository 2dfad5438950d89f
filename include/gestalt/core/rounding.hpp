#pragma once
/// \file rounding.hpp
/// std::lround without the library call, for the per-pixel loops that round image positions to
/// pixels (search lines, gap samples): GCC does not inline std::lround on the x86-64 baseline.
#include <cmath>

namespace gestalt::detail {

/// std::lround(x), bit for bit: the nearest integer, halves away from zero. Inline for
/// |x| < 2^31; NaN, infinities and larger values go to std::lround itself. The rounding step is
/// branch-free: pixel positions round up or down at random, so a branch on it mispredicts half
/// the time.
inline long lround_inline(double x) {
  if (!(std::abs(x) < 2147483648.0)) return std::lround(x);
  const long t = long(x);          // towards zero
  const double f = x - double(t);  // exact: x and t lie within a factor of two (or t = 0)
  return t + long(f >= 0.5) - long(f <= -0.5);
}

}  // namespace gestalt::detail
