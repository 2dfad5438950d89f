#pragma once
/// \file lift.hpp
/// 3D lifting of 2D shapes (seed §3.7): with the camera intrinsics and the plane the objects stand
/// on, the view rays of a shape's lowest junctions are intersected with the plane, which fixes the
/// footprint (for a cuboid: the corners below its outer vertical edges, detail::box_outline);
/// heights come from the vertical lines above the footprint that pass closest to the view rays
/// of the upper junctions. A cuboid so lifted is then refined against its whole outline: the
/// box standing on the plane whose projected silhouette overlaps the outline most
/// (LiftOptions::refine_iterations). Returns pose and size of cuboids, upright cylinders and
/// cones, and spheres resting on the plane. With a depth frame of the same view, depth_lift.hpp
/// lifts onto what depth shows; depth_check.hpp keeps the shapes whose outline shows depth
/// boundaries. The whole pipeline is rgbd_shape_detector.hpp.
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Dense>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/intrinsics.hpp"
#include "gestalt/grouping2d/detail/upright.hpp"
#include "gestalt/grouping2d/grouper.hpp"
#include "gestalt/grouping2d/support_plane.hpp"

namespace gestalt::grouping2d {

/// A shape in 3D: centroid (metres, camera frame), axes (columns: footprint axis 1, footprint
/// axis 2, up) and size along them (metres; cylinders and cones: diameter, diameter, height;
/// spheres: diameter ×3).
struct LiftedShape {
  ShapeClass cls = ShapeClass::cuboid;                 ///< the 2D shape's class
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< centre, camera frame (metres)
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< columns: footprint axis 1, footprint axis 2, up
  Eigen::Vector3d size = Eigen::Vector3d::Zero();      ///< extents along the axes (metres)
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

}  // namespace gestalt::grouping2d
