#pragma once
/// \file contours.hpp
/// The contours of a frame's surfaces, for the assembly level: every surface pixel with a
/// 4-neighbour outside the surface, with its 3D point, the surface normal there and the
/// outward contour direction in the image; and a nanoflann kd-tree over the 3D contour points of
/// every surface that asks for one, so that the nearest contour points of two surfaces are found
/// in O(n log m).
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nanoflann.hpp>

#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/core/surface_set.hpp"
#include "gestalt/core/thread_pool.hpp"

namespace gestalt {

/// The contour pixels of every surface of a frame (pixels with a 4-neighbour outside the
/// surface), with 3D point, normal and outward direction, and a kd-tree over each surface's
/// contour in 3D: what the assembly level measures proximity and continuity on.
struct SurfaceContours {
  /// One contour pixel of a surface.
  struct Point {
    std::uint32_t pixel = 0;                           ///< pixel index v·width + u
    Eigen::Vector3f p = Eigen::Vector3f::Zero();       ///< 3D point (metres)
    Eigen::Vector3f normal = Eigen::Vector3f::Zero();  ///< surface normal there (zero if none)
    Eigen::Vector2f out = Eigen::Vector2f::Zero();     ///< unit image direction out of the surface
  };
  std::vector<Point> points;         ///< grouped by surface
  std::vector<std::uint32_t> first;  ///< points of surface k: [first[k], first[k + 1])

  std::size_t size() const { return first.empty() ? 0 : first.size() - 1; }       ///< surfaces
  const Point* begin(std::size_t k) const { return points.data() + first[k]; }    ///< surface k's first contour point
  const Point* end(std::size_t k) const { return points.data() + first[k + 1]; }  ///< past surface k's last contour point
  std::size_t count(std::size_t k) const { return first[k + 1] - first[k]; }      ///< surface k's contour points

  /// The contours of every surface of S (labels: S.map.labels). With a pool, the surfaces are
  /// traced on its threads and joined in their order: the same points.
  void compute(const RgbdFrame& f, const NormalMap& nm, const SurfaceSet& S, ThreadPool* pool = nullptr) {
    const std::size_t n = S.size();
    if (parts_.size() < n) parts_.resize(n);
    parallel_for(pool, n, [&](std::size_t k) { trace(f, nm, S, k, parts_[k]); });
    first.assign(n + 1, 0);
    points.clear();
    for (std::size_t k = 0; k < n; ++k) {
      first[k] = std::uint32_t(points.size());
      points.insert(points.end(), parts_[k].begin(), parts_[k].end());
    }
    first[n] = std::uint32_t(points.size());
    trees.clear();
    trees.resize(n);
  }

  /// The nanoflann dataset of one surface's contour points.
  struct Cloud {
    const Point* p = nullptr;                                                                    ///< the surface's first contour point
    std::size_t n = 0;                                                                           ///< its contour points
    std::size_t kdtree_get_point_count() const { return n; }                                     ///< nanoflann: points
    float kdtree_get_pt(std::size_t i, std::size_t d) const { return p[i].p[Eigen::Index(d)]; }  ///< nanoflann: coordinate d of point i
    /// nanoflann: no precomputed bounding box (it computes one).
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
      return false;
    }
  };
  /// A 3D kd-tree over one surface's contour points.
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Cloud>, Cloud, 3, std::uint32_t>;

  /// The kd-tree over surface k's contour points, built on first use (not thread-safe: one
  /// SurfaceContours per thread, as in a Segmenter::Workspace). Null for an empty contour.
  const Tree* tree(std::size_t k) const {
    auto& t = trees[k];
    if (!t && count(k) > 0) {
      t = std::make_unique<TreeData>();
      t->cloud = Cloud{begin(k), count(k)};
      t->tree = std::make_unique<Tree>(3, t->cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
    }
    return t ? t->tree.get() : nullptr;
  }

  /// The contour point of surface k nearest to x (index into points) and its squared distance;
  /// {-1, inf} when k has no contour.
  std::pair<long, float> nearest(std::size_t k, const Eigen::Vector3f& x) const {
    return nearest_within(k, x, std::numeric_limits<float>::infinity());
  }

  /// The same, but only among points nearer than sqrt(bound2): {-1, inf} when there is none. The
  /// bound lets the kd-tree skip every branch farther away, so a query that cannot matter to the
  /// caller (a point already known to be farther than those it keeps) costs little.
  std::pair<long, float> nearest_within(std::size_t k, const Eigen::Vector3f& x, float bound2) const {
    const Tree* t = tree(k);
    if (!t) return {-1, std::numeric_limits<float>::infinity()};
    Nearest r(bound2);
    t->findNeighbors(r, x.data(), nanoflann::SearchParams());
    if (r.index < 0) return {-1, std::numeric_limits<float>::infinity()};
    return {long(first[k]) + r.index, r.d2};
  }

private:
  /// Surface k's contour points, in the order of its pixels.
  static void trace(const RgbdFrame& f, const NormalMap& nm, const SurfaceSet& S, std::size_t k, std::vector<Point>& out) {
    const auto& L = S.map.labels;
    const int W = L.width(), H = L.height();
    static const int du[8] = {1, 0, -1, 0, 1, -1, -1, 1}, dv[8] = {0, 1, 0, -1, 1, 1, -1, -1};
    out.clear();
    const std::int32_t* const l = L.data();
    const auto label = std::int32_t(k);
    std::uint32_t row0 = 0, row1 = 0;  // the pixels [row0, row1) of row v: a surface's pixels come row by row
    int v = 0;
    for (auto it = S.map.begin(k); it != S.map.end(k); ++it) {
      const std::uint32_t i = *it;
      if (i < row0 || i >= row1) {
        v = int(i / std::uint32_t(W));
        row0 = std::uint32_t(v) * std::uint32_t(W);
        row1 = row0 + std::uint32_t(W);
      }
      const int u = int(i - row0);
      // Away from the image border the four neighbours need no bounds checks.
      if (u > 0 && v > 0 && u < W - 1 && v < H - 1 && l[i - 1] == label && l[i + 1] == label && l[i - std::uint32_t(W)] == label &&
          l[i + std::uint32_t(W)] == label)
        continue;  // not on the contour
      const auto inside = [&](int d) {
        const int x = u + du[d], y = v + dv[d];
        return x >= 0 && y >= 0 && x < W && y < H && L(x, y) == label;
      };
      if (inside(0) && inside(1) && inside(2) && inside(3)) continue;  // not on the contour
      Eigen::Vector2f o = Eigen::Vector2f::Zero();
      for (int d = 0; d < 8; ++d)
        if (!inside(d)) o += Eigen::Vector2f(float(du[d]), float(dv[d]));
      Point q;
      q.pixel = i;
      q.p = f.point(i);
      if (i < nm.valid.size() && nm.valid[i]) q.normal = nm.normals[i];
      const float len = o.norm();
      q.out = len > 0 ? Eigen::Vector2f(o / len) : Eigen::Vector2f::Zero();
      out.push_back(q);
    }
  }

  /// nanoflann result set of one nearest neighbour strictly nearer than a bound.
  struct Nearest {
    float d2;
    long index = -1;
    explicit Nearest(float bound2) : d2(bound2) {}
    float worstDist() const { return d2; }
    bool full() const { return index >= 0; }
    bool addPoint(float dist, std::uint32_t i) {
      if (dist < d2) {
        d2 = dist;
        index = long(i);
      }
      return true;
    }
  };
  struct TreeData {
    Cloud cloud;
    std::unique_ptr<Tree> tree;
  };
  mutable std::vector<std::unique_ptr<TreeData>> trees;
  std::vector<std::vector<Point>> parts_;  // by surface, joined into points
};

}  // namespace gestalt
