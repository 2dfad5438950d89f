#pragma once
/// \file patch_graph.hpp
/// The patch graph: one node per surface, one edge per pair of surfaces that touch in the image
/// (2D neighbours), flagged as 3D neighbours when border points are closer than d_max = kNeighbor3dFactor·z (core/constants.hpp),
/// with the border pixel pairs of every edge. Computed once per frame and shared by all relations.
#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

#include "gestalt/core/frame.hpp"
#include "gestalt/core/surface_set.hpp"
#include "gestalt/signal/patch_stats.hpp"

namespace gestalt {

/// The graph of neighbouring surfaces of one frame: an edge per pair of surfaces that touch in
/// the image, with their shared border; the structural relations are evaluated on its edges.
struct PatchGraph {
  /// A 2D-neighbouring pair a < b; border pixel pairs [first, first + count) of border_pairs,
  /// each (pixel of a, pixel of b) 4-neighbours.
  struct Edge {
    std::int32_t a = 0;           ///< the lower surface index
    std::int32_t b = 0;           ///< the higher surface index
    bool neighbors_3d = false;    ///< some border pixel pair is also close in 3D
    std::uint32_t border_2d = 0;  ///< border pixel pairs in the image
    std::uint32_t border_3d = 0;  ///< of them, those close in 3D (neighbor_3d_factor · z)
    std::uint32_t first = 0;      ///< first border pair in border_pairs
    std::uint32_t count = 0;      ///< border pairs of this edge
  };
  std::vector<Edge> edges;                                            ///< the edges, by (a, b)
  std::vector<std::pair<std::uint32_t, std::uint32_t>> border_pairs;  ///< every edge's border pixel pairs (pixel of a, pixel of b)
  std::size_t nodes = 0;                                              ///< surfaces

  /// Builds the graph from a surface set; d_max = neighbor_3d_factor · z.
  void build(const RgbdFrame&, const SurfaceSet& s) {
    const PatchMap& pm = s.map;
    nodes = pm.size();
    edges.clear();
    edges.reserve(pm.adjacency.size());
    for (const auto& adj : pm.adjacency) {
      Edge e;
      e.a = adj.a;
      e.b = adj.b;
      e.border_2d = adj.border_2d;
      e.border_3d = adj.border_3d;
      e.neighbors_3d = adj.border_3d > 0;
      edges.push_back(e);
    }
    // Border pairs grouped by edge: count, offsets, fill (raster order within an edge).
    std::vector<std::uint32_t> fill(edges.size(), 0);
    std::uint32_t total = 0;
    for (std::size_t k = 0; k < edges.size(); ++k) {
      edges[k].first = total;
      total += edges[k].border_2d;
    }
    border_pairs.resize(total);
    // Consecutive border pairs mostly belong to one edge: its index is kept for the next pair.
    std::int32_t last_a = -1, last_b = -1;
    std::size_t edge = 0;
    for_each_border_pair(pm.labels, [&](std::size_t i, std::size_t j, std::int32_t a, std::int32_t b) {
      if (a != last_a || b != last_b) {
        edge = std::size_t(pm.find_adjacency(a, b) - pm.adjacency.data());
        last_a = a;
        last_b = b;
      }
      border_pairs[edges[edge].first + fill[edge]++] =
          a < b ? std::make_pair(std::uint32_t(i), std::uint32_t(j)) : std::make_pair(std::uint32_t(j), std::uint32_t(i));
    });
    for (std::size_t k = 0; k < edges.size(); ++k) edges[k].count = fill[k];
  }
  /// The first of e's border pixel pairs.
  const std::pair<std::uint32_t, std::uint32_t>* begin(const Edge& e) const { return border_pairs.data() + e.first; }
  /// Past the last of e's border pixel pairs.
  const std::pair<std::uint32_t, std::uint32_t>* end(const Edge& e) const { return border_pairs.data() + e.first + e.count; }
};

}  // namespace gestalt
