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
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <queue>
#include <tuple>
#include <type_traits>
#include <vector>

#include "gestalt/core/policies.hpp"
#include "gestalt/core/disjoint_sets.hpp"
#include "gestalt/core/error.hpp"

namespace gestalt {

namespace detail {
inline void check_edges(std::size_t nodes, const std::vector<WeightedEdge>& edges, const std::vector<double>& node_pixels, const char* who) {
  const std::string w = who;
  if (!node_pixels.empty() && node_pixels.size() != nodes) throw InvalidArgument(w + ": node_pixels must be empty or one per node");
  for (const auto& e : edges) {
    if (e.a < 0 || e.b < 0 || std::size_t(e.a) >= nodes || std::size_t(e.b) >= nodes) throw InvalidArgument(w + ": edge refers to a node out of range");
    if (!(e.w >= 0 && e.w <= 1)) throw InvalidArgument(w + ": edge weight must be in [0, 1]");
    if (!(e.length >= 0) || std::isinf(e.length)) throw InvalidArgument(w + ": edge length must be finite and >= 0");
  }
}
}  // namespace detail

/// The partition policies below, by what they assume:
///  - FelzenszwalbPartitioner: the seed's choice; merges along the weakest edges while an edge is
///    below the components' internal variation Int(C) + k/|C|. Int(C) is the largest weight inside,
///    so one uncertain edge inside a component lets it accept equally uncertain edges outside.
///  - ThresholdPartitioner: connected components of the confident edges; one wrong edge merges.
///  - GreedyContractionPartitioner: correlation clustering (multicut) by greedy additive edge
///    contraction; all edges between two components vote, by their log-odds.

/// Felzenszwalb & Huttenlocher (IJCV 2004): edges in increasing weight; components A, B merge
/// over edge w when w <= min(Int(A) + τ(A), Int(B) + τ(B)), τ(C) = k / |C|. |C| counts pixels
/// (default; k in pixels) or patches (the seed's §4.8 setting is k = 0.5 over patches).
struct FelzenszwalbPartitioner {
  /// What |C| in τ(C) = k / |C| counts.
  enum class SizeMeasure {
    patches,  ///< the surfaces in the component
    pixels    ///< the pixels of its surfaces
  };
  /// Parameters of the Felzenszwalb–Huttenlocher merge.
  struct Params {
    double k = 1000;                         ///< chosen on mOSD learn, leave-one-category-out (docs/results.md)
    SizeMeasure size = SizeMeasure::pixels;  ///< what |C| counts
  };
  /// Its parameters, checked at each call that uses them.
  Params params;

  /// The Partitioner contract (core/policies.hpp): labels[i] = the component of node i, numbered
  /// 0, 1, ... in node order; edges carry w = 1 − P(same); node_pixels[i] = pixels of node i.
  void partition(std::size_t nodes, const std::vector<WeightedEdge>& edges, const std::vector<double>& node_pixels,
                 std::vector<int>& labels) const {
    detail::require(params.k >= 0 && std::isfinite(params.k), "FelzenszwalbPartitioner::Params::k must be finite and >= 0");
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
  /// Parameters of the threshold partition.
  struct Params {
    double threshold = 0.5;  ///< edges with w below this (P(same) above 1 − this) join, in [0, 1]
  };
  /// Its parameters, checked at each call that uses them.
  Params params;

  /// The Partitioner contract (core/policies.hpp): labels[i] = the component of node i, numbered
  /// 0, 1, ... in node order; edges carry w = 1 − P(same); node_pixels[i] = pixels of node i.
  void partition(std::size_t nodes, const std::vector<WeightedEdge>& edges, const std::vector<double>& node_pixels,
                 std::vector<int>& labels) const {
    detail::require_in(params.threshold, 0, 1, "ThresholdPartitioner::Params::threshold");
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

/// Correlation clustering of the patch graph (the multicut objective) by greedy additive edge
/// contraction (Keuper et al., ICCV 2015): every edge carries the log-odds
/// c = log(P / (1 − P)) − log(p0 / (1 − p0)) of P = 1 − w; parallel edges between two components
/// add up; the pair of components with the largest summed c > 0 is contracted, until none is left.
/// So two components merge when the edges between them, together, say "same object" more than
/// "different"; a single confident edge cannot be outvoted by nothing, but several confident
/// "different" edges outvote one "same" edge. Deterministic (ties broken by node ids); about
/// O(E log E) for the sparse patch graph.
struct GreedyContractionPartitioner {
  /// Parameters of the greedy contraction.
  struct Params {
    double prior = 0.85;         ///< p0: P(same) at which an edge is neutral, in (0, 1); chosen on mOSD learn (docs/results.md)
    double clamp = 1e-4;         ///< P is clamped to [clamp, 1 − clamp] before the log-odds
    /// Each edge's log-odds count length^border_exponent times (0: every edge once; 1: in
    /// proportion to its border length; 0.5 in between).
    double border_exponent = 0;
    /// Components of fewer pixels than this (node_pixels; 0 = off) are then contracted, the
    /// smallest first, into the neighbouring component with the largest summed log-odds, even if
    /// that is negative: fragments too small to carry evidence of their own.
    double min_pixels = 1000;  ///< chosen on mOSD learn with the prior (docs/results.md)
  };
  /// Its parameters, checked at each call that uses them.
  Params params;

  /// The Partitioner contract (core/policies.hpp): labels[i] = the component of node i, numbered
  /// 0, 1, ... in node order; edges carry w = 1 − P(same); node_pixels[i] = pixels of node i.
  void partition(std::size_t nodes, const std::vector<WeightedEdge>& edges, const std::vector<double>& node_pixels,
                 std::vector<int>& labels) const {
    detail::require(params.prior > 0 && params.prior < 1, "GreedyContractionPartitioner::Params::prior must be in (0, 1)");
    detail::require(params.clamp > 0 && params.clamp < 0.5, "GreedyContractionPartitioner::Params::clamp must be in (0, 0.5)");
    detail::require_in(params.border_exponent, 0, 2, "GreedyContractionPartitioner::Params::border_exponent");
    detail::require_in(params.min_pixels, 0, std::numeric_limits<double>::infinity(), "GreedyContractionPartitioner::Params::min_pixels");
    detail::check_edges(nodes, edges, node_pixels, "GreedyContractionPartitioner::partition");
    const double bias = std::log(params.prior / (1 - params.prior));
    std::vector<std::map<int, double>> adj(nodes);
    for (const auto& e : edges) {
      if (e.a == e.b) continue;
      const double p = std::clamp(1.0 - e.w, params.clamp, 1.0 - params.clamp);
      const double c = (std::log(p / (1 - p)) - bias) * (params.border_exponent == 0 ? 1.0 : std::pow(std::max(e.length, 1.0), params.border_exponent));
      adj[std::size_t(e.a)][e.b] += c;
      adj[std::size_t(e.b)][e.a] += c;
    }
    std::vector<int> version(nodes, 0);
    // Components: a contracted b points at its survivor; find() compresses paths.
    detail::DisjointSets sets(nodes, std::vector<double>(nodes, 1.0));
    auto& parent = sets.parent;
    // Merges component b into a: b's edges move to a, parallel ones adding up.
    auto contract = [&](int a, int b) {
      auto& A = adj[std::size_t(a)];
      auto& B = adj[std::size_t(b)];
      A.erase(b);
      for (const auto& [x, cx] : B) {
        if (x == a) continue;
        auto& X = adj[std::size_t(x)];
        X.erase(b);
        X[a] = (A[x] += cx);
      }
      B.clear();
      parent[std::size_t(b)] = a;
    };
    // (cost, -min id, -max id, version of a, version of b): the largest cost first, then the
    // smallest ids, so the order does not depend on the heap's internals.
    using Entry = std::tuple<double, int, int, int, int>;
    std::priority_queue<Entry> heap;
    auto push = [&](int a, int b, double c) {
      if (c <= 0) return;
      if (a > b) std::swap(a, b);
      heap.emplace(c, -a, -b, version[std::size_t(a)], version[std::size_t(b)]);
    };
    for (std::size_t a = 0; a < nodes; ++a)
      for (const auto& [b, c] : adj[a])
        if (int(a) < b) push(int(a), b, c);
    while (!heap.empty()) {
      const auto [c, na, nb, va, vb] = heap.top();
      heap.pop();
      int a = -na, b = -nb;
      if (version[std::size_t(a)] != va || version[std::size_t(b)] != vb) continue;  // stale
      // Contract the smaller adjacency into the larger; the survivor keeps its id.
      if (adj[std::size_t(a)].size() < adj[std::size_t(b)].size()) std::swap(a, b);
      contract(a, b);
      ++version[std::size_t(a)];
      ++version[std::size_t(b)];
      for (const auto& [x, cx] : adj[std::size_t(a)]) push(a, x, cx);
    }
    if (params.min_pixels > 0 && node_pixels.size() == nodes) {
      std::vector<double> px(nodes, 0.0);
      for (std::size_t i = 0; i < nodes; ++i) px[std::size_t(sets.find(int(i)))] += node_pixels[i];
      // (−pixels, −id): the smallest component first; stale entries are skipped by size.
      std::priority_queue<std::pair<double, int>> small;
      for (std::size_t i = 0; i < nodes; ++i)
        if (parent[i] == int(i) && px[i] < params.min_pixels) small.emplace(-px[i], -int(i));
      while (!small.empty()) {
        const auto [npx, nid] = small.top();
        small.pop();
        const int b = -nid;
        if (parent[std::size_t(b)] != b || px[std::size_t(b)] != -npx || adj[std::size_t(b)].empty()) continue;
        int a = -1;
        double best = -std::numeric_limits<double>::infinity();
        for (const auto& [x, cx] : adj[std::size_t(b)])
          if (cx > best) { best = cx; a = x; }
        contract(a, b);
        px[std::size_t(a)] += px[std::size_t(b)];
        if (px[std::size_t(a)] < params.min_pixels) small.emplace(-px[std::size_t(a)], -a);
      }
    }
    sets.dense_labels(labels);  // in node order
  }
};

/// One of the partitioners above, chosen at run time (from a command line or a config file);
/// each keeps its own Params.
struct RuntimePartitioner {
  /// Which partitioner runs.
  enum class Kind {
    greedy_contraction,  ///< GreedyContractionPartitioner
    felzenszwalb,        ///< FelzenszwalbPartitioner
    threshold            ///< ThresholdPartitioner
  };
  /// The choice; each partitioner keeps its own Params below.
  struct Params {
    Kind kind = Kind::greedy_contraction;  ///< the partitioner that runs
  };
  /// Its parameters, checked at each call that uses them.
  Params params;
  GreedyContractionPartitioner greedy_contraction;  ///< runs for Kind::greedy_contraction
  FelzenszwalbPartitioner felzenszwalb;             ///< runs for Kind::felzenszwalb
  ThresholdPartitioner threshold;                   ///< runs for Kind::threshold

  /// The Partitioner contract (core/policies.hpp): labels[i] = the component of node i, numbered
  /// 0, 1, ... in node order; edges carry w = 1 − P(same); node_pixels[i] = pixels of node i.
  void partition(std::size_t nodes, const std::vector<WeightedEdge>& edges, const std::vector<double>& node_pixels,
                 std::vector<int>& labels) const {
    switch (params.kind) {
      case Kind::greedy_contraction: return greedy_contraction.partition(nodes, edges, node_pixels, labels);
      case Kind::felzenszwalb: return felzenszwalb.partition(nodes, edges, node_pixels, labels);
      case Kind::threshold: return threshold.partition(nodes, edges, node_pixels, labels);
    }
    throw InvalidArgument("RuntimePartitioner: unknown kind");
  }
};

namespace detail {
/// The greedy-contraction partitioner a segmenter's partitioner holds, if any.
template <class P>
GreedyContractionPartitioner* greedy_of(P& p) {
  if constexpr (std::is_same_v<std::remove_const_t<P>, GreedyContractionPartitioner>)
    return &p;
  else if constexpr (std::is_same_v<std::remove_const_t<P>, RuntimePartitioner>)
    return &p.greedy_contraction;
  else
    return nullptr;
}
template <class P>
const GreedyContractionPartitioner* greedy_of(const P& p) {
  return greedy_of(const_cast<P&>(p));
}

}  // namespace detail

}  // namespace gestalt
