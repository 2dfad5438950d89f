#pragma once
/// \file bspline.hpp
/// Least-squares fitting of tensor-product B-spline surfaces (bspline_surface.hpp; Richtsfeld's
/// thesis §4.6.2), written on Eigen. Fitting alternates
///  (a) closest-point parameters (ξ_k, η_k) of every point by Newton's method from the previous
///      estimate, and
///  (b) the control points minimising ½ Σ ‖S(ξ_k, η_k) − p_k‖² + w_s ∫∫ ‖S''‖² (thin-plate energy
///      S_ξξ² + 2 S_ξη² + S_ηη²), a linear least-squares problem,
/// initialised by PCA of the points.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "gestalt/core/error.hpp"
#include "gestalt/core/pca.hpp"
#include "gestalt/core/surface_set.hpp"
#include "gestalt/primitive/bspline_surface.hpp"

namespace gestalt {

/// Result of a B-spline fit.
struct BSplineFit {
  std::shared_ptr<BSplineSurface> surface;  ///< the fitted surface
  ///@{
  std::vector<double> s, t;  ///< parameters of every input point
  ///@}
  std::vector<double> distance;  ///< ‖S(ξ_k, η_k) − p_k‖ of every input point (metres)
  double rms = 0;            ///< RMS distance of the points to S(ξ_k, η_k) (metres)
  int iterations = 0;        ///< alternations of (a) and (b), over all refinements
  int refinements = 0;       ///< knots inserted
};

/// Least-squares B-spline surface fitter (§4.6.2).
struct BSplineFitter {
  /// The surface's degree and grid, the fit's weights and stopping rules.
  struct Params {
    int degree = 2;  ///< polynomial degree (2: quadratic)
    ///@{
    int nu = 3, nv = 3;          ///< control grid
    ///@}
    double smoothness = 0.1;     ///< w_s, weight of the thin-plate energy
    int max_iterations = 10;     ///< alternations of (a) and (b)
    double tolerance = 1e-6;     ///< stop when the RMS changes less than this (metres)
    int newton_steps = 1;        ///< Newton steps per point and alternation (warm-started)
    /// Knot insertion: while the RMS exceeds refine_rms (metres; 0 = never), insert one knot
    /// (Boehm) in the middle of the span and direction where the residual is least explained,
    /// and continue fitting, up to max_refinements times and max_ctrl control points per direction.
    double refine_rms = 0;
    int max_refinements = 2;  ///< knots inserted at most
    int max_ctrl = 6;         ///< control points per direction at most
  };
  /// Its parameters, checked at each call that uses them.
  Params params;

  /// Fits points (metres). Throws InvalidArgument for fewer points than control points, identical
  /// or collinear points (no surface is defined), or invalid parameters.
  BSplineFit fit(const std::vector<Eigen::Vector3d>& pts) const {
    const Params& P = params;
    detail::require(P.degree >= 1 && P.degree <= 5, "BSplineFitter::Params::degree must be in [1, 5]");
    detail::require(P.nu > P.degree && P.nv > P.degree && P.nu <= 32 && P.nv <= 32,
                    "BSplineFitter::Params: need degree < nu, nv <= 32 control points per direction");
    detail::require(P.smoothness >= 0 && std::isfinite(P.smoothness), "BSplineFitter::Params::smoothness must be finite and >= 0");
    detail::require(P.max_iterations >= 1, "BSplineFitter::Params::max_iterations must be >= 1");
    detail::require(P.tolerance >= 0 && std::isfinite(P.tolerance), "BSplineFitter::Params::tolerance must be finite and >= 0");
    detail::require(P.newton_steps >= 0, "BSplineFitter::Params::newton_steps must be >= 0");
    detail::require(P.refine_rms >= 0 && std::isfinite(P.refine_rms), "BSplineFitter::Params::refine_rms must be finite and >= 0 (0: never)");
    detail::require(P.max_refinements >= 0, "BSplineFitter::Params::max_refinements must be >= 0");
    detail::require(P.max_ctrl >= 2 && P.max_ctrl <= 32, "BSplineFitter::Params::max_ctrl must be in [2, 32]");
    const std::size_t N = pts.size(), M = std::size_t(P.nu * P.nv);
    if (N < M) throw InvalidArgument("BSplineFitter::fit: " + std::to_string(N) + " points for " + std::to_string(M) + " control points");
    // PCA frame.
    for (const auto& p : pts) detail::require(p.allFinite(), "BSplineFitter::fit: points must be finite");
    detail::PointScatter ps = detail::point_scatter([&](auto&& fn) {
      for (const auto& p : pts) fn(p);
    });
    const Eigen::Vector3d c = ps.mean;
    ps.scatter /= double(N);  // the covariance: thresholds below are absolute
    const auto es = ps.solve();
    const Eigen::Vector3d ev = es.eigenvalues();  // ascending
    if (!(ev(2) > 1e-16)) throw InvalidArgument("BSplineFitter::fit: points are identical");
    if (!(ev(1) > 1e-6 * ev(2))) throw InvalidArgument("BSplineFitter::fit: points are collinear");
    const Eigen::Vector3d e1 = es.eigenvectors().col(2), e2 = es.eigenvectors().col(1);
    BSplineFit out;
    auto surf = std::make_shared<BSplineSurface>();
    surf->degree = P.degree;
    surf->nu = P.nu;
    surf->nv = P.nv;
    surf->knots_u = detail::clamped_knots(P.nu, P.degree);
    surf->knots_v = detail::clamped_knots(P.nv, P.degree);
    surf->update_basis();
    double lo1 = 1e300, hi1 = -1e300, lo2 = 1e300, hi2 = -1e300;
    for (const auto& p : pts) {
      const double a = (p - c).dot(e1), b = (p - c).dot(e2);
      lo1 = std::min(lo1, a); hi1 = std::max(hi1, a);
      lo2 = std::min(lo2, b); hi2 = std::max(hi2, b);
    }
    out.s.resize(N);
    out.t.resize(N);
    for (std::size_t k = 0; k < N; ++k) {
      out.s[k] = ((pts[k] - c).dot(e1) - lo1) / (hi1 - lo1);
      out.t[k] = ((pts[k] - c).dot(e2) - lo2) / std::max(hi2 - lo2, 1e-12);
    }
    // The thin-plate energy is measured in the parameter square; scaling it by the patch extent
    // (metres) keeps w_s dimensionless with respect to the patch size.
    double prev = std::numeric_limits<double>::infinity();
    // Each alternation: (b) control points for the current parameters, then (a) Newton steps from
    // them. The first evaluation of the Newton step is the residual of the solve, so convergence
    // is judged on it; one final pass measures the residual at the final parameters.
    Eigen::Matrix<double, Eigen::Dynamic, 3> Pm(Eigen::Index(N), 3);
    for (std::size_t k = 0; k < N; ++k) Pm.row(Eigen::Index(k)) = pts[k].transpose();
    Eigen::MatrixXd R = regulariser(*surf);
    BiquadraticPatches patches;
    out.iterations = 0;
    for (int refinement = 0;; ++refinement) {
      for (int it = 0; it < std::max(1, P.max_iterations); ++it) {
        solve_control_points(*surf, Pm, out.s, out.t, R);
        double ss = 0;
        if (surf->degree == 2 && surf->tables_current()) {
          patches.build(*surf);
          const auto eval = [&patches](double a, double b, Eigen::Vector3d* r) { patches.eval(a, b, r); };
          for (std::size_t k = 0; k < N; ++k) {
            double r2 = 0;
            detail::newton_closest(eval, pts[k], out.s[k], out.t[k], std::max(1, P.newton_steps), &r2);
            ss += r2;
          }
        } else {
          for (std::size_t k = 0; k < N; ++k) {
            double r2 = 0;
            surf->closest(pts[k], out.s[k], out.t[k], std::max(1, P.newton_steps), &r2);
            ss += r2;
          }
        }
        const double rms = std::sqrt(ss / double(N));
        ++out.iterations;
        if (std::abs(prev - rms) < P.tolerance) break;
        prev = rms;
      }
      double ss = 0;
      out.distance.resize(N);
      for (std::size_t k = 0; k < N; ++k) {
        const double r2 = (surf->point(out.s[k], out.t[k]) - pts[k]).squaredNorm();
        out.distance[k] = std::sqrt(r2);
        ss += r2;
      }
      out.rms = std::sqrt(ss / double(N));
      if (!(P.refine_rms > 0) || out.rms <= P.refine_rms || refinement >= P.max_refinements) break;
      if (!refine(*surf, pts, out.s, out.t, std::size_t(P.nu * P.nv))) break;
      out.refinements = refinement + 1;
      if (N < std::size_t(surf->nu * surf->nv)) break;
      R = regulariser(*surf);
      prev = std::numeric_limits<double>::infinity();
    }
    surf->coverage.fill(0);
    for (std::size_t k = 0; k < N; ++k) {
      const int a = std::clamp(int(out.s[k] * BSplineSurface::kCover), 0, BSplineSurface::kCover - 1);
      const int b = std::clamp(int(out.t[k] * BSplineSurface::kCover), 0, BSplineSurface::kCover - 1);
      surf->coverage[std::size_t(a + BSplineSurface::kCover * b)] = 1;
    }
    out.surface = surf;
    return out;
  }

  /// Boehm's knot insertion (The NURBS Book, A5.3 applied per row or column): the surface is
  /// unchanged, one control point more in that direction.
  static void insert_knot(BSplineSurface& surf, bool in_u, double x) {
    const int d = surf.degree;
    std::vector<double>& U = in_u ? surf.knots_u : surf.knots_v;
    const int n = in_u ? surf.nu : surf.nv;  // control points along the direction
    int k = d;
    while (k < n - 1 && x >= U[std::size_t(k + 1)]) ++k;
    const int nu1 = in_u ? surf.nu + 1 : surf.nu, nv1 = in_u ? surf.nv : surf.nv + 1;
    Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> Q(nu1 * nv1, 3);
    const int lines = in_u ? surf.nv : surf.nu;
    for (int l = 0; l < lines; ++l) {
      auto P = [&](int i) -> Eigen::Vector3d {
        return (in_u ? surf.ctrl.row(i + surf.nu * l) : surf.ctrl.row(l + surf.nu * i)).transpose();
      };
      auto put = [&](int i, const Eigen::Vector3d& v) {
        if (in_u) Q.row(i + nu1 * l) = v.transpose();
        else Q.row(l + nu1 * i) = v.transpose();
      };
      for (int i = 0; i <= n; ++i) {
        if (i <= k - d) put(i, P(i));
        else if (i > k) put(i, P(i - 1));
        else {
          const double alpha = (x - U[std::size_t(i)]) / (U[std::size_t(i + d)] - U[std::size_t(i)]);
          put(i, alpha * P(i) + (1 - alpha) * P(i - 1));
        }
      }
    }
    U.insert(U.begin() + k + 1, x);
    surf.ctrl = Q;
    if (in_u) surf.nu = nu1;
    else surf.nv = nv1;
    surf.update_basis();
  }

private:
  /// A degree-2 surface in power form, one biquadratic patch per pair of knot spans:
  /// S(x, y) = Σ_{i,j ≤ 2} P_ij x^i y^j in the span-local coordinates, rebuilt from the control
  /// points after every solve. The Newton steps of fitting evaluate S and its derivatives from it
  /// with about a third of the operations of basis functions and tensor product.
  struct BiquadraticPatches {
    const BSplineSurface* surf = nullptr;
    std::vector<Eigen::Vector3d> P;  ///< 9 per span pair (qu + spans_u·qv), index i + 3j

    void build(const BSplineSurface& s) {
      surf = &s;
      const int Su = s.poly_u.spans, Sv = s.poly_v.spans;
      P.assign(std::size_t(9 * Su * Sv), Eigen::Vector3d::Zero());
      for (int qv = 0; qv < Sv; ++qv)
        for (int qu = 0; qu < Su; ++qu) {
          Eigen::Vector3d* out = &P[std::size_t(9 * (qu + Su * qv))];
          const double* cu = &s.poly_u.c[std::size_t(qu * 9)];  // [a][i]
          const double* cv = &s.poly_v.c[std::size_t(qv * 9)];  // [b][j]
          for (int b = 0; b < 3; ++b)
            for (int a = 0; a < 3; ++a) {
              const Eigen::Vector3d c = s.ctrl.row((qu + a) + s.nu * (qv + b)).transpose();
              for (int j = 0; j < 3; ++j)
                for (int i = 0; i < 3; ++i) out[i + 3 * j] += (cu[3 * a + i] * cv[3 * b + j]) * c;
            }
        }
    }
    void eval(double s, double t, Eigen::Vector3d r[6]) const {
      double x, y;
      const int qu = surf->poly_u.locate(std::clamp(s, 0.0, 1.0), x), qv = surf->poly_v.locate(std::clamp(t, 0.0, 1.0), y);
      const double iu = surf->poly_u.inv_len[std::size_t(qu)], iv = surf->poly_v.inv_len[std::size_t(qv)];
      const Eigen::Vector3d* Q = &P[std::size_t(9 * (qu + surf->poly_u.spans * qv))];
      Eigen::Vector3d R[3], R1[3];  // per power of y: the polynomial in x and its x-derivative
      for (int j = 0; j < 3; ++j) {
        R[j] = Q[3 * j] + x * (Q[1 + 3 * j] + x * Q[2 + 3 * j]);
        R1[j] = Q[1 + 3 * j] + (2 * x) * Q[2 + 3 * j];
      }
      r[0] = R[0] + y * (R[1] + y * R[2]);
      r[1] = iu * (R1[0] + y * (R1[1] + y * R1[2]));
      r[2] = iv * (R[1] + (2 * y) * R[2]);
      r[3] = (2 * iu * iu) * (Q[2] + y * (Q[5] + y * Q[8]));
      r[4] = (iu * iv) * (R1[1] + (2 * y) * R1[2]);
      r[5] = (2 * iv * iv) * R[2];
    }
  };

  // ∫∫ over [0,1]² of Σ (B_ξξ B_ξξ + 2 B_ξη B_ξη + B_ηη B_ηη), by Gauss–Legendre quadrature with
  // degree + 1 points per knot span in each direction (exact for these piecewise polynomials).
  Eigen::MatrixXd regulariser(const BSplineSurface& s) const {
    const int M = s.nu * s.nv, d = s.degree;
    static const double gx[5][5] = {{0}, {-0.5773502691896258, 0.5773502691896258}, {-0.7745966692414834, 0, 0.7745966692414834},
                                    {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526},
                                    {-0.9061798459386640, -0.5384693101056831, 0, 0.5384693101056831, 0.9061798459386640}};
    static const double gw[5][5] = {{2}, {1, 1}, {0.5555555555555556, 0.8888888888888888, 0.5555555555555556},
                                    {0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538},
                                    {0.2369268850561891, 0.4786286704993665, 0.5688888888888889, 0.4786286704993665, 0.2369268850561891}};
    const int q = std::min(d, 4);  // q + 1 points
    Eigen::MatrixXd R = Eigen::MatrixXd::Zero(M, M);
    const int su_n = s.nu - d, sv_n = s.nv - d;
    for (int a = 0; a < su_n; ++a)
      for (int b = 0; b < sv_n; ++b)
        for (int i = 0; i <= q; ++i)
          for (int j = 0; j <= q; ++j) {
            const double u0 = s.knots_u[std::size_t(d + a)], lu = s.knots_u[std::size_t(d + a + 1)] - u0;
            const double v0 = s.knots_v[std::size_t(d + b)], lv = s.knots_v[std::size_t(d + b + 1)] - v0;
            if (!(lu > 0 && lv > 0)) continue;
            const double u = u0 + lu * (0.5 + 0.5 * gx[q][i]), v = v0 + lv * (0.5 + 0.5 * gx[q][j]);
            const double w = gw[q][i] * gw[q][j] * 0.25 * lu * lv;
            double du[3][8], dv[3][8];
            const int spu = detail::basis_derivatives(s.knots_u, s.nu, d, u, du);
            const int spv = detail::basis_derivatives(s.knots_v, s.nv, d, v, dv);
            std::vector<std::pair<int, std::array<double, 3>>> nz;
            for (int y = 0; y <= d; ++y)
              for (int x = 0; x <= d; ++x)
                nz.push_back({(spu - d + x) + s.nu * (spv - d + y), {du[2][x] * dv[0][y], du[1][x] * dv[1][y], du[0][x] * dv[2][y]}});
            for (const auto& [I, A] : nz)
              for (const auto& [J, B] : nz) R(I, J) += w * (A[0] * B[0] + 2 * A[1] * B[1] + A[2] * B[2]);
          }
    return R;
  }

  /// Chooses where to insert a knot: the signed residuals along the surface normal are binned
  /// per knot span and per half span in ξ and in η; the direction whose half-span means vary most
  /// (the shape the current spans cannot follow) gets a knot in the middle of its worst span.
  /// Returns false when no direction may grow.
  bool refine(BSplineSurface& surf, const std::vector<Eigen::Vector3d>& pts, const std::vector<double>& ps,
              const std::vector<double>& pt, std::size_t /*initial*/) const {
    const int d = surf.degree;
    struct Bins {
      std::vector<double> sum, n;
    };
    auto span_of = [&](const std::vector<double>& knots, int nctrl, double x) {
      int sp = d;
      while (sp < nctrl - 1 && x >= knots[std::size_t(sp + 1)]) ++sp;
      return sp;
    };
    // Two bins per span: (span - d) * 2 + (x beyond the span's middle).
    const int su_n = surf.nu - d, sv_n = surf.nv - d;
    Bins bu{std::vector<double>(std::size_t(2 * su_n), 0.0), std::vector<double>(std::size_t(2 * su_n), 0.0)};
    Bins bv{std::vector<double>(std::size_t(2 * sv_n), 0.0), std::vector<double>(std::size_t(2 * sv_n), 0.0)};
    std::vector<double> ss_u(std::size_t(su_n), 0.0), ss_v(std::size_t(sv_n), 0.0);
    for (std::size_t k = 0; k < pts.size(); ++k) {
      Eigen::Vector3d S, Su, Sv;
      surf.evaluate(ps[k], pt[k], &S, &Su, &Sv);
      Eigen::Vector3d n = Su.cross(Sv);
      const double nn = n.norm();
      if (!(nn > 0)) continue;
      const double r = (pts[k] - S).dot(n / nn);
      const int a = span_of(surf.knots_u, surf.nu, ps[k]), b = span_of(surf.knots_v, surf.nv, pt[k]);
      const double mu = 0.5 * (surf.knots_u[std::size_t(a)] + surf.knots_u[std::size_t(a + 1)]);
      const double mv = 0.5 * (surf.knots_v[std::size_t(b)] + surf.knots_v[std::size_t(b + 1)]);
      const std::size_t iu = std::size_t(2 * (a - d) + (ps[k] >= mu)), iv = std::size_t(2 * (b - d) + (pt[k] >= mv));
      bu.sum[iu] += r; bu.n[iu] += 1;
      bv.sum[iv] += r; bv.n[iv] += 1;
      ss_u[std::size_t(a - d)] += r * r;
      ss_v[std::size_t(b - d)] += r * r;
    }
    // Explained variance of the bin means (weighted): large when the residual follows ξ (or η).
    auto spread = [](const Bins& B) {
      double tot = 0, m = 0, v = 0;
      for (std::size_t i = 0; i < B.n.size(); ++i) { tot += B.n[i]; m += B.sum[i]; }
      if (!(tot > 0)) return 0.0;
      m /= tot;
      for (std::size_t i = 0; i < B.n.size(); ++i)
        if (B.n[i] > 0) v += B.n[i] * (B.sum[i] / B.n[i] - m) * (B.sum[i] / B.n[i] - m);
      return v / tot;
    };
    const bool can_u = surf.nu < params.max_ctrl, can_v = surf.nv < params.max_ctrl;
    if (!can_u && !can_v) return false;
    const bool in_u = can_u && (!can_v || spread(bu) >= spread(bv));
    const std::vector<double>& ss = in_u ? ss_u : ss_v;
    const int worst = int(std::max_element(ss.begin(), ss.end()) - ss.begin());
    const std::vector<double>& kn = in_u ? surf.knots_u : surf.knots_v;
    const double x = 0.5 * (kn[std::size_t(d + worst)] + kn[std::size_t(d + worst + 1)]);
    insert_knot(surf, in_u, x);
    return true;
  }

  void solve_control_points(BSplineSurface& s, const Eigen::Matrix<double, Eigen::Dynamic, 3>& pts, const std::vector<double>& ps,
                            const std::vector<double>& pt, const Eigen::MatrixXd& R) const {
    const int M = s.nu * s.nv, d = s.degree;
    const Eigen::Index N = pts.rows();
    Eigen::MatrixXd AtA = Eigen::MatrixXd::Zero(M, M);
    Eigen::Matrix<double, Eigen::Dynamic, 3> AtP;
    auto basis = [&](Eigen::Index k, int* idx, double* val) {
      double du[3][8], dv[3][8];
      const int spu = s.basis_u(ps[std::size_t(k)], du, 0);
      const int spv = s.basis_v(pt[std::size_t(k)], dv, 0);
      int n = 0;
      for (int y = 0; y <= d; ++y)
        for (int x = 0; x <= d; ++x) {
          idx[n] = (spu - d + x) + s.nu * (spv - d + y);
          val[n] = du[0][x] * dv[0][y];
          ++n;
        }
      return n;
    };
    int idx[64];
    double val[64];
    if (M <= 64) {
      // Small grids: the dense design matrix, stored transposed (a point's basis values are one
      // contiguous column), and one rank update, which vectorises. With a single knot span each
      // way every basis function is non-zero at every point, so no zero fill is needed.
      const bool full = s.nu == d + 1 && s.nv == d + 1;
      Eigen::MatrixXd At = full ? Eigen::MatrixXd(M, N) : Eigen::MatrixXd::Zero(M, N);
      if (full && d == 2 && s.tables_current()) {  // the default 3 × 3 biquadratic grid, unrolled
        for (Eigen::Index k = 0; k < N; ++k) {
          double du[3][8], dv[3][8];
          s.poly_u.eval<2, 0>(ps[std::size_t(k)], du);
          s.poly_v.eval<2, 0>(pt[std::size_t(k)], dv);
          double* col = At.col(k).data();
          for (int y = 0; y < 3; ++y)
            for (int x = 0; x < 3; ++x) col[3 * y + x] = du[0][x] * dv[0][y];
        }
      } else {
        for (Eigen::Index k = 0; k < N; ++k) {
          const int n = basis(k, idx, val);
          double* col = At.col(k).data();
          for (int a = 0; a < n; ++a) col[idx[a]] = val[a];
        }
      }
      AtA.selfadjointView<Eigen::Lower>().rankUpdate(At);
      AtA.triangularView<Eigen::StrictlyUpper>() = AtA.transpose();
      AtP.noalias() = At * pts;
    } else {
      AtP = Eigen::Matrix<double, Eigen::Dynamic, 3>::Zero(M, 3);
      for (Eigen::Index k = 0; k < N; ++k) {
        const int n = basis(k, idx, val);
        for (int a = 0; a < n; ++a) {
          AtP.row(idx[a]) += val[a] * pts.row(k);
          for (int b = 0; b < n; ++b) AtA(idx[a], idx[b]) += val[a] * val[b];
        }
      }
    }
    // Data term ½‖A C − P‖², smoothness w_s ∫‖S''‖² (factor 2: derivative of w_s CᵀRC).
    const Eigen::MatrixXd Hm = AtA + 2.0 * params.smoothness * R + 1e-12 * Eigen::MatrixXd::Identity(M, M);
    s.ctrl = Hm.ldlt().solve(AtP);
  }
};

}  // namespace gestalt
