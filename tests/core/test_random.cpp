#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "gestalt/core/random.hpp"

using namespace gestalt;

TEST_CASE("random: our distributions are fixed by their engine, and equal libstdc++'s on it", "[core]") {
  std::mt19937_64 a(7), b(7);
#ifdef __GLIBCXX__
  // The grouping and the plane RANSAC drew from libstdc++'s distributions before; ours give the
  // same values, so no result changed when they replaced them.
  for (std::uint64_t n : {1ull, 2ull, 3ull, 7ull, 1000ull, 4000000007ull, (1ull << 63) + 5}) {
    std::uniform_int_distribution<std::uint64_t> pick(0, n - 1);
    for (int k = 0; k < 200; ++k) REQUIRE(gestalt::detail::uniform_index(a, n) == pick(b));
  }
  for (double lambda : {0.01, 0.5, 1.0, 3.0}) {
    std::exponential_distribution<double> ex(lambda);
    for (int k = 0; k < 200; ++k) REQUIRE(gestalt::detail::exponential(a, lambda) == ex(b));
  }
#endif
  // Properties: indices in range and about uniform; exponential mean about 1 / lambda.
  std::vector<int> hist(5, 0);
  for (int k = 0; k < 50000; ++k) {
    const auto i = gestalt::detail::uniform_index(a, 5);
    REQUIRE(i < 5);
    ++hist[std::size_t(i)];
  }
  for (int h : hist) CHECK(std::abs(h - 10000) < 500);
  double sum = 0;
  for (int k = 0; k < 50000; ++k) sum += gestalt::detail::exponential(a, 2.0);
  CHECK(sum / 50000 == Approx(0.5).epsilon(0.03));
}

TEST_CASE("random: SplitMix64 is one generator for scenes and shuffles", "[core]") {
  gestalt::detail::Rng r(3);
  const std::uint64_t first = r.next();
  CHECK(gestalt::detail::Rng(3).next() == first);
  CHECK(gestalt::detail::Rng::from_state(3 * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull).next() == first);
  std::vector<std::size_t> v(20);
  std::iota(v.begin(), v.end(), 0);
  auto w = v;
  gestalt::detail::seeded_shuffle(v, 5);
  gestalt::detail::seeded_shuffle(w, 5);
  CHECK(v == w);
  std::vector<std::size_t> sorted = v;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t k = 0; k < sorted.size(); ++k) CHECK(sorted[k] == k);  // a permutation
  auto u = sorted;
  gestalt::detail::seeded_shuffle(u, 6);
  CHECK(u != v);
}
