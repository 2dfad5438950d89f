#pragma once
// Deterministic synthetic data sets of different shapes for the classifier tests and benchmarks.
#include <cmath>
#include <vector>

#include "gestalt/learn/dataset.hpp"
#include "gestalt/synth/scene.hpp"  // detail::Rng

namespace gestalt::test {

struct Data {
  FeatureMatrix X;
  std::vector<int> y;
};

/// Two noisy concentric rings in 2D (class 1 inside), plus `extra` pure-noise dimensions.
inline Data rings(std::size_t n, std::uint64_t seed, int extra = 0) {
  detail::Rng r(seed);
  Data d;
  d.X.resize(Eigen::Index(n), 2 + extra);
  d.y.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int c = int(r.next() & 1);
    const double rad = (c ? 1.0 : 2.0) + 0.35 * r.normal(), a = r.uniform(0, 6.283185307179586);
    d.X(Eigen::Index(i), 0) = rad * std::cos(a);
    d.X(Eigen::Index(i), 1) = rad * std::sin(a);
    for (int k = 0; k < extra; ++k) d.X(Eigen::Index(i), 2 + k) = r.normal();
    d.y[i] = c;
  }
  return d;
}

/// Checkerboard (XOR of signs) in the first 3 of `dims` dimensions, 10 % label noise.
inline Data checkerboard(std::size_t n, std::uint64_t seed, int dims = 5) {
  detail::Rng r(seed);
  Data d;
  d.X.resize(Eigen::Index(n), dims);
  d.y.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    int parity = 0;
    for (int k = 0; k < dims; ++k) {
      const double v = r.uniform(-1, 1);
      d.X(Eigen::Index(i), k) = v;
      if (k < 3) parity ^= v > 0;
    }
    d.y[i] = r.uniform() < 0.1 ? 1 - parity : parity;
  }
  return d;
}

/// Two Gaussian blobs in `dims` dimensions, unbalanced (share of class 1 = pos_share).
inline Data blobs(std::size_t n, std::uint64_t seed, int dims = 4, double pos_share = 0.5) {
  detail::Rng r(seed);
  Data d;
  d.X.resize(Eigen::Index(n), dims);
  d.y.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int c = r.uniform() < pos_share;
    for (int k = 0; k < dims; ++k) d.X(Eigen::Index(i), k) = r.normal() + (c ? 1.5 : -1.5) * (k == 0) + 3.0 * k;
    d.y[i] = c;
  }
  return d;
}

}  // namespace gestalt::test
