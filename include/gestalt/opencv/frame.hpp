#pragma once
/// \file opencv/frame.hpp
/// OpenCV adapters (optional; link gestalt::opencv): view cv::Mat point/colour images as an
/// RgbdFrame without copying, read RGB + 16-bit depth PNG pairs, and convert images back.
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"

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

/// Reads an RGB PNG and a 16-bit depth PNG (see frame_from_depth). Throws IoError naming the file.
inline RgbdFrame read_rgbd_png(const std::string& color_path, const std::string& depth_path, double depth_scale,
                               const Intrinsics& K = Intrinsics::kinect()) {
  const cv::Mat depth = cv::imread(depth_path, cv::IMREAD_ANYDEPTH);
  if (depth.empty()) throw IoError(depth_path, "cannot read depth image");
  if (depth.type() != CV_16UC1) throw IoError(depth_path, "depth image must be 16-bit single channel");
  cv::Mat bgr;
  if (!color_path.empty()) {
    bgr = cv::imread(color_path, cv::IMREAD_COLOR);
    if (bgr.empty()) throw IoError(color_path, "cannot read colour image");
    if (bgr.size() != depth.size()) throw IoError(color_path, "colour and depth images differ in size");
  }
  return frame_from_depth(bgr, depth, depth_scale, K);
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
