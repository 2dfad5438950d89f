#pragma once
/// \file cloud.hpp
/// pcl::PointCloud in and out. Only for projects that have PCL: this header includes PCL's
/// point_cloud.h and point_types.h (headers only, no PCL library to link); the rest of gestalt
/// never needs it.
///
/// In: any PCL point type with x, y, z (PointXYZ, PointXYZRGB, PointXYZRGBA, PointXYZRGBL,
/// PointXYZRGBNormal, ...), with colour when the type has one (PCL keeps it as bytes b, g, r, a).
///  - An organized cloud (height > 1) is viewed without copying: the frame reads cloud.points
///    with the point type's stride (32 bytes for the RGB types), so the cloud must outlive the
///    frame and must not be resized meanwhile. Its intrinsics are fitted to its points, as
///    read_pcd_frame() does, so a cloud segments exactly as the PCD file it was loaded from.
///  - An unorganized cloud (height 1) is projected into an image with given intrinsics (a copy).
/// Out: the input cloud's points with a label each, as pcl::PointXYZRGBL, in the input's order
/// and layout (organized or not).
///
///   pcl::PointCloud<pcl::PointXYZRGBA>::Ptr cloud = ...;                 // from a grabber
///   const gestalt::RgbdFrame f = gestalt::frame_from_pcl(*cloud);      // a view, no copy
///   const auto& r = seg.segment(f, ws);
///   const auto labelled = gestalt::to_labeled_pcl(*cloud, f, r.labels);  // PointXYZRGBL
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/core/intrinsics.hpp"

namespace gestalt {

/// How frame_from_pcl() treats a cloud.
struct PclFrameOptions {
  /// Organized clouds: the fall-back when intrinsics cannot be fitted to the points (fewer than
  /// 16 valid points, or an RMS residual of 0.5 px or more). Unorganized clouds: the projection.
  Intrinsics intrinsics = Intrinsics::kinect();
  int width = 640;   ///< image size an unorganized cloud is projected into
  int height = 480;  ///< see width
};

namespace detail {
template <class PointT>
constexpr bool pcl_has_color = pcl::traits::has_color<PointT>::value;

template <class PointT>
void check_pcl_cloud(const pcl::PointCloud<PointT>& c, const char* fn) {
  const std::size_t n = std::size_t(c.width) * std::size_t(c.height);
  if (c.width == 0 || c.height == 0)
    throw InvalidArgument(std::string(fn) + ": empty cloud (width " + std::to_string(c.width) + ", height " + std::to_string(c.height) + ")");
  if (c.points.size() != n)
    throw InvalidArgument(std::string(fn) + ": cloud holds " + std::to_string(c.points.size()) + " points, width * height is " + std::to_string(n));
  if (c.height > 1 && (c.width > (1u << 16) || c.height > (1u << 16)))
    throw InvalidArgument(std::string(fn) + ": organized cloud wider or taller than 65536");
}
}  // namespace detail

/// The frame of a PCL cloud; see the file comment. Throws InvalidArgument when width * height
/// is not the number of points, or the cloud is empty.
template <class PointT>
RgbdFrame frame_from_pcl(const pcl::PointCloud<PointT>& cloud, const PclFrameOptions& o = {}) {
  static_assert(std::is_same_v<decltype(PointT::x), float> && std::is_same_v<decltype(PointT::z), float>,
                "frame_from_pcl: the point type needs float members x, y, z");
  detail::check_pcl_cloud(cloud, "frame_from_pcl");
  const PointT* p = cloud.points.data();
  if (cloud.height > 1) {
    const int w = int(cloud.width), h = int(cloud.height);
    const std::ptrdiff_t step = std::ptrdiff_t(sizeof(PointT));
    const std::uint8_t* rgb = nullptr;
    if constexpr (detail::pcl_has_color<PointT>) rgb = &p->b;  // PCL's colour bytes are b, g, r, a
    RgbdFrame f = RgbdFrame::view(w, h, &p->x, step, step * w, rgb, step, step * w, ColorOrder::bgr);
    const auto fit = fit_intrinsics(w, h, [&](int u, int v) { return Eigen::Vector3f(f.point(u, v)); });
    f.intrinsics = (fit && fit->rms_px < 0.5) ? fit->intrinsics : o.intrinsics;
    return f;
  }
  std::vector<Eigen::Vector3f> pts(cloud.points.size());
  std::vector<Rgb8> cols;
  for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = Eigen::Vector3f(p[i].x, p[i].y, p[i].z);
  if constexpr (detail::pcl_has_color<PointT>) {
    cols.resize(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) cols[i] = Rgb8{p[i].r, p[i].g, p[i].b};
  }
  return organize(pts, cols, {}, o.intrinsics, o.width, o.height).frame;
}

/// The frame's points with their labels as an organized PointXYZRGBL cloud (NaN where the frame
/// has no depth, label 0 there). labels: one per pixel, or empty (all 0).
inline pcl::PointCloud<pcl::PointXYZRGBL> to_labeled_pcl(const RgbdFrame& f, const LabelImage& labels) {
  detail::require(labels.empty() || (labels.width() == f.width() && labels.height() == f.height()),
                  "to_labeled_pcl: labels must be empty or the frame's size");
  pcl::PointCloud<pcl::PointXYZRGBL> out(std::uint32_t(f.width()), std::uint32_t(f.height()));
  out.is_dense = false;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u) {
      pcl::PointXYZRGBL& q = out.at(u, v);
      const bool ok = f.valid(u, v);
      const Eigen::Vector3f p = ok ? Eigen::Vector3f(f.point(u, v)) : Eigen::Vector3f(nan, nan, nan);
      q.x = p.x(), q.y = p.y(), q.z = p.z();
      const Rgb8 c = f.color(u, v);
      q.r = c.r, q.g = c.g, q.b = c.b, q.a = 255;
      q.label = labels.empty() ? 0u : std::uint32_t(labels(u, v));
    }
  return out;
}

/// The input cloud's points, in its order and layout, with the label of the object each belongs
/// to, as PointXYZRGBL. f is frame_from_pcl(in) and labels its segmentation. An organized cloud's
/// point (u, v) takes pixel (u, v)'s label. An unorganized cloud's point takes the label of the
/// pixel it projects to when it is the point that pixel kept or lies within 1 % of its depth (a
/// point hidden behind a nearer one there, or outside the image, gets 0).
template <class PointT>
pcl::PointCloud<pcl::PointXYZRGBL> to_labeled_pcl(const pcl::PointCloud<PointT>& in, const RgbdFrame& f, const LabelImage& labels) {
  detail::check_pcl_cloud(in, "to_labeled_pcl");
  detail::require(labels.empty() || (labels.width() == f.width() && labels.height() == f.height()),
                  "to_labeled_pcl: labels must be empty or the frame's size");
  const bool organized = in.height > 1;
  if (organized)
    detail::require(int(in.width) == f.width() && int(in.height) == f.height(),
                    "to_labeled_pcl: an organized cloud must have the frame's size (the frame of frame_from_pcl(cloud))");
  pcl::PointCloud<pcl::PointXYZRGBL> out;
  out.width = in.width;
  out.height = in.height;
  out.is_dense = in.is_dense;
  out.header = in.header;
  out.sensor_origin_ = in.sensor_origin_;
  out.sensor_orientation_ = in.sensor_orientation_;
  out.points.resize(in.points.size());
  const Intrinsics& K = f.intrinsics;
  for (std::size_t i = 0; i < in.points.size(); ++i) {
    const PointT& p = in.points[i];
    pcl::PointXYZRGBL& q = out.points[i];
    q.x = p.x, q.y = p.y, q.z = p.z;
    if constexpr (detail::pcl_has_color<PointT>) {
      q.r = p.r, q.g = p.g, q.b = p.b, q.a = p.a;
    } else {
      q.r = q.g = q.b = 0, q.a = 255;
    }
    q.label = 0;
    if (labels.empty()) continue;
    if (organized) {
      q.label = std::uint32_t(labels[i]);
      continue;
    }
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && p.z > 0)) continue;
    const double uf = std::round(K.fx * p.x / p.z + K.cx), vf = std::round(K.fy * p.y / p.z + K.cy);
    if (!(uf >= 0 && vf >= 0 && uf < f.width() && vf < f.height())) continue;
    const int u = int(uf), v = int(vf);
    if (f.valid(u, v) && std::abs(f.point(u, v).z() - p.z) <= 0.01f * p.z) q.label = std::uint32_t(labels(u, v));
  }
  return out;
}

}  // namespace gestalt
