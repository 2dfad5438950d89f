#pragma once
/// \file search_lines.hpp
/// AnytimeGrouper, part of its definition (included by grouping2d/grouper.hpp, not on its own).
/// Set-up and growth: validation, downsampling, edges to lines and arcs, the search lines and the vote image, the exponential rank draw of the next primitive (step), and visits of vote cells.
#include <limits>

#include "gestalt/grouping2d/grouper.hpp"

namespace gestalt::grouping2d {

inline auto AnytimeGrouper::run_for(double ms) -> std::size_t {
  const auto t0 = std::chrono::steady_clock::now();
  const auto limit = std::chrono::duration<double, std::milli>(std::max(0.0, ms));
  std::size_t k = 0;
  for (;;) {
    for (int i = 0; i < 64; ++i) {
      if (!step()) return k;
      ++k;
    }
    if (std::chrono::steady_clock::now() - t0 >= limit) return k;
  }
}

inline auto AnytimeGrouper::require_near(std::vector<Line>& lines, int width, int height, const char* what) -> void {
  const double reach = 4.0 * double(std::max(width, height)) + 16;
  for (auto& l : lines) {
    gestalt::detail::require(
        l.p[0].allFinite() && l.p[1].allFinite() && l.p[0].cwiseAbs().maxCoeff() <= reach && l.p[1].cwiseAbs().maxCoeff() <= reach, what);
    if (l.significance <= 0) l.significance = l.length();
  }
}

inline auto AnytimeGrouper::validate() const -> void {
  const auto& p = params;
  gestalt::detail::require(p.rank_share > 0 && std::isfinite(p.rank_share), "GroupingParams::rank_share must be > 0");
  gestalt::detail::require(p.max_width == 0 || p.max_width >= 16, "GroupingParams::max_width must be 0 (no limit) or >= 16");
  gestalt::detail::require(p.max_closure_lines >= 3, "GroupingParams::max_closure_lines must be >= 3");
  gestalt::detail::require(p.min_rim_sides >= 0 && p.min_rim_sides <= 2, "GroupingParams::min_rim_sides must be 0, 1 or 2");
  gestalt::detail::require(p.agreement_weight >= 0 && std::isfinite(p.agreement_weight), "GroupingParams::agreement_weight must be >= 0");
  gestalt::detail::require(p.area_weight >= 0 && std::isfinite(p.area_weight), "GroupingParams::area_weight must be >= 0");
  gestalt::detail::require(p.min_relative_significance >= 0 && p.min_relative_significance <= 1,
                           "GroupingParams::min_relative_significance must be in [0, 1]");
  gestalt::detail::require(p.shared_border_overlap >= 0 && p.shared_border_overlap <= 1, "GroupingParams::shared_border_overlap must be in [0, 1]");
  gestalt::detail::require(p.max_shape_containment >= 0 && p.max_shape_containment <= 1, "GroupingParams::max_shape_containment must be in [0, 1]");
  gestalt::detail::require(p.attention_sigma_share > 0, "GroupingParams::attention_sigma_share must be > 0");
  // The rest by range: pixels and pixel counts >= 0 (or >= 1 where zero would stop the
  // grouping), angles within [0, π], shares and support fractions within [0, 1].
  using gestalt::detail::require_in;
  constexpr double inf = std::numeric_limits<double>::infinity(), pi = 3.14159265358979323846;
  require_in(p.min_chain_pixels, 2, inf, "GroupingParams::min_chain_pixels");
  require_in(p.touch_distance, 0, inf, "GroupingParams::touch_distance");
  require_in(p.search_band, 0, 64, "GroupingParams::search_band");
  require_in(p.pixels_per_ms, 1e-9, inf, "GroupingParams::pixels_per_ms");
  require_in(p.collinear_angle, 0, pi, "GroupingParams::collinear_angle");
  require_in(p.collinear_offset, 0, inf, "GroupingParams::collinear_offset");
  require_in(p.l_min_angle, 0, pi, "GroupingParams::l_min_angle");
  require_in(p.max_gap_share, 0, inf, "GroupingParams::max_gap_share");
  require_in(p.max_shape_overlap, 0, 1, "GroupingParams::max_shape_overlap");
  require_in(p.min_sphere_share, 0, 1, "GroupingParams::min_sphere_share");
  require_in(p.parallel_angle, 0, pi, "GroupingParams::parallel_angle");
  require_in(p.min_closure_area, 0, inf, "GroupingParams::min_closure_area");
  require_in(p.min_closure_coverage, 0, 1, "GroupingParams::min_closure_coverage");
  require_in(p.corner_tolerance, 0, inf, "GroupingParams::corner_tolerance");
  require_in(p.two_face_weight, 0, inf, "GroupingParams::two_face_weight");
  require_in(p.third_face_tolerance, 0, inf, "GroupingParams::third_face_tolerance");
  require_in(p.arc_junction_angle, 0, pi, "GroupingParams::arc_junction_angle");
  require_in(p.min_ellipse_support, 0, 1, "GroupingParams::min_ellipse_support");
  require_in(p.min_ellipse_axis, 0, inf, "GroupingParams::min_ellipse_axis");
  require_in(p.min_rim_support, 0, 1, "GroupingParams::min_rim_support");
  require_in(p.min_rim_edge_support, 0, 1, "GroupingParams::min_rim_edge_support");
  require_in(p.min_rim_contrast, 0, inf, "GroupingParams::min_rim_contrast");
  require_in(p.cut_corner_share, 0, 1, "GroupingParams::cut_corner_share");
  require_in(p.min_run_turn, 0, 2 * pi, "GroupingParams::min_run_turn");
  require_in(p.vertex_line_angle, 0, pi, "GroupingParams::vertex_line_angle");
  require_in(p.sphere_min_axis_ratio, 0, 1, "GroupingParams::sphere_min_axis_ratio");
  require_in(p.sphere_min_support, 0, 1, "GroupingParams::sphere_min_support");
  if (p.attention)
    gestalt::detail::require(std::isfinite(p.attention->x) && std::isfinite(p.attention->y) && p.attention->width >= 0 && p.attention->height >= 0,
                             "GroupingParams::attention: ROI must be finite with width, height >= 0");
  if (p.rim_depth) {
    const auto& D = *p.rim_depth;
    gestalt::detail::require(std::isfinite(D.camera_height) && D.camera_height > 0, "GroupingParams::rim_depth: camera_height must be > 0 metres");
    gestalt::detail::require(D.height.width() == D.outline.width() && D.height.height() == D.outline.height(),
                             "GroupingParams::rim_depth: height and outline images must have the same size");
    gestalt::detail::require(std::isfinite(D.min_height_m) && D.min_height_m > 0 && std::isfinite(D.max_spread_m) && D.max_spread_m >= 0 &&
                                 D.min_side_support >= 0 && D.min_side_support <= 1 && D.max_side_inset >= 0 && D.max_side_inset <= 1,
                             "GroupingParams::rim_depth: need min_height_m > 0, max_spread_m >= 0, min_side_support and max_side_inset in [0, 1]");
  }
  if (p.upright) {
    p.upright->K.validate();
    gestalt::detail::require(p.upright->up.allFinite() && p.upright->up.norm() > 0, "GroupingParams::upright: up must be a non-zero finite vector");
    gestalt::detail::require(p.upright_tolerance > 0 && std::isfinite(p.upright_tolerance), "GroupingParams::upright_tolerance must be > 0");
  }
  if (!p.support_region.empty()) {
    for (const Vec2& q : p.support_region) gestalt::detail::require(q.allFinite(), "GroupingParams::support_region: points must be finite");
    const auto hull = detail::convex_hull(p.support_region);
    gestalt::detail::require(hull.size() >= 3 && std::abs(detail::polygon_area(hull)) > 0,
                             "GroupingParams::support_region: needs at least three points not on one line (or none)");
    gestalt::detail::require(p.support_margin >= 0 && std::isfinite(p.support_margin), "GroupingParams::support_margin must be >= 0");
  }
}

template <class Pixel>
auto AnytimeGrouper::scaled(const Image<Pixel>& in, Image<Pixel>& small) -> const Image<Pixel>* {
  if (params.max_width <= 0 || in.width() <= params.max_width) return &in;
  const int f = (in.width() + params.max_width - 1) / params.max_width;
  downsample(in, f, small);
  scale_ = f;
  return &small;
}

inline auto AnytimeGrouper::from_edges() -> void {
  if (!past_deadline()) chains_ = link_edge_chains(edges_, params.min_chain_pixels);
  if (!past_deadline()) {
    Segments S = segment_chains(chains_, params.segments);
    lines_ = std::move(S.lines);
    arcs_ = std::move(S.arcs);
  }
  lines_.insert(lines_.end(), extra_lines_.begin(), extra_lines_.end());
  extra_lines_.clear();
  init();
}

inline auto AnytimeGrouper::downsample(const Image<Rgb8>& in, int f, Image<Rgb8>& out) -> void {
  const int w = in.width() / f, h = in.height() / f;
  out.resize(std::max(w, 1), std::max(h, 1));
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      int r = 0, g = 0, b = 0;
      for (int y = 0; y < f; ++y)
        for (int x = 0; x < f; ++x) {
          const Rgb8 c = in(u * f + x, v * f + y);
          r += c.r, g += c.g, b += c.b;
        }
      const int n = f * f;
      out(u, v) = Rgb8{std::uint8_t(r / n), std::uint8_t(g / n), std::uint8_t(b / n)};
    }
}

inline auto AnytimeGrouper::downsample(const Image<float>& in, int f, Image<float>& out) -> void {
  const int w = in.width() / f, h = in.height() / f;
  out.resize(std::max(w, 1), std::max(h, 1), 0.f);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      float s = 0;
      for (int y = 0; y < f; ++y)
        for (int x = 0; x < f; ++x) s += in(u * f + x, v * f + y);
      out(u, v) = s / float(f * f);
    }
}

inline auto AnytimeGrouper::weighted(double sig, const Vec2& at) const -> double {
  if (!params.attention) return sig;
  const Vec2 c = (params.attention->centre().array() + 0.5) / scale_ - 0.5;
  const double s = params.attention_sigma_share * W_;
  return sig * std::exp(-(at - c).squaredNorm() / (2 * s * s));
}

inline auto AnytimeGrouper::init() -> void {
  head_.resize(W_, H_, -1);
  rng_.seed(params.seed);
  parent_.assign(lines_.size(), -1);
  outward_.clear();
  for (const Line& l : lines_) outward_.insert(outward_.end(), {l.outward(0), l.outward(1)});
  line_junctions_.assign(lines_.size() * 2, {});
  end_rep_.resize(lines_.size() * 2);
  end_members_.assign(lines_.size() * 2, {});
  for (int n = 0; n < int(end_rep_.size()); ++n) end_rep_[std::size_t(n)] = n, end_members_[std::size_t(n)] = {n};
  for (int i = 0; i < int(lines_.size()); ++i) draw_body(i);
  for (int i = 0; i < int(lines_.size()); ++i) {
    const Line& l = lines_[std::size_t(i)];
    Searchable s{0, i, weighted(l.significance, 0.5 * (l.p[0] + l.p[1])), {}};
    for (int e = 0; e < 2; ++e) {
      const Vec2 out = l.outward(e), nrm(-out.y(), out.x());
      s.sls.push_back(add_sl(i, 0, e, 0, l.p[e], out));
      s.sls.push_back(add_sl(i, 0, e, 1, l.p[e], nrm));
      s.sls.push_back(add_sl(i, 0, e, 1, l.p[e], -nrm));
    }
    add_searchable(std::move(s));
  }
  // Lines whose ends touch (consecutive pieces of a chain, or chains broken at a branching
  // pixel) meet there already: their search lines start back to back and would never cross.
  {
    const double r = params.touch_distance;
    // (cell, 2 * line + end), sorted: a cell's ends in the order of their index.
    std::vector<std::pair<std::int64_t, int>> grid;
    const double cell = std::max(1.0, 2 * r);
    // Line ends lie within four image sizes of the image (require_near), so cells fit 32 bits.
    auto key = [](std::int64_t x, std::int64_t y) { return x * (std::int64_t(1) << 32) + y; };
    auto cell_of = [&](const Vec2& q) { return std::make_pair(std::int64_t(std::floor(q.x() / cell)), std::int64_t(std::floor(q.y() / cell))); };
    const int n = int(lines_.size());
    grid.reserve(std::size_t(2 * n));
    for (int i = 0; i < n; ++i)
      for (int e = 0; e < 2; ++e) {
        const auto c = cell_of(lines_[std::size_t(i)].p[e]);
        grid.emplace_back(key(c.first, c.second), 2 * i + e);
      }
    std::sort(grid.begin(), grid.end());
    for (int i = 0; i < n; ++i)
      for (int e = 0; e < 2; ++e) {
        const Vec2 q = lines_[std::size_t(i)].p[e];
        const auto k = cell_of(q);
        for (int dx = -1; dx <= 1; ++dx)
          for (int dy = -1; dy <= 1; ++dy) {
            const std::int64_t c = key(k.first + dx, k.second + dy);
            auto it = std::lower_bound(grid.begin(), grid.end(), std::make_pair(c, std::numeric_limits<int>::min()));
            for (; it != grid.end() && it->first == c; ++it) {
              const int o = it->second;
              const int j = o / 2, f = o % 2;
              if (j <= i || (lines_[std::size_t(j)].p[f] - q).norm() > r) continue;
              if (!collinearity(i, e, j, f)) l_junction(i, e, j, f);
            }
          }
      }
  }
  arc_sets_ = gestalt::detail::DisjointSets(arcs_.size(), std::vector<double>(arcs_.size(), 1.0));
  for (int i = 0; i < int(arcs_.size()); ++i) {
    const Arc& a = arcs_[std::size_t(i)];
    Searchable s{1, i, weighted(a.significance, a.point(0.5)), {}};
    for (int e = 0; e < 2; ++e) s.sls.push_back(add_sl(i, 1, e, 0, a.end_point(e), a.outward(e)));
    add_searchable(std::move(s));
  }
  for (int i = 0; i < int(arcs_.size()); ++i)
    if (std::abs(arcs_[std::size_t(i)].sweep) >= 0.8 * M_PI) try_ellipse({i});
  for (int c = 0; c < int(chains_.size()); ++c) chain_convex_runs(c);
  // Consecutive arcs of one chain that curve the same way are joined already (an arc junction
  // without gap): group them at once rather than waiting for their search lines to meet.
  for (int i = 0; i + 1 < int(arcs_.size()); ++i) {
    const Arc& A = arcs_[std::size_t(i)];
    const Arc& B = arcs_[std::size_t(i + 1)];
    if (A.chain == B.chain && (A.sweep > 0) == (B.sweep > 0) && B.first - A.last <= 2 * params.segments.min_line_pixels) arc_junction(i, 1, i + 1, 0);
  }
}

inline auto AnytimeGrouper::add_sl(int owner, int kind, int end, int normal, const Vec2& origin, const Vec2& dir) -> int {
  SearchLine s;
  s.owner = owner;
  s.owner_kind = std::uint8_t(kind);
  s.end = std::uint8_t(end);
  s.normal = std::uint8_t(normal);
  s.origin = origin;
  s.dir = dir;
  s.last = Eigen::Vector2i(int(gestalt::detail::lround_inline(origin.x())), int(gestalt::detail::lround_inline(origin.y())));
  sls_.push_back(s);
  recent_hits_.emplace_back();
  recent_hits_.back().fill(-1);
  recent_next_.push_back(0);
  return int(sls_.size()) - 1;
}

inline auto AnytimeGrouper::add_searchable(Searchable s) -> void {
  const double sig = s.sig;
  searchables_.push_back(std::move(s));
  const int id = int(searchables_.size()) - 1;
  auto it = std::lower_bound(active_.begin(), active_.end(), sig, [&](int a, double v) { return searchables_[std::size_t(a)].sig > v; });
  active_.insert(it, id);
}

inline auto AnytimeGrouper::draw_body(int li) -> void {
  const Line& l = lines_[std::size_t(li)];
  const int n = int(std::ceil(l.length())) + 1;
  Eigen::Vector2i prev(-1, -1);
  for (int k = 0; k <= n; ++k) {
    const Vec2 q = l.p[0] + (l.p[1] - l.p[0]) * (double(k) / n);
    const Eigen::Vector2i px(int(gestalt::detail::lround_inline(q.x())), int(gestalt::detail::lround_inline(q.y())));
    if (px == prev || !head_.contains(px.x(), px.y())) continue;
    if (prev.x() >= 0 && px.x() != prev.x() && px.y() != prev.y() && head_.contains(px.x(), prev.y())) push_vote(px.x(), prev.y(), -1 - li);
    push_vote(px.x(), px.y(), -1 - li);
    prev = px;
  }
}

inline auto AnytimeGrouper::step() -> bool {
  while (!active_.empty()) {
    const double mean = std::max(1.0, params.rank_share * double(active_.size()));
    std::size_t r = std::size_t(gestalt::detail::exponential(rng_, 1.0 / mean));
    if (r >= active_.size()) r %= active_.size();
    const int id = active_[r];
    bool grew = false;
    // Index afresh each time: growing may add searchables (ellipses) and reallocate.
    for (std::size_t q = 0; q < searchables_[std::size_t(id)].sls.size(); ++q) grew |= grow(searchables_[std::size_t(id)].sls[q]);
    if (grew) {
      ++steps_;
      return true;
    }
    active_.erase(std::find(active_.begin(), active_.end(), id));
  }
  return false;
}

inline auto AnytimeGrouper::grow(int s) -> bool {
  SearchLine& L = sls_[std::size_t(s)];
  if (L.done) return false;
  const Vec2 q = L.origin + L.dir * double(L.length + 1);
  const Eigen::Vector2i px(int(gestalt::detail::lround_inline(q.x())), int(gestalt::detail::lround_inline(q.y())));
  if (!head_.contains(px.x(), px.y())) {
    L.done = true;
    return false;
  }
  ++L.length;
  if (px == L.last) return true;
  const Eigen::Vector2i prev = L.last;
  L.last = px;
  if (px.x() != prev.x() && px.y() != prev.y() && head_.contains(px.x(), prev.y()))
    visit(s, px.x(), prev.y());  // 4-connected: never slip through a diagonal
  visit(s, px.x(), px.y());
  return true;
}

inline auto AnytimeGrouper::visit(int s, int u, int v) -> void {
  const SearchLine& L = sls_[std::size_t(s)];
  const int w = L.normal ? std::max(0, params.search_band - 1) : params.search_band;
  const bool horizontal = std::abs(L.dir.x()) >= std::abs(L.dir.y());
  const std::uint8_t kind = L.owner_kind;  // hit() may add search lines: no references into sls_ past here
  for (int k = -w; k <= w; ++k) {
    const int x = horizontal ? u : u + k, y = horizontal ? v + k : v;
    if (!head_.contains(x, y)) continue;
    for (std::int32_t q = head_(x, y); q >= 0; q = votes_[std::size_t(q)].next) {
      const std::int32_t other = votes_[std::size_t(q)].id;
      // A line meeting a line, or an arc an arc, depends on the two search lines alone, not
      // on where they meet, and a repeat changes nothing (the junction is known, or was
      // refused): one search line runs along another's votes for many pixels, so its last
      // few partners are skipped.
      if (other >= 0 && kind != 2 && sls_[std::size_t(other)].owner_kind == kind) {
        auto& recent = recent_hits_[std::size_t(s)];
        if (std::find(recent.begin(), recent.end(), other) != recent.end()) continue;
        recent[std::size_t(recent_next_[std::size_t(s)]++ % recent.size())] = other;
      }
      hit(s, other, Vec2(x, y));
    }
  }
  push_vote(u, v, s);
}

}  // namespace gestalt::grouping2d
