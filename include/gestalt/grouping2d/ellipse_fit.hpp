#pragma once
/// \file ellipse_fit.hpp
/// Direct least-squares ellipse fitting (Fitzgibbon, Pilu & Fisher 1999) in the numerically
/// stable formulation of Halíř & Flusser (1998), on centred and scaled coordinates.
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

namespace gestalt::grouping2d {

/// An image ellipse: centre, semi-axes a ≥ b (pixels) and the angle of the a axis (radians,
/// from the u axis towards v).
struct Ellipse {
  Eigen::Vector2d centre{0, 0};  ///< pixels
  double a = 0;                  ///< semi-major axis, pixels
  double b = 0;                  ///< semi-minor axis, pixels
  double angle = 0;              ///< of the major axis, radians from u towards v
  double significance = 0;  ///< supported circumference (pixels)
  double support = 0;       ///< share of the circumference with edge support, in [0, 1]
  std::vector<int> arcs;    ///< the arcs it was fitted to
  Eigen::Vector2d major_axis() const { return {std::cos(angle), std::sin(angle)}; }   ///< unit direction of a
  Eigen::Vector2d minor_axis() const { return {-std::sin(angle), std::cos(angle)}; }  ///< unit direction of b
  /// The point at parameter t (radians).
  Eigen::Vector2d point(double t) const { return centre + a * std::cos(t) * major_axis() + b * std::sin(t) * minor_axis(); }
  /// The two ends of the major axis (the vertices).
  Eigen::Vector2d vertex(int k) const { return k == 0 ? Eigen::Vector2d(centre + a * major_axis()) : Eigen::Vector2d(centre - a * major_axis()); }
  /// Approximate distance (pixels) of q from the ellipse: first-order (Sampson) distance
  /// |f| / |∇f| of the implicit form f = (x/a)² + (y/b)² − 1 in the ellipse's frame.
  double distance(const Eigen::Vector2d& q) const {
    const Eigen::Vector2d d = q - centre;
    const double x = d.dot(major_axis()), y = d.dot(minor_axis());
    const double f = (x / a) * (x / a) + (y / b) * (y / b) - 1;
    const double g = 2 * std::sqrt(x * x / (a * a * a * a) + y * y / (b * b * b * b));
    if (g <= 1e-12) return b;
    return std::abs(f) / g;
  }
  /// Ellipse parameter angle of q.
  double parameter(const Eigen::Vector2d& q) const {
    const Eigen::Vector2d d = q - centre;
    return std::atan2(d.dot(minor_axis()) / b, d.dot(major_axis()) / a);
  }
  /// Circumference, pixels (Ramanujan's approximation).
  double circumference() const {
    const double h = (a - b) * (a - b) / ((a + b) * (a + b));
    return M_PI * (a + b) * (1 + 3 * h / (10 + std::sqrt(4 - 3 * h)));
  }
};

/// Fits an ellipse to the points; false when fewer than 6 points or the best conic is not an
/// ellipse (collinear or hyperbolic data).
inline bool fit_ellipse(const std::vector<Eigen::Vector2d>& pts, Ellipse& out) {
  const int n = int(pts.size());
  if (n < 6) return false;
  Eigen::Vector2d mean(0, 0);
  for (const auto& p : pts) mean += p;
  mean /= n;
  double scale = 0;
  for (const auto& p : pts) scale += (p - mean).norm();
  scale /= n;
  if (!(scale > 1e-9)) return false;
  Eigen::MatrixXd D1(n, 3), D2(n, 3);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d q = (pts[std::size_t(i)] - mean) / scale;
    D1.row(i) << q.x() * q.x(), q.x() * q.y(), q.y() * q.y();
    D2.row(i) << q.x(), q.y(), 1.0;
  }
  const Eigen::Matrix3d S1 = D1.transpose() * D1, S2 = D1.transpose() * D2, S3 = D2.transpose() * D2;
  Eigen::FullPivLU<Eigen::Matrix3d> lu(S3);
  if (!lu.isInvertible()) return false;
  const Eigen::Matrix3d T = -lu.inverse() * S2.transpose();
  const Eigen::Matrix3d M = S1 + S2 * T;
  Eigen::Matrix3d Mc;
  Mc.row(0) = M.row(2) / 2;
  Mc.row(1) = -M.row(1);
  Mc.row(2) = M.row(0) / 2;
  Eigen::EigenSolver<Eigen::Matrix3d> es(Mc);
  if (es.info() != Eigen::Success) return false;
  int best = -1;
  double best_cond = 0;
  Eigen::Vector3d a1 = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d v = es.eigenvectors().col(k).real();
    const double cond = 4 * v(0) * v(2) - v(1) * v(1);
    if (cond > 0 && (best < 0 || cond > best_cond)) {
      best = k;
      best_cond = cond;
      a1 = v;
    }
  }
  if (best < 0) return false;
  const Eigen::Vector3d a2 = T * a1;
  // Conic A x² + B xy + C y² + D x + E y + F = 0 in normalised coordinates.
  const double A = a1(0), B = a1(1), C = a1(2), D = a2(0), E = a2(1), F = a2(2);
  Eigen::Matrix2d Q;
  Q << 2 * A, B, B, 2 * C;
  const Eigen::Vector2d c = Q.fullPivLu().solve(Eigen::Vector2d(-D, -E));
  if (!c.allFinite()) return false;
  const double Fc = A * c.x() * c.x() + B * c.x() * c.y() + C * c.y() * c.y() + D * c.x() + E * c.y() + F;
  Eigen::Matrix2d Mq;
  Mq << A, B / 2, B / 2, C;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> se(Mq);
  const double l0 = se.eigenvalues()(0), l1 = se.eigenvalues()(1);
  const double s0 = -Fc / l0, s1 = -Fc / l1;
  if (!(s0 > 0 && s1 > 0)) return false;
  // Larger semi-axis belongs to the smaller eigenvalue magnitude.
  const double r0 = std::sqrt(s0), r1 = std::sqrt(s1);
  const Eigen::Vector2d e0 = se.eigenvectors().col(0), e1 = se.eigenvectors().col(1);
  Ellipse e;
  e.centre = mean + scale * c;
  if (r0 >= r1) {
    e.a = r0 * scale;
    e.b = r1 * scale;
    e.angle = std::atan2(e0.y(), e0.x());
  } else {
    e.a = r1 * scale;
    e.b = r0 * scale;
    e.angle = std::atan2(e1.y(), e1.x());
  }
  if (!(std::isfinite(e.a) && std::isfinite(e.b) && e.b > 0)) return false;
  out = e;
  return true;
}

}  // namespace gestalt::grouping2d
