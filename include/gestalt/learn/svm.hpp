#pragma once
/// \file svm.hpp
/// C-SVC with an RBF kernel trained by our SMO solver (detail/smo.hpp), with Platt-scaled
/// probabilities fitted on 5-fold cross-validated decision values by the Newton method of Lin,
/// Lin & Weng (2007) — what `svm-train -b 1` computes — and libsvm-compatible model files.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/learn/dataset.hpp"
#include "gestalt/core/random.hpp"
#include "gestalt/learn/detail/rbf_sum.hpp"
#include "gestalt/learn/detail/smo.hpp"
#include "gestalt/learn/scaling.hpp"

namespace gestalt {

/// Training parameters (libsvm's names and defaults where they exist).
struct SvmParams {
  double C = 1.0;             ///< soft-margin penalty
  double gamma = 0;           ///< RBF γ; 0 means 1 / number of features (libsvm's default)
  double eps = 1e-3;          ///< stopping tolerance on the KKT violation
  double cache_mb = 100;      ///< kernel column cache bound (MiB)
  bool shrinking = true;      ///< libsvm's shrinking heuristic (same solution, faster)
  double weight_positive = 1; ///< C of class 1 is C · weight_positive (unbalanced data)
  double weight_negative = 1; ///< C of class 0 is C · weight_negative
  bool probability = true;    ///< fit Platt scaling on internal cross-validation
  int probability_folds = 5;  ///< folds of that cross-validation (>= 2)
  std::uint64_t seed = 1;     ///< fold assignment of the probability cross-validation
};

/// A trained binary RBF SVM: f(x) = Σ coef_i exp(−γ‖sv_i − x‖²) − ρ; f > 0 predicts
/// `positive_label` (libsvm's label[0]). P(positive_label | x) = 1 / (1 + exp(A f + B)).
struct SvmModel {
  double gamma = 0;         ///< RBF γ
  double rho = 0;           ///< the decision function's offset ρ
  int positive_label = 1;   ///< label of f > 0 (libsvm's label[0]); the other label is 1 − it
  bool has_probability = false;  ///< Platt's A and B were fitted (libsvm's probA/probB)
  double prob_a = 0;             ///< Platt's A
  double prob_b = 0;             ///< Platt's B
  std::size_t dim = 0;           ///< features per vector
  FeatureMatrix sv;          ///< support vectors, one per row
  std::vector<double> coef;  ///< α_i y_i
  std::size_t n_sv_positive = 0;  ///< the first n_sv_positive rows belong to positive_label

  std::size_t support_vectors() const { return coef.size(); }  ///< number of support vectors

  /// The support vectors and coefficients in blocks of eight for detail::rbf_blocks_sum (value
  /// k of vector 8b + l at b·8·dim + 8k + l, then 8·blocks coefficients; padding vectors are zero
  /// with coefficient 0). Derived from sv and coef by prepare(), which training and the model
  /// readers call; after changing sv or coef by hand call it again (decision_raw() falls back to
  /// a slower, equal computation while its size does not fit).
  std::vector<double> blocks;

  /// Fills `blocks` from sv and coef.
  void prepare() { blocks = make_blocks(); }

  /// f(x) for a dim-long feature vector (no checks: see decision()). Eight kernel terms side by
  /// side (detail/rbf_sum.hpp): the same value on every CPU.
  double decision_raw(const double* x) const {
    const std::size_t nb = (coef.size() + detail::kRbfBlock - 1) / detail::kRbfBlock;
    std::vector<double> local;
    const double* B = blocks.data();
    if (blocks.size() != nb * detail::kRbfBlock * (dim + 1)) {
      local = make_blocks();
      B = local.data();
    }
    double acc[detail::kRbfBlock] = {};
    detail::rbf_blocks_sum(B, B + nb * detail::kRbfBlock * dim, nb, x, dim, -gamma, acc);
    // The eight partial sums joined pairwise, in a fixed order.
    const double s = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
    return s - rho;
  }
  /// Decision value oriented towards label 1 (positive means "class 1").
  double decision(const double* x, std::size_t n) const {
    detail::check_features(x, Eigen::Index(n), Eigen::Index(dim), "SvmModel::decision");
    const double f = decision_raw(x);
    return positive_label == 1 ? f : -f;
  }
  /// P(label 1 | x) from the Platt sigmoid, clamped to [1e-7, 1 − 1e-7] as libsvm does.
  double probability(const double* x, std::size_t n) const {
    if (!has_probability) throw InvalidArgument("SvmModel::probability: model was trained without probability estimates");
    detail::check_features(x, Eigen::Index(n), Eigen::Index(dim), "SvmModel::probability");
    const double p = sigmoid(decision_raw(x));
    return positive_label == 1 ? p : 1 - p;
  }
  /// P(positive_label) of a raw decision value.
  double sigmoid(double f) const {
    const double fApB = f * prob_a + prob_b;
    const double p = fApB >= 0 ? std::exp(-fApB) / (1.0 + std::exp(-fApB)) : 1.0 / (1 + std::exp(fApB));
    return std::clamp(p, 1e-7, 1 - 1e-7);
  }

private:
  std::vector<double> make_blocks() const {
    const std::size_t n = coef.size(), nb = (n + detail::kRbfBlock - 1) / detail::kRbfBlock;
    std::vector<double> out(nb * detail::kRbfBlock * (dim + 1), 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t b = i / detail::kRbfBlock, l = i % detail::kRbfBlock;
      for (std::size_t k = 0; k < dim; ++k) out[(b * dim + k) * detail::kRbfBlock + l] = sv(Eigen::Index(i), Eigen::Index(k));
      out[nb * detail::kRbfBlock * dim + i] = coef[i];
    }
    return out;
  }
};

namespace detail {

/// Platt sigmoid fit of Lin, Lin & Weng (2007): minimises the regularised cross-entropy of
/// P = 1 / (1 + exp(A f + B)) with a Newton method and backtracking line search.
inline void fit_sigmoid(const std::vector<double>& dec, const std::vector<signed char>& y, double& A, double& B) {
  double prior1 = 0, prior0 = 0;
  for (auto v : y) (v > 0 ? prior1 : prior0) += 1;
  const int max_iter = 100;
  const double min_step = 1e-10, sigma = 1e-12, eps = 1e-5;
  const double hi = (prior1 + 1.0) / (prior1 + 2.0), lo = 1 / (prior0 + 2.0);
  const std::size_t l = dec.size();
  std::vector<double> t(l);
  for (std::size_t i = 0; i < l; ++i) t[i] = y[i] > 0 ? hi : lo;
  A = 0.0;
  B = std::log((prior0 + 1.0) / (prior1 + 1.0));
  auto objective = [&](double a, double b) {
    double f = 0;
    for (std::size_t i = 0; i < l; ++i) {
      const double fApB = dec[i] * a + b;
      f += fApB >= 0 ? t[i] * fApB + std::log1p(std::exp(-fApB)) : (t[i] - 1) * fApB + std::log1p(std::exp(fApB));
    }
    return f;
  };
  double fval = objective(A, B);
  for (int iter = 0; iter < max_iter; ++iter) {
    double h11 = sigma, h22 = sigma, h21 = 0, g1 = 0, g2 = 0;
    for (std::size_t i = 0; i < l; ++i) {
      const double fApB = dec[i] * A + B;
      double p, q;
      if (fApB >= 0) {
        p = std::exp(-fApB) / (1.0 + std::exp(-fApB));
        q = 1.0 / (1.0 + std::exp(-fApB));
      } else {
        p = 1.0 / (1.0 + std::exp(fApB));
        q = std::exp(fApB) / (1.0 + std::exp(fApB));
      }
      const double d2 = p * q;
      h11 += dec[i] * dec[i] * d2;
      h22 += d2;
      h21 += dec[i] * d2;
      const double d1 = t[i] - p;
      g1 += dec[i] * d1;
      g2 += d1;
    }
    if (std::abs(g1) < eps && std::abs(g2) < eps) break;
    const double det = h11 * h22 - h21 * h21;
    const double dA = -(h22 * g1 - h21 * g2) / det, dB = -(-h21 * g1 + h11 * g2) / det;
    const double gd = g1 * dA + g2 * dB;
    double step = 1;
    while (step >= min_step) {
      const double nA = A + step * dA, nB = B + step * dB;
      const double nf = objective(nA, nB);
      if (nf < fval + 0.0001 * step * gd) {
        A = nA;
        B = nB;
        fval = nf;
        break;
      }
      step /= 2;
    }
    if (step < min_step) break;
  }
}

/// One SMO training on rows idx of X (labels ±1), bounds Cp for +1 and Cn for −1.
inline SvmModel train_svm_once(const FeatureMatrix& X, const std::vector<signed char>& ypm, const std::vector<std::size_t>& idx,
                               double Cp, double Cn, const SvmParams& p, double gamma) {
  const std::size_t l = idx.size(), d = std::size_t(X.cols());
  std::vector<double> x(l * d);
  std::vector<signed char> y(l);
  std::vector<double> C(l);
  for (std::size_t i = 0; i < l; ++i) {
    for (std::size_t k = 0; k < d; ++k) x[i * d + k] = X(Eigen::Index(idx[i]), Eigen::Index(k));
    y[i] = ypm[idx[i]];
    C[i] = y[i] > 0 ? Cp : Cn;
  }
  SmoSolver solver(x.data(), l, d, y, C, gamma, p.eps, std::size_t(p.cache_mb * 1024 * 1024), p.shrinking);
  const SmoResult r = solver.solve();
  SvmModel m;
  m.gamma = gamma;
  m.rho = r.rho;
  m.positive_label = 1;
  m.dim = d;
  std::vector<std::size_t> pos, neg;
  for (std::size_t i = 0; i < l; ++i)
    if (r.alpha[i] > 0) (y[i] > 0 ? pos : neg).push_back(i);
  m.n_sv_positive = pos.size();
  m.sv.resize(Eigen::Index(pos.size() + neg.size()), Eigen::Index(d));
  m.coef.clear();
  Eigen::Index row = 0;
  for (const auto* group : {&pos, &neg})
    for (std::size_t i : *group) {
      for (std::size_t k = 0; k < d; ++k) m.sv(row, Eigen::Index(k)) = x[i * d + k];
      m.coef.push_back(r.alpha[i] * y[i]);
      ++row;
    }
  m.prepare();
  return m;
}

}  // namespace detail

/// Trains an SVM on X (rows) with labels y ∈ {0, 1}; decision() and probability() refer to class 1.
inline SvmModel train_svm(const FeatureMatrix& X, const std::vector<int>& y, const SvmParams& p = {}) {
  detail::check_training_set(X, y, "train_svm");
  detail::require(p.C > 0 && std::isfinite(p.C), "SvmParams::C must be finite and > 0");
  detail::require(p.gamma >= 0 && std::isfinite(p.gamma), "SvmParams::gamma must be finite and >= 0");
  detail::require(p.eps > 0, "SvmParams::eps must be > 0");
  detail::require(p.weight_positive > 0 && p.weight_negative > 0, "SvmParams: class weights must be > 0");
  detail::require(p.probability_folds >= 2, "SvmParams::probability_folds must be >= 2");
  detail::require(p.cache_mb > 0, "SvmParams::cache_mb must be > 0");
  const double gamma = p.gamma > 0 ? p.gamma : 1.0 / double(X.cols());
  const std::size_t l = y.size();
  // libsvm's convention: the class of the first sample is +1 (label[0]). Following it makes the
  // solver take exactly libsvm's path (ties in the working-set selection break the same way).
  const int first = y[0];
  std::vector<signed char> ypm(l);
  for (std::size_t i = 0; i < l; ++i) ypm[i] = y[i] == first ? 1 : -1;
  const double w_first = first == 1 ? p.weight_positive : p.weight_negative;
  const double w_other = first == 1 ? p.weight_negative : p.weight_positive;
  const double Cp = p.C * w_first, Cn = p.C * w_other;
  // Samples grouped by class, the class of the first sample first (stable within a class), as
  // libsvm orders them: the solver then takes the same path and reaches the same solution.
  std::vector<std::size_t> all;
  all.reserve(l);
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t i = 0; i < l; ++i)
      if ((y[i] == y[0]) == (pass == 0)) all.push_back(i);
  double A = 0, B = 0;
  bool prob = false;
  if (p.probability) {
    // Decision values of each sample from a model that did not see it (seeded folds).
    std::vector<std::size_t> perm = all;
    detail::seeded_shuffle(perm, p.seed);  // folds: contiguous runs of the shuffled order
    std::vector<double> dec(l, 0.0);
    const std::size_t k = std::size_t(p.probability_folds);
    for (std::size_t f = 0; f < k; ++f) {
      const std::size_t begin = f * l / k, end = (f + 1) * l / k;
      std::vector<std::size_t> train;
      train.reserve(l - (end - begin));
      std::size_t np = 0, nn = 0;
      for (std::size_t j = 0; j < l; ++j)
        if (j < begin || j >= end) {
          train.push_back(perm[j]);
          (ypm[perm[j]] > 0 ? np : nn) += 1;
        }
      if (np == 0 || nn == 0) {
        for (std::size_t j = begin; j < end; ++j) dec[perm[j]] = np > 0 ? 1 : nn > 0 ? -1 : 0;
        continue;
      }
      SvmParams sub = p;
      sub.probability = false;
      const SvmModel m = detail::train_svm_once(X, ypm, train, Cp, Cn, sub, gamma);
      for (std::size_t j = begin; j < end; ++j) dec[perm[j]] = m.decision_raw(X.row(Eigen::Index(perm[j])).data());
    }
    detail::fit_sigmoid(dec, ypm, A, B);
    prob = true;
  }
  SvmModel m = detail::train_svm_once(X, ypm, all, Cp, Cn, p, gamma);
  m.positive_label = first;
  m.has_probability = prob;
  m.prob_a = A;
  m.prob_b = B;
  return m;
}

}  // namespace gestalt
