#pragma once
/// \file draw.hpp
/// Overlay drawing of the grouping on an RGB image (no OpenCV needed): search lines, closures,
/// rectangles and shapes in distinct colours.
#include <cmath>

#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/grouping2d/grouper.hpp"

namespace gestalt::grouping2d {

/// Colours of the overlay.
struct OverlayColors {
  Rgb8 search_line{150, 150, 150};  ///< search lines
  Rgb8 closure{255, 230, 0};        ///< closures
  Rgb8 rectangle{0, 120, 255};      ///< rectangles
  Rgb8 cuboid{255, 0, 0};           ///< cuboids
  Rgb8 cylinder{0, 220, 0};         ///< cylinders
  Rgb8 cone{255, 140, 0};           ///< cones
  Rgb8 sphere{230, 0, 230};         ///< spheres
  /// The colour of a shape class.
  Rgb8 of(ShapeClass c) const {
    switch (c) {
      case ShapeClass::cuboid: return cuboid;
      case ShapeClass::cylinder: return cylinder;
      case ShapeClass::cone: return cone;
      case ShapeClass::sphere: return sphere;
    }
    return cuboid;
  }
};

/// Draws the segment a–b (pixels) with the given thickness (1 or more).
inline void draw_segment(Image<Rgb8>& img, const Vec2& a, const Vec2& b, Rgb8 c, int thickness = 1) {
  if (!a.allFinite() || !b.allFinite()) return;
  const double len = (b - a).norm();
  if (len > 1e5) return;
  const int n = int(std::ceil(len)) + 1;
  const int r = thickness / 2;
  for (int k = 0; k <= n; ++k) {
    const Vec2 q = a + (b - a) * (double(k) / n);
    const int u = int(std::lround(q.x())), v = int(std::lround(q.y()));
    for (int dv = -r; dv <= r; ++dv)
      for (int du = -r; du <= r; ++du)
        if (img.contains(u + du, v + dv)) img(u + du, v + dv) = c;
  }
}

/// Draws the closed polygon p (pixels).
inline void draw_polygon(Image<Rgb8>& img, const std::vector<Vec2>& p, Rgb8 c, int thickness = 1) {
  for (std::size_t i = 0; i < p.size(); ++i) draw_segment(img, p[i], p[(i + 1) % p.size()], c, thickness);
}

/// Draws a grouper's search lines (processing resolution, scaled to img) and a result's
/// closures, rectangles and shapes onto img, which must have the input image's size.
inline void draw_grouping(Image<Rgb8>& img, const AnytimeGrouper& g, const GroupingResult& r, const OverlayColors& col = {}) {
  const double s = g.scale();
  auto up = [&](const Vec2& q) { return Vec2((q.array() + 0.5) * s - 0.5); };
  // Search lines blended at a quarter, so that the image stays visible under thousands of them.
  Image<Rgb8> lines = img;
  for (const auto& L : g.search_lines())
    if (L.length > 0) draw_segment(lines, up(L.origin), up(L.origin + L.dir * L.length), col.search_line);
  for (std::size_t i = 0; i < img.size(); ++i) {
    const Rgb8 a = img[i], b = lines[i];
    img[i] = Rgb8{std::uint8_t((3 * a.r + b.r) / 4), std::uint8_t((3 * a.g + b.g) / 4), std::uint8_t((3 * a.b + b.b) / 4)};
  }
  for (const auto& c : r.closures) draw_polygon(img, c.polygon, col.closure);
  for (const auto& q : r.rectangles) draw_polygon(img, {q.corners.begin(), q.corners.end()}, col.rectangle, 2);
  for (const auto& sh : r.shapes) draw_polygon(img, sh.outline, col.of(sh.cls), 3);
}

}  // namespace gestalt::grouping2d
