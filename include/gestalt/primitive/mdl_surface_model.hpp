#pragma once
/// \file mdl_surface_model.hpp
/// Minimum Description Length model selection between planes and B-splines, and merging of
/// neighbouring patches (Richtsfeld's thesis §4.6.3, Eq. 4.9–4.10, Algorithm 1).
///
/// Savings of a hypothesis H explaining N points with S_m parameters (3 for a plane, 3 per control
/// point for a B-spline): S_H = N / A_m − κ1·S_m − (κ2 / A_m)·Σ_k (1 − p(f_k | H)), where
/// p(f_k | H) = exp(−d_k² / (2 σ(z_k)²)) is a Gaussian error model of the distance d_k of point k
/// to the model with the Kinect axial noise σ(z) = 0.0012 + 0.0019 (z − 0.4)² m, and A_m is a
/// normalising point count (`normalizer`; documented choice, see docs/architecture.md).
/// Per patch a B-spline replaces the plane when its savings are higher; then 3D-neighbouring pairs
/// are merged best-first while one merged model (plane or B-spline) saves more than the two apart
/// (S_ij > S_i + S_j), every patch keeping one fixed sample set so both sides are measured alike.
/// A group much smaller than its partner (Params::absorb_ratio) is tried as absorbed by the
/// partner's model instead of a refit over both (docs/architecture.md).
#include <algorithm>
#include <limits>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <tuple>
#include <vector>

#include "gestalt/core/constants.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/core/patch_map.hpp"
#include "gestalt/core/surface_set.hpp"
#include "gestalt/primitive/bspline.hpp"
#include "gestalt/primitive/plane_model.hpp"
#include "gestalt/signal/patch_stats.hpp"

namespace gestalt {

/// The SurfaceModel of the thesis (§4.6): each patch as a plane or a B-spline, whichever has the
/// shorter description (MDL: model parameters against the error of the points under the
/// depth-dependent noise σ(z)), and neighbouring patches merged while one model of the union
/// describes it more briefly than the two apart.
struct MdlSurfaceModel {
  /// The B-spline fitter's parameters used for MDL: BSplineFitter's with a coarser tolerance.
  static BSplineFitter::Params mdl_fit_params() {
    BSplineFitter::Params p;
    p.tolerance = 3e-5;
    return p;
  }
  /// The MDL costs and the merge's candidate rules.
  struct Params {
    double kappa1 = 0.003;        ///< cost per model parameter
    double kappa2 = 0.9;          ///< weight of the error term
    double normalizer = 10000;     ///< A_m (points)
    double sigma_scale = 1.0;     ///< multiplies σ(z) of the error model
    std::size_t min_points = 200; ///< smaller patches stay planes
    std::size_t max_fit_points = 600;  ///< evenly spaced samples per patch (all points of a smaller one)
    bool merge = true;                 ///< merge neighbouring patches (false: one model per patch)
    bool merge_into_planes = true;  ///< a merged group may be a plane, not only a B-spline (Algorithm 1 fits B-splines only)
    /// A candidate pair whose smaller group has fewer than this share of the larger one's pixels
    /// is evaluated with the larger group's model extended to the smaller group's points (no
    /// refit; see fit()); 0 refits every pair.
    double absorb_ratio = 0.1;
    double merge_max_angle = 1.2; ///< candidate pairs: plane normals within this angle (radians)...
    double merge_max_fold = 0.5;  ///< ...or a border whose mean fold is below this (radians; 0 = off)
    int fold_reach = 5;           ///< pixels inside each patch at which the fold is measured
    double neighbor_3d_factor =
        kNeighbor3dFactor;  ///< 3D border test of the fold criterion (the output adjacency keeps the input map's border counts)
    /// B-spline fits of model selection; they stop when the RMS changes by less than 30 µm,
    /// a fiftieth of the Kinect noise at 1 m, which no savings comparison can resolve.
    BSplineFitter::Params bspline = mdl_fit_params();
    /// Knot insertion (BSplineFitter::Params::refine_rms) while a fit's RMS exceeds this multiple
    /// of σ(z) at the patch's median depth; 0 keeps the control grid of `bspline`.
    double refine_factor = 0;
  };
  /// Its parameters, checked at each call that uses them.
  Params params;

  /// Error model σ(z) (metres) at depth z.
  double sigma(double z) const { return params.sigma_scale * (0.0012 + 0.0019 * (z - 0.4) * (z - 0.4)); }

  /// Savings of a model with `parameters` parameters explaining `total` points, estimated from
  /// samples at distances d (metres) and depths z, sample k standing for w[k] points.
  double savings(const std::vector<double>& d, const std::vector<double>& z, const std::vector<double>& w, std::size_t parameters,
                 std::size_t total) const {
    double err = 0;
    for (std::size_t k = 0; k < d.size(); ++k) {
      const double s = sigma(z[k]);
      err += w[k] * (1.0 - std::exp(-d[k] * d[k] / (2 * s * s)));
    }
    return double(total) / params.normalizer - params.kappa1 * double(parameters) - params.kappa2 / params.normalizer * err;
  }

  /// Fits every patch's model, merges neighbours best-first while a merged model saves more
  /// (MergeSearch, primitive/detail/mdl_merge_search.hpp), and writes the surfaces into out.
  /// Buffers reused across frames (one per thread; Segmenter::Workspace holds one).
  struct Workspace {
    PatchStatsScratch stats;  ///< merge_patches' buffers
  };
  /// Fits a model to each patch of `patches`, merges neighbours (Params::merge) and writes the
  /// surfaces to out, with the buffers of ws.
  void fit(const RgbdFrame& f, const NormalMap& nm, const PatchMap& patches, SurfaceSet& out, Workspace& ws) const;
  /// As above with buffers of its own (allocates).
  void fit(const RgbdFrame& f, const NormalMap& nm, const PatchMap& patches, SurfaceSet& out) const {
    Workspace ws;
    fit(f, nm, patches, out, ws);
  }

private:
  struct Candidate {
    double savings = -1e300;
    std::shared_ptr<const BSplineSurface> surface;  // null: plane
    double rms = 0;
    Eigen::Vector3d normal = Eigen::Vector3d::Zero(), point = Eigen::Vector3d::Zero();  // the plane (surface null)
    std::uint64_t id = 0;                                                               // identity of the model within one fit() call
  };
  /// Per patch, its fixed evenly spaced samples (metres).
  using Samples = std::vector<std::vector<Eigen::Vector3d>>;
  /// The best-first merge of 3D-neighbouring groups (primitive/detail/mdl_merge_search.hpp).
  struct MergeSearch;

  /// Every patch contributes the same evenly spaced samples (all its points up to
  /// max_fit_points) to any group it is part of, so the errors of a merged model and of the
  /// models it replaces are measured on the same points: their difference, which decides a
  /// merge, carries no sampling noise. Gathered once, contiguous per patch.
  Samples sample_patches(const RgbdFrame& f, const PatchMap& map) const {
    const std::size_t n = map.size();
    Samples samples(n);
    const std::size_t target = std::max<std::size_t>(params.max_fit_points, 1);
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t cnt = map.patches[k].count, want = std::min(cnt, target);
      const std::uint32_t* px = map.begin(k);
      samples[k].resize(want);
      for (std::size_t j = 0; j < want; ++j) samples[k][j] = f.point(std::size_t(px[(2 * j + 1) * cnt / (2 * want)])).cast<double>();
    }
    return samples;
  }

  /// The surfaces of the final groups: their plane statistics, and the B-spline where one won.
  static void write_surfaces(SurfaceSet& out, const std::vector<Candidate>& model) {
    out.surfaces.resize(out.map.size());
    for (std::size_t k = 0; k < out.map.size(); ++k) {
      Surface& s = out.surfaces[k];
      s = Surface{};
      s.plane = out.map.patches[k].plane;
      s.rms = out.map.patches[k].plane_rms;
      s.mdl_savings = model[k].savings;
      if (model[k].surface) {
        s.kind = Surface::Kind::bspline;
        s.bspline = model[k].surface;
        s.rms = float(model[k].rms);
      }
    }
  }

  /// Closest-point parameters of p on s: the nearest node of a 5 × 5 parameter grid, then Newton.
  static void project(const BSplineSurface& s, const std::array<Eigen::Vector3d, 25>& grid, const Eigen::Vector3d& p, double& u, double& v) {
    int bi = 0;
    double bd = 1e300;
    for (int i = 0; i < 25; ++i) {
      const double d = (grid[std::size_t(i)] - p).squaredNorm();
      if (d < bd) { bd = d; bi = i; }
    }
    u = (bi % 5) / 4.0;
    v = (bi / 5) / 4.0;
    s.closest(p, u, v, 4);
  }
  static std::array<Eigen::Vector3d, 25> grid_of(const BSplineSurface& s) {
    std::array<Eigen::Vector3d, 25> g;
    for (int i = 0; i < 25; ++i) g[std::size_t(i)] = s.point((i % 5) / 4.0, (i / 5) / 4.0);
    return g;
  }

  /// Error term Σ w_k (1 − p(f_k | m)) of the samples of `group` under model m (its plane, or the
  /// closest points of its B-spline); stops early once it reaches `limit`.
  double error_under(const Candidate& m, const std::vector<std::vector<Eigen::Vector3d>>& samples, const PatchMap& pm, const std::vector<int>& group,
                     double limit) const {
    double err = 0;
    std::array<Eigen::Vector3d, 25> grid;
    if (m.surface) grid = grid_of(*m.surface);
    for (int k : group) {
      const auto& S = samples[std::size_t(k)];
      if (S.empty()) continue;
      const double w = double(pm.patches[std::size_t(k)].count) / double(S.size());
      for (const auto& q : S) {
        double d;
        if (m.surface) {
          double u, v;
          project(*m.surface, grid, q, u, v);
          d = (m.surface->point(u, v) - q).norm();
        } else {
          d = std::abs(m.normal.dot(q - m.point));
        }
        const double sg = sigma(q.z());
        err += w * (1.0 - std::exp(-d * d / (2 * sg * sg)));
        if (!(err < limit)) return err;
      }
    }
    return err;
  }

  /// A copy of s whose coverage also holds the closest-point parameters of the group's samples;
  /// rms receives their RMS distance.
  static std::shared_ptr<const BSplineSurface> with_coverage(const BSplineSurface& s, const std::vector<std::vector<Eigen::Vector3d>>& samples,
                                                             const std::vector<int>& group, double& rms) {
    auto c = std::make_shared<BSplineSurface>(s);
    const auto grid = grid_of(s);
    double ss = 0;
    std::size_t cnt = 0;
    for (int k : group)
      for (const auto& q : samples[std::size_t(k)]) {
        double u, v;
        project(s, grid, q, u, v);
        ss += (s.point(u, v) - q).squaredNorm();
        ++cnt;
        const int a = std::clamp(int(u * BSplineSurface::kCover), 0, BSplineSurface::kCover - 1);
        const int b = std::clamp(int(v * BSplineSurface::kCover), 0, BSplineSurface::kCover - 1);
        c->coverage[std::size_t(a + BSplineSurface::kCover * b)] = 1;
      }
    rms = std::sqrt(ss / double(std::max<std::size_t>(cnt, 1)));
    return c;
  }

  /// Best of plane and B-spline for the union of the given patches (B-spline only if asked).
  /// The savings of a model are at most N/A_m − κ1·S_m (no error); when that bound of the B-spline
  /// cannot beat the plane or `must_exceed`, the B-spline is not fitted (the result is the same).
  /// plane_suffices: return the plane without trying a B-spline when the plane already beats
  /// must_exceed (merge candidates; the merged group's model is chosen in full afterwards).
  Candidate best_model(const std::vector<std::vector<Eigen::Vector3d>>& samples, const PatchMap& pm, const std::vector<int>& group,
                       bool bspline_only = false, double must_exceed = -1e300, bool plane_suffices = false) const {
    std::size_t total = 0;
    for (int k : group) total += pm.patches[std::size_t(k)].count;
    const double bspline_bound = double(total) / params.normalizer - params.kappa1 * 3.0 * double(params.bspline.nu * params.bspline.nv);
    if (bspline_only && !(bspline_bound > must_exceed)) return Candidate{};
    // The group's samples (see fit()); w[k] is the number of pixels sample k stands for.
    std::vector<Eigen::Vector3d> pts;
    std::vector<double> w;
    std::size_t m_total = 0;
    for (int k : group) m_total += samples[std::size_t(k)].size();
    pts.reserve(m_total);
    w.reserve(m_total);
    for (int k : group) {
      const auto& S = samples[std::size_t(k)];
      if (S.empty()) continue;
      pts.insert(pts.end(), S.begin(), S.end());
      w.insert(w.end(), S.size(), double(pm.patches[std::size_t(k)].count) / double(S.size()));
    }
    std::vector<double> d(pts.size()), z(pts.size());
    for (std::size_t k = 0; k < pts.size(); ++k) z[k] = pts[k].z();
    Candidate best;
    if (!bspline_only || group.size() == 1) {
      // Plane of the group: total least squares over the sampled points.
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      double wsum = 0;
      for (std::size_t k = 0; k < pts.size(); ++k) { c += w[k] * pts[k]; wsum += w[k]; }
      c /= std::max(wsum, 1e-300);
      Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
      for (std::size_t k = 0; k < pts.size(); ++k) C += w[k] * (pts[k] - c) * (pts[k] - c).transpose();
      C *= double(pts.size()) / std::max(wsum, 1e-300);
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
      const Eigen::Vector3d nrm = es.eigenvectors().col(0);
      for (std::size_t k = 0; k < pts.size(); ++k) d[k] = std::abs(nrm.dot(pts[k] - c));
      if (!bspline_only) {
        best.savings = savings(d, z, w, 3, total);
        best.normal = nrm;
        best.point = c;
        best.rms = std::sqrt(es.eigenvalues()(0) / double(std::max<std::size_t>(pts.size(), 1)));
      }
    }
    if (total < params.min_points || pts.size() < std::size_t(params.bspline.nu * params.bspline.nv)) return best;
    if (!(bspline_bound > best.savings) || !(bspline_bound > must_exceed)) return best;
    if (plane_suffices && best.savings > must_exceed) return best;
    BSplineFitter fitter;
    fitter.params = params.bspline;
    if (params.refine_factor > 0) {
      // Knot insertion while the fit is worse than refine_factor × the noise at the median depth.
      std::vector<double> zs = z;
      std::nth_element(zs.begin(), zs.begin() + std::ptrdiff_t(zs.size() / 2), zs.end());
      const double zm = zs[zs.size() / 2];
      fitter.params.refine_rms = params.refine_factor * sigma(zm);
    }
    BSplineFit fit;
    try {
      fit = fitter.fit(pts);
    } catch (const InvalidArgument&) {
      return best;  // degenerate point set: stays a plane
    }
    const double sb = savings(fit.distance, z, w, fit.surface->parameters(), total);
    if (sb > best.savings) {
      best.savings = sb;
      best.surface = fit.surface;
      best.rms = fit.rms;
    }
    return best;
  }
};

}  // namespace gestalt

#include "gestalt/primitive/detail/mdl_merge_search.hpp"

namespace gestalt {

inline void MdlSurfaceModel::fit(const RgbdFrame& f, const NormalMap& nm, const PatchMap& patches, SurfaceSet& out, Workspace& ws) const {
  constexpr double inf = std::numeric_limits<double>::infinity(), pi = 3.14159265358979323846;
  detail::require_in(params.normalizer, 1e-12, inf, "MdlSurfaceModel::Params::normalizer");
  detail::require_in(params.kappa1, 0, inf, "MdlSurfaceModel::Params::kappa1");
  detail::require_in(params.kappa2, 0, inf, "MdlSurfaceModel::Params::kappa2");
  detail::require_in(params.sigma_scale, 1e-12, inf, "MdlSurfaceModel::Params::sigma_scale");
  detail::require(params.max_fit_points >= 1, "MdlSurfaceModel::Params::max_fit_points must be >= 1");
  detail::require_in(params.merge_max_angle, 0, pi, "MdlSurfaceModel::Params::merge_max_angle");
  detail::require_in(params.merge_max_fold, 0, pi, "MdlSurfaceModel::Params::merge_max_fold");
  detail::require(params.fold_reach >= 0, "MdlSurfaceModel::Params::fold_reach must be >= 0");
  detail::require_in(params.refine_factor, 0, inf, "MdlSurfaceModel::Params::refine_factor");
  detail::require(params.absorb_ratio >= 0 && params.absorb_ratio <= 1, "MdlSurfaceModel::Params::absorb_ratio must be in [0, 1]");
  PlaneSurfaceModel().fit(f, nm, patches, out);
  const std::size_t n = out.size();
  const Samples samples = sample_patches(f, out.map);
  std::vector<Candidate> model(n);
  for (std::size_t k = 0; k < n; ++k) {
    model[k] = best_model(samples, out.map, {int(k)});
    model[k].id = k;
  }
  if (params.merge) {
    MergeSearch search(*this, f, nm, samples, out, model);
    search.run();
    search.finish(ws.stats);
  }
  write_surfaces(out, model);
}

}  // namespace gestalt
