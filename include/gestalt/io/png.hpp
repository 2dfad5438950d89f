#pragma once
/// \file png.hpp
/// A dependency-free PNG writer (8-bit RGB, 16-bit grey): per-row adaptive filters and the
/// project's own deflate (deflate.hpp), so that previews and label images need no library.
/// Reading PNGs (RGB + 16-bit depth pairs) goes through the OpenCV adapter.
#include <algorithm>
#include <cstdlib>
#include <array>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/io/deflate.hpp"

namespace gestalt {
namespace detail {
inline std::uint32_t crc32(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) crc = table[(crc ^ p[i]) & 0xff] ^ (crc >> 8);
  return ~crc;
}

inline void put_be32(std::vector<std::uint8_t>& o, std::uint32_t v) {
  o.push_back(std::uint8_t(v >> 24)); o.push_back(std::uint8_t(v >> 16));
  o.push_back(std::uint8_t(v >> 8)); o.push_back(std::uint8_t(v));
}

/// Filters each scanline with the PNG filter (none, sub, up, average, Paeth) whose residuals
/// have the smallest sum of magnitudes, the usual heuristic, and returns the filtered stream.
inline std::vector<std::uint8_t> filter_scanlines(int w, int h, int bytes_per_pixel, const std::vector<std::uint8_t>& pixels) {
  const std::size_t row = std::size_t(w) * std::size_t(bytes_per_pixel), bpp = std::size_t(bytes_per_pixel);
  std::vector<std::uint8_t> raw((row + 1) * std::size_t(h)), cand[5];
  for (auto& c : cand) c.resize(row);
  const std::vector<std::uint8_t> zero(row, 0);
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* cur = pixels.data() + row * std::size_t(y);
    const std::uint8_t* up = y > 0 ? cur - row : zero.data();
    std::size_t best = 0, best_cost = ~std::size_t(0);
    for (std::size_t f = 0; f < 5; ++f) {
      std::size_t cost = 0;
      for (std::size_t x = 0; x < row; ++x) {
        const int a = x >= bpp ? cur[x - bpp] : 0, b = up[x], c = x >= bpp ? up[x - bpp] : 0;
        int pred = 0;
        if (f == 1)
          pred = a;
        else if (f == 2)
          pred = b;
        else if (f == 3)
          pred = (a + b) / 2;
        else if (f == 4) {
          const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
          pred = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
        }
        const std::uint8_t r = std::uint8_t(cur[x] - pred);
        cand[f][x] = r;
        cost += r < 128 ? r : 256 - r;
      }
      if (cost < best_cost) best_cost = cost, best = f;
    }
    std::uint8_t* dst = raw.data() + (row + 1) * std::size_t(y);
    dst[0] = std::uint8_t(best);
    std::copy(cand[best].begin(), cand[best].end(), dst + 1);
  }
  return raw;
}

/// Encodes an image (rows of w pixels of bytes_per_pixel bytes, no padding) as a PNG byte stream.
inline std::vector<std::uint8_t> encode_png(int w, int h, int bit_depth, int color_type, int bytes_per_pixel,
                                            const std::vector<std::uint8_t>& pixels) {
  const std::vector<std::uint8_t> raw = filter_scanlines(w, h, bytes_per_pixel, pixels);
  const std::vector<std::uint8_t> z = zlib_compress(raw.data(), raw.size());
  std::vector<std::uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto chunk = [&](const char* type, const std::vector<std::uint8_t>& data) {
    put_be32(out, std::uint32_t(data.size()));
    const std::size_t start = out.size();
    out.insert(out.end(), type, type + 4);
    out.insert(out.end(), data.begin(), data.end());
    put_be32(out, crc32(out.data() + start, out.size() - start));
  };
  std::vector<std::uint8_t> ihdr;
  put_be32(ihdr, std::uint32_t(w));
  put_be32(ihdr, std::uint32_t(h));
  ihdr.push_back(std::uint8_t(bit_depth)); ihdr.push_back(std::uint8_t(color_type));
  ihdr.push_back(0); ihdr.push_back(0); ihdr.push_back(0);
  chunk("IHDR", ihdr);
  chunk("IDAT", z);
  chunk("IEND", {});
  return out;
}

inline void write_file(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw IoError(path, "cannot open file for writing");
  f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  if (!f) throw IoError(path, "write failed");
}
}  // namespace detail

/// Writes an RGB8 image (row-major, width × height) as PNG.
inline void write_png_rgb(const std::string& path, const Image<Rgb8>& img) {
  detail::require(img.width() > 0 && img.height() > 0, "write_png_rgb: empty image");
  std::vector<std::uint8_t> px(img.size() * 3);
  for (std::size_t i = 0; i < img.size(); ++i) { px[3 * i] = img[i].r; px[3 * i + 1] = img[i].g; px[3 * i + 2] = img[i].b; }
  detail::write_file(path, detail::encode_png(img.width(), img.height(), 8, 2, 3, px));
}

/// Writes a 16-bit grey image as PNG (e.g. a label image or depth in millimetres).
inline void write_png_gray16(const std::string& path, const Image<std::uint16_t>& img) {
  detail::require(img.width() > 0 && img.height() > 0, "write_png_gray16: empty image");
  std::vector<std::uint8_t> px(img.size() * 2);
  for (std::size_t i = 0; i < img.size(); ++i) { px[2 * i] = std::uint8_t(img[i] >> 8); px[2 * i + 1] = std::uint8_t(img[i] & 0xff); }
  detail::write_file(path, detail::encode_png(img.width(), img.height(), 16, 0, 2, px));
}

/// A distinct, stable colour for a label (0 is black).
inline Rgb8 label_color(std::uint32_t label) {
  if (label == 0) return Rgb8{0, 0, 0};
  std::uint32_t h = label * 2654435761u;
  h ^= h >> 15;
  return Rgb8{std::uint8_t(64 + (h & 0xbf)), std::uint8_t(64 + ((h >> 8) & 0xbf)), std::uint8_t(64 + ((h >> 16) & 0xbf))};
}

/// Colour image blending labels (alpha in [0, 1]) over the frame's colour.
inline Image<Rgb8> label_overlay(const RgbdFrame& f, const LabelImage& labels, double alpha = 0.6) {
  Image<Rgb8> img = color_image(f);
  for (std::size_t i = 0; i < img.size() && i < labels.size(); ++i) {
    if (labels[i] == 0) continue;
    const Rgb8 c = label_color(labels[i]), o = img[i];
    auto mix = [&](std::uint8_t a, std::uint8_t b) { return std::uint8_t(alpha * a + (1 - alpha) * b); };
    img[i] = Rgb8{mix(c.r, o.r), mix(c.g, o.g), mix(c.b, o.b)};
  }
  return img;
}

}  // namespace gestalt
