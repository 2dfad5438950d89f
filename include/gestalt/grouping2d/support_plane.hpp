#pragma once
/// \file support_plane.hpp
/// The plane objects stand on, in camera coordinates: estimated from a depth frame by RANSAC
/// (estimate_support_plane), and where it is seen in the image (support_region).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Dense>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/pca.hpp"
#include "gestalt/core/random.hpp"
#include "gestalt/grouping2d/detail/geometry.hpp"
#include "gestalt/grouping2d/segments.hpp"

namespace gestalt::grouping2d {

/// A plane n·X + d = 0 in camera coordinates (metres), n a unit vector oriented so that the
/// camera centre lies on the positive side (d > 0): objects standing on it have n·X + d > 0.
struct SupportPlane {
  Eigen::Vector3d n{0, -1, 0};                                              ///< unit normal, towards the camera's side
  double d = 1;                                                             ///< offset: the camera's height above the plane (metres)
  double distance(const Eigen::Vector3d& X) const { return n.dot(X) + d; }  ///< signed height of X above the plane
  /// Plane from a camera pose: camera height h (metres) above the plane and the plane normal
  /// ("up") expressed in camera coordinates.
  static SupportPlane from_camera(const Eigen::Vector3d& up_in_camera, double height) {
    gestalt::detail::require(up_in_camera.allFinite() && up_in_camera.norm() > 0, "SupportPlane::from_camera: up must be a non-zero finite vector");
    gestalt::detail::require(std::isfinite(height) && height > 0, "SupportPlane::from_camera: height must be > 0 metres");
    return {up_in_camera.normalized(), height};
  }
};

/// The dominant plane of a depth frame by RANSAC (seeded, deterministic): the plane with most
/// valid points within inlier_m metres, refined by least squares on its inliers, oriented so the
/// camera is on its positive side. nullopt when fewer than 3 valid points exist or no plane holds
/// min_share of them.
inline std::optional<SupportPlane> estimate_support_plane(const RgbdFrame& f, double inlier_m = 0.01, double min_share = 0.1, int iterations = 300,
                                                          std::uint64_t seed = 7) {
  gestalt::detail::require(inlier_m > 0 && min_share >= 0 && min_share <= 1 && iterations > 0,
                           "estimate_support_plane: need inlier_m > 0, min_share in [0, 1], iterations > 0");
  std::vector<Eigen::Vector3d> pts;
  const int step = std::max(1, std::min(f.width(), f.height()) / 120);
  for (int v = 0; v < f.height(); v += step)
    for (int u = 0; u < f.width(); u += step)
      if (f.valid(u, v)) pts.push_back(f.point(u, v).cast<double>());
  if (pts.size() < 3) return std::nullopt;
  std::mt19937_64 rng(seed);
  Eigen::Vector3d best_n = Eigen::Vector3d::Zero();
  double best_d = 0;
  std::size_t best_count = 0;
  for (int it = 0; it < iterations; ++it) {
    // Three draws in order (separate declarators are sequenced).
    const auto pick = [&] { return pts[std::size_t(gestalt::detail::uniform_index(rng, pts.size()))]; };
    const Eigen::Vector3d a = pick(), b = pick(), c = pick();
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-9) continue;
    n.normalize();
    const double d = -n.dot(a);
    std::size_t count = 0;
    for (const auto& p : pts) count += std::abs(n.dot(p) + d) < inlier_m;
    if (count > best_count) {
      best_count = count;
      best_n = n;
      best_d = d;
    }
  }
  if (best_count < 3 || double(best_count) < min_share * double(pts.size())) return std::nullopt;
  // Refined by total least squares over the inliers.
  const gestalt::detail::PointScatter ps = gestalt::detail::point_scatter([&](auto&& fn) {
    for (const auto& p : pts)
      if (std::abs(best_n.dot(p) + best_d) < inlier_m) fn(p);
  });
  Eigen::Vector3d n = ps.solve().eigenvectors().col(0);
  double d = -n.dot(ps.mean);
  if (d < 0) {
    n = -n;
    d = -d;
  }
  return SupportPlane{n, d};
}

/// Where plane P is seen in depth frame f: the convex hull (pixels) of the valid points within
/// inlier_m metres of it, sampled every step pixels (0: as estimate_support_plane samples).
/// For GroupingParams::support_region; empty when fewer than three points are on the plane.
inline std::vector<Vec2> support_region(const RgbdFrame& f, const SupportPlane& P, double inlier_m = 0.01, int step = 0) {
  gestalt::detail::require(inlier_m > 0 && std::isfinite(inlier_m) && step >= 0, "support_region: need inlier_m > 0 and step >= 0");
  if (step == 0) step = std::max(1, std::min(f.width(), f.height()) / 120);
  std::vector<Vec2> px;
  for (int v = 0; v < f.height(); v += step)
    for (int u = 0; u < f.width(); u += step)
      if (f.valid(u, v) && std::abs(P.distance(f.point(u, v).cast<double>())) < inlier_m) px.emplace_back(u, v);
  std::vector<Vec2> hull = detail::convex_hull(std::move(px));
  if (hull.size() < 3) hull.clear();
  return hull;
}

}  // namespace gestalt::grouping2d
