#pragma once
/// \file segments.hpp
/// Primitive level of the 2D grouping: splitting edge chains into straight lines and circular
/// arcs by the recursive significance criterion of Rosin & West (1995). A piece of chain is kept
/// whole when its significance — length over maximum deviation from the model — is at least that
/// of the best of its two halves (split at the point of maximum deviation); otherwise the halves
/// replace it. Lines come first; consecutive lines of one chain are then replaced by a circular
/// arc where the arc is the more significant description.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Dense>

#include "gestalt/grouping2d/edge_chains.hpp"

namespace gestalt::grouping2d {

/// An image point or direction, in pixels (u right, v down).
using Vec2 = Eigen::Vector2d;

/// A straight image line. p[0] and p[1] are its end points (pixels); chain / first / last name
/// the chain pixels it explains. significance is its length in pixels (the ranking value of
/// the anytime grouping); straightness is the Rosin & West ratio length / max deviation.
struct Line {
  Vec2 p[2];                ///< end points, pixels
  double significance = 0;  ///< its length in pixels: the grouping's ranking value
  double straightness = 0;  ///< Rosin & West: length / largest deviation of its pixels
  int chain = -1;           ///< the edge chain it explains (−1: given, not fitted)
  int first = 0;            ///< the first chain pixel it explains
  int last = 0;             ///< the last chain pixel it explains
  /// Distance between the end points, pixels.
  double length() const { return (p[1] - p[0]).norm(); }
  /// Unit direction from p[0] to p[1].
  Vec2 direction() const {
    const Vec2 d = p[1] - p[0];
    const double n = d.norm();
    return n > 0 ? Vec2(d / n) : Vec2(1, 0);
  }
  /// Unit direction pointing out of the line at end e (0 or 1).
  Vec2 outward(int e) const { return e == 0 ? Vec2(-direction()) : direction(); }
};

/// A circular arc through chain pixels first..last: centre, radius (pixels), start angle and
/// signed sweep (radians, positive = counter-clockwise in image coordinates with v down,
/// i.e. increasing atan2(v, u)). significance is the arc length in pixels.
struct Arc {
  Vec2 centre{0, 0};         ///< pixels
  double radius = 0;         ///< pixels
  double start_angle = 0;    ///< radians, atan2(v, u) about the centre
  double sweep = 0;          ///< signed radians from start_angle (positive: increasing angle)
  double significance = 0;   ///< its length in pixels
  double fit_deviation = 0;  ///< max radial deviation of its pixels (pixels)
  int chain = -1;            ///< the edge chain it explains
  int first = 0;             ///< the first chain pixel it explains
  int last = 0;              ///< the last chain pixel it explains
  /// The point at t in [0, 1] along the arc.
  Vec2 point(double t) const {
    const double a = start_angle + t * sweep;
    return centre + radius * Vec2(std::cos(a), std::sin(a));
  }
  /// End e (0: start, 1: end).
  Vec2 end_point(int e) const { return point(e == 0 ? 0.0 : 1.0); }
  /// Unit tangent pointing out of the arc at end e.
  Vec2 outward(int e) const {
    const double a = start_angle + (e == 0 ? 0.0 : sweep);
    const Vec2 t(-std::sin(a), std::cos(a));  // d/da of the point
    const double s = sweep >= 0 ? 1.0 : -1.0;
    return e == 0 ? Vec2(-s * t) : Vec2(s * t);
  }
  double length() const { return std::abs(sweep) * radius; }  ///< arc length, pixels
};

/// Parameters of the line and arc segmentation.
struct SegmentParams {
  int min_line_pixels = 6;          ///< chain pieces shorter than this are not split further
  double min_line_length = 8;       ///< lines shorter than this (pixels) are dropped
  double deviation_floor = 1.0;     ///< deviations below this count as this (pixel quantisation)
  double min_arc_sweep = 0.3;       ///< arcs sweeping less (radians) stay lines
  double min_arc_radius = 4;        ///< pixels
  double max_arc_radius = 2000;     ///< pixels; flatter arcs are lines
  double max_arc_deviation = 2.5;   ///< pixels
};

/// Lines and arcs of a set of chains.
struct Segments {
  std::vector<Line> lines;  ///< the lines
  std::vector<Arc> arcs;    ///< the arcs
};

namespace detail {

/// Max perpendicular distance of chain pixels a+1..b-1 from the chord a-b, and its index.
inline std::pair<double, int> max_chord_deviation(const std::vector<Eigen::Vector2i>& P, int a, int b) {
  const Vec2 pa = P[std::size_t(a)].cast<double>(), pb = P[std::size_t(b)].cast<double>();
  Vec2 d = pb - pa;
  const double L = d.norm();
  double best = -1;
  int at = (a + b) / 2;
  for (int i = a + 1; i < b; ++i) {
    const Vec2 q = P[std::size_t(i)].cast<double>() - pa;
    const double dev = L > 0 ? std::abs(d.x() * q.y() - d.y() * q.x()) / L : q.norm();
    if (dev > best) {
      best = dev;
      at = i;
    }
  }
  return {std::max(best, 0.0), at};
}

struct Piece {
  int a, b;
  double sig;
};

/// Rosin & West recursion for lines on chain pixels [a, b]; appends the chosen pieces.
inline double split_lines(const std::vector<Eigen::Vector2i>& P, int a, int b, const SegmentParams& p,
                          std::vector<Piece>& out, int depth = 0) {
  const auto [dev, k] = max_chord_deviation(P, a, b);
  const double L = (P[std::size_t(b)] - P[std::size_t(a)]).cast<double>().norm();
  const double sig = L / std::max(dev, p.deviation_floor);
  if (b - a + 1 < 2 * p.min_line_pixels || dev <= p.deviation_floor || depth > 64 || k <= a || k >= b) {
    out.push_back({a, b, sig});
    return sig;
  }
  std::vector<Piece> left, right;
  const double sl = split_lines(P, a, k, p, left, depth + 1);
  const double sr = split_lines(P, k, b, p, right, depth + 1);
  if (std::max(sl, sr) > sig) {
    out.insert(out.end(), left.begin(), left.end());
    out.insert(out.end(), right.begin(), right.end());
    return std::max(sl, sr);
  }
  out.push_back({a, b, sig});
  return sig;
}

/// Algebraic (Kasa) circle fit of chain pixels [a, b]; false when degenerate.
inline bool fit_circle(const std::vector<Eigen::Vector2i>& P, int a, int b, Vec2& c, double& r) {
  const int n = b - a + 1;
  if (n < 3) return false;
  Vec2 mean(0, 0);
  for (int i = a; i <= b; ++i) mean += P[std::size_t(i)].cast<double>();
  mean /= n;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (int i = a; i <= b; ++i) {
    const Vec2 q = P[std::size_t(i)].cast<double>() - mean;
    const Eigen::Vector3d row(q.x(), q.y(), 1.0);
    A += row * row.transpose();
    rhs += row * q.squaredNorm();
  }
  const Eigen::Vector3d s = A.ldlt().solve(rhs);  // x² + y² = 2cx x + 2cy y + k
  if (!s.allFinite()) return false;
  const Vec2 cc(s(0) / 2, s(1) / 2);
  const double r2 = s(2) + cc.squaredNorm();
  if (!(r2 > 0)) return false;
  c = cc + mean;
  r = std::sqrt(r2);
  return std::isfinite(r);
}

/// Signed sweep of chain pixels [a, b] around centre c (unwrapped).
inline double sweep_of(const std::vector<Eigen::Vector2i>& P, int a, int b, const Vec2& c, double& start) {
  const Vec2 q0 = P[std::size_t(a)].cast<double>() - c;
  start = std::atan2(q0.y(), q0.x());
  double prev = start, total = 0;
  for (int i = a + 1; i <= b; ++i) {
    const Vec2 q = P[std::size_t(i)].cast<double>() - c;
    const double ang = std::atan2(q.y(), q.x());
    double d = ang - prev;
    while (d > M_PI) d -= 2 * M_PI;
    while (d < -M_PI) d += 2 * M_PI;
    total += d;
    prev = ang;
  }
  return total;
}

struct ArcChoice {
  int i, j;  // line range [i, j] in the chain's line list; i == j and !arc → a line
  bool arc;
  Arc a;
  double sig;
};

/// Rosin & West recursion for arcs on a chain's lines [i, j] (by index into pieces).
inline double split_arcs(const std::vector<Eigen::Vector2i>& P, const std::vector<Piece>& L, int i, int j,
                         const SegmentParams& p, std::vector<ArcChoice>& out) {
  if (i == j) {
    out.push_back({i, j, false, {}, L[std::size_t(i)].sig});
    return L[std::size_t(i)].sig;
  }
  const int a = L[std::size_t(i)].a, b = L[std::size_t(j)].b;
  Vec2 c;
  double r = 0, sig = -1;
  Arc arc;
  int worst_piece = (i + j) / 2;
  if (j - i + 1 >= 2 && fit_circle(P, a, b, c, r)) {
    double dev = 0;
    int at = a;
    for (int k = a; k <= b; ++k) {
      const double e = std::abs((P[std::size_t(k)].cast<double>() - c).norm() - r);
      if (e > dev) {
        dev = e;
        at = k;
      }
    }
    double start = 0;
    const double sw = sweep_of(P, a, b, c, start);
    if (r >= p.min_arc_radius && r <= p.max_arc_radius && std::abs(sw) >= p.min_arc_sweep && std::abs(sw) < 2 * M_PI + 0.5 &&
        dev <= p.max_arc_deviation) {
      arc.centre = c;
      arc.radius = r;
      arc.start_angle = start;
      arc.sweep = sw;
      arc.fit_deviation = dev;
      arc.first = a;
      arc.last = b;
      arc.significance = std::abs(sw) * r;
      sig = arc.significance / std::max(dev, p.deviation_floor);
    }
    for (int m = i; m <= j; ++m)
      if (at >= L[std::size_t(m)].a && at <= L[std::size_t(m)].b) worst_piece = m;
  }
  // Split between pieces at the break nearest the worst pixel (never an empty side).
  int split = std::clamp(worst_piece, i, j - 1);
  std::vector<ArcChoice> left, right;
  const double sl = split_arcs(P, L, i, split, p, left);
  const double sr = split_arcs(P, L, split + 1, j, p, right);
  if (sig > std::max(sl, sr)) {
    out.push_back({i, j, true, arc, sig});
    return sig;
  }
  out.insert(out.end(), left.begin(), left.end());
  out.insert(out.end(), right.begin(), right.end());
  return std::max(sl, sr);
}

}  // namespace detail

/// Splits every chain into lines and arcs (Rosin & West); see the file comment.
inline Segments segment_chains(const std::vector<EdgeChain>& chains, const SegmentParams& p = {}) {
  Segments S;
  std::vector<detail::Piece> pieces;
  std::vector<detail::ArcChoice> choice;
  // split_arcs takes an arc only with min_arc_sweep <= |sweep| < 2π + 0.5.
  const bool arcs_possible = p.min_arc_sweep < 2 * M_PI + 0.5;
  for (int ci = 0; ci < int(chains.size()); ++ci) {
    const auto& P = chains[std::size_t(ci)].points;
    const int n = int(P.size());
    if (n < 2) continue;
    pieces.clear();
    if (chains[std::size_t(ci)].closed) {
      // A loop has no chord: cut it at the pixel farthest from its start.
      int far = 0;
      double best = -1;
      for (int i = 0; i < n; ++i) {
        const double d = (P[std::size_t(i)] - P[0]).cast<double>().squaredNorm();
        if (d > best) {
          best = d;
          far = i;
        }
      }
      if (far <= 0 || far >= n - 1) far = n / 2;
      detail::split_lines(P, 0, far, p, pieces);
      detail::split_lines(P, far, n - 1, p, pieces);
    } else {
      detail::split_lines(P, 0, n - 1, p, pieces);
    }
    choice.clear();
    if (arcs_possible) {
      detail::split_arcs(P, pieces, 0, int(pieces.size()) - 1, p, choice);
    } else {
      // No sweep can pass (e.g. contours as polylines): what split_arcs would return, each
      // piece a line, without its circle fits.
      for (int i = 0; i < int(pieces.size()); ++i) choice.push_back({i, i, false, {}, pieces[std::size_t(i)].sig});
    }
    for (const auto& ch : choice) {
      if (ch.arc) {
        Arc a = ch.a;
        a.chain = ci;
        S.arcs.push_back(a);
        continue;
      }
      const auto& pc = pieces[std::size_t(ch.i)];
      Line l;
      l.p[0] = P[std::size_t(pc.a)].cast<double>();
      l.p[1] = P[std::size_t(pc.b)].cast<double>();
      if (l.length() < p.min_line_length) continue;
      l.significance = l.length();
      l.straightness = pc.sig;
      l.chain = ci;
      l.first = pc.a;
      l.last = pc.b;
      S.lines.push_back(l);
    }
  }
  return S;
}

}  // namespace gestalt::grouping2d
