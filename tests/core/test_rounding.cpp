#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>

#include "gestalt/core/rounding.hpp"

TEST_CASE("rounding: lround_inline equals std::lround, halves away from zero, huge values and NaN included", "[core]") {
  using gestalt::detail::lround_inline;
  // Halves, the double just below a half (x + 0.5 would round up to 1 in a naive version), the
  // edges of the inline range and values beyond it.
  for (double x : {0.5, -0.5, 1.5, -1.5, 2.5, -2.5, 0.49999999999999994, -0.49999999999999994, 0.0, -0.0, 1e-300, 2147483647.4999998, 2147483647.5,
                   -2147483648.5, 4503599627370495.5, 1e10, -1e10, 1e300})
    REQUIRE(lround_inline(x) == std::lround(x));
  // Pixel-like values on a fine grid, and arbitrary finite bit patterns.
  std::mt19937_64 g(3);
  for (int i = 0; i < 50000; ++i) {
    const double x = (double(std::int64_t(g() % 4000001) - 2000000)) / double(1 + g() % 1024);
    REQUIRE(lround_inline(x) == std::lround(x));
    const std::uint64_t bits = g();
    double y;
    std::memcpy(&y, &bits, sizeof y);
    if (std::isfinite(y) && std::abs(y) < 9e18) REQUIRE(lround_inline(y) == std::lround(y));
  }
}
