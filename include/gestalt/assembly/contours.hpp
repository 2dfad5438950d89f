#pragma once
/// \file contours.hpp
/// The contours of a frame's surfaces, for the assembly level: every surface pixel with a
/// 4-neighbour outside the surface, with its 3D point, the surface normal there and the
/// outward contour direction in the image; and a nanoflann kd-tree over the 3D contour points of
/// every surface that asks for one, so that a relation finds the contour point of a surface
/// nearest to any point in O(log m).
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
#include "gestalt/signal/detail/label_rows.hpp"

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

  /// The contours of every surface of S (labels: S.map.labels), each in the raster order of its
  /// pixels. One scan of the label image marks the contour pixels of all surfaces; with a pool,
  /// its bands of rows and the points are made on its threads: the same points.
  void compute(const RgbdFrame& f, const NormalMap& nm, const SurfaceSet& S, ThreadPool* pool = nullptr) {
    const std::size_t n = S.size();
    const auto& L = S.map.labels;
    const int W = L.width(), H = L.height();
    constexpr int kBandRows = 16;
    const std::size_t nb = std::size_t((H + kBandRows - 1) / kBandRows);
    if (bands_.size() < nb) bands_.resize(nb);
    // Each band's contour pixels, in raster order.
    parallel_for_rows(pool, nb, [&](std::size_t b) {
      auto& out = bands_[b];
      out.clear();
      std::uint8_t marks[detail::kLabelSegment];
      for (int v = int(b) * kBandRows; v < std::min(H, int(b + 1) * kBandRows); ++v) {
        const std::int32_t* const cur = L.data() + std::size_t(v) * std::size_t(W);
        const std::int32_t* const up = v > 0 ? cur - W : nullptr;
        const std::int32_t* const down = v + 1 < H ? cur + W : nullptr;
        for (int u0 = 0; u0 < W; u0 += detail::kLabelSegment) {
          const int len = std::min(detail::kLabelSegment, W - u0);
          detail::contour_marks(cur, up, down, W, u0, len, marks);
          detail::for_each_mark(marks, len, [&](int k) {
            if (std::size_t(cur[u0 + k]) < n) out.push_back({std::uint32_t(v * W + u0 + k), 0});
          });
        }
      }
    });
    // Surface k's points at [first[k], first[k + 1]), in raster order: each pixel's place.
    first.assign(n + 1, 0);
    for (std::size_t b = 0; b < nb; ++b)
      for (const auto& c : bands_[b]) ++first[std::size_t(L[c.pixel]) + 1];
    for (std::size_t k = 0; k < n; ++k) first[k + 1] += first[k];
    next_.assign(first.begin(), first.end() - 1);
    for (std::size_t b = 0; b < nb; ++b)
      for (auto& c : bands_[b]) c.at = next_[std::size_t(L[c.pixel])]++;
    points.resize(first[n]);
    parallel_for_rows(pool, nb, [&](std::size_t b) {
      for (const auto& c : bands_[b]) points[c.at] = make_point(f, nm, L, c.pixel);
    });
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
  /// The contour point at pixel i (a pixel of a surface with a 4-neighbour outside it): its 3D
  /// point, normal, and the direction out of the surface (the mean of the directions to the
  /// 8-neighbours outside it).
  static Point make_point(const RgbdFrame& f, const NormalMap& nm, const Image<std::int32_t>& L, std::uint32_t i) {
    const int W = L.width(), H = L.height();
    static const int du[8] = {1, 0, -1, 0, 1, -1, -1, 1}, dv[8] = {0, 1, 0, -1, 1, 1, -1, -1};
    const int u = int(i % std::uint32_t(W)), v = int(i / std::uint32_t(W));
    const std::int32_t label = L[i];
    Eigen::Vector2f o = Eigen::Vector2f::Zero();
    for (int d = 0; d < 8; ++d) {
      const int x = u + du[d], y = v + dv[d];
      if (!(x >= 0 && y >= 0 && x < W && y < H && L(x, y) == label)) o += Eigen::Vector2f(float(du[d]), float(dv[d]));
    }
    Point q;
    q.pixel = i;
    q.p = f.point(i);
    if (i < nm.valid.size() && nm.valid[i]) q.normal = nm.normals[i];
    const float len = o.norm();
    q.out = len > 0 ? Eigen::Vector2f(o / len) : Eigen::Vector2f::Zero();
    return q;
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
  /// A contour pixel of one band of rows and its place in points.
  struct BandPixel {
    std::uint32_t pixel;
    std::uint32_t at;
  };
  std::vector<std::vector<BandPixel>> bands_;  // by band of rows
  std::vector<std::uint32_t> next_;            // by surface: the next place of its points
};

}  // namespace gestalt
