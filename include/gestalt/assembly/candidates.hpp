#pragma once
/// \file candidates.hpp
/// The pairs the assembly level judges (thesis §4.7.2): surfaces that are not 3D neighbours —
/// apart in the image, or meeting only across a depth step — both of at least min_pixels and
/// with contours within max_distance in 3D; at run time only pairs of two different structural
/// groups (joining surfaces already in one group decides nothing). Per pair, the nearest
/// share of each contour to the other is kept: the contour relations look at the parts of the
/// two surfaces that face each other.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gestalt/assembly/contours.hpp"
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
  /// pair of surfaces, as in training). With a pool, the surfaces' pairs are found on its
  /// threads; the result is the same.
  void find(const SurfaceSet& S, const SurfaceContours& C, const std::vector<int>& groups, const Params& p, ThreadPool* pool = nullptr) {
    detail::require(p.max_distance > 0 && std::isfinite(p.max_distance), "AssemblyCandidates::Params::max_distance must be finite and > 0");
    detail::require(p.near_share > 0 && p.near_share <= 1, "AssemblyCandidates::Params::near_share must be in (0, 1]");
    detail::require(groups.empty() || groups.size() == S.size(), "AssemblyCandidates::find: groups must be empty or one per surface");
    pairs.clear();
    near.clear();
    const std::size_t n = S.size();
    // 3D boxes of the contours: their distance bounds the contours' from below.
    lo_.assign(n, Eigen::Vector3f::Constant(1e30f));
    hi_.assign(n, Eigen::Vector3f::Constant(-1e30f));
    use_.assign(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
      if (S.map.patches[k].count < p.min_pixels || C.count(k) == 0) continue;
      use_[k] = 1;
      for (auto q = C.begin(k); q != C.end(k); ++q) {
        lo_[k] = lo_[k].cwiseMin(q->p);
        hi_[k] = hi_[k].cwiseMax(q->p);
      }
    }
    const float dmax = float(p.max_distance);
    // The kd-trees are built on first use, which is not thread-safe: all of them first.
    parallel_for(pool, n, [&](std::size_t k) {
      if (use_[k]) C.tree(k);
    });
    // The pairs (a, b > a) of each a on their own, then joined in the order of a: the same
    // pairs and points on any number of threads.
    if (parts_.size() < n) parts_.resize(n);
    parallel_for(pool, n, [&](std::size_t a) {
      Part& out = parts_[a];
      out.pairs.clear();
      out.near.clear();
      if (!use_[a]) return;
      for (std::size_t b = a + 1; b < n; ++b) {
        if (!use_[b]) continue;
        if (!groups.empty() && groups[a] == groups[b]) continue;
        const PatchAdjacency* adj = S.map.find_adjacency(int(a), int(b));
        if (adj && adj->neighbors_3d()) continue;
        const Eigen::Vector3f gap = (lo_[b] - hi_[a]).cwiseMax(lo_[a] - hi_[b]).cwiseMax(0.f);
        if (gap.norm() > dmax) continue;
        AssemblyPair e;
        e.a = std::int32_t(a);
        e.b = std::int32_t(b);
        e.touches_2d = adj != nullptr;
        e.first = std::uint32_t(out.near.size());
        // The smallest distance between the contours is the same seen from either one: a pair
        // too far apart is known after the first direction.
        e.min_distance = nearest_share(C, a, b, p.near_share, dmax, out);
        if (!(e.min_distance <= dmax)) {
          out.near.resize(e.first);
          continue;
        }
        nearest_share(C, b, a, p.near_share, std::numeric_limits<float>::infinity(), out);
        e.count = std::uint32_t(out.near.size()) - e.first;
        out.pairs.push_back(e);
      }
    });
    for (std::size_t a = 0; a < n; ++a) {
      const auto offset = std::uint32_t(near.size());
      for (AssemblyPair e : parts_[a].pairs) {
        e.first += offset;
        pairs.push_back(e);
      }
      near.insert(near.end(), parts_[a].near.begin(), parts_[a].near.end());
    }
  }

  /// The surfaces find() let take part (of at least min_pixels, with a contour).
  const std::vector<char>& used() const { return use_; }

private:
  /// One surface's pairs and their points, and the scratch of their search: find() keeps one
  /// per surface, so that the surfaces' searches can run on different threads.
  struct Part {
    std::vector<AssemblyPair> pairs;
    std::vector<NearPoint> near;
    std::vector<NearPoint> tmp;                           // distances squared until the share is chosen
    std::vector<std::pair<float, std::uint32_t>> by_box;  // (squared box distance to the other surface's contour box, point)
  };

  /// Appends the nearest share of a's contour points to b's contour, in a's contour order, and
  /// returns the smallest distance; appends nothing and returns infinity when no point of a is
  /// within `reject` of b's contour (which a few bounded queries tell). Exact, without a query
  /// for most points: they are visited by their distance to b's box (a lower bound of their
  /// distance to b's contour), in rounds of the nearest by that bound; each query is bounded by
  /// the farthest point kept so far, and the visit stops when no point left has a bound nearer
  /// than that. Of points at the same distance at the share's edge, the first visited is kept.
  float nearest_share(const SurfaceContours& C, std::size_t a, std::size_t b, double share, float reject, Part& out) {
    constexpr float inf = std::numeric_limits<float>::infinity();
    const std::uint32_t f = C.first[a], n = C.first[a + 1] - f;
    if (n == 0 || C.count(b) == 0) return inf;
    const std::size_t keep = std::max<std::size_t>(1, std::size_t(std::ceil(share * double(n))));
    out.by_box.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      const Eigen::Vector3f& x = C.points[f + i].p;
      out.by_box[i] = {(lo_[b] - x).cwiseMax(x - hi_[b]).cwiseMax(0.f).squaredNorm(), f + i};
    }
    const std::size_t first_round = 2 * keep + 16;
    if (reject < inf) {
      // A little beyond `reject`: whether the pair is kept is decided on the exact distance.
      const float r2 = reject * reject * 1.001f;
      bool near_enough = false;
      visit_by_bound(out.by_box, first_round, r2, [&](std::uint32_t i) {
        near_enough = C.nearest_within(b, C.points[i].p, r2).first >= 0;
        return near_enough ? 0.f : r2;
      });
      if (!near_enough) return inf;
    }
    // A max-heap (by squared distance) of the nearest points found so far.
    const auto farther = [](const NearPoint& x, const NearPoint& y) { return x.distance < y.distance; };
    out.tmp.clear();
    visit_by_bound(out.by_box, first_round, inf, [&](std::uint32_t i) {
      const bool full = out.tmp.size() == keep;
      const auto [j, d2] = C.nearest_within(b, C.points[i].p, full ? out.tmp.front().distance : inf);
      if (j >= 0) {
        if (full) {
          std::pop_heap(out.tmp.begin(), out.tmp.end(), farther);
          out.tmp.back() = {i, std::uint32_t(j), d2};
        } else {
          out.tmp.push_back({i, std::uint32_t(j), d2});
        }
        std::push_heap(out.tmp.begin(), out.tmp.end(), farther);
      }
      return out.tmp.size() == keep ? out.tmp.front().distance : inf;
    });
    std::sort(out.tmp.begin(), out.tmp.end(), [](const NearPoint& x, const NearPoint& y) { return x.p < y.p; });
    float best = inf;
    for (auto& q : out.tmp) {
      q.distance = std::sqrt(q.distance);
      best = std::min(best, q.distance);
    }
    out.near.insert(out.near.end(), out.tmp.begin(), out.tmp.end());
    return best;
  }

  /// Calls fn(point) for the points of by_box (squared box distance, point) whose bound is
  /// below the cut, the cut being `cut` at first and then what fn returns. Points are taken in
  /// rounds of the lowest bounds not yet visited (the first `first` of them, then twice as many
  /// each round), each round in no particular order; the visit stops when the lowest bound left
  /// is no lower than the cut. Nothing past a round needs ordering, and a large contour mostly
  /// ends within the first.
  template <class Fn>
  static void visit_by_bound(std::vector<std::pair<float, std::uint32_t>>& by_box, std::size_t first, float cut, Fn&& fn) {
    const std::size_t n = by_box.size();
    for (std::size_t s = 0, step = first; s < n; s += step, step *= 2) {
      const std::size_t e = std::min(n, s + step);
      // After nth_element, every bound past e − 1 is at least the one at e − 1.
      if (e < n) std::nth_element(by_box.begin() + long(s), by_box.begin() + long(e - 1), by_box.end());
      for (std::size_t k = s; k < e; ++k)
        if (by_box[k].first < cut) cut = fn(by_box[k].second);
      if (e == n || !(by_box[e - 1].first < cut)) return;
    }
  }

  std::vector<Eigen::Vector3f> lo_, hi_;
  std::vector<char> use_;
  std::vector<Part> parts_;  ///< by surface
};

}  // namespace gestalt
