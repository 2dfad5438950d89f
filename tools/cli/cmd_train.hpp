#pragma once
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <numeric>

#include "args.hpp"
#include "json.hpp"
#include "gestalt/eval/mosd.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/eval/objects.hpp"
#include "gestalt/learn/analysis.hpp"
#include "model.hpp"
#include "progress.hpp"

namespace gestalt::cli {

/// Balanced error of the best single threshold on one feature (either direction).
inline double stump_ber(const FeatureMatrix& X, const std::vector<int>& y, Eigen::Index k) {
  std::vector<std::size_t> idx(y.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return X(Eigen::Index(a), k) < X(Eigen::Index(b), k); });
  double P = 0, N = 0;
  for (int v : y) (v ? P : N) += 1;
  double best = 0.5, pos_below = 0, neg_below = 0;
  for (std::size_t q = 0; q < idx.size(); ++q) {
    (y[idx[q]] ? pos_below : neg_below) += 1;
    if (q + 1 < idx.size() && X(Eigen::Index(idx[q + 1]), k) == X(Eigen::Index(idx[q]), k)) continue;
    // predict 1 above the threshold, or 1 below it
    const double ber_above = 0.5 * (pos_below / P + (N - neg_below) / N);
    const double ber_below = 0.5 * ((P - pos_below) / P + neg_below / N);
    best = std::min({best, ber_above, ber_below});
  }
  return best;
}

/// Leave-one-category-out: for every mOSD category, train on the pairs of the other categories'
/// frames and segment the held-out frames; prints P/R per held-out category and pooled. This is
/// the honest estimate on learn of how the grouping carries over to scene types it never saw
/// (the test split has categories, complex and mixed, that learn lacks).
inline void cv_segment(const DefaultSegmenter& proto, const std::vector<std::string>& files, const FeatureMatrix& X,
                       const std::vector<int>& y, const std::vector<int>& frame_of, const std::string& json_path) {
  Json j;
  j.begin_object().field("stage", "objects_leave_one_category_out").field("partition_k", proto.partitioner.params.k)
      .field("size_measure", size_measure_name(proto.partitioner))
      .field("C", proto.classifier.params.svm.C).field("gamma", proto.classifier.params.svm.gamma);
  j.key("per_category").begin_object();
  std::vector<std::string> cat(files.size());
  std::map<std::string, int> cats;
  for (std::size_t i = 0; i < files.size(); ++i) cats[cat[i] = mosd_category(files[i])] = 0;
  ObjectScores total;
  std::printf("leave-one-category-out segmentation (k = %g over %s):\n%-10s %6s %7s %7s %9s\n", proto.partitioner.params.k,
              size_measure_name(proto.partitioner), "held out", "frames", "P %", "R %", "overlapF");
  for (const auto& [c, unused] : cats) {
    std::vector<Eigen::Index> rows;
    for (std::size_t i = 0; i < y.size(); ++i)
      if (cat[std::size_t(frame_of[i])] != c) rows.push_back(Eigen::Index(i));
    FeatureMatrix Xs(Eigen::Index(rows.size()), X.cols());
    std::vector<int> ys(rows.size());
    for (std::size_t r = 0; r < rows.size(); ++r) {
      Xs.row(Eigen::Index(r)) = X.row(rows[r]);
      ys[r] = y[std::size_t(rows[r])];
    }
    DefaultSegmenter seg = proto;
    seg.classifier.train(Xs, ys);
    DefaultSegmenter::Workspace ws;
    ObjectScores sc;
    for (std::size_t i = 0; i < files.size(); ++i) {
      if (cat[i] != c) continue;
      const LabeledFrame lf = read_pcd_frame(files[i]);
      sc += score_objects(seg.segment(lf.frame, ws).labels, lf.labels);
    }
    total += sc;
    j.key(c).begin_object().field("frames", double(sc.frames)).field("precision", sc.precision()).field("recall", sc.recall())
        .field("overlap_f", sc.mean(sc.overlap_f)).end_object();
    std::printf("%-10s %6zu %7.2f %7.2f %9.3f\n", c.c_str(), sc.frames, 100 * sc.precision(), 100 * sc.recall(), sc.mean(sc.overlap_f));
  }
  j.end_object().field("frames", double(total.frames)).field("precision", total.precision()).field("recall", total.recall())
      .field("overlap_f", total.mean(total.overlap_f)).end_object();
  if (!json_path.empty()) detail::write_text_file(json_path, j.str() + "\n");
  std::printf("%-10s %6zu %7.2f %7.2f %9.3f\n", "pooled", total.frames, 100 * total.precision(), 100 * total.recall(), total.mean(total.overlap_f));
}

inline int cmd_train(int argc, char** argv) {
  Args a("train", "Train the structural grouping SVM on labelled mOSD scenes and write a model folder.");
  a.option("data", "DIR", "folder of labelled .pcd scenes (the learn split)")
      .option("out", "DIR", "model folder to write", "models/structural")
      .option("C", "X", "SVM C (ignored with --grid)", "1")
      .option("gamma", "X", "RBF gamma (ignored with --grid; 0 = 1/features)", "0")
      .flag("balance", "weight the classes by their inverse frequency")
      .flag("grid", "choose C and gamma by 5-fold cross-validated balanced error (folds by frame)")
      .option("dump", "FILE", "also write the training pairs in libsvm text format (label 1 = same object)")
      .flag("cv-segment", "also report leave-one-category-out segmentation P/R on --data (train on the other categories, segment the held-out one)")
      .option("cv-json", "FILE", "write the --cv-segment report as JSON")
      .option("partition-k", "K", "Felzenszwalb-Huttenlocher k for --cv-segment (default: the segmenter's, 1000 pixels)")
      .option("size-measure", "M", "|C| in tau = k/|C| for --cv-segment: patches or pixels (default pixels)")
      .option("augment", "N", "pre-segment every frame with N clusterer angle thresholds around the default (more, more varied pairs)", "3");
  if (!a.parse(argc, argv)) return 0;
  if (!a.has("data")) throw UsageError("--data DIR is required");
  const auto files = list_pcd_files(a.get("data"));
  if (files.empty()) throw IoError(a.get("data"), "contains no .pcd files");
  DefaultSegmenter seg;
  seg.classifier.params.balance_classes = a.has("balance");
  DefaultSegmenter::Workspace ws;
  std::vector<StructuralRelations::Vector> rows;
  std::vector<int> y;
  std::vector<int> frame_of;  // cross-validation keeps a frame's pairs in one fold
  Progress progress(files.size());
  for (const auto& file : files) {
    const LabeledFrame lf = read_pcd_frame(file);
    if (lf.labels.empty()) throw IoError(file, "has no label field: training needs ground truth");
    const long n_aug = a.get_int("augment");
    if (n_aug < 1 || n_aug > 9) throw UsageError("--augment must be in [1, 9]");
    for (long k = 0; k < n_aug; ++k) {
      // Angle offsets 0.58, 0.48, 0.68, 0.43, 0.73, ...: the default first, then alternating around it.
      DefaultSegmenter variant = seg;
      const double step = 0.1 * double((k + 1) / 2) * (k % 2 ? -1 : 1);
      variant.clusterer.params.angle_offset = seg.clusterer.params.angle_offset + (k == 0 ? 0.0 : step);
      append_training_pairs(variant, lf.frame, lf.labels, ws, rows, y);
    }
    frame_of.resize(y.size(), int(&file - files.data()));
    progress.step(std::filesystem::path(file).filename().string());
  }
  FeatureMatrix X(Eigen::Index(rows.size()), Eigen::Index(StructuralRelations::size));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t k = 0; k < StructuralRelations::size; ++k) X(Eigen::Index(i), Eigen::Index(k)) = rows[i][k];
  const std::size_t pos = std::size_t(std::count(y.begin(), y.end(), 1));
  std::printf("training pairs: %zu (%zu positive, %zu negative) from %zu frames\n", y.size(), pos, y.size() - pos, files.size());
  if (a.has("dump")) {
    std::ofstream out(a.get("dump"));
    if (!out) throw IoError(a.get("dump"), "cannot open for writing");
    out.precision(9);
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      out << y[std::size_t(i)];
      for (Eigen::Index k = 0; k < X.cols(); ++k) out << ' ' << k + 1 << ':' << X(i, k);
      out << '\n';
    }
    if (!out) throw IoError(a.get("dump"), "write failed");
  }
  const auto fs = feature_fscores(X, y);
  const auto names = StructuralRelations::names();
  std::printf("%-8s %10s %10s\n", "relation", "F-score", "BER");
  for (std::size_t k = 0; k < names.size(); ++k) std::printf("%-8s %10.4f %10.4f\n", names[k].c_str(), fs[k], stump_ber(X, y, Eigen::Index(k)));
  if (a.has("grid")) {
    SvmClassifier proto;
    const auto grid = grid_search_svm(proto, X, y, {0.5, 2, 8, 32, 128, 512, 2048}, {0.01, 0.03, 0.09, 0.3, 1.0}, 5, frame_of);
    seg.classifier.params.svm.C = grid.front().C;
    seg.classifier.params.svm.gamma = grid.front().gamma;
    std::printf("grid search: best C = %g, gamma = %g, cross-validated BER = %.4f\n", grid.front().C, grid.front().gamma, grid.front().balanced_error);
  } else {
    seg.classifier.params.svm.C = a.get_double("C");
    seg.classifier.params.svm.gamma = a.get_double("gamma");
  }
  {
    SvmClassifier proto = seg.classifier;
    const auto p = cross_validate(proto, X, y, 5, 1, frame_of);
    std::vector<int> pred(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) pred[i] = p[i] >= 0.5;
    std::printf("5-fold cross-validated BER of the SVM (folds by frame): %.4f\n", balanced_error_rate(y, pred));
  }
  if (a.has("cv-segment")) {
    DefaultSegmenter cv = seg;
    apply_partition_options(a, cv);
    cv_segment(cv, files, X, y, frame_of, a.has("cv-json") ? a.get("cv-json") : std::string());
  }
  seg.classifier.train(X, y);
  save_model(seg, a.get("out"));
  std::printf("model: %zu support vectors, written to %s/\n", seg.classifier.model.support_vectors(), a.get("out").c_str());
  return 0;
}

}  // namespace gestalt::cli
