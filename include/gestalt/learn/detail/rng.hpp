#pragma once
/// \file rng.hpp
/// Deterministic shuffling for folds (same result on every platform).
#include <cstdint>
#include <utility>
#include <vector>

namespace gestalt::detail {

/// Fisher–Yates shuffle driven by SplitMix64 from seed.
inline void seeded_shuffle(std::vector<std::size_t>& v, std::uint64_t seed) {
  std::uint64_t s = seed * 0x9E3779B97F4A7C15ull + 1;
  auto next = [&] {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  };
  for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[std::size_t(next() % i)]);
}

}  // namespace gestalt::detail
