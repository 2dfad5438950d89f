#pragma once
/// \file bspline_surface.hpp
/// Tensor-product B-spline surfaces (Richtsfeld's thesis §4.6.2): S(ξ, η) = Σ_i Σ_j N_i,d(ξ)
/// N_j,d(η) c_ij on a u × v grid of control points, clamped uniform knots, (ξ, η) ∈ [0, 1]²;
/// basis functions by the Cox–de Boor recursion and in power form per span, evaluation and
/// closest points. The fitter is primitive/bspline.hpp.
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

namespace gestalt {

namespace detail {
/// Clamped uniform knot vector of n control points and degree d: d + 1 zeros, uniform interior,
/// d + 1 ones.
inline std::vector<double> clamped_knots(int n, int d) {
  std::vector<double> k(std::size_t(n + d + 1));
  const int spans = n - d;
  for (int i = 0; i < n + d + 1; ++i) k[std::size_t(i)] = std::clamp(double(i - d) / spans, 0.0, 1.0);
  return k;
}

/// Basis functions N_{span−d..span, d}(x) and their first and second derivatives (The NURBS Book,
/// algorithm A2.3), written into ders[0..2][0..d]; only up to derivative `want` (0, 1 or 2; the
/// rest is left unset). Returns the span index.
/// D > 0 fixes the degree at compile time (loops unroll); D = 0 takes it from d.
template <int D>
inline int basis_derivatives_impl(const std::vector<double>& knots, int n, int d_runtime, double x, double ders[3][8], int want) {
  const int d = D > 0 ? D : d_runtime;
  // Span: largest s with knots[s] <= x < knots[s+1], clamped to the last span at x = 1.
  // Clamped uniform knots: the span follows from x directly.
  const int spans = n - d;
  int s = d + std::min(spans - 1, std::max(0, int(x * spans)));
  while (s > d && x < knots[std::size_t(s)]) --s;  // guard rounding at span borders
  while (s < n - 1 && x >= knots[std::size_t(s + 1)]) ++s;
  constexpr int K = D > 0 ? D + 1 : 8;  // array extent (zeroed: small when the degree is fixed)
  double ndu[K][K], left[K], right[K], a[2][K] = {};
  ndu[0][0] = 1.0;
  for (int j = 1; j <= d; ++j) {
    left[j] = x - knots[std::size_t(s + 1 - j)];
    right[j] = knots[std::size_t(s + j)] - x;
    double saved = 0.0;
    for (int r = 0; r < j; ++r) {
      ndu[j][r] = right[r + 1] + left[j - r];
      const double temp = ndu[r][j - 1] / ndu[j][r];
      ndu[r][j] = saved + right[r + 1] * temp;
      saved = left[j - r] * temp;
    }
    ndu[j][j] = saved;
  }
  for (int j = 0; j <= d; ++j) ders[0][j] = ndu[j][d];
  if (want <= 0) return s;
  const int nd = std::min(std::min(2, want), d);
  for (int r = 0; r <= d; ++r) {
    int s1 = 0, s2 = 1;
    a[0][0] = 1.0;
    for (int k = 1; k <= nd; ++k) {
      double dd = 0.0;
      const int rk = r - k, pk = d - k;
      if (r >= k) {
        a[s2][0] = a[s1][0] / ndu[pk + 1][rk];
        dd = a[s2][0] * ndu[rk][pk];
      }
      const int j1 = rk >= -1 ? 1 : -rk;
      const int j2 = (r - 1 <= pk) ? k - 1 : d - r;
      for (int j = j1; j <= j2; ++j) {
        a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j];
        dd += a[s2][j] * ndu[rk + j][pk];
      }
      if (r <= pk) {
        a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
        dd += a[s2][k] * ndu[r][pk];
      }
      ders[k][r] = dd;
      std::swap(s1, s2);
    }
  }
  double f = d;
  for (int k = 1; k <= nd; ++k) {
    for (int j = 0; j <= d; ++j) ders[k][j] *= f;
    f *= d - k;
  }
  for (int k = nd + 1; k <= std::min(2, want); ++k)
    for (int j = 0; j <= d; ++j) ders[k][j] = 0;
  return s;
}
inline int basis_derivatives(const std::vector<double>& knots, int n, int d, double x, double ders[3][8], int want = 2) {
  switch (d) {
    case 1: return basis_derivatives_impl<1>(knots, n, d, x, ders, want);
    case 2: return basis_derivatives_impl<2>(knots, n, d, x, ders, want);
    case 3: return basis_derivatives_impl<3>(knots, n, d, x, ders, want);
    default: return basis_derivatives_impl<0>(knots, n, d, x, ders, want);
  }
}
/// Power form of the basis functions of one knot vector, span by span: on span q
/// (knots[d + q] <= x < knots[d + q + 1]) the d + 1 non-zero functions N_{q..q+d} are
/// N_{q+j}(x) = Σ_p c[(q·(d+1) + j)·(d+1) + p] · t^p with t = (x − knots[d + q]) / (span length),
/// so values and derivatives cost a few multiply-adds instead of the Cox–de Boor recursion
/// (the hot path of fitting: closest-point Newton steps and the design matrix). The coefficients
/// are interpolated from the recursion at d + 1 points per span (exact up to rounding).
struct SpanPolynomials {
  int degree = -1, spans = 0;
  std::vector<double> start, inv_len, c;

  void build(const std::vector<double>& knots, int n, int d) {
    degree = d;
    spans = n - d;
    const int K = d + 1;
    start.assign(std::size_t(spans), 0.0);
    inv_len.assign(std::size_t(spans), 0.0);
    c.assign(std::size_t(spans * K * K), 0.0);
    Eigen::MatrixXd V(K, K), B(K, K);
    for (int q = 0; q < spans; ++q) {
      const double x0 = knots[std::size_t(d + q)], len = knots[std::size_t(d + q + 1)] - x0;
      start[std::size_t(q)] = x0;
      if (!(len > 0)) continue;  // empty span (repeated interior knot): never selected
      inv_len[std::size_t(q)] = 1.0 / len;
      for (int m = 0; m < K; ++m) {
        const double t = (m + 0.5) / K;
        double ders[3][8];
        const int sp = basis_derivatives(knots, n, d, x0 + t * len, ders, 0);
        for (int p = 0; p < K; ++p) V(m, p) = std::pow(t, p);
        for (int j = 0; j < K; ++j) B(m, j) = sp == d + q ? ders[0][j] : 0.0;
      }
      const Eigen::MatrixXd C = V.fullPivLu().solve(B);  // C(p, j)
      for (int j = 0; j < K; ++j)
        for (int p = 0; p < K; ++p) c[std::size_t((q * K + j) * K + p)] = C(p, j);
    }
  }
  bool matches(int n, int d) const { return degree == d && spans == n - d && spans > 0; }

  /// Span q of x ∈ [0, 1] and the local coordinate t ∈ [0, 1] in it.
  int locate(double x, double& t) const {
    int q = std::min(spans - 1, std::max(0, int(x * spans)));
    while (q > 0 && x < start[std::size_t(q)]) --q;  // non-uniform knots (after insertion), rounding
    while (q < spans - 1 && x >= start[std::size_t(q + 1)]) ++q;
    t = (x - start[std::size_t(q)]) * inv_len[std::size_t(q)];
    return q;
  }

  /// Values (and first and second derivatives, up to order W) of the d + 1 functions non-zero
  /// at x ∈ [0, 1], as basis_derivatives; returns the span index (d + q) like it. D = 0: the
  /// runtime degree.
  template <int D, int W>
  int eval(double x, double ders[3][8]) const {
    const int d = D > 0 ? D : degree, K = d + 1;
    double t;
    const int q = locate(x, t);
    const double il = inv_len[std::size_t(q)];
    const double* cq = &c[std::size_t(q * K * K)];
    for (int j = 0; j < K; ++j) {
      const double* cj = cq + j * K;
      double v = cj[d], d1 = d * cj[d], d2 = d * (d - 1) * cj[d];
      for (int p = d - 1; p >= 0; --p) {
        v = v * t + cj[p];
        if (W >= 1 && p >= 1) d1 = d1 * t + p * cj[p];
        if (W >= 2 && p >= 2) d2 = d2 * t + p * (p - 1) * cj[p];
      }
      ders[0][j] = v;
      if (W >= 1) ders[1][j] = d >= 1 ? d1 * il : 0.0;
      if (W >= 2) ders[2][j] = d >= 2 ? d2 * il * il : 0.0;
    }
    return d + q;
  }
};
/// Closest-point parameters of p by Newton's method on ½‖S − p‖² from (s, t), kept in [0, 1]²;
/// eval(s, t, r) writes S, S_ξ, S_η, S_ξξ, S_ξη, S_ηη into r[0..5]. When first_residual is
/// given, it receives ‖S(ξ, η) − p‖² at the starting parameters.
template <class Eval>
void newton_closest(const Eval& eval, const Eigen::Vector3d& p, double& s, double& t, int steps, double* first_residual) {
  for (int it = 0; it < steps; ++it) {
    Eigen::Vector3d r6[6];
    eval(s, t, r6);
    const Eigen::Vector3d &Su = r6[1], &Sv = r6[2];
    const Eigen::Vector3d r = r6[0] - p;
    if (it == 0 && first_residual) *first_residual = r.squaredNorm();
    const Eigen::Vector2d g(Su.dot(r), Sv.dot(r));
    // 2 × 2 symmetric solves in closed form.
    const double j00 = Su.dot(Su), j01 = Su.dot(Sv), j11 = Sv.dot(Sv);
    const double h00 = j00 + r6[3].dot(r), h01 = j01 + r6[4].dot(r), h11 = j11 + r6[5].dot(r);
    Eigen::Vector2d step;
    const double dh = h00 * h11 - h01 * h01;
    if (dh > 1e-18 && h00 > 0)
      step = Eigen::Vector2d(h11 * g.x() - h01 * g.y(), h00 * g.y() - h01 * g.x()) / dh;
    else {  // fall back to Gauss–Newton when the full Hessian is not positive definite
      const double dj = j00 * j11 - j01 * j01;
      if (!(dj > 1e-24)) break;
      step = Eigen::Vector2d(j11 * g.x() - j01 * g.y(), j00 * g.y() - j01 * g.x()) / dj;
    }
    s = std::clamp(s - step.x(), 0.0, 1.0);
    t = std::clamp(t - step.y(), 0.0, 1.0);
    if (step.squaredNorm() < 1e-14) break;
  }
}
}  // namespace detail

/// A fitted B-spline surface with the parameter region its points cover.
struct BSplineSurface {
  int degree = 2;                                                  ///< polynomial degree in both directions
  int nu = 3;                                                      ///< control points along u
  int nv = 3;                                                      ///< control points along v
  std::vector<double> knots_u;                                     ///< clamped knot vector along u, in [0, 1]
  std::vector<double> knots_v;                                     ///< clamped knot vector along v, in [0, 1]
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> ctrl;  ///< control points (rows), index i + nu·j
  /// Coverage of the parameter square by the fitted points: kCover × kCover cells.
  static constexpr int kCover = 16;
  std::array<std::uint8_t, kCover * kCover> coverage{};  ///< 1 where a cell holds fitted points

  std::size_t parameters() const { return std::size_t(3 * nu * nv); }  ///< model parameters (for MDL): 3 per control point

  /// Rebuilds the power-form basis tables from the knot vectors (the fitter and insert_knot call
  /// it; call it after changing knots_u or knots_v by hand: the tables are checked against the
  /// degree and grid size, not against the knot values). Without tables for the current degree
  /// and grid, evaluate() falls back to the Cox–de Boor recursion (same results up to rounding).
  void update_basis() {
    poly_u.build(knots_u, nu, degree);
    poly_v.build(knots_v, nv, degree);
  }
  /// Basis functions along u (v) at x, as detail::basis_derivatives; returns the span.
  int basis_u(double x, double ders[3][8], int want) const { return basis(poly_u, knots_u, nu, x, ders, want); }
  /// The same along v.
  int basis_v(double x, double ders[3][8], int want) const { return basis(poly_v, knots_v, nv, x, ders, want); }

  /// Point and derivatives at (ξ, η) ∈ [0, 1]²; any of the outputs may be null.
  void evaluate(double s, double t, Eigen::Vector3d* S, Eigen::Vector3d* Su = nullptr, Eigen::Vector3d* Sv = nullptr, Eigen::Vector3d* Suu = nullptr,
                Eigen::Vector3d* Suv = nullptr, Eigen::Vector3d* Svv = nullptr) const {
    const int want = (Suu || Suv || Svv) ? 2 : (Su || Sv) ? 1 : 0;
    Eigen::Vector3d r[6];
    if (want == 0)
      evaluate_impl<0>(s, t, r);
    else if (want == 1)
      evaluate_impl<1>(s, t, r);
    else
      evaluate_impl<2>(s, t, r);
    if (S) *S = r[0];
    if (Su) *Su = r[1];
    if (Sv) *Sv = r[2];
    if (Suu) *Suu = r[3];
    if (Suv) *Suv = r[4];
    if (Svv) *Svv = r[5];
  }
  /// The surface point at (ξ, η) ∈ [0, 1]².
  Eigen::Vector3d point(double s, double t) const {
    Eigen::Vector3d p;
    evaluate(s, t, &p);
    return p;
  }

  /// Closest-point parameters of p by Newton's method on ½‖S − p‖², from (s, t); stays in [0, 1]².
  /// When first_residual is given, it receives ‖S(ξ, η) − p‖² at the starting parameters.
  void closest(const Eigen::Vector3d& p, double& s, double& t, int steps = 4, double* first_residual = nullptr) const {
    detail::newton_closest([this](double a, double b, Eigen::Vector3d* r) { evaluate_impl<2>(a, b, r); }, p, s, t, steps, first_residual);
  }
  /// True when (ξ, η) lies in a parameter cell that fitted points covered.
  bool covers(double s, double t) const {
    const int a = std::clamp(int(s * kCover), 0, kCover - 1), b = std::clamp(int(t * kCover), 0, kCover - 1);
    return coverage[std::size_t(a + kCover * b)] != 0;
  }

private:
  friend struct BSplineFitter;
  detail::SpanPolynomials poly_u, poly_v;
  bool tables_current() const { return poly_u.matches(nu, degree) && poly_v.matches(nv, degree); }
  template <int W>
  void evaluate_impl(double s, double t, Eigen::Vector3d r[6]) const {
    double bu[3][8], bv[3][8];
    int su, sv;
    s = std::clamp(s, 0.0, 1.0);
    t = std::clamp(t, 0.0, 1.0);
    if (tables_current() && degree == 2) {  // the default degree, unrolled
      su = poly_u.eval<2, W>(s, bu);
      sv = poly_v.eval<2, W>(t, bv);
      tensor<2, W>(su, sv, bu, bv, r);
      return;
    }
    if (tables_current()) {
      su = poly_u.eval<0, W>(s, bu);
      sv = poly_v.eval<0, W>(t, bv);
    } else {
      su = detail::basis_derivatives(knots_u, nu, degree, s, bu, W);
      sv = detail::basis_derivatives(knots_v, nv, degree, t, bv, W);
    }
    tensor<0, W>(su, sv, bu, bv, r);
  }
  /// Tensor product in two passes: along u per control row, then along v.
  template <int D, int W>
  void tensor(int su, int sv, const double bu[3][8], const double bv[3][8], Eigen::Vector3d r[6]) const {
    const int d = D > 0 ? D : degree;
    for (int k = 0; k < 6; ++k) r[k].setZero();
    for (int b = 0; b <= d; ++b) {
      Eigen::Vector3d row0 = Eigen::Vector3d::Zero(), row1 = Eigen::Vector3d::Zero(), row2 = Eigen::Vector3d::Zero();
      const double* base = ctrl.data() + 3 * std::size_t((su - d) + nu * (sv - d + b));
      for (int a = 0; a <= d; ++a) {
        const Eigen::Map<const Eigen::Vector3d> c(base + 3 * a);
        row0 += bu[0][a] * c;
        if (W >= 1) row1 += bu[1][a] * c;
        if (W >= 2) row2 += bu[2][a] * c;
      }
      r[0] += bv[0][b] * row0;
      if (W >= 1) {
        r[1] += bv[0][b] * row1;
        r[2] += bv[1][b] * row0;
      }
      if (W >= 2) {
        r[3] += bv[0][b] * row2;
        r[4] += bv[1][b] * row1;
        r[5] += bv[2][b] * row0;
      }
    }
  }
  int basis(const detail::SpanPolynomials& P, const std::vector<double>& knots, int n, double x, double ders[3][8], int want) const {
    if (!tables_current()) return detail::basis_derivatives(knots, n, degree, x, ders, want);
    if (degree == 2) return want == 0 ? P.eval<2, 0>(x, ders) : want == 1 ? P.eval<2, 1>(x, ders) : P.eval<2, 2>(x, ders);
    return want == 0 ? P.eval<0, 0>(x, ders) : want == 1 ? P.eval<0, 1>(x, ders) : P.eval<0, 2>(x, ders);
  }
};

}  // namespace gestalt
