#pragma once
/// \file lift.hpp
/// 3D lifting of 2D shapes (seed §3.7): with the camera intrinsics and the plane the objects stand
/// on, the view rays of a shape's lowest junctions are intersected with the plane, which fixes the
/// footprint (for a cuboid: the corners below its outer vertical edges, detail::box_outline);
/// heights come from the vertical lines above the footprint that pass closest to the view rays
/// of the upper junctions. A cuboid so lifted is then refined against its whole outline: the
/// box standing on the plane whose projected silhouette overlaps the outline most
/// (LiftOptions::refine_iterations). Returns pose and size of cuboids, upright cylinders and
/// cones, and spheres resting on the plane. With a depth frame of the same view, DepthCheck
/// keeps only the shapes whose outline shows depth boundaries (AnytimeGrouper::results).
#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Dense>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/intrinsics.hpp"
#include "gestalt/grouping2d/detail/upright.hpp"
#include "gestalt/grouping2d/grouper.hpp"
#include "gestalt/partition/partition.hpp"

namespace gestalt::grouping2d {

/// A plane n·X + d = 0 in camera coordinates (metres), n a unit vector oriented so that the
/// camera centre lies on the positive side (d > 0): objects standing on it have n·X + d > 0.
struct SupportPlane {
  Eigen::Vector3d n{0, -1, 0};
  double d = 1;
  double distance(const Eigen::Vector3d& X) const { return n.dot(X) + d; }
  /// Plane from a camera pose: camera height h (metres) above the plane and the plane normal
  /// ("up") expressed in camera coordinates.
  static SupportPlane from_camera(const Eigen::Vector3d& up_in_camera, double height) {
    gestalt::detail::require(up_in_camera.allFinite() && up_in_camera.norm() > 0, "SupportPlane::from_camera: up must be a non-zero finite vector");
    gestalt::detail::require(std::isfinite(height) && height > 0, "SupportPlane::from_camera: height must be > 0 metres");
    return {up_in_camera.normalized(), height};
  }
};

/// A shape in 3D: centroid (metres, camera frame), axes (columns: footprint axis 1, footprint
/// axis 2, up) and size along them (metres; cylinders and cones: diameter, diameter, height;
/// spheres: diameter ×3).
struct LiftedShape {
  ShapeClass cls = ShapeClass::cuboid;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  /// lift_shapes: the index of the cuboid this shape stands on; −1 when it stands on the plane.
  int support = -1;
  /// Height (metres) above the support plane of the surface the shape was lifted onto: the
  /// top of its supporting cuboid (stacking), or what depth shows under it (lift_shapes with a
  /// depth frame); 0 on the plane itself.
  double support_height = 0;
};

/// How lift_shape works beyond the ray–plane intersections.
struct LiftOptions {
  /// Nelder–Mead iterations refining a lifted cuboid against its outline (0: no refinement,
  /// the plain ray–plane lift of the seed).
  int refine_iterations = 400;
  /// lift_shapes: let a shape stand on the top face of a lifted cuboid below it (a box on a
  /// box) instead of the plane, where that is what the image shows. Off by default: a false
  /// cuboid spanning two objects gives a false support (docs/grouping2d.md).
  bool stacking = false;
  /// lift_shapes: how far (pixels) inside the supporting cuboid's outline the lowest point of a
  /// shape on top must lie. An object behind a box, its bottom hidden by the box, shows its
  /// lowest point on that box's outline, not inside it.
  double stacking_margin_px = 4;
  /// When > 0: a cuboid's height (metres above the plane it is lifted onto), e.g. measured in
  /// depth (lift_shapes with a depth frame: top_height). The refinement then keeps it and fits
  /// footprint and turn alone: an outline alone cannot tell a tall box near the camera from a
  /// low one farther off.
  double cuboid_height_m = 0;
};

namespace detail {

/// A box lifted from the split B of its outline H (box_outline) onto plane P: the ground
/// chain's corners on the plane, the height from the top corners above the ends of the ground
/// chain, or known_height when > 0 (measured in depth). nullopt when a ray misses the plane or
/// the box comes out flat.
///
/// Top and front face seen (a ground chain of one edge): the depth is where the top chain's
/// rays meet the plane raised by the height. With the height from the outline the ends of the
/// top chain are above the front corners by construction and its inner corners give the depth
/// (their mean). With a known height the ends need not be: an outline whose top chain misses
/// the edge between the two faces (one corner on each vertical side, as where the colour
/// edges missed that edge) has its ends at the top face's back corners. The depth is then the
/// farthest of all the top chain's corners behind the front face, at least 1 mm (a top chain
/// on the front face's top edge: the face alone seen).
///
/// ground, when given, holds the ground chain's corners on P (one per B.ground), e.g. from
/// depth (depth_ground), in place of where their rays meet P.
inline std::optional<LiftedShape> lift_box(const std::vector<Vec2>& H, const BoxOutline& B, const Intrinsics& K, const SupportPlane& P,
                                           double known_height = 0, const std::vector<Eigen::Vector3d>* ground = nullptr) {
  LiftedShape L;
  L.cls = ShapeClass::cuboid;
  const Eigen::Vector3d up = P.n;
  auto at = [&](int i) { return H[std::size_t(i)]; };
  std::vector<Eigen::Vector3d> g;
  if (ground) {
    if (ground->size() != B.ground.size()) return std::nullopt;
    g = *ground;
  } else {
    for (int i : B.ground) {
      const auto x = ray_plane(K, at(i), P.n, P.d);
      if (!x) return std::nullopt;
      g.push_back(*x);
    }
  }
  const double h = known_height > 0 ? known_height
                                    : 0.5 * (height_above(K, g.front(), up, at(B.top.front())) + height_above(K, g.back(), up, at(B.top.back())));
  if (!(h > 1e-4)) return std::nullopt;
  auto flat = [&](Eigen::Vector3d v) { return Eigen::Vector3d(v - up * up.dot(v)); };
  if (g.size() == 3) {
    // Three faces seen: the ground corner between the vertical edges and its two neighbours.
    const Eigen::Vector3d e1 = flat(g[0] - g[1]), e2 = flat(g[2] - g[1]);
    if (!(e1.norm() > 1e-4 && e2.norm() > 1e-4)) return std::nullopt;
    L.axes.col(0) = e1.normalized();
    L.axes.col(1) = up.cross(L.axes.col(0)).normalized();
    L.axes.col(2) = up;
    L.centroid = g[1] + 0.5 * (e1 + e2) + 0.5 * h * up;
    L.size = {e1.norm(), std::abs(e2.dot(L.axes.col(1))), h};
    return L;
  }
  // Top and front face seen: the front's bottom edge stands on the plane, the top face's back
  // corners lie on the plane raised by the height.
  const Eigen::Vector3d e1 = flat(g[1] - g[0]);
  if (!(e1.norm() > 1e-4)) return std::nullopt;
  const SupportPlane raised{P.n, P.d - h};
  Eigen::Vector3d perp = up.cross(e1).normalized();
  double depth = 0;
  int m = 0;
  if (known_height > 0) {
    if (perp.dot(g[0] + g[1]) < 0) perp = -perp;  // away from the camera: the top face is behind the front one
    for (int i : B.top)
      if (const auto t = ray_plane(K, at(i), raised.n, raised.d)) depth = std::max(depth, perp.dot(*t - (g[0] + h * up))), ++m;
  } else {
    for (std::size_t k = 1; k + 1 < B.top.size(); ++k) {
      const auto t = ray_plane(K, at(B.top[k]), raised.n, raised.d);
      if (!t) continue;
      depth += perp.dot(*t - (g[0] + h * up));
      ++m;
    }
    if (m > 0) depth /= m;
  }
  if (m == 0) return std::nullopt;
  if (depth < 0) perp = -perp, depth = -depth;
  // With a known height a top chain at the front face's top edge (the top face not seen in the
  // outline) leaves the box as thin as that face; depth may show more (fit_box_to_depth,
  // extend_box_back).
  if (known_height > 0) depth = std::max(depth, 1e-3);
  if (!(depth > 1e-4)) return std::nullopt;
  L.axes.col(0) = e1.normalized();
  L.axes.col(1) = perp;
  L.axes.col(2) = up;
  L.centroid = 0.5 * (g[0] + g[1]) + 0.5 * depth * perp + 0.5 * h * up;
  L.size = {e1.norm(), depth, h};
  return L;
}

/// The image outline (convex hull of the projected corners) of a lifted box; empty when a
/// corner is not in front of the camera.
inline std::vector<Vec2> box_silhouette(const LiftedShape& L, const Intrinsics& K) {
  std::vector<Vec2> px;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d X = L.centroid + L.axes.col(0) * (((i & 1) ? 0.5 : -0.5) * L.size.x()) +
                              L.axes.col(1) * (((i & 2) ? 0.5 : -0.5) * L.size.y()) + L.axes.col(2) * (((i & 4) ? 0.5 : -0.5) * L.size.z());
    if (!(X.z() > 1e-6)) return {};
    px.push_back(K.project(X));
  }
  return convex_hull(std::move(px));
}

/// Nelder–Mead minimisation of f from x0 with initial steps `step` (a simplex of N + 1 points),
/// for `iters` iterations; returns the best point found (x0 when nothing beats it).
template <int N, class F>
Eigen::Matrix<double, N, 1> nelder_mead(const Eigen::Matrix<double, N, 1>& x0, const Eigen::Matrix<double, N, 1>& step, F&& f, int iters) {
  using V = Eigen::Matrix<double, N, 1>;
  std::vector<V> xs(std::size_t(N + 1), x0);
  std::vector<double> fs(std::size_t(N + 1));
  for (int i = 0; i < N; ++i) xs[std::size_t(i + 1)][i] += step[i];
  for (std::size_t i = 0; i <= std::size_t(N); ++i) fs[i] = f(xs[i]);
  const double f0 = fs[0];
  std::vector<std::size_t> ord(std::size_t(N + 1));
  for (int it = 0; it < iters; ++it) {
    for (std::size_t i = 0; i < ord.size(); ++i) ord[i] = i;
    std::sort(ord.begin(), ord.end(), [&](std::size_t p, std::size_t q) { return fs[p] < fs[q]; });
    const std::size_t b = ord[0], w = ord[std::size_t(N)], sw = ord[std::size_t(N - 1)];
    V c = V::Zero();
    for (std::size_t k = 0; k < std::size_t(N); ++k) c += xs[ord[k]];
    c /= double(N);
    const V xr = c + (c - xs[w]);
    const double fr = f(xr);
    if (fr < fs[b]) {
      const V xe = c + 2 * (c - xs[w]);
      const double fe = f(xe);
      if (fe < fr) xs[w] = xe, fs[w] = fe;
      else xs[w] = xr, fs[w] = fr;
    } else if (fr < fs[sw]) {
      xs[w] = xr, fs[w] = fr;
    } else {
      const V xc = c + 0.5 * (xs[w] - c);
      const double fc = f(xc);
      if (fc < fs[w]) {
        xs[w] = xc, fs[w] = fc;
      } else {
        for (std::size_t k = 0; k <= std::size_t(N); ++k)
          if (k != b) xs[k] = xs[b] + 0.5 * (xs[k] - xs[b]), fs[k] = f(xs[k]);
      }
    }
  }
  std::size_t b = 0;
  for (std::size_t k = 1; k <= std::size_t(N); ++k)
    if (fs[k] < fs[b]) b = k;
  return fs[b] < f0 ? xs[b] : x0;
}

/// The lifted box standing on plane P, refined so that its silhouette (box_silhouette) matches
/// outline O: footprint centre, turn and log sizes, minimising 1 − IoU (nelder_mead).
inline LiftedShape refine_box(const LiftedShape& L0, const std::vector<Vec2>& O, const Intrinsics& K, const SupportPlane& P, int iters = 400,
                              bool keep_height = false) {
  const Eigen::Vector3d up = P.n, a0 = L0.axes.col(0), a1 = L0.axes.col(1);
  const Eigen::Vector3d base0 = L0.centroid - 0.5 * L0.size.z() * up;
  using V6 = Eigen::Matrix<double, 6, 1>;
  auto make = [&](const V6& x) {
    LiftedShape L = L0;
    const double c = std::cos(x[2]), s = std::sin(x[2]);
    L.axes.col(0) = c * a0 + s * a1;
    L.axes.col(1) = up.cross(L.axes.col(0)).normalized();
    L.size = {std::exp(x[3]), std::exp(x[4]), std::exp(x[5])};
    L.centroid = base0 + x[0] * a0 + x[1] * a1 + 0.5 * L.size.z() * up;
    return L;
  };
  auto cost = [&](const V6& x) {
    const auto sil = box_silhouette(make(x), K);
    return sil.size() < 3 ? 2.0 : 1.0 - convex_iou(sil, O);
  };
  V6 x0, step;
  x0 << 0, 0, 0, std::log(std::max(L0.size.x(), 1e-3)), std::log(std::max(L0.size.y(), 1e-3)), std::log(std::max(L0.size.z(), 1e-3));
  const double step_m = 0.1 * std::max({L0.size.x(), L0.size.y(), 0.01});
  step << step_m, step_m, 0.2, 0.2, 0.2, keep_height ? 0.0 : 0.2;
  return make(nelder_mead<6>(x0, step, cost, iters));
}

/// Where depth (frame f) puts corner i of outline H on plane P: the median depth of the valid
/// points from inset_from to inset_to pixels inside the corner (towards the outline's centre),
/// taken along the corner's ray, and dropped onto P along its normal. nullopt where fewer than
/// min_points have depth. A box's bottom hidden behind a lower object in front leaves the
/// outline's ground corners on that object's top edge, whose rays meet the plane behind the
/// box; the box's own face, seen there in depth, is where the box stands.
inline std::optional<Eigen::Vector3d> depth_ground(const std::vector<Vec2>& H, int i, const RgbdFrame& f, const SupportPlane& P, double inset_from = 2,
                                                   double inset_to = 10, int min_points = 3) {
  Vec2 c = Vec2::Zero();
  for (const Vec2& q : H) c += q;
  c /= double(H.size());
  const Vec2 q = H[std::size_t(i)];
  const double len = (c - q).norm();
  if (!(len > 0)) return std::nullopt;
  const Vec2 dir = (c - q) / len;
  std::vector<double> z;
  for (double t = inset_from; t <= std::min(inset_to, len); t += 1) {
    const Vec2 r = q + t * dir;
    const long u = std::lround(r.x()), v = std::lround(r.y());
    if (u < 0 || v < 0 || u >= f.width() || v >= f.height() || !f.valid(int(u), int(v))) continue;
    z.push_back(double(f.point(int(u), int(v)).z()));
  }
  if (int(z.size()) < min_points) return std::nullopt;
  std::nth_element(z.begin(), z.begin() + std::ptrdiff_t(z.size() / 2), z.end());
  const Eigen::Vector3d X = f.intrinsics.ray(q.x(), q.y()) * z[z.size() / 2];
  return Eigen::Vector3d(X - P.distance(X) * P.n);
}

/// The plane and options lift_shape (and lift_shapes) accept; Error otherwise.
inline void require_lift(const SupportPlane& P, const LiftOptions& opt) {
  gestalt::detail::require(P.n.allFinite() && std::abs(P.n.norm() - 1) < 1e-6 && std::isfinite(P.d),
                           "lift_shape: plane normal must be a finite unit vector and d finite");
  gestalt::detail::require(opt.refine_iterations >= 0, "lift_shape: LiftOptions::refine_iterations must be >= 0");
  gestalt::detail::require(std::isfinite(opt.cuboid_height_m) && opt.cuboid_height_m >= 0, "lift_shape: LiftOptions::cuboid_height_m must be finite and >= 0");
}

/// lift_shape's cuboid: with a depth frame f (of the same view, its intrinsics K), the ground
/// chain's corners are placed where depth shows the box's faces (depth_ground) where it can.
inline std::optional<LiftedShape> lift_cuboid(const Shape& s, const Intrinsics& K, const SupportPlane& P, const LiftOptions& opt, const RgbdFrame* f) {
  const Eigen::Vector3d up = P.n;
  // The outline splits into a ground chain, two vertical edges and a top chain
  // (box_outline); an outline with a corner too many (a hull point off a rounded corner) is
  // reduced first.
  const std::vector<Vec2> H = s.outline.size() > 6 ? reduce_convex(s.outline, 6) : s.outline;
  // A two-face cuboid (a flap) is taken as top and front face, whose ground chain is one
  // edge, where its outline allows it.
  auto B = s.faces == 2 ? box_outline(H, K, up, 1) : std::nullopt;
  if (!B) B = box_outline(H, K, up);
  if (!B) return std::nullopt;
  std::vector<Eigen::Vector3d> ground;
  if (f) {
    for (int i : B->ground) {
      auto x = depth_ground(H, i, *f, P);
      if (!x) x = ray_plane(K, H[std::size_t(i)], P.n, P.d);
      if (!x) return std::nullopt;
      ground.push_back(*x);
    }
  }
  const bool fixed = opt.cuboid_height_m > 0;
  auto Lb = lift_box(H, *B, K, P, opt.cuboid_height_m, f ? &ground : nullptr);
  if (Lb && opt.refine_iterations > 0) Lb = refine_box(*Lb, s.outline, K, P, opt.refine_iterations, fixed);
  return Lb;
}

}  // namespace detail

/// Lifts a shape (coordinates of the image the intrinsics describe) onto the support plane;
/// nullopt when its geometry does not allow it (rays missing the plane, a cuboid outline without
/// two vertical edges between a ground and a top chain, an inverted cone). A cuboid needs no
/// particular Shape::faces: its outline tells whether two or three faces are seen.
///
/// The lowest corners fix a cuboid's footprint and the top corners above its vertical edges its
/// height, but the other corners of the outline are not used, so an error in one corner moves
/// the box. With LiftOptions::refine_iterations > 0 (the default) the box is then refined:
/// footprint centre, turn and sizes are changed (Nelder–Mead) to maximise the IoU of its
/// projected silhouette with the whole outline, the box still standing on the plane.
inline std::optional<LiftedShape> lift_shape(const Shape& s, const Intrinsics& K, const SupportPlane& P, const LiftOptions& opt = {}) {
  detail::require_lift(P, opt);
  LiftedShape L;
  L.cls = s.cls;
  const Eigen::Vector3d up = P.n;
  if (s.cls == ShapeClass::cuboid) return detail::lift_cuboid(s, K, P, opt, nullptr);
  if (s.cls == ShapeClass::cylinder || s.cls == ShapeClass::cone) {
    if (s.corners.size() < 3) return std::nullopt;
    const Vec2 V0 = s.corners[0], V1 = s.corners[1];
    Vec2 B0 = V0, B1 = V1;  // ground pair
    std::vector<Vec2> tops;
    if (s.cls == ShapeClass::cylinder) {
      const Vec2 F0 = s.corners[2], F1 = s.corners[3];
      if (F0.y() + F1.y() > V0.y() + V1.y()) {  // side lines go down the image: the ellipse is the top
        B0 = F0;
        B1 = F1;
        tops = {V0, V1};
      } else {
        tops = {F0, F1};
      }
    } else {
      const Vec2 apex = s.corners[2];
      if (apex.y() > 0.5 * (V0.y() + V1.y())) return std::nullopt;  // apex below the base: not standing
      tops = {apex};
    }
    const auto g0 = detail::ray_plane(K, B0, P.n, P.d), g1 = detail::ray_plane(K, B1, P.n, P.d);
    if (!g0 || !g1) return std::nullopt;
    const Eigen::Vector3d c = 0.5 * (*g0 + *g1);
    const double diameter = (*g1 - *g0).norm();
    double h = 0;
    if (s.cls == ShapeClass::cylinder)
      h = 0.5 * (detail::height_above(K, *g0, up, tops[0]) + detail::height_above(K, *g1, up, tops[1]));
    else
      h = detail::height_above(K, c, up, tops[0]);
    if (!(diameter > 1e-4 && h > 1e-4)) return std::nullopt;
    Eigen::Vector3d ax = *g1 - *g0;
    ax -= up * up.dot(ax);
    L.axes.col(0) = ax.normalized();
    L.axes.col(1) = up.cross(L.axes.col(0)).normalized();
    L.axes.col(2) = up;
    L.centroid = c + (s.cls == ShapeClass::cylinder ? 0.5 : 0.25) * h * up;  // a cone's centroid is at h/4
    L.size = {diameter, diameter, h};
    return L;
  }
  // Sphere: centre C = t·ray(centre) at distance R from the plane with R = r_px · C_z / f.
  const Eigen::Vector3d r = K.ray(s.ellipse.centre.x(), s.ellipse.centre.y());
  const double rpx = 0.5 * (s.ellipse.a + s.ellipse.b);
  const double den = P.n.dot(r) - rpx * r.z() / K.fx;
  if (std::abs(den) < 1e-12) return std::nullopt;
  const double t = -P.d / den;
  if (!(t > 0)) return std::nullopt;
  const Eigen::Vector3d C = t * r;
  const double R = rpx * C.z() / K.fx;
  L.centroid = C;
  L.size = Eigen::Vector3d::Constant(2 * R);
  L.axes.col(2) = up;
  L.axes.col(0) = up.unitOrthogonal();
  L.axes.col(1) = up.cross(L.axes.col(0));
  return L;
}

/// Lifts the shapes of one image together (lift_shape each), so that one can stand on another:
/// with LiftOptions::stacking (off by default) a shape whose lowest outline point lies more than
/// stacking_margin_px inside a lifted cuboid's outline is lifted again onto the plane raised to
/// that cuboid's top, and kept there when its footprint centre lies over the top face (it
/// would not stand otherwise); of several such cuboids the one with the highest top wins, and
/// LiftedShape::support names it. Shapes are taken lowest in the image first, so a support is
/// itself already lifted (a stack of three). Returns one entry per shape, nullopt where
/// lift_shape gives none.
inline std::vector<std::optional<LiftedShape>> lift_shapes(const std::vector<Shape>& shapes, const Intrinsics& K, const SupportPlane& P,
                                                           const LiftOptions& opt = {}) {
  gestalt::detail::require(std::isfinite(opt.stacking_margin_px) && opt.stacking_margin_px >= 0,
                           "lift_shapes: LiftOptions::stacking_margin_px must be finite and >= 0");
  std::vector<std::optional<LiftedShape>> out(shapes.size());
  std::vector<double> lowest(shapes.size(), -1e300);  // image v of each outline's lowest point
  std::vector<Vec2> low_pt(shapes.size(), Vec2::Zero());
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    out[i] = lift_shape(shapes[i], K, P, opt);
    for (const Vec2& q : shapes[i].outline)
      if (q.y() > lowest[i]) lowest[i] = q.y(), low_pt[i] = q;
  }
  if (!opt.stacking) return out;
  std::vector<std::size_t> order(shapes.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return lowest[a] > lowest[b]; });
  // Distance of q from the boundary of polygon O when inside it (negative outside).
  auto depth_inside = [](const std::vector<Vec2>& O, const Vec2& q) {
    return O.size() >= 3 && detail::point_in_polygon(O, q) ? detail::distance_to_boundary(O, q) : -1.0;
  };
  std::vector<bool> done(shapes.size(), false);
  for (const std::size_t a : order) {
    done[a] = true;
    if (!out[a] || shapes[a].outline.empty()) continue;
    double best_top = 0;
    std::optional<LiftedShape> best;
    for (std::size_t b = 0; b < shapes.size(); ++b) {
      if (b == a || !done[b] || !out[b] || shapes[b].cls != ShapeClass::cuboid) continue;
      if (depth_inside(shapes[b].outline, low_pt[a]) <= opt.stacking_margin_px) continue;
      const LiftedShape& B = *out[b];
      const double top = P.distance(B.centroid) + 0.5 * B.size.z();
      if (!(top > best_top) || top >= P.d) continue;  // not above the best so far, or not below the camera
      auto L = lift_shape(shapes[a], K, SupportPlane{P.n, P.d - top}, opt);
      if (!L) continue;
      const Eigen::Vector3d c = L->centroid - B.centroid;
      if (std::abs(c.dot(B.axes.col(0))) > 0.5 * B.size.x() || std::abs(c.dot(B.axes.col(1))) > 0.5 * B.size.y()) continue;
      L->support = int(b);
      L->support_height = top;
      best_top = top;
      best = std::move(L);
    }
    if (best) out[a] = std::move(best);
  }
  return out;
}

namespace detail {
/// Calls fn(q, out) at points q every step pixels along polygon O's sides, with out the unit
/// normal pointing out of O there (checked offset pixels out, so a degenerate or wrongly wound
/// outline gets it right too). A side is walked for at most max_side_px pixels (no image is that
/// large), so an absurd outline cannot stall a caller.
constexpr double max_side_px = 1e5;
template <class Fn>
void for_each_outline_sample(const std::vector<Vec2>& O, double step, double offset, Fn&& fn) {
  if (O.size() < 3) return;
  const double sense = polygon_area(O) > 0 ? 1.0 : -1.0;
  for (std::size_t k = 0; k < O.size(); ++k) {
    const Vec2 a = O[k], b = O[(k + 1) % O.size()];
    const double len = (b - a).norm();
    if (!(len > 0) || !std::isfinite(len)) continue;
    const Vec2 t = (b - a) / len;
    Vec2 out = sense * Vec2(t.y(), -t.x());
    const double walk = std::min(len, max_side_px);
    for (double x = 0.5 * step; x < walk; x += step) {
      const Vec2 q = a + x * t;
      if (point_in_polygon(O, q + offset * out)) out = -out;
      fn(q, static_cast<const Vec2&>(out));
    }
  }
}
}  // namespace detail

/// Options of support_height and of lift_shapes with a depth frame.
struct DepthSupportOptions {
  /// Depth is read offset_px outside the outline (just below the shape), every step_px along the
  /// part of it within band_share of the outline's image height (at least min_band_px) above its
  /// lowest point.
  double offset_px = 5, step_px = 2, band_share = 0.15, min_band_px = 6;
  /// A sample is on a supporting surface when it lies at least min_raise_m above the plane and
  /// the surface there is horizontal: its normal (from the points normal_px pixels around it)
  /// within max_tilt_rad of the plane's.
  double min_raise_m = 0.025, normal_px = 3, max_tilt_rad = 0.45;
  /// The shape is lifted off the plane when at least min_samples samples, and at least
  /// min_share of those with valid depth, are on a supporting surface.
  int min_samples = 5;
  double min_share = 0.35;
  /// ...and when the shape's own bottom, read offset_px inside the same part of the outline
  /// (median height), lies between max_below_m under and max_above_m over that surface: the
  /// shape stands on it, rather than in front of a higher surface behind it. On mOSD learn
  /// (min_share 0.2, 0.35 and 0.5 tried, this check with 0.03, 0.05 and 0.08 over) these values
  /// raised the two stacked boxes whose support shows (centroids 6.9 and 7.1 → 2.3 cm off) and
  /// nothing else; min_share 0.2 without the check also raised five boxes and a cylinder of the
  /// other scenes, three of them lifted worse (docs/grouping2d.md).
  double max_below_m = 0.01, max_above_m = 0.08;
  /// ...and when the surface is not in front of the shape, hiding its bottom (a box behind a
  /// lower box, its outline reaching over that box's top): such a surface ends in a step in
  /// depth before the shape's own face, while one the shape stands on meets its face at a
  /// concave edge. From each supporting sample depth is followed into the shape, one pixel at a
  /// time for offset_px + occlusion_march_px pixels; a step of more than occlusion_step_m
  /// farther makes the sample one in front. The shape stays on the plane when more than
  /// max_occluded_share of its supporting samples are. On mOSD learn this kept a box standing
  /// behind a flat one (learn10) on the table (27 of 33 samples in front; 6.7 cm off when
  /// raised, 1.8 on the table) and changed no other raised shape (none of their samples in front).
  double occlusion_march_px = 20, occlusion_step_m = 0.03, max_occluded_share = 0.5;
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
  /// extend_box_back: depth is followed from extent_offset_px inside the outline's upper edges
  /// (every step_px), one pixel at a time away from the outline for at most extent_march_share
  /// of the outline's image height, while the points stay within extent_tolerance_m of the
  /// box's top and each is within extent_max_step_m of the last one (at most extent_max_gap_px
  /// pixels without depth between them). The box is extended when at least min_samples marches
  /// ran, to the median of where they ended.
  double extent_offset_px = 3, extent_march_share = 1.5, extent_tolerance_m = 0.015, extent_max_step_m = 0.02;
  int extent_max_gap_px = 3;
  /// lift_shapes: fit each lifted cuboid's footprint to the points depth shows inside its
  /// outline (fit_box_to_depth), before extending it back; fit_* are its parameters.
  bool cuboid_fit = true;
  double fit_step_px = 2, fit_inset_px = 3, fit_quantile = 0.02, fit_min_height_m = 0.01;
  int fit_min_points = 30;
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
  gestalt::detail::require(o.offset_px > 0 && std::isfinite(o.offset_px) && o.step_px > 0 && std::isfinite(o.step_px) && o.normal_px >= 1 &&
                               std::isfinite(o.normal_px),
                           "support_height: offset_px and step_px must be finite and > 0, normal_px >= 1");
  gestalt::detail::require(o.band_share >= 0 && std::isfinite(o.band_share) && o.min_band_px >= 0 && std::isfinite(o.min_band_px) &&
                               std::isfinite(o.min_raise_m) && o.max_tilt_rad >= 0 && o.max_tilt_rad <= M_PI / 2 && o.min_share >= 0 &&
                               o.min_share <= 1 && o.max_below_m >= 0 && std::isfinite(o.max_below_m) && o.max_above_m >= 0 &&
                               std::isfinite(o.max_above_m) && o.occlusion_march_px >= 0 && o.occlusion_march_px <= 1e4 &&
                               o.occlusion_step_m > 0 && std::isfinite(o.occlusion_step_m) && o.max_occluded_share >= 0 &&
                               o.max_occluded_share <= 1,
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
inline LiftedShape fit_box_to_depth(const LiftedShape& L, const Shape& s, const RgbdFrame& f, const SupportPlane& P, const DepthSupportOptions& o = {}) {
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
inline LiftedShape extend_box_back(const LiftedShape& L, const Shape& s, const RgbdFrame& f, const SupportPlane& P, const DepthSupportOptions& o = {}) {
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

/// Options of DepthCheck.
struct DepthCheckOptions {
  /// Outline samples are taken every step_px pixels along the outline, and depth is read
  /// offset_px inside and outside it.
  double step_px = 3, offset_px = 4;
  /// A sample shows an object boundary when the point outside is at least depth_jump_m farther
  /// from the camera than the point inside, or at least height_jump_m lower above the plane.
  double depth_jump_m = 0.03, height_jump_m = 0.01;
  /// A shape is accepted when at least this share of its (valid) outline samples shows a
  /// boundary. An object's outline is mostly one: on mOSD learn, with the relative cut at 0.3,
  /// the reported shapes that detect an object all had 0.57 or more (where depth was valid along
  /// it); the parts and print a cut of 0.05 lets in had 0.65 or less, mostly below 0.5. With the
  /// cut at 0.3, 0.2 and 0.5 found the same; 0.5 lets the cut go down to 0.05
  /// (min_relative_significance).
  double min_contrast = 0.5;
  /// ...or when fewer than this share of its outline samples have valid depth on both sides:
  /// where depth is missing (black or shiny surfaces, out of range) it cannot speak against a
  /// shape.
  double min_valid_share = 0.25;
  /// Cuboids also need one connected surface inside their outline: a box is a convex solid,
  /// whose visible faces meet at convex edges, so the depth seen inside its outline has no step.
  /// A cuboid spanning a box and another behind it, or the background, has one. Depth is sampled
  /// on a grid of interior_step_px pixels inside the outline, at least interior_margin_px from
  /// it. Two neighbouring samples along a grid row, column or diagonal (skipping at most
  /// interior_max_gap samples without depth between them) are connected when their 3D distance
  /// is below max(connect_m, connect_spacing × their spacing on the image at their depth). A
  /// cuboid is rejected when the largest connected piece holds less than min_connected_share of
  /// the samples with depth (0 switches the test off); it passes when fewer than
  /// min_interior_samples are taken or fewer than min_valid_share of them have depth. The table
  /// is one surface too, so two boxes standing apart on it are connected through it (letting the
  /// table join no piece lost a box on mOSD learn). Cylinders, cones and spheres are not tested:
  /// pots, mugs and bowls are open and show their inside, or the background through a handle.
  /// On mOSD learn (run to exhaustion; 0.7, 0.75, 0.8, 0.85 and 0.9 tried, and the other values
  /// around these) 0.8 found two more boxes (docs/grouping2d.md).
  double interior_step_px = 4, interior_margin_px = 6, connect_m = 0.02, connect_spacing = 3;
  int interior_max_gap = 2, min_interior_samples = 10;
  double min_connected_share = 0.8;
  /// An accepted shape ranks by its score × contrast^contrast_weight (contrast: the share of its
  /// valid outline samples that show a boundary; 1 where too little depth tells). A cuboid
  /// spanning two boxes closes as strongly in colour as either box and encloses more, so it
  /// outranks and masks both; but its outline runs across their faces, where depth shows no
  /// step. On mOSD learn (run to exhaustion, seeds 1–3): 1 found 69.8 % of the objects at
  /// 94.4–95.7 % precision against 64.6–65.6 % at 88.7–91.3 % with 0 (ranking untouched); 0.5,
  /// 0.75, 1.25, 1.5 and 2 did no better (docs/grouping2d.md).
  double contrast_weight = 1;
  /// Shapes the check weighs are reported down to this share of the best one's weighted score
  /// (it replaces GroupingParams::min_relative_significance, 0.3, which holds for colour alone).
  /// Objects beside a larger or stronger one scored below 0.3 of it and were lost; with
  /// min_contrast 0.5 the parts of objects and print that a lower cut lets in mostly fail the
  /// contrast test. On mOSD learn at 200 ms (boxes, stacked, cylindric) 0.05 with min_contrast
  /// 0.5 found 79.2 % at 91.6 % precision, against 74.0 % at 95.9 % with 0.3 and 0.2; 0.05 with
  /// min_contrast 0.2 found 80.2 % at 75.5 %, 0.4 at 83.7 %, 0.6 78.1 % at 93.8 %; 0.1 and 0.2
  /// found fewer (polls not yet within the budget; with them docs/shapes.md has learn at
  /// 75.0 / 94.7 % against 69.8 / 97.1 % for 0.3 and 0.2; docs/grouping2d.md).
  double min_relative_significance = 0.05;
};

/// Checks 2D shapes against the depth of the same view (an RGB-D frame whose colour image was
/// grouped): an object's outline is where depth steps down behind it (to the background) or
/// to the plane it stands on. Print, labels and reflections on a box close into rectangles and
/// cuboids as well as the box does, but their outline runs across one surface, and a cuboid
/// spanning two boxes runs across their faces for much of its length. The check needs no
/// lifting, so a badly lifted true shape (an occluded ground edge, a box on a box) is not lost;
/// where depth is missing along most of an outline it cannot tell, and the shape passes.
/// Pass it to AnytimeGrouper::results (or detect_shapes_anytime): rejected shapes are not
/// reported and mask nothing, and accepted ones rank by their score weighed by how much of
/// their outline shows a boundary (DepthCheckOptions::contrast_weight). It caches its weight per
/// candidate index, so one check serves every poll of one grouper; the frame must outlive it.
class DepthCheck {
public:
  DepthCheck(const RgbdFrame& frame, const SupportPlane& plane, const DepthCheckOptions& opt = {})
      : frame_(&frame), plane_(plane), opt_(opt) {
    gestalt::detail::require(opt.step_px > 0 && std::isfinite(opt.step_px) && opt.offset_px > 0 && std::isfinite(opt.offset_px),
                             "DepthCheck: step_px and offset_px must be > 0");
    gestalt::detail::require(opt.depth_jump_m > 0 && std::isfinite(opt.depth_jump_m) && opt.height_jump_m > 0 && std::isfinite(opt.height_jump_m),
                             "DepthCheck: depth_jump_m and height_jump_m must be > 0");
    gestalt::detail::require(opt.min_contrast >= 0 && opt.min_contrast <= 1, "DepthCheck: min_contrast must be in [0, 1]");
    gestalt::detail::require(opt.min_valid_share >= 0 && opt.min_valid_share <= 1, "DepthCheck: min_valid_share must be in [0, 1]");
    gestalt::detail::require(plane.n.allFinite() && std::abs(plane.n.norm() - 1) < 1e-6 && std::isfinite(plane.d),
                             "DepthCheck: plane normal must be a finite unit vector and d finite");
    gestalt::detail::require(opt.interior_step_px >= 1 && std::isfinite(opt.interior_step_px) && opt.interior_margin_px >= 0 &&
                                 std::isfinite(opt.interior_margin_px) && opt.connect_m > 0 && std::isfinite(opt.connect_m) &&
                                 opt.connect_spacing >= 0 && std::isfinite(opt.connect_spacing) && opt.interior_max_gap >= 0 &&
                                 opt.min_interior_samples >= 0,
                             "DepthCheck: interior_step_px must be >= 1, interior_margin_px, connect_spacing, interior_max_gap and "
                             "min_interior_samples >= 0, connect_m > 0 (all finite)");
    gestalt::detail::require(opt.min_connected_share >= 0 && opt.min_connected_share <= 1, "DepthCheck: min_connected_share must be in [0, 1]");
    gestalt::detail::require(opt.contrast_weight >= 0 && std::isfinite(opt.contrast_weight), "DepthCheck: contrast_weight must be finite and >= 0");
    gestalt::detail::require(opt.min_relative_significance >= 0 && opt.min_relative_significance <= 1,
                             "DepthCheck: min_relative_significance must be in [0, 1]");
  }

  /// Outline samples of a shape: how many were taken, how many had valid depth on both sides,
  /// and how many of those show an object boundary.
  struct Samples {
    std::size_t taken = 0, valid = 0, boundary = 0;
  };

  /// The outline samples of s (input-image pixels).
  Samples samples(const Shape& s) const {
    Samples r;
    detail::for_each_outline_sample(s.outline, opt_.step_px, opt_.offset_px, [&](const Vec2& q, const Vec2& out) {
      ++r.taken;
      Eigen::Vector3d Xi, Xo;
      if (!point(q - opt_.offset_px * out, Xi) || !point(q + opt_.offset_px * out, Xo)) return;
      ++r.valid;
      r.boundary += (Xo.norm() - Xi.norm() >= opt_.depth_jump_m) || (plane_.distance(Xi) - plane_.distance(Xo) >= opt_.height_jump_m);
    });
    return r;
  }

  /// The share of the outline samples of s that show an object boundary, among those with
  /// valid depth on both sides; 0 when there are none.
  double contrast(const Shape& s) const {
    const Samples r = samples(s);
    return r.valid ? double(r.boundary) / double(r.valid) : 0.0;
  }

  /// Interior samples of a shape: how many grid samples were taken inside its outline, how many
  /// had valid depth, and how many of those lie in the largest piece connected in depth.
  struct Interior {
    std::size_t taken = 0, valid = 0, connected = 0;
  };

  /// The interior samples of s (input-image pixels), whatever its class; none for a degenerate
  /// or non-finite outline.
  Interior interior(const Shape& s) const {
    Interior r;
    const std::vector<Vec2>& O = s.outline;
    if (O.size() < 3 || !std::all_of(O.begin(), O.end(), [](const Vec2& q) { return q.allFinite(); })) return r;
    double x0 = O.front().x(), x1 = x0, y0 = O.front().y(), y1 = y0;
    for (const Vec2& q : O) x0 = std::min(x0, q.x()), x1 = std::max(x1, q.x()), y0 = std::min(y0, q.y()), y1 = std::max(y1, q.y());
    const double g = opt_.interior_step_px;
    // Grid cells k·g within the outline's box and the image (so at most (W / g) × (H / g) cells;
    // clamped as doubles first, so no outline, however far out, overflows the conversion).
    const double gw = std::floor((frame_->width() - 1) / g), gh = std::floor((frame_->height() - 1) / g);
    const long c0 = long(std::clamp(std::ceil(x0 / g), 0.0, gw + 1)), c1 = long(std::clamp(std::floor(x1 / g), -1.0, gw));
    const long r0 = long(std::clamp(std::ceil(y0 / g), 0.0, gh + 1)), r1 = long(std::clamp(std::floor(y1 / g), -1.0, gh));
    if (c1 < c0 || r1 < r0) return r;
    const std::size_t GW = std::size_t(c1 - c0 + 1), GH = std::size_t(r1 - r0 + 1);
    // Scratch reused across calls (a poll checks thousands of cuboids).
    std::vector<int>& cell = scratch_.cell;  // index of the sample with depth, −1 outside or without
    std::vector<Eigen::Vector3d>& X = scratch_.X;
    cell.assign(GW * GH, -1);
    X.clear();
    // The margin test without roots: no side nearer than the margin.
    struct Side {
      Vec2 a, d;
      double dd;
    };
    std::vector<Side> sides;
    for (std::size_t k = 0, n = O.size(); k < n; ++k) sides.push_back({O[k], O[(k + 1) % n] - O[k], (O[(k + 1) % n] - O[k]).squaredNorm()});
    const double m2 = opt_.interior_margin_px * opt_.interior_margin_px;
    auto clear_of_sides = [&](const Vec2& q) {
      for (const Side& e : sides) {
        const double t = e.dd > 0 ? std::clamp((q - e.a).dot(e.d) / e.dd, 0.0, 1.0) : 0.0;
        if ((e.a + t * e.d - q).squaredNorm() < m2) return false;
      }
      return true;
    };
    // A convex outline (a cuboid's): a point is at least the margin inside when it is so from
    // every side's line, which cuts each grid row to one span, found without testing cells.
    double turn = 0;
    bool convex = true;
    for (std::size_t k = 0, n = O.size(); k < n && convex; ++k) {
      const double c = detail::cross2(O[(k + 1) % n] - O[k], O[(k + 2) % n] - O[(k + 1) % n]);
      if (c != 0 && turn != 0 && (c > 0) != (turn > 0)) convex = false;
      if (c != 0) turn = c;
    }
    convex = convex && turn != 0;
    auto take = [&](std::size_t j, long i, double y) {  // the sample at cell (i, j), inside by the margin
      ++r.taken;
      Eigen::Vector3d P;
      if (!point(Vec2(double(c0 + i) * g, y), P)) return;
      ++r.valid;
      cell[j * GW + std::size_t(i)] = int(X.size());
      X.push_back(P);
    };
    std::vector<double> xs;  // where a grid row crosses the outline (even-odd spans inside)
    for (std::size_t j = 0; j < GH; ++j) {
      const double y = double(r0 + long(j)) * g;
      if (convex) {
        // Inward unit normal of side a→b: n = ±(−d.y, d.x) / |d| with the turn's sign; inside
        // by m when n·(q − a) ≥ m, linear in q.x on the row.
        double lo = double(c0), hi = double(c1);
        for (std::size_t k = 0, n = O.size(); k < n && lo <= hi; ++k) {
          const Vec2 d = O[(k + 1) % n] - O[k];
          const double len = std::hypot(d.x(), d.y());  // (no overflow)
          if (len == 0) continue;
          const double sgn = turn > 0 ? 1.0 : -1.0;
          const double nx = -sgn * d.y() / len, ny = sgn * d.x() / len;  // unit: no overflow on absurd outlines
          // nx·(x − a.x) + ny·(y − a.y) ≥ m  over x = i·g
          const double rhs = opt_.interior_margin_px - ny * (y - O[k].y());
          if (nx > 0) lo = std::max(lo, std::ceil((O[k].x() + rhs / nx) / g));
          else if (nx < 0) hi = std::min(hi, std::floor((O[k].x() + rhs / nx) / g));
          else if (rhs > 0) hi = lo - 1;  // a horizontal side the row is too near or beyond
        }
        if (!(lo <= hi)) continue;
        for (long i = long(lo) - c0; i <= long(hi) - c0; ++i) take(j, i, y);
        continue;
      }
      xs.clear();
      for (std::size_t k = 0, n = O.size(), l = n - 1; k < n; l = k++)
        if ((O[k].y() > y) != (O[l].y() > y)) xs.push_back(O[k].x() + (y - O[k].y()) * (O[l].x() - O[k].x()) / (O[l].y() - O[k].y()));
      std::sort(xs.begin(), xs.end());
      for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
        // cells strictly inside the span (x0, x1), as the even-odd test counts them
        const double lo = std::max(std::floor(xs[k] / g) + 1, double(c0)), hi = std::min(std::ceil(xs[k + 1] / g) - 1, double(c1));
        if (!(lo <= hi)) continue;  // (NaN from an absurd outline too)
        for (long i = long(lo) - c0; i <= long(hi) - c0; ++i)
          if (clear_of_sides(Vec2(double(c0 + i) * g, y))) take(j, i, y);
      }
    }
    if (X.empty()) return r;
    // Union–find over the samples with depth (by size, path halving).
    std::vector<int>& parent = scratch_.parent;
    std::vector<std::size_t>& size = scratch_.size;
    parent.resize(X.size());
    size.assign(X.size(), 1);
    for (std::size_t a = 0; a < X.size(); ++a) parent[a] = int(a);
    auto find = [&](int a) {
      while (parent[std::size_t(a)] != a) a = parent[std::size_t(a)] = parent[std::size_t(parent[std::size_t(a)])];
      return a;
    };
    const double fx = frame_->intrinsics.fx;
    static const int dir[4][2] = {{1, 0}, {0, 1}, {1, 1}, {-1, 1}};
    static const double dir_len[4] = {1, 1, std::sqrt(2.0), std::sqrt(2.0)};
    for (std::size_t j = 0; j < GH; ++j)
      for (std::size_t i = 0; i < GW; ++i) {
        const int a = cell[j * GW + i];
        if (a < 0) continue;
        for (int di = 0; di < 4; ++di) {
          const int* d = dir[di];
          for (int k = 1; k <= opt_.interior_max_gap + 1; ++k) {  // the next sample with depth this way
            const long ni = long(i) + k * d[0], nj = long(j) + k * d[1];
            if (ni < 0 || ni >= long(GW) || nj >= long(GH)) break;
            const int b = cell[std::size_t(nj) * GW + std::size_t(ni)];
            if (b < 0) continue;
            const double spacing = k * g * dir_len[di] * std::min(X[a].z(), X[b].z()) / fx;
            if ((X[a] - X[b]).norm() < std::max(opt_.connect_m, opt_.connect_spacing * spacing)) {
              int ra = find(a), rb = find(b);
              if (ra != rb) {
                if (size[std::size_t(ra)] < size[std::size_t(rb)]) std::swap(ra, rb);
                parent[std::size_t(rb)] = ra;
                size[std::size_t(ra)] += size[std::size_t(rb)];
              }
            }
            break;
          }
        }
      }
    for (std::size_t a = 0; a < X.size(); ++a) r.connected = std::max(r.connected, size[std::size_t(find(int(a)))]);
    return r;
  }

  /// The share of the interior samples of s with depth that lie in its largest connected
  /// piece; 1 when there are none.
  double connected_share(const Shape& s) const {
    const Interior r = interior(s);
    return r.valid ? double(r.connected) / double(r.valid) : 1.0;
  }

  /// Whether s passes: its contrast reaches min_contrast, or too few of its samples have
  /// valid depth to tell (min_valid_share); and, for a cuboid, its inside is one connected
  /// surface (min_connected_share). A degenerate outline (fewer than three points) does not pass.
  bool accepts(const Shape& s) const { return passes(s, samples(s)); }

  /// The ranking weight of s in [0, 1]: 0 when it does not pass (accepts), else
  /// contrast^contrast_weight, or 1 when too few of its outline samples have valid depth to tell.
  double weight(const Shape& s) const { return weigh(s, samples(s), true); }

  /// The weight s would have without the cuboid's interior test (min_connected_share): an
  /// upper bound of weight(s) from its outline samples alone, far cheaper.
  double weight_bound(const Shape& s) const { return weigh(s, samples(s), false); }

  /// weight(s) for candidate `index` (its shape s in input-image pixels), cached per index:
  /// what AnytimeGrouper::results calls.
  double operator()(std::size_t index, const Shape& s) {
    if (index >= verdict_.size()) verdict_.resize(index + 1, -1.0);
    if (verdict_[index] < 0) {
      const bool bounded = index < bound_.size() && bound_[index] >= 0;
      if (bounded && bound_[index] == 0) verdict_[index] = 0.0;  // no bound, no weight
      else verdict_[index] = bounded ? weigh(s, bound_samples_[index], true) : weight(s);  // the bound's outline samples are the weight's
    }
    return verdict_[index];
  }

  /// weight_bound(s) for candidate `index`, cached per index: AnytimeGrouper::results ranks by
  /// it first and weighs in full (operator()) only the candidates that come to the top.
  double bound(std::size_t index, const Shape& s) {
    if (index >= bound_.size()) bound_.resize(index + 1, -1.0), bound_samples_.resize(index + 1);
    if (bound_[index] < 0) {
      if (index < verdict_.size() && verdict_[index] >= 0) {
        bound_[index] = verdict_[index];  // weighed in full already: operator() needs no samples
      } else {
        bound_samples_[index] = samples(s);
        bound_[index] = weigh(s, bound_samples_[index], false);
      }
    }
    return bound_[index];
  }

  const DepthCheckOptions& options() const { return opt_; }
  /// The relative cut for the shapes it weighs (DepthCheckOptions::min_relative_significance).
  double min_relative_significance() const { return opt_.min_relative_significance; }

private:
  double weigh(const Shape& s, const Samples& r, bool inside) const {
    if (!passes(s, r, inside)) return 0;
    if (opt_.contrast_weight <= 0 || r.valid == 0 || double(r.valid) < opt_.min_valid_share * double(r.taken)) return 1;
    return std::pow(double(r.boundary) / double(r.valid), opt_.contrast_weight);
  }

  bool passes(const Shape& s, const Samples& r, bool inside = true) const {
    if (r.taken == 0) return false;
    const bool tells = double(r.valid) >= opt_.min_valid_share * double(r.taken);  // else too little depth to tell
    if (tells && !(r.valid > 0 && double(r.boundary) >= opt_.min_contrast * double(r.valid))) return false;
    if (!inside || s.cls != ShapeClass::cuboid || opt_.min_connected_share <= 0) return true;
    const Interior in = interior(s);
    if (in.taken < std::size_t(opt_.min_interior_samples) || double(in.valid) < opt_.min_valid_share * double(in.taken)) return true;
    return double(in.connected) >= opt_.min_connected_share * double(in.valid);
  }

  bool point(const Vec2& q, Eigen::Vector3d& X) const {
    const double x = std::floor(q.x() + 0.5), y = std::floor(q.y() + 0.5);
    if (!(x >= 0 && y >= 0 && x < frame_->width() && y < frame_->height())) return false;
    const int u = int(x), v = int(y);
    if (!frame_->valid(u, v)) return false;
    X = frame_->point(u, v).cast<double>();
    return true;
  }

  const RgbdFrame* frame_;
  SupportPlane plane_;
  DepthCheckOptions opt_;
  struct Scratch {
    std::vector<int> cell, parent;
    std::vector<std::size_t> size;
    std::vector<Eigen::Vector3d> X;
  };
  mutable Scratch scratch_;      // interior()'s buffers: a DepthCheck is not for concurrent use
  std::vector<double> verdict_;  // by candidate index; −1 not yet weighed
  std::vector<double> bound_;    // likewise for weight_bound
  std::vector<Samples> bound_samples_;  // the outline samples bound() took (where it took them)
};

/// The dominant plane of a depth frame by RANSAC (seeded, deterministic): the plane with most
/// valid points within inlier_m metres, refined by least squares on its inliers, oriented so the
/// camera is on its positive side. nullopt when fewer than 3 valid points exist or no plane holds
/// min_share of them.
inline std::optional<SupportPlane> estimate_support_plane(const RgbdFrame& f, double inlier_m = 0.01, double min_share = 0.1,
                                                          int iterations = 300, std::uint64_t seed = 7) {
  gestalt::detail::require(inlier_m > 0 && min_share >= 0 && min_share <= 1 && iterations > 0,
                           "estimate_support_plane: need inlier_m > 0, min_share in [0, 1], iterations > 0");
  std::vector<Eigen::Vector3d> pts;
  const int step = std::max(1, std::min(f.width(), f.height()) / 120);
  for (int v = 0; v < f.height(); v += step)
    for (int u = 0; u < f.width(); u += step)
      if (f.valid(u, v)) pts.push_back(f.point(u, v).cast<double>());
  if (pts.size() < 3) return std::nullopt;
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, pts.size() - 1);
  Eigen::Vector3d best_n = Eigen::Vector3d::Zero();
  double best_d = 0;
  std::size_t best_count = 0;
  for (int it = 0; it < iterations; ++it) {
    const Eigen::Vector3d a = pts[pick(rng)], b = pts[pick(rng)], c = pts[pick(rng)];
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
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> in;
  for (const auto& p : pts)
    if (std::abs(best_n.dot(p) + best_d) < inlier_m) in.push_back(p);
  for (const auto& p : in) mean += p;
  mean /= double(in.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : in) C += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  Eigen::Vector3d n = es.eigenvectors().col(0);
  double d = -n.dot(mean);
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

/// Options of depth_outline and depth_lines.
struct DepthLineOptions {
  double min_height_m = 0.015;   ///< object pixels lie at least this far above the support plane (so the outline meets the table that high)
  double depth_jump_m = 0.03;    ///< a neighbour at least this much farther from the camera is behind the object...
  double relative_jump = 0.03;   ///< ...or at least this share of the object pixel's range farther
  double deviation_floor_px = 2; ///< Rosin–West deviation floor on the outline chains (Kinect outlines jitter by 1–2 px)
  double min_length_px = 25;     ///< shorter lines are dropped
  int min_chain_pixels = 10;     ///< outline chains shorter than this are not split into lines
  /// detect_shapes_anytime with a frame: also measure rim cylinders' heights in depth
  /// (GroupingParams::rim_depth, filled by rim_depth() unless already set; needs upright).
  bool rim_depth = true;
};

namespace detail {
inline void check(const DepthLineOptions& o) {
  gestalt::detail::require(std::isfinite(o.min_height_m) && o.min_height_m > 0, "DepthLineOptions::min_height_m must be > 0");
  gestalt::detail::require(std::isfinite(o.depth_jump_m) && o.depth_jump_m > 0 && std::isfinite(o.relative_jump) && o.relative_jump >= 0,
                           "DepthLineOptions: depth_jump_m must be > 0 and relative_jump >= 0");
  gestalt::detail::require(std::isfinite(o.deviation_floor_px) && o.deviation_floor_px > 0 && std::isfinite(o.min_length_px) && o.min_length_px >= 0 &&
                               o.min_chain_pixels >= 2,
                           "DepthLineOptions: deviation_floor_px must be > 0, min_length_px >= 0, min_chain_pixels >= 2");
}
}  // namespace detail

/// The object outlines that depth shows (1 on outline pixels, 0 elsewhere; the frame's size):
/// a pixel at least min_height_m above the support plane whose 4-neighbour has no depth, lies
/// below that height (where the object meets the table) or is farther by a depth jump (where it
/// stands in front of something). Print, labels and reflections, which break up colour edges,
/// do not show here, and neither does a box against a table of its colour. Objects standing
/// flush on one another are one outline: their common border shows in colour only.
inline Image<std::uint8_t> depth_outline(const RgbdFrame& f, const SupportPlane& P, const DepthLineOptions& o = {}) {
  detail::check(o);
  gestalt::detail::require(P.n.allFinite() && std::abs(P.n.norm() - 1) < 1e-6 && std::isfinite(P.d),
                           "depth_outline: plane normal must be a finite unit vector and d finite");
  const int W = f.width(), H = f.height();
  Image<std::uint8_t> e(W, H, 0);
  if (W < 3 || H < 3) return e;
  std::vector<float> h(std::size_t(W) * std::size_t(H), -1e30f), range(std::size_t(W) * std::size_t(H), 0.f);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      if (f.valid(u, v)) {
        const Eigen::Vector3d X = f.point(u, v).cast<double>();
        h[std::size_t(v) * std::size_t(W) + std::size_t(u)] = float(P.distance(X));
        range[std::size_t(v) * std::size_t(W) + std::size_t(u)] = float(X.norm());
      }
  static const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
  std::vector<std::uint8_t> obj(h.size(), 0);  // object pixels
  for (std::size_t i = 0; i < h.size(); ++i) obj[i] = h[i] >= o.min_height_m ? 1 : 0;
  for (int v = 1; v < H - 1; ++v)
    for (int u = 1; u < W - 1; ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
      if (!obj[i]) continue;
      const double jump = std::max(o.depth_jump_m, o.relative_jump * range[i]);
      for (const auto& d : nb) {
        const int a = u + d[0], b = v + d[1];
        const std::size_t j = std::size_t(b) * std::size_t(W) + std::size_t(a);
        if (!f.valid(a, b) || !obj[j] || range[j] - range[i] >= jump) {
          e(u, v) = 1;
          break;
        }
      }
    }
  return e;
}

/// The straight lines of depth_outline (input-image pixels), for AnytimeGrouper's extra lines:
/// the outline is linked into chains and split by Rosin–West with a deviation floor of
/// deviation_floor_px, and lines of at least min_length_px are kept (arcs are dropped: a
/// jittery depth outline fits ellipses worse than the colour edges do).
inline std::vector<Line> depth_lines(const Image<std::uint8_t>& e, const DepthLineOptions& o = {}) {
  detail::check(o);
  SegmentParams sp;
  sp.deviation_floor = o.deviation_floor_px;
  const Segments S = segment_chains(link_edge_chains(e, o.min_chain_pixels), sp);
  std::vector<Line> out;
  for (const Line& l : S.lines)
    if (l.length() >= o.min_length_px) {
      Line L = l;
      L.chain = -1;
      L.significance = L.length();
      out.push_back(L);
    }
  return out;
}

/// The same from the frame (its depth_outline).
inline std::vector<Line> depth_lines(const RgbdFrame& f, const SupportPlane& P, const DepthLineOptions& o = {}) {
  return depth_lines(depth_outline(f, P, o), o);
}

/// GroupingParams::rim_depth from an RGB-D frame and its support plane: each pixel's height
/// above P (NaN where no depth), the camera's height above P and the depth outline (o).
inline GroupingParams::RimDepth rim_depth(const RgbdFrame& f, const SupportPlane& P, const DepthLineOptions& o = {}) {
  GroupingParams::RimDepth D;
  D.outline = depth_outline(f, P, o);
  D.camera_height = P.d;
  D.height.resize(f.width(), f.height(), std::numeric_limits<float>::quiet_NaN());
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u)
      if (f.valid(u, v)) D.height(u, v) = float(P.distance(f.point(u, v).cast<double>()));
  return D;
}

/// detect_shapes_anytime on the colour image of an RGB-D frame with the straight depth outlines
/// (depth_lines) added to the colour edges' lines and, where p.upright is set and
/// o.rim_depth, rim cylinders' heights measured in depth (rim_depth); computing them counts
/// against the budgets.
template <class Accept>
std::vector<GroupingResult> detect_shapes_anytime(const Image<Rgb8>& color, const RgbdFrame& frame, const SupportPlane& plane,
                                                  const std::vector<double>& budgets, const GroupingParams& p, std::optional<AnytimeGrouper>* keep,
                                                  Accept&& accept, const DepthLineOptions& o = {}) {
  return detail::detect_anytime(budgets, keep, std::forward<Accept>(accept), [&](std::optional<AnytimeGrouper>& g) {
    if (!o.rim_depth || !p.upright || p.rim_depth) {
      g.emplace(color, depth_lines(frame, plane, o), p);
      return;
    }
    GroupingParams q = p;
    q.rim_depth = std::make_shared<const GroupingParams::RimDepth>(rim_depth(frame, plane, o));
    std::vector<Line> lines = depth_lines(q.rim_depth->outline, o);
    g.emplace(color, std::move(lines), q);
  });
}

}  // namespace gestalt::grouping2d
