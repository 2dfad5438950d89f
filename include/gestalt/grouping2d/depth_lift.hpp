#pragma once
/// \file depth_lift.hpp
/// Lifting with a depth frame of the same view: onto the surface depth shows under a shape
/// (support_height), cuboids with the height depth shows at their top (top_height), footprints
/// fitted to the points inside the outline (fit_box_to_depth) and extended back over the top
/// face depth shows (extend_box_back); lift_shapes with a frame composes them.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Dense>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/grouping2d/detail/outline_samples.hpp"
#include "gestalt/grouping2d/lift.hpp"

namespace gestalt::grouping2d {

/// Options of support_height and of lift_shapes with a depth frame.
struct DepthSupportOptions {
  ///@{
  /// Depth is read offset_px outside the outline (just below the shape), every step_px along the
  /// part of it within band_share of the outline's image height (at least min_band_px) above its
  /// lowest point.
  double offset_px = 5, step_px = 2, band_share = 0.15, min_band_px = 6;
  ///@}
  ///@{
  /// A sample is on a supporting surface when it lies at least min_raise_m above the plane and
  /// the surface there is horizontal: its normal (from the points normal_px pixels around it)
  /// within max_tilt_rad of the plane's.
  double min_raise_m = 0.025, normal_px = 3, max_tilt_rad = 0.45;
  ///@}
  /// The shape is lifted off the plane when at least min_samples samples, and at least
  /// min_share of those with valid depth, are on a supporting surface.
  int min_samples = 5;
  double min_share = 0.35;  ///< see min_samples
  ///@{
  /// ...and when the shape's own bottom, read offset_px inside the same part of the outline
  /// (median height), lies between max_below_m under and max_above_m over that surface: the
  /// shape stands on it, rather than in front of a higher surface behind it (min_share and these
  /// chosen on mOSD learn: `docs/tuning.md#depthsupportoptionsmax_below_m-max_above_m`).
  double max_below_m = 0.01, max_above_m = 0.08;
  ///@}
  ///@{
  /// ...and when the surface is not in front of the shape, hiding its bottom (a box behind a
  /// lower box, its outline reaching over that box's top): such a surface ends in a step in
  /// depth before the shape's own face, while one the shape stands on meets its face at a
  /// concave edge. From each supporting sample depth is followed into the shape, one pixel at a
  /// time for offset_px + occlusion_march_px pixels; a step of more than occlusion_step_m
  /// farther makes the sample one in front. The shape stays on the plane when more than
  /// max_occluded_share of its supporting samples are (checked on mOSD learn:
  /// `docs/tuning.md#depthsupportoptions-occlusion`).
  double occlusion_march_px = 20, occlusion_step_m = 0.03, max_occluded_share = 0.5;
  ///@}
  /// lift_shapes: lift each cuboid with the height depth shows at its top (top_height, less the
  /// support height; LiftOptions::cuboid_height_m) where that is at least 1 cm (docs/grouping2d.md).
  bool cuboid_height = true;
  /// lift_shapes: extend each lifted cuboid back, away from the camera, as far as depth shows
  /// its top face going on beyond the outline (extend_box_back). An outline of the front face
  /// alone, whose top face the colour edges missed, lifts as a box of no depth; the centre is
  /// then off by half the box's depth along the view (docs/grouping2d.md).
  bool cuboid_extent = true;
  /// lift_shapes: place a cuboid's ground corners where depth shows its faces (detail::
  /// depth_ground) rather than where their rays meet the plane, which is behind the box when
  /// its bottom is hidden by a lower object in front (docs/grouping2d.md).
  bool cuboid_ground = true;
  ///@{
  /// extend_box_back: depth is followed from extent_offset_px inside the outline's upper edges
  /// (every step_px), one pixel at a time away from the outline for at most extent_march_share
  /// of the outline's image height, while the points stay within extent_tolerance_m of the
  /// box's top and each is within extent_max_step_m of the last one (at most extent_max_gap_px
  /// pixels without depth between them). The box is extended when at least min_samples marches
  /// ran, to the median of where they ended.
  double extent_offset_px = 3, extent_march_share = 1.5, extent_tolerance_m = 0.015, extent_max_step_m = 0.02;
  ///@}
  int extent_max_gap_px = 3;  ///< see extent_offset_px
  /// lift_shapes: fit each lifted cuboid's footprint to the points depth shows inside its
  /// outline (fit_box_to_depth), before extending it back; fit_* are its parameters.
  bool cuboid_fit = true;
  double fit_step_px = 2;          ///< fit_box_to_depth: depth is sampled every fit_step_px inside the outline...
  double fit_inset_px = 3;         ///< ...at least fit_inset_px from its edge
  double fit_quantile = 0.02;      ///< the footprint spans this..(1 − this) quantile range of the points
  double fit_min_height_m = 0.01;  ///< points lower than this above the plane are not the box's
  int fit_min_points = 30;         ///< fewer points than this leave the box unchanged
};

/// The height above plane P (metres) of the surface shape s stands on, from the depth frame f of
/// the same view: where, just below the bottom of its outline, depth shows a horizontal surface
/// above the plane (the top of a box, a book), the median height of that surface; otherwise 0
/// (the shape stands on P, or depth cannot tell). The seed's lifting onto the plane alone puts a
/// box on a box on the table, far behind and too large. A shape whose outline stops short of the
/// object's bottom has the object's own vertical face below it, and one standing flush on a box
/// of the same footprint the lower box's front face: neither is a horizontal surface, so both stay
/// on the plane.
inline double support_height(const Shape& s, const RgbdFrame& f, const SupportPlane& P, const DepthSupportOptions& o = {}) {
  gestalt::detail::require(
      o.offset_px > 0 && std::isfinite(o.offset_px) && o.step_px > 0 && std::isfinite(o.step_px) && o.normal_px >= 1 && std::isfinite(o.normal_px),
      "support_height: offset_px and step_px must be finite and > 0, normal_px >= 1");
  gestalt::detail::require(o.band_share >= 0 && std::isfinite(o.band_share) && o.min_band_px >= 0 && std::isfinite(o.min_band_px) &&
                               std::isfinite(o.min_raise_m) && o.max_tilt_rad >= 0 && o.max_tilt_rad <= M_PI / 2 && o.min_share >= 0 &&
                               o.min_share <= 1 && o.max_below_m >= 0 && std::isfinite(o.max_below_m) && o.max_above_m >= 0 &&
                               std::isfinite(o.max_above_m) && o.occlusion_march_px >= 0 && o.occlusion_march_px <= 1e4 && o.occlusion_step_m > 0 &&
                               std::isfinite(o.occlusion_step_m) && o.max_occluded_share >= 0 && o.max_occluded_share <= 1,
                           "support_height: band_share, min_band_px, max_below_m and max_above_m must be finite and >= 0, min_raise_m "
                           "finite, max_tilt_rad in [0, pi/2], min_share and max_occluded_share in [0, 1], occlusion_march_px in "
                           "[0, 1e4], occlusion_step_m finite and > 0");
  const std::vector<Vec2>& O = s.outline;
  if (O.size() < 3 || !std::all_of(O.begin(), O.end(), [](const Vec2& q) { return q.allFinite(); })) return 0;
  double top = O.front().y(), bottom = O.front().y();
  for (const Vec2& q : O) top = std::min(top, q.y()), bottom = std::max(bottom, q.y());
  const double band = std::max(o.min_band_px, o.band_share * (bottom - top));
  const double cos_tilt = std::cos(o.max_tilt_rad);
  const int np = int(std::lround(o.normal_px));
  auto at = [&](long u, long v, Eigen::Vector3d& X) {
    if (u < 0 || v < 0 || u >= f.width() || v >= f.height() || !f.valid(int(u), int(v))) return false;
    X = f.point(int(u), int(v)).cast<double>();
    return true;
  };
  std::vector<double> h, inner;
  int valid = 0, in_front = 0;
  detail::for_each_outline_sample(O, o.step_px, o.offset_px, [&](const Vec2& q, const Vec2& out) {
    if (q.y() < bottom - band) return;
    const Vec2 r = q + o.offset_px * out, ri = q - o.offset_px * out;
    const long u = std::lround(r.x()), v = std::lround(r.y());
    Eigen::Vector3d X, A, B, C, D;
    if (at(std::lround(ri.x()), std::lround(ri.y()), X)) inner.push_back(P.distance(X));
    if (!at(u, v, X)) return;
    ++valid;
    const double hx = P.distance(X);
    if (hx < o.min_raise_m || hx >= P.d) return;
    if (!at(u - np, v, A) || !at(u + np, v, B) || !at(u, v - np, C) || !at(u, v + np, D)) return;
    const Eigen::Vector3d n = (B - A).cross(D - C);
    if (!(n.norm() > 0) || std::abs(n.normalized().dot(P.n)) < cos_tilt) return;
    h.push_back(hx);
    Eigen::Vector3d Y = X, Z;  // follow depth into the shape: does the surface end in a step?
    for (double t = 1; t <= o.offset_px + o.occlusion_march_px; t += 1) {
      const Vec2 z = r - t * out;
      if (!at(std::lround(z.x()), std::lround(z.y()), Z)) continue;
      if (Z.norm() - Y.norm() > o.occlusion_step_m) {
        ++in_front;
        break;
      }
      Y = Z;
    }
  });
  if (h.empty() || inner.empty() || int(h.size()) < o.min_samples || double(h.size()) < o.min_share * double(valid)) return 0;
  if (double(in_front) > o.max_occluded_share * double(h.size())) return 0;  // in front of the shape, not under it
  auto median = [](std::vector<double>& x) {
    std::nth_element(x.begin(), x.begin() + std::ptrdiff_t(x.size() / 2), x.end());
    return x[x.size() / 2];
  };
  const double m = median(h), bottom_h = median(inner);
  return bottom_h >= m - o.max_below_m && bottom_h <= m + o.max_above_m ? m : 0;
}

/// The height above plane P (metres) of a shape's top, from the depth frame f of the same view:
/// the median height of the points offset_px inside the upper part of its outline (sampled every
/// step_px where the outline faces up the image, the far edges of a box's top face seen from
/// above) that lie at least min_height_m above P. Points there are on the top face even where
/// the outline is cut short, and not on an object standing on or in front of the shape, as an
/// upper quantile of all the points inside would be. nullopt where fewer than min_samples such
/// points, or fewer than half those with depth, are found (depth cannot tell), or where their
/// heights vary by more than max_spread_m (interquartile; not one top face, e.g. a box's far
/// edge hidden in part by a box standing on it).
inline std::optional<double> top_height(const Shape& s, const RgbdFrame& f, const SupportPlane& P, double offset_px = 4, double step_px = 2,
                                        double min_height_m = 0.015, int min_samples = 5, double max_spread_m = 0.02) {
  gestalt::detail::require(step_px >= 0.5 && std::isfinite(step_px) && offset_px >= 0 && std::isfinite(offset_px) && std::isfinite(min_height_m),
                           "top_height: step_px must be finite and >= 0.5, offset_px finite and >= 0, min_height_m finite");
  const std::vector<Vec2>& O = s.outline;
  if (O.size() < 3 || !std::all_of(O.begin(), O.end(), [](const Vec2& q) { return q.allFinite(); })) return std::nullopt;
  std::vector<double> h;
  int valid = 0;
  detail::for_each_outline_sample(O, step_px, offset_px, [&](const Vec2& q, const Vec2& out) {
    if (out.y() > -0.5) return;  // not facing up the image
    const Vec2 r = q - offset_px * out;
    const long u = std::lround(r.x()), v = std::lround(r.y());
    if (u < 0 || v < 0 || u >= f.width() || v >= f.height() || !f.valid(int(u), int(v))) return;
    ++valid;
    const double hx = P.distance(f.point(int(u), int(v)).cast<double>());
    if (hx >= min_height_m) h.push_back(hx);
  });
  if (int(h.size()) < min_samples || 2 * int(h.size()) < valid) return std::nullopt;
  std::sort(h.begin(), h.end());
  if (h[3 * h.size() / 4] - h[h.size() / 4] > max_spread_m) return std::nullopt;  // not one top face
  return h[h.size() / 2];
}

namespace detail {
inline void require_fit_options(const DepthSupportOptions& o) {
  gestalt::detail::require(o.fit_step_px >= 0.5 && std::isfinite(o.fit_step_px) && o.fit_inset_px >= 0 && std::isfinite(o.fit_inset_px) &&
                               o.fit_quantile >= 0 && o.fit_quantile < 0.5 && std::isfinite(o.fit_min_height_m) && o.fit_min_points >= 1 &&
                               o.extent_tolerance_m > 0 && std::isfinite(o.extent_tolerance_m),
                           "fit_box_to_depth: fit_step_px must be finite and >= 0.5, fit_inset_px finite and >= 0, fit_quantile in [0, "
                           "0.5), fit_min_height_m finite, fit_min_points >= 1, extent_tolerance_m finite and > 0");
}
inline void require_extent_options(const DepthSupportOptions& o) {
  gestalt::detail::require(o.step_px >= 0.5 && std::isfinite(o.step_px) && o.extent_offset_px >= 0 && std::isfinite(o.extent_offset_px) &&
                               o.extent_march_share >= 0 && o.extent_march_share <= 100 && o.extent_tolerance_m > 0 &&
                               std::isfinite(o.extent_tolerance_m) && o.extent_max_step_m > 0 && std::isfinite(o.extent_max_step_m) &&
                               o.extent_max_gap_px >= 0 && o.extent_max_gap_px <= 1000,
                           "extend_box_back: step_px must be finite and >= 0.5, extent_offset_px finite and >= 0, extent_march_share in "
                           "[0, 100], extent_tolerance_m and extent_max_step_m finite and > 0, extent_max_gap_px in [0, 1000]");
}
}  // namespace detail

/// A lifted cuboid L of shape s fitted to what depth (frame f of the same view, support plane P)
/// shows inside its outline: the footprint's extent along each of L's horizontal axes becomes
/// the fit_quantile..(1 − fit_quantile) range of the points fit_inset_px or more inside the
/// outline (sampled every fit_step_px) that lie on the box: above fit_min_height_m and at most
/// extent_tolerance_m over its top. The box keeps its axes, height and support; L is returned
/// unchanged where fewer than fit_min_points such points are found. The outline's corners alone
/// place the box only as well as the corners are found and as the camera's view of them
/// allows (a box seen almost edge on); the points of its faces place it directly.
inline LiftedShape fit_box_to_depth(const LiftedShape& L, const Shape& s, const RgbdFrame& f, const SupportPlane& P,
                                    const DepthSupportOptions& o = {}) {
  detail::require_fit_options(o);
  if (L.cls != ShapeClass::cuboid || !L.centroid.allFinite() || !L.axes.allFinite() || !L.size.allFinite()) return L;
  const std::vector<Vec2>& O = s.outline;
  if (O.size() < 3 || !std::all_of(O.begin(), O.end(), [](const Vec2& q) { return q.allFinite(); })) return L;
  double u0 = O.front().x(), u1 = u0, v0 = O.front().y(), v1 = v0;
  for (const Vec2& q : O) u0 = std::min(u0, q.x()), u1 = std::max(u1, q.x()), v0 = std::min(v0, q.y()), v1 = std::max(v1, q.y());
  u0 = std::max(u0, 0.0), v0 = std::max(v0, 0.0), u1 = std::min(u1, double(f.width() - 1)), v1 = std::min(v1, double(f.height() - 1));
  const double top_h = P.distance(L.centroid) + 0.5 * L.size.z();
  std::vector<double> c0, c1;
  for (double v = v0; v <= v1; v += o.fit_step_px)
    for (double u = u0; u <= u1; u += o.fit_step_px) {
      const Vec2 q(u, v);
      const int iu = int(std::lround(u)), iv = int(std::lround(v));
      if (!f.valid(iu, iv) || !detail::point_in_polygon(O, q) || detail::distance_to_boundary(O, q) < o.fit_inset_px) continue;
      const Eigen::Vector3d X = f.point(iu, iv).cast<double>();
      const double h = P.distance(X);
      if (h < o.fit_min_height_m || h > top_h + o.extent_tolerance_m) continue;
      c0.push_back(L.axes.col(0).dot(X));
      c1.push_back(L.axes.col(1).dot(X));
    }
  if (int(c0.size()) < o.fit_min_points) return L;
  auto range = [&](std::vector<double>& c) {
    std::sort(c.begin(), c.end());
    const auto at = [&](double q) { return c[std::size_t(std::lround(q * double(c.size() - 1)))]; };
    return std::pair<double, double>(at(o.fit_quantile), at(1 - o.fit_quantile));
  };
  const auto [a0, b0] = range(c0);
  const auto [a1, b1] = range(c1);
  LiftedShape E = L;
  const double z = P.distance(L.centroid);  // the centre's height stays
  E.size.x() = std::max(b0 - a0, 1e-3);
  E.size.y() = std::max(b1 - a1, 1e-3);
  const Eigen::Vector3d flat = 0.5 * (a0 + b0) * L.axes.col(0) + 0.5 * (a1 + b1) * L.axes.col(1);
  E.centroid = flat - P.n * P.n.dot(flat) + (z - P.d) * P.n;  // horizontal part from the points, height as before
  return E;
}

/// A lifted cuboid L of shape s extended back, away from the camera, where depth (frame f of the
/// same view, support plane P) shows its top face going on beyond the outline: the colour edges
/// may give the front face alone (the top face's edge against its front face is faint), which
/// lifts as a box of no depth. From each sample on the outline's upper edges (those facing up
/// the image), depth is followed away from the outline while it stays on the box's top
/// (DepthSupportOptions::extent_*); of each horizontal axis, the side facing away from the
/// camera is moved out to the median of where the marches ended, where that lies beyond it.
/// Sides facing the camera are seen and are not moved; a box is never made smaller. L is
/// returned unchanged where fewer than min_samples marches start on the top (depth cannot tell)
/// or the box is lower than twice extent_tolerance_m (its top could not be told from the
/// surface it stands on).
inline LiftedShape extend_box_back(const LiftedShape& L, const Shape& s, const RgbdFrame& f, const SupportPlane& P,
                                   const DepthSupportOptions& o = {}) {
  detail::require_extent_options(o);
  if (L.cls != ShapeClass::cuboid || !L.centroid.allFinite() || !L.axes.allFinite() || !L.size.allFinite()) return L;
  const std::vector<Vec2>& O = s.outline;
  if (O.size() < 3 || !std::all_of(O.begin(), O.end(), [](const Vec2& q) { return q.allFinite(); })) return L;
  const double top_h = P.distance(L.centroid) + 0.5 * L.size.z();
  if (!(L.size.z() >= 2 * o.extent_tolerance_m)) return L;
  double top = O.front().y(), bottom = O.front().y();
  for (const Vec2& q : O) top = std::min(top, q.y()), bottom = std::max(bottom, q.y());
  const double reach = std::min(o.extent_march_share * (bottom - top), double(f.width() + f.height()));
  auto at = [&](const Vec2& r, Eigen::Vector3d& X) {
    const long u = std::lround(r.x()), v = std::lround(r.y());
    if (u < 0 || v < 0 || u >= f.width() || v >= f.height() || !f.valid(int(u), int(v))) return false;
    X = f.point(int(u), int(v)).cast<double>();
    return true;
  };
  auto on_top = [&](const Eigen::Vector3d& X) { return std::abs(P.distance(X) - top_h) <= o.extent_tolerance_m; };
  std::vector<double> far0, far1;  // where the marches ended, along the two horizontal axes (box coordinates)
  detail::for_each_outline_sample(O, o.step_px, o.extent_offset_px, [&](const Vec2& q, const Vec2& out) {
    if (out.y() > -0.5) return;  // not facing up the image
    Eigen::Vector3d X;
    if (!at(q - o.extent_offset_px * out, X) || !on_top(X)) return;
    Eigen::Vector3d last = X;
    int gap = 0;
    for (double t = 1 - o.extent_offset_px; t <= reach; t += 1) {
      Eigen::Vector3d Y;
      if (!at(q + t * out, Y)) {
        if (++gap > o.extent_max_gap_px) break;
        continue;
      }
      if (!on_top(Y) || (Y - last).norm() > o.extent_max_step_m * double(gap + 1)) break;
      last = Y;
      gap = 0;
    }
    const Eigen::Vector3d c = L.axes.transpose() * (last - L.centroid);
    far0.push_back(c.x());
    far1.push_back(c.y());
  });
  if (int(far0.size()) < o.min_samples) return L;
  LiftedShape E = L;
  for (int k = 0; k < 2; ++k) {
    std::vector<double>& far = k == 0 ? far0 : far1;
    const double away = L.axes.col(k).dot(L.centroid) >= 0 ? 1.0 : -1.0;  // the side of axis k facing away from the camera
    for (double& x : far) x *= away;
    std::nth_element(far.begin(), far.begin() + std::ptrdiff_t(far.size() / 2), far.end());
    const double grow = far[far.size() / 2] - 0.5 * L.size(k);
    if (!(grow > 0)) continue;
    E.size(k) += grow;
    E.centroid += 0.5 * grow * away * L.axes.col(k);
  }
  return E;
}

/// lift_shapes where a depth frame of the same view exists: each shape is lifted onto the
/// plane raised to its support_height (a box on a box, a can on a book), with f's intrinsics;
/// LiftedShape::support_height says how high. Cuboids get the height depth shows
/// (DepthSupportOptions::cuboid_height), ground corners where depth shows their faces
/// (cuboid_ground, detail::depth_ground), a footprint fitted to the points inside the outline
/// (cuboid_fit, fit_box_to_depth) and extended back over the top face depth shows (cuboid_extent,
/// extend_box_back). Stacking (LiftOptions::stacking) is not used: depth shows the support
/// directly, whether or not the shape below was detected. Bad options throw Error.
inline std::vector<std::optional<LiftedShape>> lift_shapes(const std::vector<Shape>& shapes, const RgbdFrame& f, const SupportPlane& P,
                                                           const LiftOptions& opt = {}, const DepthSupportOptions& dopt = {}) {
  if (dopt.cuboid_fit) detail::require_fit_options(dopt);  // bad options throw whatever the shapes
  if (dopt.cuboid_extent) detail::require_extent_options(dopt);
  std::vector<std::optional<LiftedShape>> out(shapes.size());
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    const double h = support_height(shapes[i], f, P, dopt);
    LiftOptions o = opt;
    if (dopt.cuboid_height && shapes[i].cls == ShapeClass::cuboid && o.cuboid_height_m == 0)
      if (const auto top = top_height(shapes[i], f, P))
        if (*top > h + 0.01) o.cuboid_height_m = *top - h;
    const SupportPlane raised{P.n, P.d - h};
    if (dopt.cuboid_ground && shapes[i].cls == ShapeClass::cuboid) {
      detail::require_lift(raised, o);
      out[i] = detail::lift_cuboid(shapes[i], f.intrinsics, raised, o, &f);
    } else {
      out[i] = lift_shape(shapes[i], f.intrinsics, raised, o);
    }
    if (out[i] && dopt.cuboid_fit && out[i]->cls == ShapeClass::cuboid) out[i] = fit_box_to_depth(*out[i], shapes[i], f, raised, dopt);
    if (out[i] && dopt.cuboid_extent && out[i]->cls == ShapeClass::cuboid) out[i] = extend_box_back(*out[i], shapes[i], f, raised, dopt);
    if (out[i]) out[i]->support_height = h;
  }
  return out;
}

}  // namespace gestalt::grouping2d
