#pragma once
/// \file relations.hpp
/// The eleven structural relations between neighbouring surfaces (Richtsfeld's thesis §4.7.1,
/// Eq. 4.11). Each is a small functor:
///   static constexpr const char* name;      // short name used in model files and reports
///   static constexpr unsigned needs;        // features:: flags of shared per-frame data
///   double operator()(const RelationContext&, const PatchGraph::Edge&) const;
/// Every relation is symmetric in the two surfaces. Value ranges are documented per functor.
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>

#include <Eigen/Geometry>

#include "gestalt/core/constants.hpp"
#include "gestalt/core/thread_pool.hpp"
#include "gestalt/signal/patch_stats.hpp"
#include "gestalt/structural/features.hpp"

namespace gestalt::relations {

/// r_co: colour similarity, Bhattacharyya coefficient of the surfaces' YUV 4×4×4 histograms. [0, 1]
struct ColorSimilarity {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_co";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::yuv_hist;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const {
    return detail::bhattacharyya<64>(c.features.yuv[std::size_t(e.a)].data(), c.features.yuv[std::size_t(e.b)].data());
  }
};

/// r_rs: relative size, smaller pixel count over larger. (0, 1]
struct RelativeSize {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_rs";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const {
    const double a = c.surfaces.map.patches[std::size_t(e.a)].count, b = c.surfaces.map.patches[std::size_t(e.b)].count;
    return std::min(a, b) / std::max(std::max(a, b), 1.0);
  }
};

/// r_tr: difference of texture quantity, |edge-pixel share of a − that of b| (Canny). [0, 1]
struct TextureRate {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_tr";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::edges;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const {
    return std::abs(double(c.features.texture[std::size_t(e.a)]) - double(c.features.texture[std::size_t(e.b)]));
  }
};

/// r_ga: Gabor match, the smallest Euclidean distance between the two surfaces' Gabor descriptors
/// (mean and standard deviation of 6 orientations × 5 sizes) over the 6 cyclic orientation
/// shifts, so that a rotated texture still matches. [0, ∞), grey levels
struct GaborMatch {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_ga";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::gabor;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const {
    const auto& A = c.features.gabor[std::size_t(e.a)];
    const auto& B = c.features.gabor[std::size_t(e.b)];
    double best = std::numeric_limits<double>::infinity();
    for (int shift = 0; shift < 6; ++shift) {
      double d = 0;
      for (int s = 0; s < 5; ++s)
        for (int o = 0; o < 6; ++o) {
          const std::size_t ia = std::size_t(2 * (s * 6 + o)), ib = std::size_t(2 * (s * 6 + (o + shift) % 6));
          const double dm = A[ia] - B[ib], ds = A[ia + 1] - B[ib + 1];
          d += dm * dm + ds * ds;
        }
      best = std::min(best, d);
    }
    return std::sqrt(best);
  }
};

/// r_fo: Fourier match, mean Bhattacharyya coefficient of the 5 per-coefficient 8-bin histograms
/// of |DFT| over each pixel's 8-neighbour ring. [0, 1]
struct FourierMatch {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_fo";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::fourier;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const {
    const auto& A = c.features.fourier[std::size_t(e.a)];
    const auto& B = c.features.fourier[std::size_t(e.b)];
    double s = 0;
    for (int k = 0; k < FrameFeatures::kFourierCoefficients; ++k)
      s += detail::bhattacharyya<FrameFeatures::kFourierBins>(&A[std::size_t(k * FrameFeatures::kFourierBins)], &B[std::size_t(k * FrameFeatures::kFourierBins)]);
    return s / FrameFeatures::kFourierCoefficients;
  }
};

/// r_co3: colour similarity along the border, Bhattacharyya coefficient of the YUV histograms of
/// the border pixels on either side. [0, 1]
struct BorderColor {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_co3";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const {
    float ha[64] = {}, hb[64] = {};
    std::size_t n = 0;
    for (auto it = c.graph.begin(e); it != c.graph.end(e); ++it) {
      ha[detail::yuv_bin(c.frame.color(std::size_t(it->first)))] += 1;
      hb[detail::yuv_bin(c.frame.color(std::size_t(it->second)))] += 1;
      ++n;
    }
    if (n == 0) return 0;
    for (int i = 0; i < 64; ++i) { ha[i] /= float(n); hb[i] /= float(n); }
    return detail::bhattacharyya<64>(ha, hb);
  }
};

namespace detail {
/// Signed angle (radians) between the surface normals at two border points, both projected into
/// the plane through the two points and the camera centre: positive where the surfaces fold away
/// from the camera (convex), negative where they fold towards it (concave). The normals are the
/// pixel normals border_reach pixels inside each surface (pixel normals at the border itself are
/// smeared across it by the estimation kernel); the surface model's normal where a pixel normal is
/// missing (or no normal map was given).
/// Pixels into each surface at which the normals of a border are compared (see border_angle).
constexpr int border_reach = 5;
inline bool border_angle(const RelationContext& c, std::uint32_t i, std::uint32_t j, double& angle) {
  const std::int32_t sa = c.surfaces.map.labels[i], sb = c.surfaces.map.labels[j];
  // Points border_reach pixels into each surface along the image direction from i to j: far
  // enough that the normal estimation kernel (radius 3 px) no longer straddles the border.
  const int W = c.frame.width();
  const bool have_normals = c.normals.valid.size() == c.frame.size() && c.normals.normals.size() == c.frame.size();
  const int dx = int(j % std::uint32_t(W)) - int(i % std::uint32_t(W)), dy = int(j / std::uint32_t(W)) - int(i / std::uint32_t(W));
  const std::vector<std::uint8_t>* valid = have_normals ? &c.normals.valid : nullptr;
  const std::size_t ia = walk_into_patch(c.surfaces.map.labels, valid, i, -dx, -dy, border_reach);
  const std::size_t ib = walk_into_patch(c.surfaces.map.labels, valid, j, dx, dy, border_reach);
  const Eigen::Vector3d pa = c.frame.point(ia).cast<double>(), pb = c.frame.point(ib).cast<double>();
  auto normal_at = [&](std::size_t q, std::int32_t s) -> Eigen::Vector3d {
    if (have_normals && c.normals.valid[q]) return c.normals.normals[q].cast<double>();
    return c.surfaces.surfaces[std::size_t(s)].plane.head<3>().cast<double>();
  };
  Eigen::Vector3d na = normal_at(ia, sa), nb = normal_at(ib, sb);
  const Eigen::Vector3d m = pa.cross(pb);
  const double mn = m.norm();
  if (!(mn > 0)) return false;
  const Eigen::Vector3d mu = m / mn;
  na -= na.dot(mu) * mu;
  nb -= nb.dot(mu) * mu;
  const double la = na.norm(), lb = nb.norm();
  if (!(la > 1e-9 && lb > 1e-9)) return false;
  na /= la;
  nb /= lb;
  const double a = std::acos(std::clamp(na.dot(nb), -1.0, 1.0));
  // Normals diverging along the step (nb − na)·(pb − pa) > 0: convex.
  angle = (nb - na).dot(pb - pa) >= 0 ? a : -a;
  return true;
}
}  // namespace detail

namespace detail {
/// Mean and variance (population) over the border pixel pairs of e of value(pair, out), counting
/// the pairs for which it returns true; (0, 0) without any, variance 0 with one.
template <class Value>
std::pair<double, double> border_statistics(const RelationContext& c, const PatchGraph::Edge& e, Value&& value) {
  double s = 0, sq = 0;
  std::size_t n = 0;
  for (auto it = c.graph.begin(e); it != c.graph.end(e); ++it) {
    double x;
    if (!value(*it, x)) continue;
    s += x;
    sq += x * x;
    ++n;
  }
  if (n == 0) return {0.0, 0.0};
  const double m = s / double(n);
  return {m, n < 2 ? 0.0 : std::max(0.0, sq / double(n) - m * m)};
}
/// Signed curvature angle of a border pair that is a 3D border (closer than kNeighbor3dFactor·z).
inline bool curvature_3d(const RelationContext& c, const std::pair<std::uint32_t, std::uint32_t>& p, double& angle) {
  const auto a = c.frame.point(std::size_t(p.first)), b = c.frame.point(std::size_t(p.second));
  const float d = float(kNeighbor3dFactor) * std::min(a.z(), b.z());
  return (a - b).squaredNorm() < d * d && border_angle(c, p.first, p.second, angle);
}
/// (mean, variance) of the signed curvature angle over the 3D border pairs of e, the values of
/// r_cu3 and r_cv3: from FrameFeatures::border_curvature where it holds them for e (one
/// computation for both relations), else computed here, the same way.
inline std::array<double, 2> border_curvature_statistics(const RelationContext& c, const PatchGraph::Edge& e) {
  const auto& memo = c.features.border_curvature;
  const PatchGraph::Edge* const first = c.graph.edges.data();
  if (!memo.empty() && memo.size() == c.graph.edges.size() && std::less_equal<const PatchGraph::Edge*>()(first, &e) &&
      std::less<const PatchGraph::Edge*>()(&e, first + memo.size())) {
    const auto& m = memo[std::size_t(&e - first)];
    if (!std::isnan(m[0])) return m;
  }
  const auto s = border_statistics(c, e, [&](const auto& p, double& x) { return curvature_3d(c, p, x); });
  return {s.first, s.second};
}
/// Fills out (FrameFeatures::border_curvature of c's features) for the 3D-neighbour edges of
/// c.graph, NaN for the others; on pool's threads by blocks of edges (the same values).
inline void fill_border_curvature(const RelationContext& c, std::vector<std::array<double, 2>>& out, ThreadPool* pool = nullptr) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.assign(c.graph.edges.size(), {nan, nan});  // read meanwhile: each edge computes its own
  parallel_for_blocks(pool, c.graph.edges.size(), 8, [&](std::size_t k) {
    const PatchGraph::Edge& e = c.graph.edges[k];
    if (!e.neighbors_3d) return;
    const auto s = border_statistics(c, e, [&](const auto& p, double& x) { return curvature_3d(c, p, x); });
    out[k] = {s.first, s.second};
  });
}
/// Relative depth step |z_a − z_b| / min(z_a, z_b) of a border pair.
inline bool depth_step(const RelationContext& c, const std::pair<std::uint32_t, std::uint32_t>& p, double& step) {
  const double za = c.frame.point(std::size_t(p.first)).z(), zb = c.frame.point(std::size_t(p.second)).z();
  step = std::abs(za - zb) / std::min(za, zb);
  return true;
}
}  // namespace detail

/// r_cu3: mean signed curvature angle across the 3D border (radians, see detail::border_angle),
/// over border pairs closer than the 3D-neighbour distance. [−π, π]; 0 without a 3D border.
struct BorderCurvatureMean {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_cu3";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::border_curvature;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const { return detail::border_curvature_statistics(c, e)[0]; }
};

/// r_cv3: variance of the signed curvature angle across the 3D border (radians²). [0, π²]
struct BorderCurvatureVariance {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_cv3";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::border_curvature;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const { return detail::border_curvature_statistics(c, e)[1]; }
};

/// r_di2: mean relative depth step across the 2D border, |z_a − z_b| / min(z_a, z_b). [0, ∞)
struct BorderDepthMean {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_di2";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const {
    return detail::border_statistics(c, e, [&](const auto& p, double& x) { return detail::depth_step(c, p, x); }).first;
  }
};

/// r_vd2: variance of the relative depth step across the 2D border. [0, ∞)
struct BorderDepthVariance {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_vd2";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const {
    return detail::border_statistics(c, e, [&](const auto& p, double& x) { return detail::depth_step(c, p, x); }).second;
  }
};

/// r_3d2: share of the 2D border that is also a 3D border (points closer than kNeighbor3dFactor·z). [0, 1]
struct Border3dRatio {
  /// The relation's name: its column in feature files and in a model's manifest.
  static constexpr const char* name = "r_3d2";
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = features::none;
  /// The relation's value for the pair of surfaces e.
  double operator()(const RelationContext&, const PatchGraph::Edge& e) const {
    return e.border_2d ? double(e.border_3d) / double(e.border_2d) : 0.0;
  }
};

}  // namespace gestalt::relations
