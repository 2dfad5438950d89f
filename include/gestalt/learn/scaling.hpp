#pragma once
/// \file scaling.hpp
/// Per-feature linear scaling to [lower, upper] (default [−1, 1]) fitted on training data, as
/// libsvm's svm-scale does. Values outside the training range map linearly outside the target
/// range (svm-scale's behaviour) unless clamp is set; a feature constant in training maps to the
/// middle of the target range.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/learn/dataset.hpp"

namespace gestalt {

/// Linear scaling of each feature from its training range [min, max] to [lower, upper], as
/// libsvm's svm-scale does (and in its file format: learn/svm_io.hpp).
struct FeatureScaler {
  double lower = -1.0;      ///< a feature's training minimum maps here
  double upper = 1.0;       ///< a feature's training maximum maps here
  bool clamp = false;       ///< clamp scaled values to [lower, upper]
  std::vector<double> min;  ///< per feature: training minimum
  std::vector<double> max;  ///< per feature: training maximum

  bool fitted() const { return !min.empty(); }    ///< fit() (or a read) has run
  std::size_t dim() const { return min.size(); }  ///< features

  /// Takes each column's range from X; throws InvalidArgument on empty data or a non-finite value.
  void fit(const FeatureMatrix& X) {
    detail::require(X.rows() > 0 && X.cols() > 0, "FeatureScaler::fit: empty data");
    detail::require(lower < upper, "FeatureScaler: lower must be < upper");
    min.assign(std::size_t(X.cols()), std::numeric_limits<double>::infinity());
    max.assign(std::size_t(X.cols()), -std::numeric_limits<double>::infinity());
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      for (Eigen::Index k = 0; k < X.cols(); ++k) {
        const double v = X(i, k);
        detail::require(std::isfinite(v), "FeatureScaler::fit: feature " + std::to_string(k) + " of sample " + std::to_string(i) + " is not finite");
        min[std::size_t(k)] = std::min(min[std::size_t(k)], v);
        max[std::size_t(k)] = std::max(max[std::size_t(k)], v);
      }
  }
  /// Feature k's value v scaled; the midpoint for a feature that was constant in training.
  double scale(std::size_t k, double v) const {
    if (max[k] <= min[k]) return (lower + upper) / 2;
    double s = lower + (upper - lower) * (v - min[k]) / (max[k] - min[k]);
    if (clamp) s = std::clamp(s, lower, upper);
    return s;
  }
  /// Scales x[0..dim()) in place.
  void apply(double* x) const {
    for (std::size_t k = 0; k < min.size(); ++k) x[k] = scale(k, x[k]);
  }
  /// Every row of X scaled; X must have dim() columns.
  FeatureMatrix apply(const FeatureMatrix& X) const {
    detail::require(std::size_t(X.cols()) == dim(), "FeatureScaler::apply: feature count differs from the fitted one");
    FeatureMatrix Y = X;
    for (Eigen::Index i = 0; i < Y.rows(); ++i) apply(Y.row(i).data());
    return Y;
  }
};

}  // namespace gestalt
