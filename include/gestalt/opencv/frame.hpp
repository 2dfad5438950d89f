#pragma once
/// \file opencv/frame.hpp
/// OpenCV adapters (optional; link gestalt::opencv): view cv::Mat point/colour images as an
/// RgbdFrame without copying, read RGB + 16-bit depth PNG pairs, and convert images back.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/text.hpp"

namespace gestalt::cv_adapter {

/// Views a CV_32FC3 (or CV_32FC4) point image and an optional CV_8UC3 image whose channel order
/// is R, G, B (convert BGR first) as a frame. Neither Mat is copied; both must outlive the frame.
inline RgbdFrame view_frame(const cv::Mat& xyz, const cv::Mat& rgb = cv::Mat()) {
  if (xyz.depth() != CV_32F || (xyz.channels() != 3 && xyz.channels() != 4))
    throw InvalidArgument("cv_adapter::view_frame: xyz must be CV_32FC3 or CV_32FC4");
  if (!rgb.empty() && (rgb.type() != CV_8UC3 || rgb.size() != xyz.size()))
    throw InvalidArgument("cv_adapter::view_frame: rgb must be CV_8UC3 of the same size as xyz");
  return RgbdFrame::view(xyz.cols, xyz.rows, xyz.ptr<float>(0), std::ptrdiff_t(xyz.elemSize()), std::ptrdiff_t(xyz.step[0]),
                         rgb.empty() ? nullptr : rgb.ptr<std::uint8_t>(0), 3, rgb.empty() ? 0 : std::ptrdiff_t(rgb.step[0]));
}

/// Builds an owning frame from a colour image (BGR, as cv::imread gives) and a 16-bit depth image
/// with depth[m] = value / depth_scale (TUM: 5000; millimetres: 1000). 0 means missing.
inline RgbdFrame frame_from_depth(const cv::Mat& bgr, const cv::Mat& depth16, double depth_scale, const Intrinsics& K) {
  K.validate();
  if (!(depth_scale > 0)) throw InvalidArgument("cv_adapter::frame_from_depth: depth_scale must be > 0");
  if (depth16.type() != CV_16UC1) throw InvalidArgument("cv_adapter::frame_from_depth: depth must be CV_16UC1");
  if (!bgr.empty() && (bgr.type() != CV_8UC3 || bgr.size() != depth16.size()))
    throw InvalidArgument("cv_adapter::frame_from_depth: colour must be CV_8UC3 of the depth image's size (" +
                          std::to_string(depth16.cols) + "x" + std::to_string(depth16.rows) + "), got " +
                          std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows));
  RgbdFrame f = RgbdFrame::allocate(depth16.cols, depth16.rows, !bgr.empty());
  f.intrinsics = K;
  float* xyz = f.points_data();
  Rgb8* rgb = f.colors_data();
  for (int v = 0; v < depth16.rows; ++v) {
    const std::uint16_t* d = depth16.ptr<std::uint16_t>(v);
    for (int u = 0; u < depth16.cols; ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(depth16.cols) + std::size_t(u);
      if (d[u] != 0) {
        const Eigen::Vector3d p = K.back_project(u, v, d[u] / depth_scale);
        xyz[3 * i] = float(p.x()); xyz[3 * i + 1] = float(p.y()); xyz[3 * i + 2] = float(p.z());
      }
      if (rgb) {
        const cv::Vec3b c = bgr.at<cv::Vec3b>(v, u);
        rgb[i] = Rgb8{c[2], c[1], c[0]};
      }
    }
  }
  f.update_validity();
  return f;
}

/// The largest image read_rgbd_png / decode_rgbd_png accept: 2^26 pixels (8192 × 8192). The
/// check reads the header before anything is decoded, so a hostile file cannot make OpenCV
/// allocate for a size it only claims.
inline constexpr std::size_t kMaxImagePixels = std::size_t(1) << 26;

/// What an encoded image's header says, read without decoding it (see encoded_image_info).
struct EncodedImageInfo {
  /// The image's format, as its first bytes say.
  enum class Format {
    unknown,  ///< neither PNG nor JPEG, or a header cut short
    png,      ///< PNG signature and IHDR chunk
    jpeg      ///< JPEG start-of-image marker, then a start-of-frame marker
  };
  Format format = Format::unknown;  ///< see Format
  int width = 0;                    ///< from PNG's IHDR or JPEG's first SOF marker
  int height = 0;                   ///< from PNG's IHDR or JPEG's first SOF marker
  int png_bit_depth = 0;            ///< PNG only: IHDR's bit depth
  int png_color_type = 0;           ///< PNG only: IHDR's colour type (0 = grey)
};

/// Reads the size of a PNG (IHDR) or JPEG (first start-of-frame marker) from its first bytes.
inline EncodedImageInfo encoded_image_info(const std::uint8_t* p, std::size_t n) {
  EncodedImageInfo info;
  auto be16 = [&](std::size_t i) { return int(p[i]) << 8 | int(p[i + 1]); };
  auto be32 = [&](std::size_t i) { return std::uint32_t(be16(i)) << 16 | std::uint32_t(be16(i + 2)); };
  static const std::uint8_t png_magic[8] = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a};
  if (n >= 26 && std::equal(png_magic, png_magic + 8, p) && std::equal(p + 12, p + 16, "IHDR")) {
    const std::uint32_t w = be32(16), h = be32(20);
    if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu) return info;
    info = {EncodedImageInfo::Format::png, int(w), int(h), p[24], p[25]};
    return info;
  }
  if (n < 4 || p[0] != 0xff || p[1] != 0xd8) return info;
  // JPEG: marker segments (FF xx, then a big-endian length that counts itself) up to the first
  // SOF0..SOF15 other than DHT (C4), JPG (C8) and DAC (CC): precision, height, width.
  std::size_t i = 2;
  while (i + 4 <= n) {
    if (p[i] != 0xff) return info;
    const std::uint8_t m = p[i + 1];
    if (m == 0xff) {  // a fill byte
      ++i;
      continue;
    }
    if (m == 0xd8 || m == 0x01 || (m >= 0xd0 && m <= 0xd7)) {  // markers without a length
      i += 2;
      continue;
    }
    if (m == 0xd9 || m == 0xda) return info;  // end of image or start of scan before any SOF
    const std::size_t len = std::size_t(be16(i + 2));
    if (len < 2) return info;
    if (m >= 0xc0 && m <= 0xcf && m != 0xc4 && m != 0xc8 && m != 0xcc) {
      if (i + 9 > n || len < 7) return info;
      const int h = be16(i + 5), w = be16(i + 7);
      if (w > 0 && h > 0) info = {EncodedImageInfo::Format::jpeg, w, h, 0, 0};
      return info;
    }
    i += 2 + len;
  }
  return info;
}

/// Decodes an RGB-D pair held in memory: a 16-bit greyscale depth PNG and, unless color_size is
/// 0, a colour PNG or JPEG of the same size (see frame_from_depth for depth_scale). Both headers
/// are checked before anything is decoded: format, bit depth, equal sizes, at most
/// kMaxImagePixels. Throws IoError naming color_name / depth_name.
inline RgbdFrame decode_rgbd_png(const std::uint8_t* color, std::size_t color_size, const std::uint8_t* depth, std::size_t depth_size,
                                 double depth_scale, const Intrinsics& K = Intrinsics::kinect(), const std::string& color_name = "colour image",
                                 const std::string& depth_name = "depth image") {
  using F = EncodedImageInfo::Format;
  const EncodedImageInfo d = encoded_image_info(depth, depth_size);
  if (d.format != F::png) throw IoError(depth_name, "depth image is not a PNG (no PNG signature and IHDR header)");
  if (d.png_bit_depth != 16 || d.png_color_type != 0)
    throw IoError(depth_name, "depth image must be a 16-bit greyscale PNG, got bit depth " + std::to_string(d.png_bit_depth) + ", colour type " +
                                  std::to_string(d.png_color_type));
  if (std::size_t(d.width) * std::size_t(d.height) > kMaxImagePixels)
    throw IoError(depth_name, "depth image of " + std::to_string(d.width) + " x " + std::to_string(d.height) + " exceeds 2^26 pixels");
  if (color_size > 0) {
    const EncodedImageInfo c = encoded_image_info(color, color_size);
    if (c.format == F::unknown) throw IoError(color_name, "colour image is neither a PNG nor a JPEG (or its header is cut short)");
    if (c.width != d.width || c.height != d.height)
      throw IoError(color_name, "colour image is " + std::to_string(c.width) + " x " + std::to_string(c.height) + ", the depth image " +
                                    std::to_string(d.width) + " x " + std::to_string(d.height));
  }
  auto bytes = [](const std::uint8_t* p, std::size_t n) { return cv::Mat(1, int(n), CV_8U, const_cast<std::uint8_t*>(p)); };
  if (depth_size > std::size_t(std::numeric_limits<int>::max()) || color_size > std::size_t(std::numeric_limits<int>::max()))
    throw IoError(depth_name, "encoded image over 2 GiB");
  const cv::Mat dm = cv::imdecode(bytes(depth, depth_size), cv::IMREAD_ANYDEPTH);
  if (dm.empty()) throw IoError(depth_name, "cannot decode depth image");
  if (dm.type() != CV_16UC1 || dm.cols != d.width || dm.rows != d.height)
    throw IoError(depth_name, "depth image did not decode as the 16-bit single channel image its header describes");
  cv::Mat bgr;
  if (color_size > 0) {
    bgr = cv::imdecode(bytes(color, color_size), cv::IMREAD_COLOR);
    if (bgr.empty()) throw IoError(color_name, "cannot decode colour image");
    if (bgr.size() != dm.size()) throw IoError(color_name, "colour and depth images differ in size");
  }
  return frame_from_depth(bgr, dm, depth_scale, K);
}

/// Reads an RGB PNG (or JPEG; empty color_path: none) and a 16-bit depth PNG: decode_rgbd_png on
/// the files' bytes. Throws IoError naming the file.
inline RgbdFrame read_rgbd_png(const std::string& color_path, const std::string& depth_path, double depth_scale,
                               const Intrinsics& K = Intrinsics::kinect()) {
  const std::size_t max_file = std::size_t(1) << 28;  // 256 MiB: far above any PNG of kMaxImagePixels that a sensor writes
  const std::string depth = detail::read_text_file(depth_path, max_file);
  const std::string color = color_path.empty() ? std::string() : detail::read_text_file(color_path, max_file);
  if (!color_path.empty() && color.empty()) throw IoError(color_path, "colour image is empty");
  return decode_rgbd_png(reinterpret_cast<const std::uint8_t*>(color.data()), color.size(), reinterpret_cast<const std::uint8_t*>(depth.data()),
                         depth.size(), depth_scale, K, color_path, depth_path);
}

/// Copies a gestalt RGB image into a BGR cv::Mat.
inline cv::Mat to_bgr_mat(const Image<Rgb8>& img) {
  cv::Mat m(img.height(), img.width(), CV_8UC3);
  for (int v = 0; v < img.height(); ++v)
    for (int u = 0; u < img.width(); ++u) {
      const Rgb8 c = img(u, v);
      m.at<cv::Vec3b>(v, u) = cv::Vec3b(c.b, c.g, c.r);
    }
  return m;
}

}  // namespace gestalt::cv_adapter
