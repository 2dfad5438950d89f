#pragma once
/// \file classifier.hpp
/// The Classifier policy and its two implementations: the RBF SVM with feature scaling and
/// Platt probabilities, and L2-regularised logistic regression.
///
/// A Classifier has a nested Params, a member `params`, and
///   void train(const FeatureMatrix& X, const std::vector<int>& y);   // y ∈ {0, 1}
///   double probability(const double* x, std::size_t n) const;       // P(y = 1 | x)
///   std::size_t dim() const;                                        // features it expects
#include <cmath>
#include <fstream>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Cholesky>

#include "gestalt/core/policies.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/learn/dataset.hpp"
#include "gestalt/learn/scaling.hpp"
#include "gestalt/learn/svm.hpp"
#include "gestalt/learn/svm_io.hpp"

namespace gestalt {

/// RBF SVM on features scaled to [−1, 1]; probability() is P(class 1) from Platt scaling.
struct SvmClassifier {
  /// Training parameters.
  struct Params {
    SvmParams svm;      ///< the SVM's C, γ, probability folds, ...
    bool scale = true;  ///< fit a FeatureScaler on the training data and apply it
    /// Balance classes: weight_positive = negatives/positives (assembly data has ~5 % positives).
    bool balance_classes = false;
  };
  /// Its parameters, checked at each call that uses them.
  Params params;
  FeatureScaler scaler;  ///< feature ranges of the training set (unfitted: features are used as given)
  SvmModel model;        ///< the trained model, with Platt's probability parameters

  /// Trains on the rows of X with labels y (0/1); both classes must occur.
  void train(const FeatureMatrix& X, const std::vector<int>& y) {
    detail::check_training_set(X, y, "SvmClassifier::train");
    SvmParams sp = params.svm;
    sp.probability = true;
    if (params.balance_classes) {
      double pos = 0;
      for (int v : y) pos += v;
      sp.weight_positive = (double(y.size()) - pos) / pos;
      sp.weight_negative = 1.0;
    }
    if (params.scale) {
      scaler.fit(X);
      model = train_svm(scaler.apply(X), y, sp);
    } else {
      scaler = FeatureScaler{};
      model = train_svm(X, y, sp);
    }
  }
  std::size_t dim() const { return model.dim; }   ///< features per vector (0: untrained)
  bool trained() const { return model.dim > 0; }  ///< train() or load() has run
  /// P(class 1) of the feature vector x[0..n); n must be dim(). Throws InvalidArgument when
  /// untrained or on a wrong n or a non-finite feature.
  double probability(const double* x, std::size_t n) const {
    if (!trained()) throw InvalidArgument("SvmClassifier::probability: classifier is not trained");
    detail::check_features(x, Eigen::Index(n), Eigen::Index(model.dim), "SvmClassifier::probability");
    if (!scaler.fitted()) return model.probability(x, n);
    double buf[64] = {};
    std::vector<double> big;
    double* s = buf;
    if (n > 64) {
      big.resize(n);
      s = big.data();
    }
    for (std::size_t k = 0; k < n; ++k) s[k] = scaler.scale(k, x[k]);
    return model.probability(s, n);
  }
  /// Writes PREFIX.model (libsvm format) and, when scaling, PREFIX.scale (svm-scale format).
  void save(const std::string& prefix) const {
    write_svm_model(prefix + ".model", model);
    if (scaler.fitted()) write_scaler(prefix + ".scale", scaler);
  }
  /// Reads what save() wrote; PREFIX.scale is optional (a libsvm model trained on raw features).
  void load(const std::string& prefix) {
    model = read_svm_model(prefix + ".model");
    if (!model.has_probability) throw IoError(prefix + ".model", "model has no probA/probB (train with probability estimates, svm-train -b 1)");
    std::ifstream probe(prefix + ".scale");
    if (probe) {
      scaler = read_scaler(prefix + ".scale");
      if (scaler.dim() < model.dim) throw IoError(prefix + ".scale", "has fewer features than the model");
      model.dim = scaler.dim();  // SVs may omit trailing zero features
      if (model.sv.cols() < Eigen::Index(model.dim)) model.sv.conservativeResize(Eigen::NoChange, Eigen::Index(model.dim));
    } else {
      scaler = FeatureScaler{};
    }
  }
};

/// L2-regularised logistic regression trained by Newton's method (IRLS) on scaled features.
struct LogisticClassifier {
  /// Training parameters.
  struct Params {
    double l2 = 1e-3;    ///< ridge penalty on the weights (not the bias)
    int max_iter = 50;   ///< Newton iterations at most
    double tol = 1e-8;   ///< stop when the Newton step's norm is below this
  };
  /// Its parameters, checked at each call that uses them.
  Params params;
  FeatureScaler scaler;  ///< feature ranges of the training set
  Eigen::VectorXd w;     ///< weights, bias last

  /// Trains on the rows of X with labels y (0/1); both classes must occur.
  void train(const FeatureMatrix& X, const std::vector<int>& y) {
    detail::check_training_set(X, y, "LogisticClassifier::train");
    detail::require(params.l2 >= 0 && std::isfinite(params.l2), "LogisticClassifier::Params::l2 must be finite and >= 0");
    detail::require(params.max_iter >= 1, "LogisticClassifier::Params::max_iter must be >= 1");
    detail::require(params.tol > 0 && std::isfinite(params.tol), "LogisticClassifier::Params::tol must be finite and > 0");
    scaler.fit(X);
    const FeatureMatrix S = scaler.apply(X);
    const Eigen::Index n = S.rows(), d = S.cols();
    Eigen::MatrixXd A(n, d + 1);
    A.leftCols(d) = S;
    A.col(d).setOnes();
    w = Eigen::VectorXd::Zero(d + 1);
    Eigen::VectorXd t(n);
    for (Eigen::Index i = 0; i < n; ++i) t(i) = y[std::size_t(i)];
    for (int it = 0; it < params.max_iter; ++it) {
      const Eigen::VectorXd z = A * w;
      Eigen::VectorXd p(n), r(n);
      for (Eigen::Index i = 0; i < n; ++i) {
        p(i) = 1.0 / (1.0 + std::exp(-z(i)));
        r(i) = std::max(p(i) * (1 - p(i)), 1e-12);
      }
      Eigen::VectorXd g = A.transpose() * (p - t);
      Eigen::MatrixXd Hm = A.transpose() * r.asDiagonal() * A;
      for (Eigen::Index k = 0; k < d; ++k) {
        g(k) += params.l2 * w(k);
        Hm(k, k) += params.l2;
      }
      const Eigen::VectorXd step = Hm.ldlt().solve(g);
      w -= step;
      if (step.norm() < params.tol) break;
    }
  }
  std::size_t dim() const { return scaler.dim(); }  ///< features per vector (0: untrained)
  /// P(class 1) of x[0..n); n must be dim(). Throws InvalidArgument when untrained or on a
  /// wrong n or a non-finite feature.
  double probability(const double* x, std::size_t n) const {
    if (w.size() == 0) throw InvalidArgument("LogisticClassifier::probability: classifier is not trained");
    detail::check_features(x, Eigen::Index(n), Eigen::Index(dim()), "LogisticClassifier::probability");
    double z = w(Eigen::Index(n));
    for (std::size_t k = 0; k < n; ++k) z += w(Eigen::Index(k)) * scaler.scale(k, x[k]);
    return 1.0 / (1.0 + std::exp(-z));
  }
};

}  // namespace gestalt
