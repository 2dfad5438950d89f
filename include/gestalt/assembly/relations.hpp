#pragma once
/// \file relations.hpp
/// The fifteen assembly relations between surfaces that are not 3D neighbours (Richtsfeld's
/// thesis §4.7.2, Eq. 4.12), and a gap occlusion relation of ours, as functors like the
/// structural ones:
///   static constexpr const char* name;  static constexpr unsigned needs;
///   double operator()(const AssemblyContext&, const AssemblyPair&) const;
/// composed in an AssemblyRelationSet, so that a user swaps or adds one the same way. Every
/// relation is symmetric in the two surfaces; value ranges are documented per functor.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gestalt/assembly/candidates.hpp"
#include "gestalt/assembly/contour_grouping.hpp"
#include "gestalt/assembly/contours.hpp"
#include "gestalt/assembly/detail/gap_samples.hpp"
#include "gestalt/core/rounding.hpp"
#include "gestalt/core/thread_pool.hpp"
#include "gestalt/structural/relation_set.hpp"
#include "gestalt/structural/relations.hpp"

namespace gestalt {

/// Per-surface normal statistics: the mean resultant length R of the pixel normals (1: all
/// alike; 1 − R is their circular variance).
struct AssemblyFeatures {
  /// R per surface, indexed like the SurfaceSet.
  std::vector<float> normal_resultant;
  /// Fills normal_resultant from the normal map's pixels of each surface (with a pool, the
  /// surfaces on its threads).
  void compute(const NormalMap& nm, const SurfaceSet& S, ThreadPool* pool = nullptr) {
    normal_resultant.assign(S.size(), 0.f);
    parallel_for(pool, S.size(), [&](std::size_t k) {
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      float n = 0;
      for (auto it = S.map.begin(k); it != S.map.end(k); ++it)
        if (nm.valid[*it]) {
          sum += nm.normals[*it];
          n += 1;
        }
      normal_resultant[k] = n > 0 ? sum.norm() / n : 0.f;
    });
  }
};

namespace assembly_relations::detail {
/// A collinearity between lines of the two surfaces, measured in 3D: the angle between the two
/// lines and the distance of the second line's joining end from the first line.
struct Collinearity3d {
  double angle = 0, distance = 0;
  int junction = -1;
  double cost() const { return angle + distance / 0.1; }  // radians + tenths of a metre
};
/// Support of a closure joining lines of the two surfaces: the share of its perimeter their
/// lines cover, the share of its area their pixels fill, and the share of its perimeter in gaps
/// between consecutive lines.
struct ClosureSupport {
  double line = 0, area = 0, gaps = 1;
};
/// The contour grouping's evidence, kept for the relations that share it: the best collinearity
/// (r_cs, r_oc) and the best closure (r_ls, r_as, r_gl) of the pair being evaluated, found once
/// per pair rather than once per relation, and the surfaces under each closure's area, counted
/// once per closure rather than once per pair it joins. One per frame.
struct EvidenceMemo {
  struct Key {
    std::int32_t a = -1, b = -1;
    std::uint32_t first = 0;
    bool operator==(const Key& o) const { return a == o.a && b == o.b && first == o.first; }
  };
  Key collinearity_of, closure_of;  ///< the pair each value below belongs to
  Collinearity3d collinearity;
  ClosureSupport closure;
  static Key key(const AssemblyPair& e) { return {e.a, e.b, e.first}; }
  /// Per closure id: its area samples (every second pixel of its box inside it), and how many of
  /// them fall on each surface, (surface, count) by surface; counted on first use.
  struct ClosureArea {
    bool counted = false;
    double inside = 0;
    std::vector<std::pair<std::int32_t, std::uint32_t>> surfaces;
    double on(std::int32_t k) const {
      const auto it = std::lower_bound(surfaces.begin(), surfaces.end(), std::make_pair(k, std::uint32_t(0)));
      return it != surfaces.end() && it->first == k ? double(it->second) : 0.0;
    }
  };
  std::vector<ClosureArea> closure_area;
  /// Closure areas counted beforehand (by count_closure_areas on another memo), read before
  /// closure_area: memos of pairs evaluated on different threads share them. Null: none.
  const std::vector<ClosureArea>* counted = nullptr;
};
}  // namespace assembly_relations::detail

/// Everything an assembly relation may read for one frame: what the structural relations see,
/// the contours (with kd-trees on request), the candidate pairs' nearest contour points and the one
/// contour grouping of the frame.
struct AssemblyContext {
  /// The structural relations' view of the frame (surfaces, normals, colour features).
  const RelationContext& base;
  /// Each surface's contour points (and a kd-tree over them on request).
  const SurfaceContours& contours;
  /// The candidate pairs with their nearest contour points.
  const AssemblyCandidates& candidates;
  /// The frame's one 2D grouping of patch contours (closures, collinear lines).
  const ContourGrouping& grouping;
  /// Per-surface normal statistics.
  const AssemblyFeatures& features;
  assembly_relations::detail::EvidenceMemo& evidence;  ///< shared evidence of this frame: a fresh memo per frame and thread
};

/// True when R is an assembly relation: name, needs and operator()(AssemblyContext, AssemblyPair).
template <class R>
using is_assembly_relation = is_relation_of<AssemblyContext, AssemblyPair, R>;

/// Static-asserts, with a message naming the members, that R is an assembly relation.
template <class R>
constexpr bool check_assembly_relation() {
  static_assert(is_assembly_relation<R>::value,
                "Assembly relation: needs `static constexpr const char* name`, `static constexpr unsigned needs` (features:: flags) and "
                "`double operator()(const AssemblyContext&, const AssemblyPair&) const`");
  return true;
}

/// The assembly relations R..., evaluated per candidate pair into a fixed-size vector.
template <class... R>
struct AssemblyRelationSet : BasicRelationSet<AssemblyContext, AssemblyPair, R...> {
  static_assert((check_assembly_relation<R>() && ...), "every member of an AssemblyRelationSet must be an assembly relation");
  /// The same set with More... appended: a user's own relations next to the built-in ones.
  template <class... More>
  using with = AssemblyRelationSet<R..., More...>;
};

namespace assembly_relations {

/// A structural relation that looks only at the two surfaces (not their border): the same
/// value for a candidate pair. r_co, r_rs, r_tr, r_ga, r_fo.
template <class R>
struct Similarity {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = R::name;
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = R::needs;
  /// The structural relation itself, evaluated on the two surfaces.
  R relation;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const {
    PatchGraph::Edge edge;
    edge.a = e.a;
    edge.b = e.b;
    return relation(c.base, edge);
  }
};

/// r_md: smallest 3D distance between the two contours. [0, max_distance], metres
struct MinDistance {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_md";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext&, const AssemblyPair& e) const { return e.min_distance; }
};

/// r_nm: angle between the surfaces' mean normals. [0, π]
struct NormalMean {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_nm";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const {
    const auto& P = c.base.surfaces.map.patches;
    const double d = P[std::size_t(e.a)].mean_normal.dot(P[std::size_t(e.b)].mean_normal);
    return std::acos(std::clamp(d, -1.0, 1.0));
  }
};

/// r_nv: difference of the circular variances (1 − mean resultant length) of the surfaces' normals. [0, 1]
struct NormalVariance {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_nv";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const {
    return std::abs(double(c.features.normal_resultant[std::size_t(e.a)]) - double(c.features.normal_resultant[std::size_t(e.b)]));
  }
};

/// r_ac: over the nearest contour points (AssemblyCandidates::Params::near_share of each
/// contour), the mean angle between the surface normal at a point and at its nearest point on
/// the other surface. [0, π]
struct ContourNormalAngle {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_ac";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const {
    double s = 0, n = 0;
    for (auto q = c.candidates.begin(e); q != c.candidates.end(e); ++q) {
      const Eigen::Vector3f& na = c.contours.points[q->p].normal;
      const Eigen::Vector3f& nb = c.contours.points[q->q].normal;
      if (na.isZero() || nb.isZero()) continue;
      s += std::acos(std::clamp(double(na.dot(nb)), -1.0, 1.0));
      n += 1;
    }
    return n > 0 ? s / n : 3.14159265358979 / 2;
  }
};

/// r_dn: over the same nearest contour points, the mean distance to the nearest point of the
/// other surface along the surface normal, |n_p · (q − p)|: small when the gap lies in the
/// surfaces' continuation, large when one stands in front of the other. [0, max_distance], metres
struct ContourNormalDistance {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_dn";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const {
    double s = 0, n = 0;
    for (auto q = c.candidates.begin(e); q != c.candidates.end(e); ++q) {
      const auto& P = c.contours.points[q->p];
      if (P.normal.isZero()) continue;
      s += std::abs(double(P.normal.dot(c.contours.points[q->q].p - P.p)));
      n += 1;
    }
    return n > 0 ? s / n : double(e.min_distance);
  }
};

namespace detail {
/// The 3D point of image position x (nearest pixel with valid depth within 2 px), if any.
inline bool point_at(const RgbdFrame& f, const grouping2d::Vec2& x, Eigen::Vector3f& out) {
  const int u0 = int(gestalt::detail::lround_inline(x.x())), v0 = int(gestalt::detail::lround_inline(x.y()));
  for (int r = 0; r <= 2; ++r)
    for (int dv = -r; dv <= r; ++dv)
      for (int du = -r; du <= r; ++du) {
        const int u = u0 + du, v = v0 + dv;
        if (u < 0 || v < 0 || u >= f.width() || v >= f.height() || !f.valid(u, v)) continue;
        out = f.point(u, v);
        return true;
      }
  return false;
}

inline Collinearity3d find_best_collinearity(const AssemblyContext& c, const AssemblyPair& e) {
  Collinearity3d best;
  best.angle = 3.14159265358979 / 2;
  best.distance = 0.1;
  for (int id : c.grouping.collinearities_of(e.a, e.b)) {
    const auto& j = c.grouping.collinearities[std::size_t(id)];
    const auto& la = c.grouping.lines[std::size_t(j.a)];
    const auto& lb = c.grouping.lines[std::size_t(j.b)];
    Eigen::Vector3f a0, a1, b0, b1;
    if (!point_at(c.base.frame, la.p[0], a0) || !point_at(c.base.frame, la.p[1], a1) || !point_at(c.base.frame, lb.p[0], b0) ||
        !point_at(c.base.frame, lb.p[1], b1))
      continue;
    const Eigen::Vector3f da = a1 - a0, db = b1 - b0;
    if (da.norm() < 1e-6f || db.norm() < 1e-6f) continue;
    Collinearity3d k;
    k.angle = std::acos(std::clamp(double(std::abs(da.normalized().dot(db.normalized()))), 0.0, 1.0));
    const Eigen::Vector3f end_b = j.eb == 0 ? b0 : b1;
    k.distance = double((end_b - a0).cross(da.normalized()).norm());
    k.junction = id;
    if (k.cost() < best.cost()) best = k;
  }
  return best;
}
/// The best collinearity of the pair (find_best_collinearity), found once per pair.
inline const Collinearity3d& best_collinearity(const AssemblyContext& c, const AssemblyPair& e) {
  auto& m = c.evidence;
  if (!(m.collinearity_of == EvidenceMemo::key(e))) {
    m.collinearity = find_best_collinearity(c, e);
    m.collinearity_of = EvidenceMemo::key(e);
  }
  return m.collinearity;
}
}  // namespace detail

/// r_cs: collinearity continuity: of the collinearities the contour grouping found between lines
/// of the two surfaces, the best one's 3D angle (radians) plus its normal distance in tenths of
/// a metre (the distance of one line's joining end from the other line). π/2 + 1 without one. [0, ∞)
struct CollinearityContinuity {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_cs";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const { return detail::best_collinearity(c, e).cost(); }
};

/// r_oc: mean collinearity occlusion: along the gap of the best collinearity (r_cs), the depth
/// interpolated between the two joining line ends minus the measured depth, averaged over the
/// gap pixels with depth: positive when something stands in front of the gap (the surfaces may
/// continue behind it), about 0 when the gap is empty space at their depth. 0 without a
/// collinearity. Metres
struct CollinearityOcclusion {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_oc";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const {
    const auto& best = detail::best_collinearity(c, e);
    if (best.junction < 0) return 0;
    const auto& j = c.grouping.collinearities[std::size_t(best.junction)];
    const grouping2d::Vec2 pa = c.grouping.lines[std::size_t(j.a)].p[j.ea], pb = c.grouping.lines[std::size_t(j.b)].p[j.eb];
    Eigen::Vector3f A, B;
    const RgbdFrame& f = c.base.frame;
    if (!detail::point_at(f, pa, A) || !detail::point_at(f, pb, B)) return 0;
    const int steps = std::max(2, int(std::ceil((pb - pa).norm())));
    double s = 0, n = 0;
    for (int t = 1; t < steps; ++t) {
      const double w = double(t) / steps;
      const grouping2d::Vec2 x = pa + w * (pb - pa);
      const int u = int(gestalt::detail::lround_inline(x.x())), v = int(gestalt::detail::lround_inline(x.y()));
      if (u < 0 || v < 0 || u >= f.width() || v >= f.height() || !f.valid(u, v)) continue;
      const double z_hyp = (1 - w) * A.z() + w * B.z();
      s += z_hyp - double(f.point(u, v).z());
      n += 1;
    }
    return n > 0 ? s / n : 0.0;
  }
};

/// r_go: gap occlusion (ours, beyond Eq. 4.12, which sees occlusion only through a collinearity):
/// between each of the nearest contour points and its nearest point on the other surface (every
/// fourth of them along each contour), the image pixels of the straight 3D gap are compared with the gap's own depth.
/// A pixel nearer by more than `margin` has something standing in front of the gap (the surfaces
/// may continue behind it); one farther by more shows what lies behind the gap (the surfaces
/// cannot meet there). The share of the former minus that of the latter, over the gap pixels
/// with depth; pixels of the two surfaces themselves and without depth do not count. [−1, 1];
/// 0 without such pixels (the gap is too short to see or without depth).
struct GapOcclusion {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_go";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  static constexpr double margin = 0.01;  ///< metres: about three Kinect depth steps at 1 m
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const {
    const RgbdFrame& f = c.base.frame;
    const auto& L = c.base.surfaces.map.labels;
    const Intrinsics& K = f.intrinsics;
    double front = 0, behind = 0, n = 0;
    int k = 0;
    for (auto q = c.candidates.begin(e); q != c.candidates.end(e); ++q, ++k) {
      if (k % 4 != 0) continue;
      const Eigen::Vector3d A = c.contours.points[q->p].p.cast<double>(), B = c.contours.points[q->q].p.cast<double>();
      const Eigen::Vector2d pa = K.project(A), pb = K.project(B);
      const int steps = int(std::ceil((pb - pa).norm()));
      const Eigen::Vector3d D = B - A;
      // The gap's points A + (t / steps)(B − A), t = 1 … steps − 1, their pixels and depths a
      // batch at a time (assembly/detail/gap_samples.hpp).
      constexpr int kB = gestalt::detail::kGapBatch;
      int us[kB], vs[kB];
      double zs[kB];
      for (int t0 = 1; t0 < steps; t0 += kB) {
        gestalt::detail::gap_samples(A.data(), D.data(), steps, t0, K, us, vs, zs);
        for (int l = 0; l < std::min(kB, steps - t0); ++l) {
          const int u = us[l], v = vs[l];
          if (u < 0 || v < 0 || u >= f.width() || v >= f.height() || !f.valid(u, v)) continue;
          const std::int32_t owner = L(u, v);
          if (owner == e.a || owner == e.b) continue;
          const double dz = zs[l] - double(f.point(u, v).z());
          front += dz > margin;
          behind += dz < -margin;
          n += 1;
        }
      }
    }
    return n > 0 ? (front - behind) / n : 0.0;
  }
};

namespace detail {
/// The area samples of closure `id` and the surfaces they fall on (EvidenceMemo::ClosureArea).
inline const EvidenceMemo::ClosureArea& closure_area(const AssemblyContext& c, int id) {
  if (const auto* shared = c.evidence.counted; shared && std::size_t(id) < shared->size() && (*shared)[std::size_t(id)].counted)
    return (*shared)[std::size_t(id)];
  auto& all = c.evidence.closure_area;
  if (all.size() != c.grouping.closures.size()) all.assign(c.grouping.closures.size(), {});
  auto& A = all[std::size_t(id)];
  if (A.counted) return A;
  A.counted = true;
  const auto& poly = c.grouping.closures[std::size_t(id)].polygon;
  double lo_u = 1e30, lo_v = 1e30, hi_u = -1e30, hi_v = -1e30;
  for (const auto& p : poly) {
    lo_u = std::min(lo_u, p.x()), hi_u = std::max(hi_u, p.x());
    lo_v = std::min(lo_v, p.y()), hi_v = std::max(hi_v, p.y());
  }
  const auto& L = c.base.surfaces.map.labels;
  // Samples per label + 1 (0: no surface); a label image holds −1 and the surfaces' indices.
  const std::size_t ns = c.base.surfaces.size();
  std::vector<std::uint32_t> owners(ns + 1, 0);
  // Per sampled row, the sides' crossings as point_in_polygon computes them (the same
  // expression, which does not depend on u), sorted: a sample is inside where an odd number of
  // crossings lie to its right, as point_in_polygon counts.
  std::vector<double> xs;
  const int u_first = std::max(0, int(lo_u)), u_last = std::min(L.width() - 1, int(hi_u));
  for (int v = std::max(0, int(lo_v)); v <= std::min(L.height() - 1, int(hi_v)); v += 2) {
    xs.clear();
    const double y = v;
    for (std::size_t i = 0, n = poly.size(), j = n - 1; i < n; j = i++)
      if ((poly[i].y() > y) != (poly[j].y() > y)) {
        const double x = (poly[j].x() - poly[i].x()) * (y - poly[i].y()) / (poly[j].y() - poly[i].y()) + poly[i].x();
        if (!std::isnan(x)) xs.push_back(x);  // u < NaN is false: such a side never counts
      }
    std::sort(xs.begin(), xs.end());
    std::size_t left = 0;  // crossings at or left of u (not u < x)
    for (int u = u_first; u <= u_last; u += 2) {
      while (left < xs.size() && !(double(u) < xs[left])) ++left;
      if ((xs.size() - left) % 2 == 0) continue;
      A.inside += 1;
      const std::int32_t l = L(u, v);
      gestalt::detail::require(l >= -1 && l < std::int32_t(ns), "closure_area: a label outside the frame's surfaces");
      ++owners[std::size_t(l + 1)];
    }
  }
  for (std::size_t k = 0; k <= ns; ++k)
    if (owners[k] > 0) A.surfaces.emplace_back(std::int32_t(k) - 1, owners[k]);
  return A;
}
/// Counts, into c.evidence, the areas of every closure that joins a candidate pair, each on one
/// thread of the pool (or all on the caller's): what closure_area would count on first use.
inline void count_closure_areas(const AssemblyContext& c, ThreadPool* pool) {
  auto& all = c.evidence.closure_area;
  if (all.size() != c.grouping.closures.size()) all.assign(c.grouping.closures.size(), {});
  std::vector<int> ids;
  for (const auto& e : c.candidates.pairs)
    for (int id : c.grouping.closures_of(e.a, e.b)) ids.push_back(id);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  // Each item writes only its own closure's entry (the vector is sized above).
  parallel_for(pool, ids.size(), [&](std::size_t k) { closure_area(c, ids[k]); });
}
inline ClosureSupport closure_support(const AssemblyContext& c, const AssemblyPair& e, int id) {
  ClosureSupport s;
  const grouping2d::Closure& cl = c.grouping.closures[std::size_t(id)];
  const auto& poly = cl.polygon;
  if (poly.size() < 3) return s;
  double perimeter = 0;
  for (std::size_t k = 0; k < poly.size(); ++k) perimeter += (poly[(k + 1) % poly.size()] - poly[k]).norm();
  if (!(perimeter > 0)) return s;
  double own = 0, covered = 0;
  for (int l : cl.lines) {
    const double len = c.grouping.lines[std::size_t(l)].length();
    covered += len;
    const int o = c.grouping.owner[std::size_t(l)];
    if (o == e.a || o == e.b) own += len;
  }
  s.line = std::min(1.0, own / perimeter);
  s.gaps = std::clamp(1.0 - covered / perimeter, 0.0, 1.0);
  const auto& A = closure_area(c, id);
  s.area = A.inside > 0 ? (A.on(e.a) + A.on(e.b)) / A.inside : 0.0;
  return s;
}
/// The closure joining the two surfaces with the most line and area support.
inline ClosureSupport find_best_closure(const AssemblyContext& c, const AssemblyPair& e) {
  ClosureSupport best;
  double score = -1;
  for (int id : c.grouping.closures_of(e.a, e.b)) {
    const ClosureSupport s = closure_support(c, e, id);
    if (s.line + s.area > score) {
      score = s.line + s.area;
      best = s;
    }
  }
  return best;
}
/// The best closure of the pair (find_best_closure), found once per pair.
inline const ClosureSupport& best_closure(const AssemblyContext& c, const AssemblyPair& e) {
  auto& m = c.evidence;
  if (!(m.closure_of == EvidenceMemo::key(e))) {
    m.closure = find_best_closure(c, e);
    m.closure_of = EvidenceMemo::key(e);
  }
  return m.closure;
}
}  // namespace detail

/// r_ls: closure line support: of the best closure through lines of both surfaces, the share of
/// its perimeter their lines cover. 0 without a closure. [0, 1]
struct ClosureLineSupport {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_ls";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const { return detail::best_closure(c, e).line; }
};

/// r_as: closure area support: the share of that closure's area the two surfaces' pixels fill. 0 without a closure. [0, 1]
struct ClosureAreaSupport {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_as";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const { return detail::best_closure(c, e).area; }
};

/// r_gl: closure line gaps: the share of that closure's perimeter not covered by lines. 1 without a closure. [0, 1]
struct ClosureGaps {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_gl";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const { return detail::best_closure(c, e).gaps; }
};

}  // namespace assembly_relations

/// The fifteen assembly relations of Eq. 4.12, in its order, and the gap occlusion r_go.
using AssemblyRelations =
    AssemblyRelationSet<assembly_relations::Similarity<relations::ColorSimilarity>, assembly_relations::Similarity<relations::RelativeSize>,
                        assembly_relations::Similarity<relations::TextureRate>, assembly_relations::Similarity<relations::GaborMatch>,
                        assembly_relations::Similarity<relations::FourierMatch>, assembly_relations::MinDistance, assembly_relations::NormalMean,
                        assembly_relations::NormalVariance, assembly_relations::ContourNormalAngle, assembly_relations::ContourNormalDistance,
                        assembly_relations::CollinearityContinuity, assembly_relations::CollinearityOcclusion, assembly_relations::ClosureLineSupport,
                        assembly_relations::ClosureAreaSupport, assembly_relations::ClosureGaps, assembly_relations::GapOcclusion>;

}  // namespace gestalt
