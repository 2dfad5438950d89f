#pragma once
/// \file edge_chains.hpp
/// Signal level of the 2D grouping: linking Canny edge pixels into ordered 8-connected chains,
/// the input of the Rosin & West segmentation into lines and arcs.
#include <array>
#include <cstdint>
#include <cstring>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/image.hpp"

namespace gestalt::grouping2d {

/// An ordered run of edge pixels; consecutive pixels are 8-neighbours. closed means the last
/// pixel is an 8-neighbour of the first (a loop).
struct EdgeChain {
  std::vector<Eigen::Vector2i> points;  ///< the pixels (u, v), in order
  bool closed = false;                  ///< the chain is a loop
};

namespace detail {
inline constexpr std::array<int, 8> kDu = {1, 0, -1, 0, 1, -1, -1, 1};  // 4-neighbours first
inline constexpr std::array<int, 8> kDv = {0, 1, 0, -1, 1, 1, -1, -1};
}  // namespace detail

/// Links the non-zero pixels of an edge image into chains. Tracing starts at chain ends (pixels
/// with one edge neighbour) so open contours come out whole, then at any pixel left (loops);
/// at a branching pixel one branch is continued and the others start chains of their own.
/// Chains shorter than min_length pixels are dropped.
inline std::vector<EdgeChain> link_edge_chains(const Image<std::uint8_t>& edges, int min_length = 8) {
  const int W = edges.width(), H = edges.height();
  std::vector<EdgeChain> chains;
  if (W == 0 || H == 0) return chains;
  Image<std::uint8_t> left(W, H, 0);
  for (std::size_t i = 0; i < edges.size(); ++i) left[i] = edges[i] ? 1 : 0;
  auto neighbours = [&](int u, int v) {
    int n = 0;
    for (int k = 0; k < 8; ++k) {
      const int x = u + detail::kDu[std::size_t(k)], y = v + detail::kDv[std::size_t(k)];
      n += (left.contains(x, y) && left(x, y)) ? 1 : 0;
    }
    return n;
  };
  std::vector<Eigen::Vector2i> fwd, bwd;
  auto trace = [&](int u, int v, std::vector<Eigen::Vector2i>& out) {
    // Walks from (u, v), which is already taken, along untaken pixels.
    for (;;) {
      int next = -1;
      for (int k = 0; k < 8; ++k) {
        const int x = u + detail::kDu[std::size_t(k)], y = v + detail::kDv[std::size_t(k)];
        if (left.contains(x, y) && left(x, y)) {
          next = k;
          break;
        }
      }
      if (next < 0) return;
      u += detail::kDu[std::size_t(next)];
      v += detail::kDv[std::size_t(next)];
      left(u, v) = 0;
      out.emplace_back(u, v);
    }
  };
  auto emit = [&](int u0, int v0) {
    fwd.clear();
    bwd.clear();
    left(u0, v0) = 0;
    trace(u0, v0, fwd);
    trace(u0, v0, bwd);  // the other way from the seed (loops and mid-chain seeds)
    if (int(fwd.size() + bwd.size()) + 1 < min_length) return;
    EdgeChain c;
    c.points.reserve(fwd.size() + bwd.size() + 1);
    for (auto it = bwd.rbegin(); it != bwd.rend(); ++it) c.points.push_back(*it);
    c.points.emplace_back(u0, v0);
    c.points.insert(c.points.end(), fwd.begin(), fwd.end());
    const Eigen::Vector2i d = c.points.front() - c.points.back();
    c.closed = c.points.size() > 4 && std::abs(d.x()) <= 1 && std::abs(d.y()) <= 1;
    chains.push_back(std::move(c));
  };
  // The first pixel at or after u of row v still left (W if none): edge images are mostly
  // empty, so eight pixels at a time are skipped while all are zero. Tracing only takes pixels,
  // so a stretch found empty stays empty.
  auto next_left = [&](int u, int v) {
    const std::uint8_t* const row = &left(0, v);
    for (; u + 8 <= W; u += 8) {
      std::uint64_t w;
      std::memcpy(&w, row + u, sizeof w);
      if (w != 0) break;
    }
    for (; u < W; ++u)
      if (row[u]) return u;
    return W;
  };
  for (int v = 0; v < H; ++v)
    for (int u = next_left(0, v); u < W; u = next_left(u + 1, v))
      if (neighbours(u, v) == 1) emit(u, v);
  for (int v = 0; v < H; ++v)
    for (int u = next_left(0, v); u < W; u = next_left(u + 1, v)) emit(u, v);
  return chains;
}

}  // namespace gestalt::grouping2d
