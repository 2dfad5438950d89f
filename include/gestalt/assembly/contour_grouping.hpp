#pragma once
/// \file contour_grouping.hpp
/// One 2D perceptual grouping per frame over the surfaces' contours (thesis §4.7.2): the contour
/// of every surface taking part in the assembly level is linked into chains and split into
/// lines, each line tagged with its surface; the anytime grouper (grouping2d/grouper.hpp) then
/// grows search lines between all of them at once for a fixed number of steps. Its collinearity
/// junctions and closures that join lines of two surfaces are the evidence of the closure and
/// collinearity relations of that pair (assembly/relations.hpp), indexed by pair here so that
/// every pair shares the one grouping.
#include <algorithm>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "gestalt/assembly/contours.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/core/surface_set.hpp"
#include "gestalt/core/thread_pool.hpp"
#include "gestalt/grouping2d/edge_chains.hpp"
#include "gestalt/grouping2d/grouper.hpp"
#include "gestalt/grouping2d/segments.hpp"

namespace gestalt {

/// The 2D perceptual grouping of a frame's surface contours (thesis §4.7): lines fitted to each
/// surface's contour, grown by the anytime grouper into collinearities and closures that join
/// lines of different surfaces, the assembly relations' evidence that the surfaces belong together.
struct ContourGrouping {
  /// How long the grouping runs and its tolerances.
  struct Params {
    /// Search-line steps of the grouping per frame. The grouping is anytime: fewer steps find
    /// fewer (but the most significant) junctions and closures; chosen on mOSD learn
    /// (docs/assembly.md).
    std::size_t steps = 3000;
    int min_chain_pixels = 8;  ///< contour chains shorter than this are not split into lines
    /// The grouper's tolerances; lines come straight from the contours, without edge detection.
    grouping2d::GroupingParams grouping{};
  };

  std::vector<grouping2d::Line> lines;               ///< contour lines of all surfaces (image pixels)
  std::vector<int> owner;                            ///< surface of each line
  std::vector<grouping2d::Junction> collinearities;  ///< between lines of two different surfaces
  std::vector<grouping2d::Closure> closures;         ///< holding lines of at least two surfaces
  ///@{
  /// Per pair of surfaces (a < b): indices into collinearities and into closures.
  std::map<std::pair<int, int>, std::vector<int>> pair_collinearities, pair_closures;
  ///@}
  std::size_t steps_done = 0;  ///< search-line steps the last compute() ran

  /// Groups the contours of the surfaces k with use[k] != 0. With a pool, the surfaces'
  /// contours are split into lines on its threads (the grouping itself is one sequence of
  /// steps): the same lines, junctions and closures.
  void compute(const SurfaceSet& S, const SurfaceContours& C, const std::vector<char>& use, const Params& p, ThreadPool* pool = nullptr) {
    detail::require(use.size() == S.size(), "ContourGrouping::compute: one use flag per surface");
    lines.clear();
    owner.clear();
    collinearities.clear();
    closures.clear();
    pair_collinearities.clear();
    pair_closures.clear();
    steps_done = 0;
    const int W = S.map.labels.width(), H = S.map.labels.height();
    grouping2d::SegmentParams sp = p.grouping.segments;
    sp.min_arc_sweep = 1e9;  // contours become polylines: every piece a line
    if (surface_lines_.size() < S.size()) surface_lines_.resize(S.size());
    parallel_for(pool, S.size(), [&](std::size_t k) {
      auto& out = surface_lines_[k];
      out.clear();
      if (!use[k] || C.count(k) == 0) return;
      const Patch& P = S.map.patches[k];
      const int u0 = std::max(0, P.u_min - 1), v0 = std::max(0, P.v_min - 1);
      const int u1 = std::min(W - 1, P.u_max + 1), v1 = std::min(H - 1, P.v_max + 1);
      Image<std::uint8_t> crop(u1 - u0 + 1, v1 - v0 + 1, 0);
      for (auto q = C.begin(k); q != C.end(k); ++q) crop(int(q->pixel % std::uint32_t(W)) - u0, int(q->pixel / std::uint32_t(W)) - v0) = 1;
      const auto chains = grouping2d::link_edge_chains(crop, p.min_chain_pixels);
      out = grouping2d::segment_chains(chains, sp).lines;
      for (auto& l : out) {
        l.p[0] += grouping2d::Vec2(u0, v0);
        l.p[1] += grouping2d::Vec2(u0, v0);
        l.chain = -1;
      }
    });
    for (std::size_t k = 0; k < S.size(); ++k) {
      lines.insert(lines.end(), surface_lines_[k].begin(), surface_lines_[k].end());
      owner.insert(owner.end(), surface_lines_[k].size(), int(k));
    }
    if (lines.empty()) return;
    grouping2d::GroupingParams gp = p.grouping;
    gp.closures_only = true;  // the relations read junctions and closures alone
    grouping2d::AnytimeGrouper g(lines, W, H, gp);
    steps_done = g.run_steps(p.steps);
    // The grouping splits lines at T-junctions into halves appended to its lines: they belong to
    // the surface of the line they come from.
    const std::size_t given = lines.size();
    lines = g.lines();
    for (std::size_t l = given; l < lines.size(); ++l) owner.push_back(owner[std::size_t(g.line_origin(int(l)))]);
    auto key = [](int a, int b) { return a < b ? std::make_pair(a, b) : std::make_pair(b, a); };
    for (const auto& j : g.junctions()) {
      if (j.kind != grouping2d::Junction::Kind::collinearity) continue;
      const int a = owner[std::size_t(j.a)], b = owner[std::size_t(j.b)];
      if (a == b) continue;
      pair_collinearities[key(a, b)].push_back(int(collinearities.size()));
      collinearities.push_back(j);
    }
    std::vector<int> owners;
    for (const auto& c : g.closures()) {
      owners.clear();
      for (int l : c.lines) owners.push_back(owner[std::size_t(l)]);
      std::sort(owners.begin(), owners.end());
      owners.erase(std::unique(owners.begin(), owners.end()), owners.end());
      if (owners.size() < 2) continue;
      const int id = int(closures.size());
      closures.push_back(c);
      for (std::size_t x = 0; x < owners.size(); ++x)
        for (std::size_t y = x + 1; y < owners.size(); ++y) pair_closures[key(owners[x], owners[y])].push_back(id);
    }
  }

  /// The collinearities (or closures) joining lines of surfaces a and b; empty if none.
  const std::vector<int>& collinearities_of(int a, int b) const { return find(pair_collinearities, a, b); }
  /// The closures holding lines of surfaces a and b; empty if none.
  const std::vector<int>& closures_of(int a, int b) const { return find(pair_closures, a, b); }

private:
  std::vector<std::vector<grouping2d::Line>> surface_lines_;  // by surface, joined into lines

  static const std::vector<int>& find(const std::map<std::pair<int, int>, std::vector<int>>& m, int a, int b) {
    static const std::vector<int> none;
    const auto it = m.find(a < b ? std::make_pair(a, b) : std::make_pair(b, a));
    return it == m.end() ? none : it->second;
  }
};

}  // namespace gestalt
