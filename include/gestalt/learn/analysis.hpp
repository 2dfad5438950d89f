#pragma once
/// \file analysis.hpp
/// Feature and model analysis: F-score per feature (Chen & Lin 2006), balanced error rate,
/// k-fold cross-validation of any Classifier and a (C, γ) grid search for the SVM.
#include <cmath>
#include <algorithm>
#include <limits>
#include <vector>

#include "gestalt/learn/classifier.hpp"
#include "gestalt/learn/dataset.hpp"
#include "gestalt/learn/detail/rng.hpp"

namespace gestalt {

/// F-score of each feature: (x̄⁺ − x̄)² + (x̄⁻ − x̄)² over the sum of the two class variances
/// (unbiased). Larger means more discriminative; 0 for a constant feature.
inline std::vector<double> feature_fscores(const FeatureMatrix& X, const std::vector<int>& y) {
  detail::check_training_set(X, y, "feature_fscores");
  const Eigen::Index d = X.cols();
  std::vector<double> out(std::size_t(d), 0.0);
  for (Eigen::Index k = 0; k < d; ++k) {
    double sp = 0, sn = 0, np = 0, nn = 0;
    for (Eigen::Index i = 0; i < X.rows(); ++i) (y[std::size_t(i)] ? (sp += X(i, k), np += 1) : (sn += X(i, k), nn += 1));
    const double mp = sp / np, mn = sn / nn, m = (sp + sn) / (np + nn);
    double vp = 0, vn = 0;
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      const double v = X(i, k);
      if (y[std::size_t(i)]) vp += (v - mp) * (v - mp);
      else vn += (v - mn) * (v - mn);
    }
    vp = np > 1 ? vp / (np - 1) : 0;
    vn = nn > 1 ? vn / (nn - 1) : 0;
    const double num = (mp - m) * (mp - m) + (mn - m) * (mn - m);
    out[std::size_t(k)] = vp + vn > 0 ? num / (vp + vn) : (num > 0 ? std::numeric_limits<double>::infinity() : 0.0);
  }
  return out;
}

/// Balanced error rate: ½ (FN / P + FP / N) of predictions against truth (both in {0, 1}).
inline double balanced_error_rate(const std::vector<int>& truth, const std::vector<int>& pred) {
  detail::require(truth.size() == pred.size() && !truth.empty(), "balanced_error_rate: truth and predictions must be non-empty and of equal size");
  double P = 0, N = 0, fn = 0, fp = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (truth[i]) { P += 1; fn += pred[i] ? 0 : 1; }
    else { N += 1; fp += pred[i] ? 1 : 0; }
  }
  return 0.5 * ((P > 0 ? fn / P : 0) + (N > 0 ? fp / N : 0));
}

/// Out-of-fold P(y = 1) of every sample from k-fold cross-validation (seeded folds).
template <class Classifier>
std::vector<double> cross_validate(const Classifier& proto, const FeatureMatrix& X, const std::vector<int>& y, int folds = 5,
                                   std::uint64_t seed = 1) {
  detail::check_training_set(X, y, "cross_validate");
  detail::require(folds >= 2 && std::size_t(folds) <= y.size(), "cross_validate: folds must be in [2, samples]");
  const std::size_t l = y.size(), k = std::size_t(folds);
  std::vector<std::size_t> perm(l);
  for (std::size_t i = 0; i < l; ++i) perm[i] = i;
  detail::seeded_shuffle(perm, seed);
  std::vector<double> prob(l, 0.5);
  for (std::size_t f = 0; f < k; ++f) {
    const std::size_t b = f * l / k, e = (f + 1) * l / k;
    FeatureMatrix Xt(Eigen::Index(l - (e - b)), X.cols());
    std::vector<int> yt;
    Eigen::Index r = 0;
    for (std::size_t j = 0; j < l; ++j)
      if (j < b || j >= e) {
        Xt.row(r++) = X.row(Eigen::Index(perm[j]));
        yt.push_back(y[perm[j]]);
      }
    Classifier c = proto;
    bool both = false;
    for (int v : yt) both |= v != yt[0];
    if (!both) {
      for (std::size_t j = b; j < e; ++j) prob[perm[j]] = yt[0];
      continue;
    }
    c.train(Xt, yt);
    for (std::size_t j = b; j < e; ++j) prob[perm[j]] = c.probability(X.row(Eigen::Index(perm[j])).data(), std::size_t(X.cols()));
  }
  return prob;
}

/// One cell of a grid search.
struct GridResult {
  double C = 0, gamma = 0, balanced_error = 1;
};

/// Cross-validated balanced error rate of SvmClassifier over the (C, γ) grid; best first.
inline std::vector<GridResult> grid_search_svm(const SvmClassifier& proto, const FeatureMatrix& X, const std::vector<int>& y,
                                               const std::vector<double>& Cs, const std::vector<double>& gammas, int folds = 5) {
  std::vector<GridResult> out;
  for (double C : Cs)
    for (double g : gammas) {
      SvmClassifier c = proto;
      c.params.svm.C = C;
      c.params.svm.gamma = g;
      const auto p = cross_validate(c, X, y, folds);
      std::vector<int> pred(p.size());
      for (std::size_t i = 0; i < p.size(); ++i) pred[i] = p[i] >= 0.5;
      out.push_back({C, g, balanced_error_rate(y, pred)});
    }
  std::sort(out.begin(), out.end(), [](const GridResult& a, const GridResult& b) { return a.balanced_error < b.balanced_error; });
  return out;
}

}  // namespace gestalt
