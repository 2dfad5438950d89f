#pragma once
/// \file overlay.hpp
/// Pictures of a segmentation: each object's outline in its colour and its label number drawn
/// inside it, over the blended label overlay, so that a picture can be read next to the objects
/// JSON (whose "label" is the number drawn). Digits come from a built-in 5 × 7 pixel font.
#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/io/png.hpp"

namespace gestalt {

namespace detail {
/// Rows of the digits 0–9, 5 pixels wide (bit 4 is the left column), 7 rows tall.
inline const std::uint8_t* digit_glyph(int d) {
  static const std::uint8_t glyphs[10][7] = {{0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e}, {0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e},
                                             {0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f}, {0x1f, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0e},
                                             {0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02}, {0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e},
                                             {0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e}, {0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08},
                                             {0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e}, {0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c}};
  return glyphs[d];
}
}  // namespace detail

/// Size in pixels of a number drawn by draw_number() at the given scale.
inline int number_width(std::uint32_t n, int scale) { return int(std::to_string(n).size()) * 6 * scale - scale; }
inline int number_height(int scale) { return 7 * scale; }  ///< see number_width

/// Draws the decimal number n with its top-left corner at (x, y), each font pixel a scale × scale
/// square in `ink`, with a one-pixel `halo` around the strokes so it reads on any background.
/// Parts outside the image are clipped.
inline void draw_number(Image<Rgb8>& img, int x, int y, std::uint32_t n, int scale = 2, Rgb8 ink = {255, 255, 255}, Rgb8 halo = {0, 0, 0}) {
  detail::require(scale >= 1 && scale <= 64, "draw_number: scale must be in 1..64");
  const std::string s = std::to_string(n);
  const int w = number_width(n, scale), h = number_height(scale);
  auto ink_at = [&](int px, int py) {  // is (px, py), relative to (x, y), a stroke pixel?
    if (px < 0 || py < 0 || px >= w || py >= h) return false;
    const int cell = px / (6 * scale), cx = (px % (6 * scale)) / scale, cy = py / scale;
    if (cx >= 5) return false;  // the gap between digits
    return ((detail::digit_glyph(s[std::size_t(cell)] - '0')[cy] >> (4 - cx)) & 1) != 0;
  };
  for (int py = -1; py <= h; ++py)
    for (int px = -1; px <= w; ++px) {
      const int u = x + px, v = y + py;
      if (u < 0 || v < 0 || u >= img.width() || v >= img.height()) continue;
      if (ink_at(px, py)) {
        img(u, v) = ink;
        continue;
      }
      bool near = false;
      for (int dy = -1; dy <= 1 && !near; ++dy)
        for (int dx = -1; dx <= 1 && !near; ++dx) near = ink_at(px + dx, py + dy);
      if (near) img(u, v) = halo;
    }
}

/// Paints every object pixel that touches another label (4-neighbourhood) or the image border in
/// its label's colour: each object's outline, one pixel wide.
inline void draw_label_outlines(Image<Rgb8>& img, const LabelImage& labels) {
  detail::require(img.width() == labels.width() && img.height() == labels.height(), "draw_label_outlines: image and labels differ in size");
  const int w = labels.width(), h = labels.height();
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const std::uint32_t l = labels(u, v);
      if (l == 0) continue;
      const bool edge = u == 0 || v == 0 || u == w - 1 || v == h - 1 || labels(u - 1, v) != l || labels(u + 1, v) != l || labels(u, v - 1) != l ||
                        labels(u, v + 1) != l;
      if (edge) img(u, v) = label_color(l);
    }
}

/// Where draw_label_ids() puts each label's number: the object pixel nearest the centroid of its
/// pixels (the centroid itself when it lies on the object; a ring-shaped object's centroid does
/// not). Index l holds label l; labels without pixels get (-1, -1).
inline std::vector<std::pair<int, int>> label_anchors(const LabelImage& labels) {
  std::uint32_t top = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) top = std::max(top, labels[i]);
  detail::require(top < (1u << 24), "label_anchors: labels above 2^24");
  std::vector<double> su(top + 1, 0.0), sv(top + 1, 0.0), n(top + 1, 0.0);
  for (int v = 0; v < labels.height(); ++v)
    for (int u = 0; u < labels.width(); ++u) {
      const std::uint32_t l = labels(u, v);
      su[l] += u, sv[l] += v, n[l] += 1;
    }
  std::vector<std::pair<int, int>> at(top + 1, {-1, -1});
  std::vector<double> best(top + 1, std::numeric_limits<double>::infinity());
  for (int v = 0; v < labels.height(); ++v)
    for (int u = 0; u < labels.width(); ++u) {
      const std::uint32_t l = labels(u, v);
      if (l == 0) continue;
      const double du = u - su[l] / n[l], dv = v - sv[l] / n[l], d = du * du + dv * dv;
      if (d < best[l]) best[l] = d, at[l] = {u, v};
    }
  return at;
}

/// Draws each non-zero label's number centred on its anchor (label_anchors()).
inline void draw_label_ids(Image<Rgb8>& img, const LabelImage& labels, int scale = 2) {
  detail::require(img.width() == labels.width() && img.height() == labels.height(), "draw_label_ids: image and labels differ in size");
  const auto at = label_anchors(labels);
  for (std::uint32_t l = 1; l < at.size(); ++l) {
    if (at[l].first < 0) continue;
    const int w = number_width(l, scale), h = number_height(scale);
    const int x = std::clamp(at[l].first - w / 2, 1, std::max(1, img.width() - w - 1));
    const int y = std::clamp(at[l].second - h / 2, 1, std::max(1, img.height() - h - 1));
    draw_number(img, x, y, l, scale);
  }
}

/// The segmentation picture `gestalt segment` writes: labels blended over the frame's colour
/// (alpha), each object's outline in its colour and its label number inside it.
inline Image<Rgb8> object_overlay(const RgbdFrame& f, const LabelImage& labels, double alpha = 0.6, int digit_scale = 2) {
  detail::require(labels.width() == f.width() && labels.height() == f.height(), "object_overlay: labels must have the frame's size");
  Image<Rgb8> img = label_overlay(f, labels, alpha);
  draw_label_outlines(img, labels);
  draw_label_ids(img, labels, digit_scale);
  return img;
}

}  // namespace gestalt
