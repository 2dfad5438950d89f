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
#include <vector>

#include <Eigen/Core>

#include "gestalt/assembly/contours.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/core/surface_set.hpp"

namespace gestalt {

/// One candidate pair a < b and its contour geometry. Its nearest contour point pairs are
/// AssemblyCandidates::near[first, first + count): for each of the nearest share of a's contour
/// points (to b) and of b's (to a), the point and its nearest on the other surface.
struct AssemblyPair {
  std::int32_t a = 0, b = 0;
  float min_distance = 0;   ///< smallest 3D distance between the two contours (metres)
  bool touches_2d = false;  ///< 2D neighbours (meeting across a depth step)
  std::uint32_t first = 0, count = 0;
};

struct AssemblyCandidates {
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
  struct NearPoint {
    std::uint32_t p = 0, q = 0;  ///< indices into SurfaceContours::points: the point, its nearest on the other surface
    float distance = 0;
  };

  std::vector<AssemblyPair> pairs;
  std::vector<NearPoint> near;

  const NearPoint* begin(const AssemblyPair& e) const { return near.data() + e.first; }
  const NearPoint* end(const AssemblyPair& e) const { return near.data() + e.first + e.count; }

  /// Finds the candidate pairs of S. groups: a structural group per surface, or empty (every
  /// pair of surfaces, as in training).
  void find(const SurfaceSet& S, const SurfaceContours& C, const std::vector<int>& groups, const Params& p) {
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
    for (std::size_t a = 0; a < n; ++a) {
      if (!use_[a]) continue;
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
        e.first = std::uint32_t(near.size());
        const float d_ab = nearest_share(C, a, b, p.near_share);
        const float d_ba = nearest_share(C, b, a, p.near_share);
        e.min_distance = std::min(d_ab, d_ba);
        if (!(e.min_distance <= dmax)) {
          near.resize(e.first);
          continue;
        }
        e.count = std::uint32_t(near.size()) - e.first;
        pairs.push_back(e);
      }
    }
  }

  /// The surfaces find() let take part (of at least min_pixels, with a contour).
  const std::vector<char>& used() const { return use_; }

private:
  /// Appends the nearest share of a's contour points to b's contour; returns the smallest distance.
  float nearest_share(const SurfaceContours& C, std::size_t a, std::size_t b, double share) {
    tmp_.clear();
    for (std::uint32_t i = C.first[a]; i < C.first[a + 1]; ++i) {
      const auto [j, d2] = C.nearest(b, C.points[i].p);
      if (j < 0) continue;
      tmp_.push_back({i, std::uint32_t(j), std::sqrt(d2)});
    }
    if (tmp_.empty()) return std::numeric_limits<float>::infinity();
    const std::size_t keep = std::max<std::size_t>(1, std::size_t(std::ceil(share * double(tmp_.size()))));
    std::nth_element(tmp_.begin(), tmp_.begin() + long(keep - 1), tmp_.end(),
                     [](const NearPoint& x, const NearPoint& y) { return x.distance < y.distance; });
    float best = std::numeric_limits<float>::infinity();
    for (std::size_t k = 0; k < keep; ++k) best = std::min(best, tmp_[k].distance);
    near.insert(near.end(), tmp_.begin(), tmp_.begin() + long(keep));
    return best;
  }

  std::vector<Eigen::Vector3f> lo_, hi_;
  std::vector<char> use_;
  std::vector<NearPoint> tmp_;
};

}  // namespace gestalt
