// A custom Classifier — the stage that turns a pair's relation vector into P(same object) —
// plugged into the Segmenter in place of the SVM (docs/extending.md).
//
// KnnClassifier standardises the features, keeps the training pairs in a nanoflann kd-tree and
// answers with the smoothed share of positives among the k nearest: (positives + 1) / (k + 2).
// The contract: nested Params, train(X, y), probability(x, n) const, dim() const.
//
//   example_07_custom_classifier [LEARN_DIR [HELD_OUT_CATEGORY]]
// With LEARN_DIR it trains on the learn scenes outside HELD_OUT_CATEGORY (default occluded) and
// evaluates on that category; without, on synthetic scenes (train seeds 100..119, test 1..5).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include <nanoflann.hpp>

#include <gestalt/core/mosd.hpp>
#include <gestalt/eval/ground_truth.hpp>
#include <gestalt/eval/objects.hpp>
#include <gestalt/io/pcd.hpp>
#include <gestalt/learn/training_pairs.hpp>
#include <gestalt/pipeline/segmenter.hpp>
#include <gestalt/synth/scene.hpp>

class KnnClassifier {
public:
  struct Params {
    int k = 15;  ///< neighbours that vote
  };
  Params params;

  void train(const gestalt::FeatureMatrix& X, const std::vector<int>& y) {
    gestalt::detail::check_training_set(X, y, "KnnClassifier::train");  // the library's own checks: sizes, classes, finite values
    gestalt::detail::require(params.k >= 1, "KnnClassifier::Params::k must be >= 1");
    mean_ = X.colwise().mean();
    scale_ = ((X.rowwise() - mean_).array().square().colwise().mean()).sqrt().cwiseMax(1e-12).inverse();
    auto d = std::make_shared<Data>();
    d->points = (X.rowwise() - mean_).array().rowwise() * scale_.array();
    d->labels = y;
    d->tree = std::make_unique<Tree>(int(X.cols()), *d, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    data_ = std::move(d);
  }

  double probability(const double* x, std::size_t n) const {
    gestalt::detail::require(data_ != nullptr, "KnnClassifier::probability: classifier is not trained");
    gestalt::detail::require(n == dim(), "KnnClassifier::probability: wrong feature count");
    Eigen::RowVectorXd q(static_cast<Eigen::Index>(n));
    for (std::size_t i = 0; i < n; ++i) q[Eigen::Index(i)] = (x[i] - mean_[Eigen::Index(i)]) * scale_[Eigen::Index(i)];
    const std::size_t k = std::min<std::size_t>(std::size_t(params.k), data_->labels.size());
    std::vector<std::size_t> idx(k);
    std::vector<double> d2(k);
    k_nearest(q, k, idx, d2);
    double pos = 0;
    for (std::size_t i = 0; i < k; ++i) pos += data_->labels[idx[i]];
    return (pos + 1) / (double(k) + 2);
  }

  std::size_t dim() const { return std::size_t(mean_.size()); }

private:
  struct Data {  // the nanoflann dataset: rows of standardised features
    gestalt::FeatureMatrix points;
    std::vector<int> labels;
    std::size_t kdtree_get_point_count() const { return std::size_t(points.rows()); }
    double kdtree_get_pt(std::size_t i, std::size_t d) const { return points(Eigen::Index(i), Eigen::Index(d)); }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
      return false;
    }
    using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Data>, Data, -1, std::size_t>;
    std::unique_ptr<Tree> tree;
  };
  using Tree = Data::Tree;

  void k_nearest(const Eigen::RowVectorXd& q, std::size_t k, std::vector<std::size_t>& idx, std::vector<double>& d2) const {
    nanoflann::KNNResultSet<double, std::size_t> r(k);
    r.init(idx.data(), d2.data());
    data_->tree->findNeighbors(r, q.data(), nanoflann::SearchParams());
  }

  Eigen::RowVectorXd mean_, scale_;
  std::shared_ptr<const Data> data_;  // shared: a copied classifier (the Segmenter copies stages) keeps one tree
};

template <class Seg>
gestalt::ObjectScores train_and_test(const std::vector<gestalt::LabeledFrame>& train, const std::vector<gestalt::LabeledFrame>& test) {
  Seg seg;
  seg.assembly.params.enabled = false;  // the structural level alone
  typename Seg::Workspace ws;
  std::vector<typename Seg::RelationVector> rows;
  std::vector<int> y;
  for (const auto& lf : train) gestalt::append_training_pairs(seg, lf.frame, lf.labels, ws, rows, y);
  gestalt::FeatureMatrix X(Eigen::Index(rows.size()), Eigen::Index(typename Seg::RelationVector().size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t k = 0; k < rows[i].size(); ++k) X(Eigen::Index(i), Eigen::Index(k)) = rows[i][k];
  if constexpr (std::is_same_v<decltype(seg.classifier), gestalt::SvmClassifier>) {
    seg.classifier.params.svm.C = 8;  // the committed model's settings (docs/tuning.md)
    seg.classifier.params.svm.gamma = 0.3;
  }
  seg.classifier.train(X, y);
  gestalt::ObjectScores s;
  for (const auto& lf : test) s += gestalt::score_objects(seg.segment(lf.frame, ws).labels, gestalt::scored_labels(lf));
  return s;
}

using Svm = gestalt::Segmenter<>;
using Knn = gestalt::Segmenter<gestalt::NormalsClusterer, gestalt::PlaneSurfaceModel, gestalt::StructuralRelations, KnnClassifier>;

int main(int argc, char** argv) try {
  std::vector<gestalt::LabeledFrame> train, test;
  const std::string held_out = argc > 2 ? argv[2] : "occluded";
  if (argc > 1) {
    for (const auto& file : gestalt::list_pcd_files(argv[1]))
      (gestalt::mosd_category(file) == held_out ? test : train).push_back(gestalt::read_pcd_frame(file));
    if (test.empty()) throw gestalt::InvalidArgument("no scene of category '" + held_out + "' in " + argv[1]);
  } else {
    for (std::uint64_t s = 100; s < 120; ++s) train.push_back(gestalt::synth_frame(s));
    for (std::uint64_t s = 1; s <= 5; ++s) test.push_back(gestalt::synth_frame(s));
  }
  const auto a = train_and_test<Svm>(train, test);
  const auto b = train_and_test<Knn>(train, test);
  std::printf("%-12s %8s %8s %10s   (%zu training scenes, %zu evaluated)\n", "classifier", "P %", "R %", "overlap F", train.size(), test.size());
  std::printf("%-12s %8.2f %8.2f %10.3f\n", "SVM (RBF)", 100 * a.precision(), 100 * a.recall(), a.mean(a.overlap_f));
  std::printf("%-12s %8.2f %8.2f %10.3f\n", "k-NN", 100 * b.precision(), 100 * b.recall(), b.mean(b.overlap_f));
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
