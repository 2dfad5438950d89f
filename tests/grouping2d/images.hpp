#pragma once
// Synthetic grey images for the 2D grouping tests: filled polygons on a dark background.
#include <vector>

#include "gestalt/core/image.hpp"
#include "gestalt/grouping2d/detail/geometry.hpp"

namespace gestalt::test {

inline void fill_polygon(Image<float>& img, const std::vector<Eigen::Vector2d>& poly, float value) {
  Image<std::uint8_t> m;
  grouping2d::detail::rasterize_polygon(poly, img.width(), img.height(), m);
  for (std::size_t i = 0; i < m.size(); ++i)
    if (m[i]) img[i] = value;
}

/// Draws a cube as three faces (top, front, left side) at offset o with scale s; returns the
/// outline hexagon.
inline std::vector<Eigen::Vector2d> draw_cube(Image<float>& img, Eigen::Vector2d o = {0, 0}, double s = 1.0) {
  using V = Eigen::Vector2d;
  const V a = o + s * V(90, 70), b = o + s * V(190, 60), c = o + s * V(235, 90), d = o + s * V(135, 100);  // top face
  const V h = s * V(0, 80);
  fill_polygon(img, {a, b, c, d}, 210.f);
  fill_polygon(img, {d, c, c + h, d + h}, 150.f);
  fill_polygon(img, {a, d, d + h, a + h}, 90.f);
  return {a, b, c, c + h, d + h, a + h};
}

/// A cube in a 320 × 240 image.
inline Image<float> cube_image() {
  Image<float> img(320, 240, 30.f);
  draw_cube(img);
  return img;
}

/// An upright cylinder: body rectangle and top ellipse (semi-axes 50 and b, top rim at v = 80,
/// bottom at v = 170), in a 320 × 240 image.
inline Image<float> cylinder_image(double b = 18) {
  Image<float> img(320, 240, 30.f);
  std::vector<Eigen::Vector2d> body{{110, 80}, {210, 80}, {210, 170}, {110, 170}};
  fill_polygon(img, body, 120.f);
  std::vector<Eigen::Vector2d> bottom, top;
  for (int k = 0; k < 90; ++k) {
    const double t = 2 * M_PI * k / 90;
    bottom.emplace_back(160 + 50 * std::cos(t), 170 + b * std::sin(t));
    top.emplace_back(160 + 50 * std::cos(t), 80 + b * std::sin(t));
  }
  fill_polygon(img, bottom, 120.f);
  fill_polygon(img, top, 220.f);
  return img;
}

}  // namespace gestalt::test
