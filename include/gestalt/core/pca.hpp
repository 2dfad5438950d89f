#pragma once
/// \file pca.hpp
/// Principal components of a 3D point set, written once for every fit that needs them: the
/// support plane, the table plane of a labelled frame, the B-spline fitter's frame and the
/// objects' oriented boxes.
#include <cstddef>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

namespace gestalt::detail {

/// Mean and scatter matrix Σ (p − mean)(p − mean)ᵀ of n points (metres, metres²).
struct PointScatter {
  std::size_t n = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  /// Eigen-decomposition of the scatter: eigenvalues ascending, so eigenvectors().col(0) is the
  /// normal of the total-least-squares plane and eigenvalues()(0) its sum of squared distances.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solve() const { return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter); }
};

/// The scatter of the points that for_each_point(f) passes to f(const Eigen::Vector3d&); it is
/// called twice (mean, then scatter about it), so it must visit the same points each time. The
/// mean of no points is zero.
template <class ForEachPoint>
PointScatter point_scatter(ForEachPoint&& for_each_point) {
  PointScatter s;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for_each_point([&](const Eigen::Vector3d& p) {
    sum += p;
    ++s.n;
  });
  if (s.n == 0) return s;
  s.mean = sum / double(s.n);
  // The six distinct sums of the symmetric scatter, each added in point order (what
  // `scatter += d dᵀ` adds to each entry, as d_i·d_j = d_j·d_i), without its three repeats.
  double xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  for_each_point([&](const Eigen::Vector3d& p) {
    const double dx = p.x() - s.mean.x(), dy = p.y() - s.mean.y(), dz = p.z() - s.mean.z();
    xx += dx * dx;
    xy += dx * dy;
    xz += dx * dz;
    yy += dy * dy;
    yz += dy * dz;
    zz += dz * dz;
  });
  s.scatter << xx, xy, xz, xy, yy, yz, xz, yz, zz;
  return s;
}

}  // namespace gestalt::detail
