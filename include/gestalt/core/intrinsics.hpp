#pragma once
/// \file intrinsics.hpp
/// Pinhole camera intrinsics (pixels) and the projection between the camera frame (metres,
/// z forward, x right, y down) and the image.
#include <cmath>
#include <optional>

#include <Eigen/Core>

#include "gestalt/core/error.hpp"

namespace gestalt {

/// Pinhole intrinsics: focal lengths fx, fy and principal point cx, cy, all in pixels.
struct Intrinsics {
  double fx = 525.0;  ///< focal length along u, pixels
  double fy = 525.0;  ///< focal length along v, pixels
  double cx = 319.5;  ///< principal point u, pixels
  double cy = 239.5;  ///< principal point v, pixels

  /// Kinect / mOSD default (fx = fy = 525, cx = 319.5, cy = 239.5).
  static Intrinsics kinect() { return Intrinsics{}; }

  /// Throws InvalidArgument unless the focal lengths are positive and everything is finite.
  void validate() const {
    detail::require(std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy),
                    "Intrinsics: fx, fy, cx, cy must be finite");
    detail::require(fx > 0 && fy > 0, "Intrinsics: fx and fy must be > 0 pixels");
  }

  /// Image coordinates (u, v) in pixels of a camera-frame point p (metres, p.z() > 0).
  Eigen::Vector2d project(const Eigen::Vector3d& p) const {
    return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
  }
  /// The camera-frame point at depth z (metres) seen at pixel (u, v).
  Eigen::Vector3d back_project(double u, double v, double z) const {
    return {(u - cx) / fx * z, (v - cy) / fy * z, z};
  }
  /// Unit-free viewing ray direction through pixel (u, v), z component 1.
  Eigen::Vector3d ray(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy, 1.0}; }
};

/// Result of fitting intrinsics to an organized cloud.
struct IntrinsicsFit {
  Intrinsics intrinsics;  ///< the fitted intrinsics
  double rms_px = 0.0;  ///< RMS reprojection residual in pixels
  std::size_t points = 0;  ///< number of points used
};

/// Least-squares fit of fx, cx (from u = fx·x/z + cx) and fy, cy (from v) to an organized cloud
/// given as a callable point(u, v) -> Eigen::Vector3f (NaN for invalid). Returns nullopt when fewer
/// than 16 valid points with spread in x/z and y/z exist.
template <class PointAt>
std::optional<IntrinsicsFit> fit_intrinsics(int width, int height, PointAt&& point) {
  // Normal equations of two independent 2-parameter linear fits.
  double sxx = 0, sx = 0, sxu = 0, su = 0, syy = 0, sy = 0, syv = 0, sv = 0;
  std::size_t n = 0;
  const int step = (width * height > 20000) ? 3 : 1;
  for (int v = 0; v < height; v += step)
    for (int u = 0; u < width; u += step) {
      const Eigen::Vector3f p = point(u, v);
      if (!std::isfinite(p.z()) || p.z() <= 0 || !std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
      const double a = double(p.x()) / p.z(), b = double(p.y()) / p.z();
      sxx += a * a; sx += a; sxu += a * u; su += u;
      syy += b * b; sy += b; syv += b * v; sv += v;
      ++n;
    }
  if (n < 16) return std::nullopt;
  const double dn = double(n);
  const double detx = sxx * dn - sx * sx, dety = syy * dn - sy * sy;
  if (!(std::abs(detx) > 1e-12 * dn * dn) || !(std::abs(dety) > 1e-12 * dn * dn)) return std::nullopt;
  IntrinsicsFit fit;
  fit.intrinsics.fx = (sxu * dn - sx * su) / detx;
  fit.intrinsics.cx = (sxx * su - sx * sxu) / detx;
  fit.intrinsics.fy = (syv * dn - sy * sv) / dety;
  fit.intrinsics.cy = (syy * sv - sy * syv) / dety;
  double ss = 0;
  for (int v = 0; v < height; v += step)
    for (int u = 0; u < width; u += step) {
      const Eigen::Vector3f p = point(u, v);
      if (!std::isfinite(p.z()) || p.z() <= 0 || !std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
      const Eigen::Vector2d q = fit.intrinsics.project(p.cast<double>());
      ss += (q.x() - u) * (q.x() - u) + (q.y() - v) * (q.y() - v);
    }
  fit.rms_px = std::sqrt(ss / dn);
  fit.points = n;
  return fit;
}

}  // namespace gestalt
