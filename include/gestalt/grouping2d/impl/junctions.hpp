#pragma once
/// \file junctions.hpp
/// AnytimeGrouper, part of its definition (included by grouping2d/grouper.hpp, not on its own).
/// Junction creation where search lines meet: collinearities, L- and T-junctions, the virtual lines a T-junction splits off, and the modules each new line junction triggers.
#include "gestalt/grouping2d/grouper.hpp"

namespace gestalt::grouping2d {

inline auto AnytimeGrouper::hit(int s, std::int32_t other, const Vec2& at) -> void {
  const SearchLine A = sls_[std::size_t(s)];
  if (other < 0) {
    const int m = -1 - other;
    if (A.owner_kind == 0 && !A.normal && m != A.owner) t_junction(A.owner, A.end, m, at);
    if (A.owner_kind == 2) ellipse_junction_body(A, m);
    return;
  }
  const SearchLine B = sls_[std::size_t(other)];
  if (A.owner_kind == B.owner_kind && A.owner == B.owner) return;
  if (A.owner_kind == 0 && B.owner_kind == 0) {
    if (!A.normal && !B.normal) {
      if (!collinearity(A.owner, A.end, B.owner, B.end)) l_junction(A.owner, A.end, B.owner, B.end);
    } else if (A.normal != B.normal) {
      l_junction(A.owner, A.end, B.owner, B.end);
    }
  } else if (A.owner_kind == 1 && B.owner_kind == 1) {
    arc_junction(A.owner, A.end, B.owner, B.end);
  } else if (A.owner_kind == 2 && B.owner_kind == 0 && !B.normal) {
    ellipse_junction(A, B.owner, B.end);
  } else if (B.owner_kind == 2 && A.owner_kind == 0 && !A.normal) {
    ellipse_junction(B, A.owner, A.end);
  }
}

inline auto AnytimeGrouper::known(Junction::Kind k, int a, int ea, int b, int eb) -> bool {
  if (std::make_pair(a, ea) > std::make_pair(b, eb) && k != Junction::Kind::ellipse_junction) {
    std::swap(a, b);
    std::swap(ea, eb);
  }
  return !junction_keys_.insert(std::make_tuple(int(k), a, ea, b, eb)).second;
}

inline auto AnytimeGrouper::add_junction(const Junction& j) -> int {
  junctions_.push_back(j);
  const int id = int(junctions_.size()) - 1;
  if (j.kind == Junction::Kind::l_junction) {
    if (const auto c = far_cell(j.point))
      ljunction_grid_[*c].push_back(id);
    else
      ljunction_anywhere_.push_back(id);
  }
  if (j.kind == Junction::Kind::collinearity || j.kind == Junction::Kind::l_junction) {
    line_junctions_[std::size_t(end_rep_[std::size_t(2 * j.a + j.ea)])].push_back(id);
    line_junctions_[std::size_t(end_rep_[std::size_t(2 * j.b + j.eb)])].push_back(id);
  }
  return id;
}

inline auto AnytimeGrouper::collinearity(int l, int el, int m, int em) -> bool {
  const Line& A = lines_[std::size_t(l)];
  const Line& B = lines_[std::size_t(m)];
  const Vec2 oa = A.outward(el), ob = B.outward(em);
  if (oa.dot(ob) > -std::cos(params.collinear_angle)) return false;
  const Vec2 pa = A.p[el], pb = B.p[em];
  const double gap = (pb - pa).norm();
  const double lateral = std::abs(detail::cross2(oa, pb - pa));
  if (lateral > params.collinear_offset + 0.1 * gap) return false;
  if ((pb - pa).dot(oa) < -0.5 * params.collinear_offset) return false;  // overlapping, not continuing
  if (gap > params.max_gap_share * (A.length() + B.length()) + 5) return false;
  if (known(Junction::Kind::collinearity, l, el, m, em)) return true;
  Junction j;
  j.kind = Junction::Kind::collinearity;
  j.a = l, j.ea = el, j.b = m, j.eb = em;
  j.point = 0.5 * (pa + pb);
  j.gap = gap;
  const int id = add_junction(j);
  on_line_junction(id);
  return true;
}

inline auto AnytimeGrouper::l_junction(int l, int el, int m, int em) -> bool {
  const Line& A = lines_[std::size_t(l)];
  const Line& B = lines_[std::size_t(m)];
  const Vec2 oa = A.outward(el), ob = B.outward(em);
  const double s = std::abs(detail::cross2(oa, ob));
  if (s < std::sin(params.l_min_angle)) return false;
  Vec2 x;
  if (!detail::intersect_lines(A.p[el], oa, B.p[em], ob, x)) return false;
  const double ta = (x - A.p[el]).dot(oa), tb = (x - B.p[em]).dot(ob);
  // The corner must lie ahead of both ends (a little overlap allowed).
  if (ta < -std::max(3.0, 0.2 * A.length()) || tb < -std::max(3.0, 0.2 * B.length())) return false;
  // ...and not farther from an end than the line is long: beyond that the arms are unrelated.
  if (ta > params.max_gap_share * A.length() + 5 || tb > params.max_gap_share * B.length() + 5) return false;
  if (known(Junction::Kind::l_junction, l, el, m, em)) return true;
  Junction j;
  j.kind = Junction::Kind::l_junction;
  j.a = l, j.ea = el, j.b = m, j.eb = em;
  j.point = x;
  j.gap = std::abs(ta) + std::abs(tb);
  j.turn = detail::cross2(oa, -ob) > 0 ? 1 : -1;
  const int id = add_junction(j);
  on_line_junction(id);
  return true;
}

inline auto AnytimeGrouper::t_junction(int l, int el, int m, const Vec2& at) -> void {
  if (root(l) == root(m)) return;
  const Line B = lines_[std::size_t(m)];
  const Line& A = lines_[std::size_t(l)];
  if (std::abs(detail::cross2(A.direction(), B.direction())) < std::sin(params.l_min_angle)) return;
  Vec2 x;
  if (!detail::intersect_lines(A.p[el], A.outward(el), B.p[0], B.direction(), x)) return;
  const double t = (x - B.p[0]).dot(B.direction());
  const double len = B.length();
  if (t < 0.2 * len) {
    l_junction(l, el, m, 0);
    return;
  }
  if (t > 0.8 * len) {
    l_junction(l, el, m, 1);
    return;
  }
  if (known(Junction::Kind::t_junction, l, el, m, 0)) return;
  (void)at;
  Junction j;
  j.kind = Junction::Kind::t_junction;
  j.a = l, j.ea = el, j.b = m, j.eb = -1;
  j.point = x;
  j.gap = (x - A.p[el]).norm();
  add_junction(j);
  // Halves of m (not drawn; they take part in junctions and closures).
  Line h0 = B, h1 = B;
  h0.p[1] = x;
  h1.p[0] = x;
  h0.significance = h0.length();
  h1.significance = h1.length();
  const int i0 = add_virtual_line(h0, m), i1 = add_virtual_line(h1, m);
  l_junction(l, el, i0, 1);
  l_junction(l, el, i1, 0);
  if (!known(Junction::Kind::collinearity, i0, 1, i1, 0)) {
    Junction c;
    c.kind = Junction::Kind::collinearity;
    c.a = i0, c.ea = 1, c.b = i1, c.eb = 0;
    c.point = x;
    c.gap = 0;
    add_junction(c);
  }
}

inline auto AnytimeGrouper::add_virtual_line(const Line& l, int parent) -> int {
  const int h = int(lines_.size());
  for (int e = 0; e < 2; ++e) {
    const int n = 2 * h + e;
    const bool shared = l.p[e] == lines_[std::size_t(parent)].p[e];
    const int r = shared ? end_rep_[std::size_t(2 * parent + e)] : n;
    end_rep_.push_back(r);
    end_members_.emplace_back();
    if (shared)
      end_members_[std::size_t(r)].push_back(n);
    else
      end_members_[std::size_t(n)] = {n};
  }
  lines_.push_back(l);
  outward_.insert(outward_.end(), {l.outward(0), l.outward(1)});
  parent_.push_back(parent);
  line_junctions_.emplace_back();
  line_junctions_.emplace_back();
  return h;
}

inline auto AnytimeGrouper::on_line_junction(int id) -> void {
  const Junction j = junctions_[std::size_t(id)];
  if (j.kind == Junction::Kind::l_junction) {
    find_closure(id, j.turn);
    // The flaps whose predicted far corner may be within reach (the grid holds every flap
    // in the cells its far corners' tolerance squares cover), in the order of all flaps.
    std::vector<int> near = flap_anywhere_;
    if (const auto c = far_cell(j.point)) {
      const auto it = flap_grid_.find(*c);
      if (it != flap_grid_.end()) near.insert(near.end(), it->second.begin(), it->second.end());
    } else {
      for (int f = 0; f < int(flaps_.size()); ++f) near.push_back(f);
    }
    std::sort(near.begin(), near.end());
    near.erase(std::unique(near.begin(), near.end()), near.end());
    for (int f : near) cuboid_from_flap_and_l(f, id);
  } else {
    find_closure(id, 1);
    find_closure(id, -1);
  }
}

}  // namespace gestalt::grouping2d
