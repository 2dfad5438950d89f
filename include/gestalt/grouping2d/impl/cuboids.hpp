#pragma once
/// \file cuboids.hpp
/// AnytimeGrouper, part of its definition (included by grouping2d/grouper.hpp, not on its own).
/// Rectangles, flaps (two rectangles sharing an edge) and cuboids: from silhouettes, from flaps with a third face, and from flaps meeting an L-junction at their predicted far corner.
#include "gestalt/grouping2d/grouper.hpp"

namespace gestalt::grouping2d {

inline auto AnytimeGrouper::restore_cut_corner(std::vector<Vec2>& P, int sides) const -> bool {
  const std::size_t n = P.size();
  double perim = 0, shortest = 1e300;
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double len = (P[(i + 1) % n] - P[i]).norm();
    perim += len;
    if (len < shortest) shortest = len, k = i;
  }
  if (shortest > params.cut_corner_share * perim / sides) return false;
  const Vec2 a0 = P[(k + n - 1) % n], a1 = P[k], b0 = P[(k + 1) % n], b1 = P[(k + 2) % n];
  Vec2 x;
  if (!detail::intersect_lines(a0, a1 - a0, b1, b0 - b1, x) || (x - a1).norm() > perim / sides) return false;
  P[k] = x;
  P.erase(P.begin() + long((k + 1) % n));
  return true;
}

inline auto AnytimeGrouper::on_closure(int ci) -> void {
  if (params.closures_only) return;
  const Closure& c = closures_[std::size_t(ci)];
  if (params.silhouette_cuboids) {
    std::vector<Vec2> H = c.polygon;
    while (H.size() > 6 && H.size() <= 8 && restore_cut_corner(H, 6)) {}
    if (H.size() == 6) cuboid_from_silhouette(ci, H);
  }
  std::vector<Vec2> P = c.polygon;
  while (P.size() > 4 && P.size() <= 6 && restore_cut_corner(P, 4)) {}
  if (P.size() != 4) return;
  Rectangle r;
  r.closure = ci;
  for (int k = 0; k < 4; ++k) r.corners[std::size_t(k)] = P[std::size_t(k)];
  const auto& q = r.corners;
  const bool par0 = angle_between(q[1] - q[0], q[3] - q[2]) < params.parallel_angle;
  const bool par1 = angle_between(q[2] - q[1], q[0] - q[3]) < params.parallel_angle;
  if (!par0 && !par1) return;
  r.lines = c.lines;
  r.significance = c.significance;
  rects_.push_back(r);
  const int ri = int(rects_.size()) - 1;
  for (int o = 0; o < ri; ++o) try_flap(ri, o);
}

inline auto AnytimeGrouper::cuboid_from_silhouette(int ci, const std::vector<Vec2>& H) -> void {
  for (int i = 0; i < 3; ++i)
    if (angle_between(H[std::size_t(i + 1)] - H[std::size_t(i)], H[std::size_t((i + 4) % 6)] - H[std::size_t(i + 3)]) >= params.parallel_angle)
      return;
  const Closure& c = closures_[std::size_t(ci)];
  std::vector<int> el;
  for (int l : c.lines) el.push_back(root(l));
  add_cuboid(H, el, c.significance, 3);
}

inline auto AnytimeGrouper::nearest_side(const Rectangle& R, const Vec2& q) -> int {
  int best = 0;
  double bd = 1e300;
  for (int k = 0; k < 4; ++k) {
    const Vec2 a = R.corners[std::size_t(k)], b = R.corners[std::size_t((k + 1) % 4)];
    const Vec2 d = b - a;
    const double t = std::clamp((q - a).dot(d) / std::max(1e-9, d.squaredNorm()), 0.0, 1.0);
    const double dist = (a + t * d - q).norm();
    if (dist < bd) bd = dist, best = k;
  }
  return best;
}

inline auto AnytimeGrouper::try_flap(int a, int b) -> void {
  const Rectangle& R = rects_[std::size_t(a)];
  const Rectangle& Q = rects_[std::size_t(b)];
  std::set<int> rl;
  for (int l : R.lines) rl.insert(root(l));
  int i = -1, j = -1;
  for (int l : Q.lines) {
    if (!rl.count(root(l))) continue;
    const Line& L = lines_[std::size_t(l)];
    const Vec2 mid = 0.5 * (L.p[0] + L.p[1]);
    i = nearest_side(R, mid);
    j = nearest_side(Q, mid);
    const Vec2 r0 = R.corners[std::size_t(i)], r1 = R.corners[std::size_t((i + 1) % 4)];
    const Vec2 q0 = Q.corners[std::size_t(j)], q1 = Q.corners[std::size_t((j + 1) % 4)];
    if (angle_between(r1 - r0, q1 - q0) < params.parallel_angle) break;
    i = j = -1;
  }
  if (i < 0) {
    for (int x = 0; x < 4 && i < 0; ++x)
      for (int y = 0; y < 4 && i < 0; ++y) {
        const Vec2 r0 = R.corners[std::size_t(x)], r1 = R.corners[std::size_t((x + 1) % 4)];
        const Vec2 q0 = Q.corners[std::size_t(y)], q1 = Q.corners[std::size_t((y + 1) % 4)];
        const double tol = std::max(4.0, params.corner_tolerance * std::min((r1 - r0).norm(), (q1 - q0).norm()));
        if (((r0 - q1).norm() < tol && (r1 - q0).norm() < tol) || ((r0 - q0).norm() < tol && (r1 - q1).norm() < tol)) i = x, j = y;
      }
  }
  if (i < 0) return;
  const Vec2 r0 = R.corners[std::size_t(i)], d = R.corners[std::size_t((i + 1) % 4)] - r0;
  const double sa = detail::cross2(d, rcentre(R) - r0), sb = detail::cross2(d, rcentre(Q) - r0);
  if (sa * sb >= 0) return;  // on the same side: overlapping, not a flap
  if (!flap_of_.emplace(std::minmax(a, b), int(flaps_.size())).second) return;
  rect_flaps_.resize(rects_.size());
  rect_flaps_[std::size_t(a)].push_back(int(flaps_.size()));
  rect_flaps_[std::size_t(b)].push_back(int(flaps_.size()));
  flaps_.push_back({a, b, i, j, R.significance + Q.significance});
  index_flap_far_corners(int(flaps_.size()) - 1);
  if (params.two_face_cuboids) {
    std::vector<Vec2> pts(R.corners.begin(), R.corners.end());
    pts.insert(pts.end(), Q.corners.begin(), Q.corners.end());
    std::vector<int> el;
    for (int l : R.lines) el.push_back(root(l));
    for (int l : Q.lines) el.push_back(root(l));
    add_cuboid(pts, el, params.two_face_weight * (R.significance + Q.significance), 2);
  }
  on_flap(int(flaps_.size()) - 1);
}

inline auto AnytimeGrouper::on_flap(int f) -> void {
  const Flap F = flaps_[std::size_t(f)];
  // Three faces pairwise sharing edges: earlier flaps G sharing a rectangle with F, and a
  // flap between their other rectangles.
  std::vector<int> sharing;
  for (int r : {F.r0, F.r1})
    for (int g : rect_flaps_[std::size_t(r)])
      if (g < f) sharing.push_back(g);
  std::sort(sharing.begin(), sharing.end());
  sharing.erase(std::unique(sharing.begin(), sharing.end()), sharing.end());
  for (int g : sharing) {
    const Flap& G = flaps_[std::size_t(g)];
    int common = -1;
    for (int x : {F.r0, F.r1})
      for (int y : {G.r0, G.r1})
        if (x == y) common = x;
    if (common < 0) continue;
    const int fa = F.r0 == common ? F.r1 : F.r0, ga = G.r0 == common ? G.r1 : G.r0;
    if (fa == ga) continue;
    const auto it = flap_of_.find(std::minmax(fa, ga));
    if (it == flap_of_.end() || it->second >= f) continue;
    std::vector<Vec2> pts;
    std::vector<int> el;
    double sig = 0;
    for (int r : {common, fa, ga}) {
      const Rectangle& R = rects_[std::size_t(r)];
      pts.insert(pts.end(), R.corners.begin(), R.corners.end());
      for (int l : R.lines) el.push_back(root(l));
      sig += R.significance;
    }
    add_cuboid(pts, el, sig);
  }
  // The L-junctions within reach of the flap's predicted far corners, in the order of all
  // junctions.
  std::vector<int> near = ljunction_anywhere_;
  for (int k = 0; k < 2; ++k) {
    const auto box = far_corner_cells(f, k);
    if (!box) {
      for (int j = 0; j < int(junctions_.size()); ++j)
        if (junctions_[std::size_t(j)].kind == Junction::Kind::l_junction) near.push_back(j);
      continue;
    }
    for (long x = (*box)[0]; x <= (*box)[2]; ++x)
      for (long y = (*box)[1]; y <= (*box)[3]; ++y) {
        const auto it = ljunction_grid_.find(cell_key(x, y));
        if (it != ljunction_grid_.end()) near.insert(near.end(), it->second.begin(), it->second.end());
      }
  }
  std::sort(near.begin(), near.end());
  near.erase(std::unique(near.begin(), near.end()), near.end());
  for (int j : near) cuboid_from_flap_and_l(f, j);
}

inline auto AnytimeGrouper::far_corner_cells(int f, int k) const -> std::optional<std::array<long, 4>> {
  const FarCorner& c = flap_far_[std::size_t(f)][std::size_t(k)];
  const Vec2 Fp = c.Fp;
  const double tol = c.tol;
  if (!(Fp.allFinite() && std::isfinite(tol) && std::abs(Fp.x()) + tol < 1e8 && std::abs(Fp.y()) + tol < 1e8 && tol < 4096)) return std::nullopt;
  return std::array<long, 4>{long(std::floor((Fp.x() - tol) / kFarCell)), long(std::floor((Fp.y() - tol) / kFarCell)),
                             long(std::floor((Fp.x() + tol) / kFarCell)), long(std::floor((Fp.y() + tol) / kFarCell))};
}

inline auto AnytimeGrouper::index_flap_far_corners(int f) -> void {
  flap_far_.push_back({flap_far_corner(flaps_[std::size_t(f)], 0), flap_far_corner(flaps_[std::size_t(f)], 1)});
  for (int k = 0; k < 2; ++k) {
    const auto box = far_corner_cells(f, k);
    if (!box) {
      flap_anywhere_.push_back(f);
      continue;
    }
    for (long x = (*box)[0]; x <= (*box)[2]; ++x)
      for (long y = (*box)[1]; y <= (*box)[3]; ++y) {
        std::vector<int>& cell = flap_grid_[cell_key(x, y)];
        if (cell.empty() || cell.back() != f) cell.push_back(f);
      }
  }
}

inline auto AnytimeGrouper::flap_far_corner(const Flap& F, int k) const -> FarCorner {
  const Rectangle& R = rects_[std::size_t(F.r0)];
  const Rectangle& Q = rects_[std::size_t(F.r1)];
  FarCorner c;
  const int ri = (F.s0 + k) % 4;
  c.E = R.corners[std::size_t(ri)];
  c.A = R.corners[std::size_t(k == 0 ? (ri + 3) % 4 : (ri + 1) % 4)];
  int qi = 0;
  double best = 1e300;
  for (int q = 0; q < 4; ++q)
    if ((Q.corners[std::size_t(q)] - c.E).norm() < best) {
      best = (Q.corners[std::size_t(q)] - c.E).norm();
      qi = q;
    }
  const Vec2 qn = Q.corners[std::size_t((qi + 1) % 4)], qp = Q.corners[std::size_t((qi + 3) % 4)];
  const Vec2 other_shared = R.corners[std::size_t(k == 0 ? (ri + 1) % 4 : (ri + 3) % 4)];
  c.B = (qn - other_shared).norm() < (qp - other_shared).norm() ? qp : qn;
  c.Fp = c.A + c.B - c.E;
  c.tol = std::max(8.0, params.third_face_tolerance * std::max((c.A - c.E).norm(), (c.B - c.E).norm()));
  return c;
}

inline auto AnytimeGrouper::cuboid_from_flap_and_l(int f, int jid) -> void {
  const Flap& F = flaps_[std::size_t(f)];
  const Junction& J = junctions_[std::size_t(jid)];
  const Rectangle& R = rects_[std::size_t(F.r0)];
  const Rectangle& Q = rects_[std::size_t(F.r1)];
  for (int k = 0; k < 2; ++k) {
    // Shared corner E (corner s0 + k of R); A its other neighbour on R; B on Q.
    const FarCorner& c = flap_far_[std::size_t(f)][std::size_t(k)];
    const Vec2 E = c.E, A = c.A, B = c.B, Fp = c.Fp;
    if ((J.point - Fp).norm() > c.tol) continue;
    const Vec2 da = lines_[std::size_t(J.a)].direction(), db = lines_[std::size_t(J.b)].direction();
    const bool fits = (angle_between(da, B - E) < params.parallel_angle && angle_between(db, A - E) < params.parallel_angle) ||
                      (angle_between(da, A - E) < params.parallel_angle && angle_between(db, B - E) < params.parallel_angle);
    if (!fits) continue;
    const Vec2 face_c = 0.25 * (E + A + B + Fp);
    if (detail::point_in_polygon(rpoly(R), face_c) || detail::point_in_polygon(rpoly(Q), face_c)) continue;
    std::vector<Vec2> pts(R.corners.begin(), R.corners.end());
    pts.insert(pts.end(), Q.corners.begin(), Q.corners.end());
    pts.push_back(Fp);
    std::vector<int> el;
    for (int l : R.lines) el.push_back(root(l));
    for (int l : Q.lines) el.push_back(root(l));
    el.push_back(root(J.a));
    el.push_back(root(J.b));
    add_cuboid(pts, el, F.significance + lines_[std::size_t(J.a)].length() + lines_[std::size_t(J.b)].length());
  }
}

inline auto AnytimeGrouper::add_cuboid(const std::vector<Vec2>& pts, std::vector<int> el, double sig, int faces) -> void {
  std::sort(el.begin(), el.end());
  el.erase(std::unique(el.begin(), el.end()), el.end());
  if (!shape_keys_.insert(std::make_pair(int(ShapeClass::cuboid), el)).second) return;
  Shape s;
  s.cls = ShapeClass::cuboid;
  s.outline = detail::convex_hull(pts);
  if (s.outline.size() < 4) return;
  s.corners = s.outline;
  s.faces = faces;
  s.elements = std::move(el);
  s.significance = sig;
  add_shape(std::move(s));
}

}  // namespace gestalt::grouping2d
