#pragma once
/// \file candidates.hpp
/// The pairs the assembly level judges (thesis §4.7.2): surfaces that are not 3D neighbours —
/// apart in the image, or meeting only across a depth step — both of at least min_pixels and
/// with contours within max_distance in 3D; at run time only pairs of two different structural
/// groups (joining surfaces already in one group decides nothing). Per pair, the nearest
/// share of each contour to the other is kept: the contour relations look at the parts of the
/// two surfaces that face each other. They come from the distances between the two contours,
/// sixteen at a time (detail/contour_distances.hpp): exact, and at a few hundred points per
/// contour cheaper than a kd-tree's queries.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <tuple>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gestalt/assembly/contours.hpp"
#include "gestalt/assembly/detail/contour_distances.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/core/surface_set.hpp"
#include "gestalt/core/thread_pool.hpp"

namespace gestalt {

/// One candidate pair a < b and its contour geometry. Its nearest contour point pairs are
/// AssemblyCandidates::near[first, first + count): for each of the nearest share of a's contour
/// points (to b), then of b's (to a), each in its contour's order, the point and its nearest on
/// the other surface.
struct AssemblyPair {
  std::int32_t a = 0;       ///< the lower surface index
  std::int32_t b = 0;       ///< the higher surface index
  float min_distance = 0;   ///< smallest 3D distance between the two contours (metres)
  bool touches_2d = false;  ///< 2D neighbours (meeting across a depth step)
  std::uint32_t first = 0;  ///< first of its nearest point pairs in AssemblyCandidates::near
  std::uint32_t count = 0;  ///< its nearest point pairs
};

/// The assembly level's candidate pairs of a frame: surfaces, not 3D neighbours and (in use) in
/// different structural groups, whose contours come within max_distance, each with its
/// nearest contour point pairs.
struct AssemblyCandidates {
  /// Which pairs are candidates.
  struct Params {
    /// Surfaces smaller than this (pixels) take no part: their contours are too short to carry
    /// the contour relations, and they are left to the partition's fragment absorption. Chosen on
    /// mOSD learn (docs/assembly.md: leave-one-category-out against candidate pairs per frame).
    std::size_t min_pixels = 300;
    /// Pairs whose contours are farther apart than this (metres) are not candidates; chosen with
    /// min_pixels.
    double max_distance = 0.10;
    /// Share of each contour, nearest to the other surface, kept for the contour relations.
    double near_share = 0.2;
  };
  /// A contour point of one surface of a pair and its nearest on the other.
  struct NearPoint {
    std::uint32_t p = 0;  ///< index into SurfaceContours::points: the point
    std::uint32_t q = 0;  ///< index into SurfaceContours::points: its nearest on the other surface
    float distance = 0;   ///< their 3D distance (metres)
  };

  std::vector<AssemblyPair> pairs;  ///< the candidate pairs, by (a, b)
  std::vector<NearPoint> near;      ///< every pair's nearest point pairs

  const NearPoint* begin(const AssemblyPair& e) const { return near.data() + e.first; }          ///< e's first nearest pair
  const NearPoint* end(const AssemblyPair& e) const { return near.data() + e.first + e.count; }  ///< past e's last nearest pair

  /// Finds the candidate pairs of S. groups: a structural group per surface, or empty (every
  /// pair of surfaces, as in training). With a pool, the surfaces' pairs and the pairs' nearest
  /// points are found on its threads; the result is the same.
  void find(const SurfaceSet& S, const SurfaceContours& C, const std::vector<int>& groups, const Params& p, ThreadPool* pool = nullptr) {
    find_pairs(S, C, groups, p, pool);
    parallel_for(pool, pairs.size(), [&](std::size_t k) { find_near(C, k); });
    join_near();
  }

  ///@{
  /// find() in three steps, so that other work can run beside the second (the assembly level
  /// groups the contours of the pairs' surfaces meanwhile). find_pairs() sets pairs (a, b and
  /// touches_2d; their nearest points, count and min_distance are not known yet); find_near(C,
  /// k) finds pair k's nearest points, once for each pair, and may run for different pairs at
  /// once on different threads; join_near() then sets near and each pair's first, count and
  /// min_distance. Calling a step out of this order throws InvalidArgument.
  void find_pairs(const SurfaceSet& S, const SurfaceContours& C, const std::vector<int>& groups, const Params& p, ThreadPool* pool = nullptr) {
    detail::require(p.max_distance > 0 && std::isfinite(p.max_distance), "AssemblyCandidates::Params::max_distance must be finite and > 0");
    detail::require(p.near_share > 0 && p.near_share <= 1, "AssemblyCandidates::Params::near_share must be in (0, 1]");
    detail::require(groups.empty() || groups.size() == S.size(), "AssemblyCandidates::find: groups must be empty or one per surface");
    pairs.clear();
    near.clear();
    share_ = p.near_share;
    const std::size_t n = S.size();
    // 3D boxes of the contours: their distance bounds the contours' from below. The used
    // surfaces' points with their coordinates apart, for the distances in vector blocks.
    lo_.assign(n, Eigen::Vector3f::Constant(1e30f));
    hi_.assign(n, Eigen::Vector3f::Constant(-1e30f));
    use_.assign(n, 0);
    columns_.clear();
    column_of_.assign(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
      if (S.map.patches[k].count < p.min_pixels || C.count(k) == 0) continue;
      use_[k] = 1;
      for (auto q = C.begin(k); q != C.end(k); ++q) {
        lo_[k] = lo_[k].cwiseMin(q->p);
        hi_[k] = hi_[k].cwiseMax(q->p);
      }
      const SurfaceContours::Point* pts = C.begin(k);
      column_of_[k] = columns_.add(C.count(k), [&](std::size_t i) -> const Eigen::Vector3f& { return pts[i].p; });
    }
    const float dmax = float(p.max_distance);
    // The pairs (a, b > a) of each a on their own, then joined in the order of a: the same
    // pairs on any number of threads.
    if (parts_.size() < n) parts_.resize(n);
    parallel_for(pool, n, [&](std::size_t a) {
      Part& out = parts_[a];
      out.pairs.clear();
      if (!use_[a]) return;
      for (std::size_t b = a + 1; b < n; ++b) {
        if (!use_[b]) continue;
        if (!groups.empty() && groups[a] == groups[b]) continue;
        const PatchAdjacency* adj = S.map.find_adjacency(int(a), int(b));
        if (adj && adj->neighbors_3d()) continue;
        const Eigen::Vector3f gap = (lo_[b] - hi_[a]).cwiseMax(lo_[a] - hi_[b]).cwiseMax(0.f);
        if (gap.norm() > dmax) continue;
        if (!within(a, b, dmax, out)) continue;
        AssemblyPair e;
        e.a = std::int32_t(a);
        e.b = std::int32_t(b);
        e.touches_2d = adj != nullptr;
        out.pairs.push_back(e);
      }
    });
    for (std::size_t a = 0; a < n; ++a) pairs.insert(pairs.end(), parts_[a].pairs.begin(), parts_[a].pairs.end());
    if (near_.size() < pairs.size()) near_.resize(pairs.size());
    for (std::size_t k = 0; k < pairs.size(); ++k) near_[k].done = false;
  }

  /// Pair k's nearest points (after find_pairs(); k < pairs.size()).
  void find_near(const SurfaceContours& C, std::size_t k) {
    detail::require(k < pairs.size(), "AssemblyCandidates::find_near: no such pair (call find_pairs first)");
    const AssemblyPair& e = pairs[k];
    const auto a = std::size_t(e.a), b = std::size_t(e.b);
    PairNear& out = near_[k];
    detail::require(!out.done, "AssemblyCandidates::find_near: pair already searched (once per pair after find_pairs)");
    out.done = true;
    out.near.clear();
    const detail::ContourColumns A = columns_.columns(column_of_[a]), B = columns_.columns(column_of_[b]);
    const std::size_t keep_a = keep_of(A.n), keep_b = keep_of(B.n);
    // Only points whose distance to the other's box is at most u can be kept or be a kept
    // point's nearest, u bounding both shares' edges from above (edge_bound); the distances
    // between those points, once, give the smallest per point of either (to the other) exactly
    // where it matters: a kept point's nearest lies within u of it, so among them. Finding u
    // costs about (|A| + |B|) · 32 distances, which only pays for large pairs.
    detail::ContourColumns An = A, Bn = B;
    out.index_a.resize(A.padded);
    out.index_b.resize(B.padded);
    if (A.n * B.n >= kPruneFrom) {
      const float u = std::max(edge_bound(A, B, keep_a, out), edge_bound(B, A, keep_b, out));
      const float u2 = std::nextafter(u, std::numeric_limits<float>::infinity());  // bounds ≤ u, as near_box keeps those < its bound
      out.index_a.resize(detail::contour_near_box(A, lo_[b].data(), hi_[b].data(), u2, out.index_a.data()));
      out.index_b.resize(detail::contour_near_box(B, lo_[a].data(), hi_[a].data(), u2, out.index_b.data()));
      out.pruned.clear();
      out.pruned.add_points(A, out.index_a.data(), out.index_a.size());
      out.pruned.add_points(B, out.index_b.data(), out.index_b.size());
      An = out.pruned.columns(0);
      Bn = out.pruned.columns(1);
    } else {
      std::iota(out.index_a.begin(), out.index_a.end(), 0u);
      std::iota(out.index_b.begin(), out.index_b.end(), 0u);
    }
    out.row_min.resize(An.n);
    out.col_min.assign(Bn.padded, std::numeric_limits<float>::infinity());
    detail::contour_minima(An, 0, An.n, Bn, out.row_min.data(), out.col_min.data());
    out.min_distance = nearest_share({An, out.index_a.data(), C.first[a], out.row_min.data()},
                                     {Bn, out.index_b.data(), C.first[b], out.col_min.data()}, keep_a, out);
    nearest_share({Bn, out.index_b.data(), C.first[b], out.col_min.data()}, {An, out.index_a.data(), C.first[a], out.row_min.data()}, keep_b, out);
  }

  /// Joins the nearest points of every pair into near, in the order of pairs.
  void join_near() {
    near.clear();
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      detail::require(near_[k].done, "AssemblyCandidates::join_near: call find_near for every pair first");
      AssemblyPair& e = pairs[k];
      e.first = std::uint32_t(near.size());
      e.count = std::uint32_t(near_[k].near.size());
      e.min_distance = near_[k].min_distance;
      near.insert(near.end(), near_[k].near.begin(), near_[k].near.end());
    }
  }
  ///@}

  /// The surfaces find() let take part (of at least min_pixels, with a contour).
  const std::vector<char>& used() const { return use_; }

private:
  /// One surface's pairs and the scratch of within().
  struct Part {
    std::vector<AssemblyPair> pairs;
    detail::ContourColumnStore near_points;  // the two surfaces' points near the other's box
    std::vector<std::uint32_t> kept;         // the points near the other's box, by index
    std::vector<float> row_min, col_min;
  };
  /// One pair's nearest points and the scratch of their search.
  struct PairNear {
    std::vector<NearPoint> near;
    std::vector<std::uint32_t> index_a, index_b;  // the points of a and of b that can matter
    detail::ContourColumnStore pruned;            // their coordinates (sets 0 and 1)
    std::vector<float> row_min, col_min;          // the smallest squared distance per point of those of a, of b
    std::vector<float> order;                     // scratch of nearest_share()
    std::vector<std::uint32_t> near_q;            // scratch of nearest_share(): the other's points it searches
    detail::ContourColumnStore sub;               // their coordinates
    detail::ContourColumnStore sample;            // scratch of edge_bound()
    std::vector<float> sample_min;
    float min_distance = 0;
    bool done = false;  // searched since the last find_pairs()
  };

  /// Pairs of contours with at least this many distances between them are pruned first
  /// (find_near).
  static constexpr std::size_t kPruneFrom = 100000;
  /// How many of a's n contour points the nearest share keeps.
  std::size_t keep_of(std::size_t n) const { return std::max<std::size_t>(1, std::size_t(std::ceil(share_ * double(n)))); }
  /// Whether some contour point of a lies within `reject` of b's contour. Only points nearer
  /// than `reject` (with a little slack) to the other's box can be, so only those are compared,
  /// a few rows at a time until one is within.
  bool within(std::size_t a, std::size_t b, float reject, Part& s) const {
    const float r2 = reject * reject * 1.001f;
    s.near_points.clear();
    for (const auto& [self, other] : {std::pair{a, b}, std::pair{b, a}}) {
      const detail::ContourColumns P = columns_.columns(column_of_[self]);
      s.kept.resize(P.padded);
      const std::size_t kept = detail::contour_near_box(P, lo_[other].data(), hi_[other].data(), r2, s.kept.data());
      if (kept == 0) return false;
      s.near_points.add_points(P, s.kept.data(), kept);
    }
    const detail::ContourColumns A = s.near_points.columns(0), B = s.near_points.columns(1);
    s.row_min.resize(A.n);
    s.col_min.assign(B.padded, std::numeric_limits<float>::infinity());
    constexpr std::size_t kRows = 16;
    for (std::size_t i = 0; i < A.n; i += kRows) {
      const std::size_t e = std::min(A.n, i + kRows);
      detail::contour_minima(A, i, e, B, s.row_min.data(), s.col_min.data());
      for (std::size_t r = i; r < e; ++r)
        if (std::sqrt(s.row_min[r]) <= reject) return true;
    }
    return false;
  }

  /// Points of one surface of a pair that can matter to it (find_near): their columns, their
  /// indices in the surface's contour, where the surface's points start in
  /// SurfaceContours::points, and each one's smallest squared distance to the other side's.
  struct Side {
    detail::ContourColumns c;
    const std::uint32_t* index;
    std::uint32_t first;
    const float* d2;
  };

  /// An upper bound of the keep-th smallest squared distance of P's points to Q: the keep-th
  /// smallest of their squared distances to an even sample of Q's points.
  float edge_bound(const detail::ContourColumns& P, const detail::ContourColumns& Q, std::size_t keep, PairNear& out) const {
    constexpr std::size_t kSample = 2 * detail::kContourLanes;
    const std::size_t step = (Q.n + kSample - 1) / kSample;
    out.sample.clear();
    out.sample.add((Q.n + step - 1) / step, [&](std::size_t i) { return Eigen::Vector3f(Q.x[i * step], Q.y[i * step], Q.z[i * step]); });
    const detail::ContourColumns S = out.sample.columns(0);
    out.order.resize(P.n);
    out.sample_min.assign(S.padded, std::numeric_limits<float>::infinity());
    detail::contour_minima(P, 0, P.n, S, out.order.data(), out.sample_min.data());
    std::nth_element(out.order.begin(), out.order.begin() + std::ptrdiff_t(keep - 1), out.order.end());
    return out.order[keep - 1];
  }

  /// Appends the nearest share, `keep` points, of P's surface to Q's to out.near, in contour
  /// order, and returns the smallest distance. P and Q hold every point that can be kept or be a
  /// kept point's nearest. Of points at the same distance at the share's edge, the first in
  /// contour order is kept; each kept point's nearest is the first in contour order at that
  /// distance.
  float nearest_share(const Side& P, const Side& Q, std::size_t keep, PairNear& out) const {
    const std::size_t n = P.c.n;
    out.order.assign(P.d2, P.d2 + n);
    std::nth_element(out.order.begin(), out.order.begin() + std::ptrdiff_t(keep - 1), out.order.end());
    const float edge = out.order[keep - 1];
    std::size_t at_edge = keep;  // how many points at the edge's distance are kept
    for (std::size_t i = 0; i < n; ++i) at_edge -= P.d2[i] < edge;
    // A kept point's nearest q is at most `edge` from P, so its own smallest distance to P is
    // too: only those points of Q are searched, in contour order.
    out.near_q.resize(Q.c.n);
    std::size_t m = 0;
    for (std::size_t j = 0; j < Q.c.n; ++j) {
      out.near_q[m] = std::uint32_t(j);
      m += Q.d2[j] <= edge;
    }
    out.sub.clear();
    out.sub.add_points(Q.c, out.near_q.data(), m);
    const detail::ContourColumns Qn = out.sub.columns(0);
    float best = std::numeric_limits<float>::infinity();
    for (std::size_t i = 0; i < n; ++i) {
      if (!(P.d2[i] < edge || (P.d2[i] == edge && at_edge > 0))) continue;
      if (!(P.d2[i] < edge)) --at_edge;
      const float x = P.c.x[i], y = P.c.y[i], z = P.c.z[i];
      const std::size_t t = detail::contour_first_at(x, y, z, Qn, P.d2[i]);
      std::size_t j = t < Qn.n ? out.near_q[t] : 0;
      float d = P.d2[i];
      if (t == Qn.n) std::tie(j, d) = detail::contour_nearest(x, y, z, Q.c);
      const float dist = std::sqrt(d);
      out.near.push_back({P.first + P.index[i], Q.first + Q.index[j], dist});
      best = std::min(best, dist);
    }
    return best;
  }

  double share_ = 0.2;  // Params::near_share of the last find_pairs()
  std::vector<Eigen::Vector3f> lo_, hi_;
  std::vector<char> use_;
  detail::ContourColumnStore columns_;  // the used surfaces' contour points
  std::vector<std::size_t> column_of_;  // by surface: its set in columns_
  std::vector<Part> parts_;             // by surface
  std::vector<PairNear> near_;          // by pair
};

}  // namespace gestalt
