#pragma once
/// \file closures.hpp
/// AnytimeGrouper, part of its definition (included by grouping2d/grouper.hpp, not on its own).
/// Closures: convex contours found by Dijkstra on the line/junction graph with consistent turning.
#include "gestalt/grouping2d/grouper.hpp"

namespace gestalt::grouping2d {

inline auto AnytimeGrouper::find_closure(int jid, int sense) -> void {
  const Junction J = junctions_[std::size_t(jid)];
  // Path: enter b at eb, ..., end by entering a at 1 - ea; junction J closes it. The search
  // carries the accumulated turning: a convex contour turns once around (2π) with one sign.
  const int start = 2 * J.b + J.eb, target = 2 * J.a + (1 - J.ea);
  // The search's per-node state lives in closure_search_, reused across calls: a node's entries
  // count only when its stamp is this search's (a node never reached is at infinite distance).
  auto& X = closure_search_;
  const std::size_t N = 2 * lines_.size();
  if (X.stamp.size() < N) {
    X.dist.resize(N);
    X.turned.resize(N);
    X.prev.resize(N);
    X.depth.resize(N);
    X.stamp.resize(N, 0);
  }
  if (++X.search == 0) {  // the stamps wrapped around: start them afresh
    std::fill(X.stamp.begin(), X.stamp.end(), 0u);
    X.search = 1;
  }
  const auto dist = [&](int n) { return X.stamp[std::size_t(n)] == X.search ? X.dist[std::size_t(n)] : std::numeric_limits<double>::infinity(); };
  using Item = std::pair<double, int>;
  auto& pq = X.queue;  // a min-heap, as std::priority_queue<Item, std::vector<Item>, std::greater<Item>> keeps it
  pq.clear();
  const auto later = std::greater<Item>();
  X.stamp[std::size_t(start)] = X.search;
  X.dist[std::size_t(start)] = 0;
  X.prev[std::size_t(start)] = {-1, -1};
  X.depth[std::size_t(start)] = 1;
  X.turned[std::size_t(start)] = turning_angle(J.a, J.ea, J.b, J.eb);
  pq.push_back({0, start});
  bool found = false;
  const double full = 2 * M_PI;
  while (!pq.empty()) {
    std::pop_heap(pq.begin(), pq.end(), later);
    const auto [d, node] = pq.back();
    pq.pop_back();
    if (d > dist(node)) continue;
    if (node == target) {
      found = std::abs(std::abs(X.turned[std::size_t(node)]) - full) < 0.6;
      break;
    }
    if (X.depth[std::size_t(node)] >= params.max_closure_lines) continue;
    const int line = node / 2, exit_end = 1 - node % 2;
    const int exit_rep = end_rep_[std::size_t(2 * line + exit_end)];
    for (int k : line_junctions_[std::size_t(exit_rep)]) {
      if (k == jid) continue;
      const Junction& K = junctions_[std::size_t(k)];
      int other;
      int turn;
      if (end_rep_[std::size_t(2 * K.a + K.ea)] == exit_rep) {
        other = 2 * K.b + K.eb;
        turn = K.turn;
      } else {
        other = 2 * K.a + K.ea;
        turn = -K.turn;
      }
      if (turn != 0 && turn != sense) continue;
      // Go on along the line the junction names, or along any half of it sharing that end.
      for (int next : end_members_[std::size_t(end_rep_[std::size_t(other)])]) {
        if (next / 2 == line) continue;
        if (next / 2 == J.b && next != start) continue;
        const double tr = X.turned[std::size_t(node)] + turning_angle(line, exit_end, next / 2, next % 2);
        if (tr * sense < -0.3 || std::abs(tr) > full + 0.4) continue;  // turned back, or more than once around
        const double nd = d + K.gap + 1;
        if (nd < dist(next)) {
          X.stamp[std::size_t(next)] = X.search;
          X.dist[std::size_t(next)] = nd;
          X.prev[std::size_t(next)] = {node, k};
          X.depth[std::size_t(next)] = X.depth[std::size_t(node)] + 1;
          X.turned[std::size_t(next)] = tr;
          pq.push_back({nd, next});
          std::push_heap(pq.begin(), pq.end(), later);
        }
      }
    }
  }
  if (!found) return;
  Closure c;
  std::vector<int> nodes, juncs;
  for (int n = target;;) {
    nodes.push_back(n);
    if (n == start) break;
    const auto pr = X.prev[std::size_t(n)];
    juncs.push_back(pr.second);
    n = pr.first;
  }
  std::reverse(nodes.begin(), nodes.end());
  std::reverse(juncs.begin(), juncs.end());
  juncs.push_back(jid);
  std::set<int> roots;
  for (int n : nodes) {
    if (!roots.insert(root(n / 2)).second) return;  // a line used twice
    c.lines.push_back(n / 2);
    c.entry.push_back(n % 2);
  }
  c.junctions = juncs;
  // Polygon: L-junction corners; collinearities contribute no corner.
  double len = 0, gap = 0;
  for (int l : c.lines) len += lines_[std::size_t(l)].length();
  for (int k : c.junctions) {
    const Junction& K = junctions_[std::size_t(k)];
    gap += K.gap;
    if (K.kind == Junction::Kind::l_junction) c.polygon.push_back(K.point);
  }
  if (c.polygon.size() < 3) return;
  // Convex and turning once around.
  const auto& P = c.polygon;
  int sign = 0;
  double turning = 0;
  for (std::size_t i = 0, n = P.size(); i < n; ++i) {
    const Vec2 e0 = P[(i + 1) % n] - P[i], e1 = P[(i + 2) % n] - P[(i + 1) % n];
    const double cr = detail::cross2(e0, e1);
    const int sg = cr > 0 ? 1 : -1;
    if (sign == 0) sign = sg;
    if (sg != sign) return;
    turning += std::atan2(cr, e0.dot(e1));
  }
  if (std::abs(std::abs(turning) - 2 * M_PI) > 0.5) return;
  if (std::abs(detail::polygon_area(P)) < params.min_closure_area) return;
  if (len / (len + gap) < params.min_closure_coverage) return;
  std::vector<int> key(c.lines);
  std::sort(key.begin(), key.end());
  if (!closure_keys_.insert(key).second) return;
  c.significance = len * len / (len + gap);
  closures_.push_back(std::move(c));
  on_closure(int(closures_.size()) - 1);
}

}  // namespace gestalt::grouping2d
