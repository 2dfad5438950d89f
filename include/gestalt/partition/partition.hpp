#pragma once
/// \file partition.hpp
/// The global decision (§4.8): partition the patch graph with edge weights w = 1 − P(same object).
/// The Partitioner policy and two implementations: Felzenszwalb–Huttenlocher and plain
/// thresholded connected components.
///
/// A Partitioner has a nested Params, a member `params`, and
///   void partition(std::size_t nodes, const std::vector<WeightedEdge>& edges,
///                  const std::vector<double>& node_pixels, std::vector<int>& labels) const;
/// writing a dense component id in [0, m) per node.
#include <algorithm>
#include <numeric>
#include <type_traits>
#include <vector>

#include "gestalt/core/error.hpp"

namespace gestalt {

/// An edge of the patch graph with weight w ∈ [0, 1] (1 − P(same)).
struct WeightedEdge {
  int a = 0, b = 0;
  double w = 1;
};

template <class P, class = void>
struct has_partition_member : std::false_type {};
template <class P>
struct has_partition_member<P, std::void_t<decltype(std::declval<const P&>().partition(
                                   std::size_t{}, std::declval<const std::vector<WeightedEdge>&>(), std::declval<const std::vector<double>&>(),
                                   std::declval<std::vector<int>&>()))>> : std::true_type {};

template <class P>
constexpr bool check_partitioner() {
  static_assert(has_partition_member<P>::value,
                "Partitioner: needs `void partition(std::size_t, const std::vector<WeightedEdge>&, const std::vector<double>&, "
                "std::vector<int>&) const`");
  return true;
}

namespace detail {
struct DisjointSets {
  std::vector<int> parent;
  std::vector<double> size;
  std::vector<double> internal;  // largest edge weight inside (Felzenszwalb's Int(C))
  explicit DisjointSets(std::size_t n, const std::vector<double>& sizes) : parent(n), size(sizes), internal(n, 0.0) {
    std::iota(parent.begin(), parent.end(), 0);
  }
  int find(int x) {
    while (parent[std::size_t(x)] != x) {
      parent[std::size_t(x)] = parent[std::size_t(parent[std::size_t(x)])];
      x = parent[std::size_t(x)];
    }
    return x;
  }
  void unite(int a, int b, double w) {
    if (size[std::size_t(a)] < size[std::size_t(b)]) std::swap(a, b);
    parent[std::size_t(b)] = a;
    size[std::size_t(a)] += size[std::size_t(b)];
    internal[std::size_t(a)] = std::max({internal[std::size_t(a)], internal[std::size_t(b)], w});
  }
  void dense_labels(std::vector<int>& labels) {
    const std::size_t n = parent.size();
    std::vector<int> id(n, -1);
    labels.assign(n, 0);
    int next = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const int r = find(int(i));
      if (id[std::size_t(r)] < 0) id[std::size_t(r)] = next++;
      labels[i] = id[std::size_t(r)];
    }
  }
};
inline void check_edges(std::size_t nodes, const std::vector<WeightedEdge>& edges, const std::vector<double>& node_pixels, const char* who) {
  const std::string w = who;
  if (!node_pixels.empty() && node_pixels.size() != nodes) throw InvalidArgument(w + ": node_pixels must be empty or one per node");
  for (const auto& e : edges) {
    if (e.a < 0 || e.b < 0 || std::size_t(e.a) >= nodes || std::size_t(e.b) >= nodes) throw InvalidArgument(w + ": edge refers to a node out of range");
    if (!(e.w >= 0 && e.w <= 1)) throw InvalidArgument(w + ": edge weight must be in [0, 1]");
  }
}
}  // namespace detail

/// Felzenszwalb & Huttenlocher (IJCV 2004): edges in increasing weight; components A, B merge
/// over edge w when w <= min(Int(A) + τ(A), Int(B) + τ(B)), τ(C) = k / |C|. |C| counts patches
/// (default) or pixels (then k is in pixels, and the default k = 0.5 makes τ negligible).
struct FelzenszwalbPartitioner {
  enum class SizeMeasure { patches, pixels };
  struct Params {
    double k = 0.5;
    SizeMeasure size = SizeMeasure::patches;
  };
  Params params;

  void partition(std::size_t nodes, const std::vector<WeightedEdge>& edges, const std::vector<double>& node_pixels,
                 std::vector<int>& labels) const {
    detail::require(params.k >= 0, "FelzenszwalbPartitioner::Params::k must be >= 0");
    detail::check_edges(nodes, edges, node_pixels, "FelzenszwalbPartitioner::partition");
    if (params.size == SizeMeasure::pixels && node_pixels.size() != nodes)
      throw InvalidArgument("FelzenszwalbPartitioner: SizeMeasure::pixels needs node_pixels");
    std::vector<double> sizes = params.size == SizeMeasure::pixels ? node_pixels : std::vector<double>(nodes, 1.0);
    detail::DisjointSets ds(nodes, sizes);
    std::vector<std::size_t> order(edges.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return edges[x].w < edges[y].w; });
    for (std::size_t idx : order) {
      const WeightedEdge& e = edges[idx];
      const int a = ds.find(e.a), b = ds.find(e.b);
      if (a == b) continue;
      const double ta = ds.internal[std::size_t(a)] + params.k / ds.size[std::size_t(a)];
      const double tb = ds.internal[std::size_t(b)] + params.k / ds.size[std::size_t(b)];
      if (e.w <= std::min(ta, tb)) ds.unite(a, b, e.w);
    }
    ds.dense_labels(labels);
  }
};

/// Connected components over edges with w < threshold (P(same) > 1 − threshold).
struct ThresholdPartitioner {
  struct Params {
    double threshold = 0.5;
  };
  Params params;

  void partition(std::size_t nodes, const std::vector<WeightedEdge>& edges, const std::vector<double>& node_pixels,
                 std::vector<int>& labels) const {
    detail::check_edges(nodes, edges, node_pixels, "ThresholdPartitioner::partition");
    detail::DisjointSets ds(nodes, std::vector<double>(nodes, 1.0));
    for (const auto& e : edges) {
      if (e.w >= params.threshold) continue;
      const int a = ds.find(e.a), b = ds.find(e.b);
      if (a != b) ds.unite(a, b, e.w);
    }
    ds.dense_labels(labels);
  }
};

}  // namespace gestalt
