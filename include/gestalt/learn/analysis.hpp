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
#include "gestalt/core/random.hpp"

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

/// Out-of-fold P(y = 1) of every sample from k-fold cross-validation. Folds are seeded; when
/// groups is given (one id per sample, e.g. the frame a pair came from), whole groups go to one
/// fold, so correlated samples never sit on both sides of a split.
template <class Classifier>
std::vector<double> cross_validate(const Classifier& proto, const FeatureMatrix& X, const std::vector<int>& y, int folds = 5,
                                   std::uint64_t seed = 1, const std::vector<int>& groups = {}) {
  detail::check_training_set(X, y, "cross_validate");
  detail::require(folds >= 2 && std::size_t(folds) <= y.size(), "cross_validate: folds must be in [2, samples]");
  detail::require(groups.empty() || groups.size() == y.size(), "cross_validate: groups must be empty or one per sample");
  const std::size_t l = y.size(), k = std::size_t(folds);
  std::vector<std::size_t> fold_of(l);
  if (groups.empty()) {
    std::vector<std::size_t> perm(l);
    for (std::size_t i = 0; i < l; ++i) perm[i] = i;
    detail::seeded_shuffle(perm, seed);
    for (std::size_t j = 0; j < l; ++j) fold_of[perm[j]] = j * k / l;
  } else {
    std::vector<int> ids(groups);
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    std::vector<std::size_t> order(ids.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    detail::seeded_shuffle(order, seed);
    std::vector<std::size_t> gfold(ids.size());
    for (std::size_t j = 0; j < order.size(); ++j) gfold[order[j]] = j % k;
    for (std::size_t i = 0; i < l; ++i)
      fold_of[i] = gfold[std::size_t(std::lower_bound(ids.begin(), ids.end(), groups[i]) - ids.begin())];
  }
  std::vector<double> prob(l, 0.5);
  for (std::size_t f = 0; f < k; ++f) {
    std::vector<std::size_t> train, test;
    for (std::size_t j = 0; j < l; ++j) (fold_of[j] == f ? test : train).push_back(j);
    if (test.empty() || train.empty()) continue;
    FeatureMatrix Xt(Eigen::Index(train.size()), X.cols());
    std::vector<int> yt;
    for (std::size_t r = 0; r < train.size(); ++r) {
      Xt.row(Eigen::Index(r)) = X.row(Eigen::Index(train[r]));
      yt.push_back(y[train[r]]);
    }
    bool both = false;
    for (int v : yt) both |= v != yt[0];
    if (!both) {
      for (std::size_t j : test) prob[j] = yt[0];
      continue;
    }
    Classifier c = proto;
    c.train(Xt, yt);
    for (std::size_t j : test) prob[j] = c.probability(X.row(Eigen::Index(j)).data(), std::size_t(X.cols()));
  }
  return prob;
}

/// One cell of a grid search.
struct GridResult {
  double C = 0;               ///< the SVM's C
  double gamma = 0;           ///< the RBF γ
  double balanced_error = 1;  ///< mean of the two classes' cross-validated error rates
};

/// Cross-validated balanced error rate of SvmClassifier over the (C, γ) grid; best first.
inline std::vector<GridResult> grid_search_svm(const SvmClassifier& proto, const FeatureMatrix& X, const std::vector<int>& y,
                                               const std::vector<double>& Cs, const std::vector<double>& gammas, int folds = 5,
                                               const std::vector<int>& groups = {}) {
  std::vector<GridResult> out;
  for (double C : Cs)
    for (double g : gammas) {
      SvmClassifier c = proto;
      c.params.svm.C = C;
      c.params.svm.gamma = g;
      const auto p = cross_validate(c, X, y, folds, 1, groups);
      std::vector<int> pred(p.size());
      for (std::size_t i = 0; i < p.size(); ++i) pred[i] = p[i] >= 0.5;
      out.push_back({C, g, balanced_error_rate(y, pred)});
    }
  std::sort(out.begin(), out.end(), [](const GridResult& a, const GridResult& b) { return a.balanced_error < b.balanced_error; });
  return out;
}

}  // namespace gestalt
