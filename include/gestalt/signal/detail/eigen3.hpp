#pragma once
/// \file eigen3.hpp
/// Closed-form smallest eigenpair of a symmetric positive semi-definite 3×3 matrix, the per-pixel
/// kernel of normal estimation. No trigonometry: the smallest root of the characteristic cubic is
/// found by Newton's method from 0, which for a PSD matrix climbs monotonically to it (the cubic
/// is increasing and concave on [0, λ0]); the eigenvector is the largest cross product of two rows
/// of A − λ0·I.
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace gestalt::detail {

/// Smallest eigenvalue λ0 and its unit eigenvector of the symmetric matrix
/// [a00 a01 a02; a01 a11 a12; a02 a12 a22]. Returns false when the eigenvector is undefined
/// (λ0 has multiplicity > 1, e.g. collinear or identical points). trace receives λ0 + λ1 + λ2.
inline bool smallest_eigen_sym3(double a00, double a01, double a02, double a11, double a12, double a22, double& lambda0,
                                Eigen::Vector3d& vec, double& trace) {
  const double c2 = a00 + a11 + a22;
  const double c1 = a00 * a11 + a00 * a22 + a11 * a22 - a01 * a01 - a02 * a02 - a12 * a12;
  const double c0 = a00 * (a11 * a22 - a12 * a12) - a01 * (a01 * a22 - a12 * a02) + a02 * (a01 * a12 - a11 * a02);
  trace = c2;
  if (!(c2 > 0)) return false;
  // Newton from 0: the first step gives c0/c1, λ0 up to a factor (1 + O(λ0/λ1)), and each
  // further step squares the relative error, so well-separated (planar) cases stop after 2–3.
  double l = 0;
  if (c0 > 0 && c1 > 0) {
    for (int it = 0; it < 16; ++it) {
      const double f = ((l - c2) * l + c1) * l - c0;
      const double df = (3 * l - 2 * c2) * l + c1;
      if (!(df > 0)) break;
      const double step = f / df;
      l -= step;
      if (std::abs(step) <= 1e-10 * l) break;
    }
  }
  lambda0 = l < 0 ? 0 : l;
  const Eigen::Vector3d r0(a00 - lambda0, a01, a02), r1(a01, a11 - lambda0, a12), r2(a02, a12, a22 - lambda0);
  const Eigen::Vector3d x01 = r0.cross(r1), x02 = r0.cross(r2), x12 = r1.cross(r2);
  const double d01 = x01.squaredNorm(), d02 = x02.squaredNorm(), d12 = x12.squaredNorm();
  double dmax = d01;
  vec = x01;
  if (d02 > dmax) { dmax = d02; vec = x02; }
  if (d12 > dmax) { dmax = d12; vec = x12; }
  // The rows span a plane only when the other two eigenvalues are clearly above λ0.
  if (!(dmax > 1e-20 * c2 * c2 * c2 * c2)) return false;
  vec /= std::sqrt(dmax);
  return true;
}

}  // namespace gestalt::detail
