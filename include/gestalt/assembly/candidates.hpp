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
  /// min_distance. The kd-trees of C are all built by find_pairs(). Calling a step out of this
  /// order throws InvalidArgument.
  void find_pairs(const SurfaceSet& S, const SurfaceContours& C, const std::vector<int>& groups, const Params& p, ThreadPool* pool = nullptr) {
    detail::require(p.max_distance > 0 && std::isfinite(p.max_distance), "AssemblyCandidates::Params::max_distance must be finite and > 0");
    detail::require(p.near_share > 0 && p.near_share <= 1, "AssemblyCandidates::Params::near_share must be in (0, 1]");
    detail::require(groups.empty() || groups.size() == S.size(), "AssemblyCandidates::find: groups must be empty or one per surface");
    pairs.clear();
    near.clear();
    refs_.clear();
    share_ = p.near_share;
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
    // pairs on any number of threads.
    if (parts_.size() < n) parts_.resize(n);
    parallel_for(pool, n, [&](std::size_t a) {
      Part& out = parts_[a];
      out.pairs.clear();
      out.saved.clear();
      out.saved_at.clear();
      if (!use_[a]) return;
      for (std::size_t b = a + 1; b < n; ++b) {
        if (!use_[b]) continue;
        if (!groups.empty() && groups[a] == groups[b]) continue;
        const PatchAdjacency* adj = S.map.find_adjacency(int(a), int(b));
        if (adj && adj->neighbors_3d()) continue;
        const Eigen::Vector3f gap = (lo_[b] - hi_[a]).cwiseMax(lo_[a] - hi_[b]).cwiseMax(0.f);
        if (gap.norm() > dmax) continue;
        // The smallest distance between the contours is the same seen from either one: a pair
        // too far apart is known from a's side.
        if (!within(C, a, b, dmax, out.by_box)) continue;
        AssemblyPair e;
        e.a = std::int32_t(a);
        e.b = std::int32_t(b);
        e.touches_2d = adj != nullptr;
        out.pairs.push_back(e);
        out.saved_at.push_back(std::uint32_t(out.saved.size()));
        out.saved.insert(out.saved.end(), out.by_box.begin(), out.by_box.end());
      }
    });
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t k = 0; k < parts_[a].pairs.size(); ++k) {
        pairs.push_back(parts_[a].pairs[k]);
        refs_.push_back({std::uint32_t(a), parts_[a].saved_at[k]});
      }
    if (near_.size() < pairs.size()) near_.resize(pairs.size());
    for (std::size_t k = 0; k < pairs.size(); ++k) near_[k].done = false;
  }

  /// Pair k's nearest points (after find_pairs(); k < pairs.size()).
  void find_near(const SurfaceContours& C, std::size_t k) {
    detail::require(k < pairs.size() && k < refs_.size(), "AssemblyCandidates::find_near: no such pair (call find_pairs first)");
    const AssemblyPair& e = pairs[k];
    const auto a = std::size_t(e.a), b = std::size_t(e.b);
    PairNear& out = near_[k];
    detail::require(!out.done, "AssemblyCandidates::find_near: pair already searched (once per pair after find_pairs)");
    out.done = true;
    out.near.clear();
    // a's points as within() left them ordered, so that ties at the share's edge go as they
    // would have in one pass.
    auto* box_a = parts_[refs_[k].first].saved.data() + refs_[k].second;
    out.min_distance = nearest_share(C, b, box_a, C.count(a), out);
    out.by_box.resize(C.count(b));
    box_bounds(C, b, a, out.by_box.data());
    nearest_share(C, a, out.by_box.data(), C.count(b), out);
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
  using Bound = std::pair<float, std::uint32_t>;  // (squared box distance to the other surface's contour box, point)
  /// One surface's pairs and, for each, its points' bounds as within() left them.
  struct Part {
    std::vector<AssemblyPair> pairs;
    std::vector<Bound> saved;             // the pairs' bounds, one run of the surface's contour each
    std::vector<std::uint32_t> saved_at;  // by pair: where its run starts in saved
    std::vector<Bound> by_box;            // scratch of within()
  };
  /// One pair's nearest points and the scratch of their search.
  struct PairNear {
    std::vector<NearPoint> near;
    std::vector<NearPoint> tmp;  // distances squared until the share is chosen
    std::vector<Bound> by_box;   // the other direction's bounds
    float min_distance = 0;
    bool done = false;  // searched since the last find_pairs()
  };

  /// How many of a's n contour points the nearest share keeps.
  std::size_t keep_of(std::size_t n) const { return std::max<std::size_t>(1, std::size_t(std::ceil(share_ * double(n)))); }
  /// The bound of every contour point of a: its squared distance to b's contour box.
  void box_bounds(const SurfaceContours& C, std::size_t a, std::size_t b, Bound* out) const {
    const std::uint32_t f = C.first[a], n = C.first[a + 1] - f;
    for (std::uint32_t i = 0; i < n; ++i) {
      const Eigen::Vector3f& x = C.points[f + i].p;
      out[i] = {(lo_[b] - x).cwiseMax(x - hi_[b]).cwiseMax(0.f).squaredNorm(), f + i};
    }
  }

  /// Whether some contour point of a lies within `reject` of b's contour, which a few bounded
  /// queries tell; by_box gets a's bounds, in the order the visit left them. A little beyond
  /// `reject` ends the visit; a point found there, outside `reject`, decides on the exact
  /// smallest distance.
  bool within(const SurfaceContours& C, std::size_t a, std::size_t b, float reject, std::vector<Bound>& by_box) const {
    const std::size_t n = C.count(a);
    by_box.resize(n);
    box_bounds(C, a, b, by_box.data());
    const float r2 = reject * reject * 1.001f;
    float found = -1;
    visit_by_bound(by_box.data(), n, 2 * keep_of(n) + 16, r2, [&](std::uint32_t i) {
      const auto q = C.nearest_within(b, C.points[i].p, r2);
      if (q.first >= 0) found = q.second;
      return q.first >= 0 ? 0.f : r2;
    });
    if (found < 0) return false;
    if (std::sqrt(found) <= reject) return true;
    for (std::uint32_t i = C.first[a]; i < C.first[a + 1]; ++i) {
      const auto q = C.nearest_within(b, C.points[i].p, found);
      if (q.first >= 0) found = q.second;
    }
    return std::sqrt(found) <= reject;
  }

  /// Appends the nearest share of one surface's n contour points to b's contour to out.near, in
  /// their contour's order, and returns the smallest distance (infinity for an empty contour).
  /// by_box: their bounds to b (box_bounds), in any order. Exact, without a query for most points: they are
  /// visited by their distance to b's box (a lower bound of their distance to b's contour), in
  /// rounds of the nearest by that bound; each query is bounded by the farthest point kept so
  /// far, and the visit stops when no point left has a bound nearer than that. Of points at the
  /// same distance at the share's edge, the first visited is kept.
  float nearest_share(const SurfaceContours& C, std::size_t b, Bound* by_box, std::size_t n, PairNear& out) const {
    constexpr float inf = std::numeric_limits<float>::infinity();
    if (n == 0 || C.count(b) == 0) return inf;
    const std::size_t keep = keep_of(n);
    // A max-heap (by squared distance) of the nearest points found so far.
    const auto farther = [](const NearPoint& x, const NearPoint& y) { return x.distance < y.distance; };
    out.tmp.clear();
    visit_by_bound(by_box, n, 2 * keep + 16, inf, [&](std::uint32_t i) {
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

  /// Calls fn(point) for the points of by_box[0, n) (bound, point) whose bound is below the
  /// cut, the cut being `cut` at first and then what fn returns. Points are taken in rounds of
  /// the lowest bounds not yet visited (the first `first` of them, then twice as many each
  /// round), each round in no particular order; the visit stops when the lowest bound left is
  /// no lower than the cut. Nothing past a round needs ordering, and a large contour mostly
  /// ends within the first.
  template <class Fn>
  static void visit_by_bound(Bound* by_box, std::size_t n, std::size_t first, float cut, Fn&& fn) {
    for (std::size_t s = 0, step = first; s < n; s += step, step *= 2) {
      const std::size_t e = std::min(n, s + step);
      // After nth_element, every bound past e − 1 is at least the one at e − 1.
      if (e < n) std::nth_element(by_box + s, by_box + (e - 1), by_box + n);
      for (std::size_t k = s; k < e; ++k)
        if (by_box[k].first < cut) cut = fn(by_box[k].second);
      if (e == n || !(by_box[e - 1].first < cut)) return;
    }
  }

  double share_ = 0.2;  // Params::near_share of the last find_pairs()
  std::vector<Eigen::Vector3f> lo_, hi_;
  std::vector<char> use_;
  std::vector<Part> parts_;                                    // by surface
  std::vector<std::pair<std::uint32_t, std::uint32_t>> refs_;  // by pair: (its a's Part, where its bounds start in saved)
  std::vector<PairNear> near_;                                 // by pair
};

}  // namespace gestalt
