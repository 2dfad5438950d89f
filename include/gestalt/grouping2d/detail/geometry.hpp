#pragma once
/// \file geometry.hpp
/// Small 2D polygon helpers for the grouping: convex hull, area, containment, rasterisation.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/image.hpp"

namespace gestalt::grouping2d::detail {

inline double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

/// Convex hull (Andrew's monotone chain), counter-clockwise in a y-up frame; collinear points dropped.
inline std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross2(h[k - 1] - h[k - 2], p[i] - h[k - 2]) <= 1e-9) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross2(h[k - 1] - h[k - 2], p[i] - h[k - 2]) <= 1e-9) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  return h;
}

/// Signed area (shoelace).
inline double polygon_area(const std::vector<Eigen::Vector2d>& p) {
  double a = 0;
  for (std::size_t i = 0, n = p.size(); i < n; ++i) a += cross2(p[i], p[(i + 1) % n]);
  return 0.5 * a;
}

/// Even-odd point containment.
inline bool point_in_polygon(const std::vector<Eigen::Vector2d>& p, const Eigen::Vector2d& q) {
  bool in = false;
  for (std::size_t i = 0, n = p.size(), j = n - 1; i < n; j = i++) {
    if ((p[i].y() > q.y()) != (p[j].y() > q.y()) &&
        q.x() < (p[j].x() - p[i].x()) * (q.y() - p[i].y()) / (p[j].y() - p[i].y()) + p[i].x())
      in = !in;
  }
  return in;
}

/// Distance from q to the boundary (the closed chain of sides) of a non-empty polygon p.
inline double distance_to_boundary(const std::vector<Eigen::Vector2d>& p, const Eigen::Vector2d& q) {
  double best = (p.front() - q).norm();
  for (std::size_t i = 0, n = p.size(); i < n; ++i) {
    const Eigen::Vector2d a = p[i], d = p[(i + 1) % n] - a;
    const double t = d.squaredNorm() > 0 ? std::clamp((q - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * d - q).norm());
  }
  return best;
}

/// Distance from q to polygon p when q lies outside it (0 inside or on it).
inline double distance_outside(const std::vector<Eigen::Vector2d>& p, const Eigen::Vector2d& q) {
  if (p.empty()) return 0;
  if (p.size() >= 3 && point_in_polygon(p, q)) return 0;
  return distance_to_boundary(p, q);
}

/// Calls f(u, v) for every pixel of a width × height image inside polygon p (scanline fill:
/// pixel centres at integer coordinates, even-odd rule).
template <class F>
inline void for_each_pixel_in_polygon(const std::vector<Eigen::Vector2d>& p, int width, int height, F&& f) {
  if (p.size() < 3) return;
  double ymin = 1e300, ymax = -1e300;
  for (const auto& q : p) {
    ymin = std::min(ymin, q.y());
    ymax = std::max(ymax, q.y());
  }
  const int v0 = std::max(0, int(std::ceil(ymin))), v1 = std::min(height - 1, int(std::floor(ymax)));
  std::vector<double> xs;
  for (int v = v0; v <= v1; ++v) {
    xs.clear();
    const double y = v;
    for (std::size_t i = 0, n = p.size(), j = n - 1; i < n; j = i++) {
      const auto& a = p[j];
      const auto& b = p[i];
      if ((a.y() > y) != (b.y() > y)) xs.push_back(a.x() + (y - a.y()) * (b.x() - a.x()) / (b.y() - a.y()));
    }
    std::sort(xs.begin(), xs.end());
    for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
      const int u0 = std::max(0, int(std::ceil(xs[k]))), u1 = std::min(width - 1, int(std::floor(xs[k + 1])));
      for (int u = u0; u <= u1; ++u) f(u, v);
    }
  }
}

/// Fills the polygon into a mask of the given size (pixel centres inside → 1), scanline.
inline void rasterize_polygon(const std::vector<Eigen::Vector2d>& p, int width, int height, Image<std::uint8_t>& mask) {
  mask.resize(width, height, 0);
  for_each_pixel_in_polygon(p, width, height, [&](int u, int v) { mask(u, v) = 1; });
}

/// Intersection of the infinite lines p + s·d and q + t·e; false when (nearly) parallel.
inline bool intersect_lines(const Eigen::Vector2d& p, const Eigen::Vector2d& d, const Eigen::Vector2d& q, const Eigen::Vector2d& e,
                            Eigen::Vector2d& x) {
  const double den = cross2(d, e);
  if (std::abs(den) < 1e-9) return false;
  const double s = cross2(q - p, e) / den;
  x = p + s * d;
  return true;
}

/// Convex polygon p reduced to k ≥ 3 vertices, one vertex at a time, by whichever change moves
/// the area least: dropping a vertex (cutting off its triangle) or replacing a side by the
/// meeting point of its neighbours (restoring a cut corner, only where that point lies beyond
/// the side). A hull with one vertex too many, e.g. a box outline with a rounded corner, gets its
/// polygon back.
inline std::vector<Eigen::Vector2d> reduce_convex(std::vector<Eigen::Vector2d> p, std::size_t k) {
  k = std::max<std::size_t>(k, 3);
  while (p.size() > k) {
    const std::size_t n = p.size();
    auto at = [&](std::size_t i) -> const Eigen::Vector2d& { return p[i % n]; };
    double best = 1e300;
    std::size_t where = 0;
    bool merge = false;
    Eigen::Vector2d meet(0, 0);
    for (std::size_t i = 0; i < n; ++i) {
      // Drop vertex i + 1.
      const double drop = 0.5 * std::abs(cross2(at(i + 1) - at(i), at(i + 2) - at(i)));
      if (drop < best) best = drop, where = i + 1, merge = false;
      // Replace side (i + 1, i + 2) by the meeting point of sides (i, i + 1) and (i + 2, i + 3).
      Eigen::Vector2d x;
      const Eigen::Vector2d d = at(i + 1) - at(i), e = at(i + 3) - at(i + 2);
      if (intersect_lines(at(i), d, at(i + 2), e, x) && d.dot(x - at(i + 1)) > 0 && e.dot(at(i + 2) - x) > 0) {
        const double grow = 0.5 * std::abs(cross2(at(i + 2) - at(i + 1), x - at(i + 1)));
        if (grow < best) best = grow, where = i + 1, merge = true, meet = x;
      }
    }
    const std::size_t a = where % n;
    if (merge) {
      const std::size_t b = (where + 1) % n;
      p[a] = meet;
      p.erase(p.begin() + std::ptrdiff_t(b));
    } else {
      p.erase(p.begin() + std::ptrdiff_t(a));
    }
  }
  return p;
}

/// Area of the intersection of two convex polygons (Sutherland–Hodgman clipping).
inline double convex_intersection_area(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  if (a.size() < 3 || b.size() < 3) return 0;
  std::vector<Eigen::Vector2d> out = a, in;
  const double orient = polygon_area(b) >= 0 ? 1.0 : -1.0;
  for (std::size_t i = 0, n = b.size(); i < n && !out.empty(); ++i) {
    const Eigen::Vector2d p = b[i], q = b[(i + 1) % n];
    auto inside = [&](const Eigen::Vector2d& x) { return orient * cross2(q - p, x - p) >= 0; };
    in.swap(out);
    out.clear();
    for (std::size_t k = 0, m = in.size(); k < m; ++k) {
      const Eigen::Vector2d s = in[k], e = in[(k + 1) % m];
      const bool si = inside(s), ei = inside(e);
      if (si != ei) {
        const double den = cross2(e - s, q - p);
        if (std::abs(den) > 1e-12) out.push_back(s + (e - s) * (cross2(p - s, q - p) / den));
      }
      if (ei) out.push_back(e);
    }
  }
  return std::abs(polygon_area(out));
}

/// Intersection over union of two convex polygons.
inline double convex_iou(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  const double i = convex_intersection_area(a, b);
  const double u = std::abs(polygon_area(a)) + std::abs(polygon_area(b)) - i;
  return u > 0 ? i / u : 0.0;
}

}  // namespace gestalt::grouping2d::detail
