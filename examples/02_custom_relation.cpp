// Add a relation, retrain, compare — end to end.
//
// The relation below is the angle between the two surfaces' plane normals. It is appended to the
// eleven structural relations; both segmenters are trained on the same scenes and evaluated on
// the same held-out scenes with the seed's precision/recall.
//
//   example_02_custom_relation [TRAIN_DIR EVAL_DIR]
//   example_02_custom_relation --loco LEARN_DIR
// Without folders it uses synthetic scenes (train seeds 100..139, test seeds 1..15). With --loco
// it compares the two on the learn split alone, leaving one mOSD category out at a time (train
// on the others, segment the held-out one): the way to decide whether a relation joins the set,
// since the test split must not choose.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gestalt/core/mosd.hpp>
#include <gestalt/eval/ground_truth.hpp>
#include <gestalt/eval/objects.hpp>
#include <gestalt/io/pcd.hpp>
#include <gestalt/pipeline/segmenter.hpp>
#include <gestalt/learn/training_pairs.hpp>
#include <gestalt/synth/scene.hpp>

/// A user relation: one struct, no base class. Angle between the plane normals (radians, [0, π]).
struct NormalAngle {
  static constexpr const char* name = "r_user_normal_angle";
  static constexpr unsigned needs = gestalt::features::none;  // no shared per-frame data needed
  double operator()(const gestalt::RelationContext& c, const gestalt::PatchGraph::Edge& e) const {
    const auto na = c.surfaces.surfaces[std::size_t(e.a)].plane.head<3>();
    const auto nb = c.surfaces.surfaces[std::size_t(e.b)].plane.head<3>();
    return std::acos(std::clamp(double(na.dot(nb)), -1.0, 1.0));
  }
};

namespace r = gestalt::relations;
/// The eleven structural relations plus the new one.
using ExtendedRelations =
    gestalt::RelationSet<r::ColorSimilarity, r::RelativeSize, r::TextureRate, r::GaborMatch, r::FourierMatch, r::BorderColor, r::BorderCurvatureMean,
                         r::BorderCurvatureVariance, r::BorderDepthMean, r::BorderDepthVariance, r::Border3dRatio, NormalAngle>;

using Standard = gestalt::Segmenter<>;
using Extended = gestalt::Segmenter<gestalt::NormalsClusterer, gestalt::PlaneSurfaceModel, ExtendedRelations>;

std::vector<gestalt::LabeledFrame> load(const std::string& dir, std::uint64_t seed0, int count) {
  std::vector<gestalt::LabeledFrame> out;
  if (!dir.empty())
    for (const auto& f : gestalt::list_pcd_files(dir)) out.push_back(gestalt::read_pcd_frame(f));
  else
    for (int k = 0; k < count; ++k) out.push_back(gestalt::synth_frame(seed0 + std::uint64_t(k)));
  return out;
}

template <class Seg>
gestalt::ObjectScores train_and_test(const std::vector<gestalt::LabeledFrame>& train, const std::vector<gestalt::LabeledFrame>& test) {
  Seg seg;
  typename Seg::Workspace ws;
  std::vector<typename Seg::RelationVector> rows;
  std::vector<int> y;
  for (const auto& lf : train) gestalt::append_training_pairs(seg, lf.frame, lf.labels, ws, rows, y);
  if (y.empty()) throw gestalt::InvalidArgument("no training pairs (no labelled objects in the training scenes)");
  gestalt::FeatureMatrix X(Eigen::Index(rows.size()), Eigen::Index(rows.empty() ? 0 : rows[0].size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t k = 0; k < rows[i].size(); ++k) X(Eigen::Index(i), Eigen::Index(k)) = rows[i][k];
  seg.classifier.params.svm.C = 2;
  seg.classifier.params.svm.gamma = 1;
  seg.classifier.train(X, y);           // the same trainer, now on 12 features
  seg.assembly.params.enabled = false;  // structural relation sets are compared: the assembly level stays out
  gestalt::ObjectScores s;
  for (const auto& lf : test) s += gestalt::score_objects(seg.segment(lf.frame, ws).labels, gestalt::scored_labels(lf));
  return s;
}

/// Leave-one-category-out on one folder of mOSD scenes, pooled over the held-out categories.
template <class Seg>
gestalt::ObjectScores leave_one_category_out(const std::vector<std::string>& files, const std::vector<gestalt::LabeledFrame>& frames) {
  std::vector<std::string> cats;
  for (const auto& f : files) cats.push_back(gestalt::mosd_category(f));
  std::vector<std::string> distinct = cats;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  gestalt::ObjectScores pooled;
  for (const auto& c : distinct) {
    std::vector<gestalt::LabeledFrame> train, held;
    for (std::size_t i = 0; i < frames.size(); ++i) (cats[i] == c ? held : train).push_back(frames[i]);
    const auto s = train_and_test<Seg>(train, held);
    std::printf("  held out %-10s P %6.2f R %6.2f\n", c.c_str(), 100 * s.precision(), 100 * s.recall());
    pooled += s;
  }
  return pooled;
}

int main(int argc, char** argv) try {
  if (argc == 3 && std::string(argv[1]) == "--loco") {
    const auto files = gestalt::list_pcd_files(argv[2]);
    std::vector<gestalt::LabeledFrame> frames;
    for (const auto& f : files) frames.push_back(gestalt::read_pcd_frame(f));
    std::printf("structural (11):\n");
    const auto a = leave_one_category_out<Standard>(files, frames);
    std::printf("structural + normal angle:\n");
    const auto b = leave_one_category_out<Extended>(files, frames);
    std::printf("%-28s %8s %8s %10s   (leave-one-category-out on %s)\n", "relations", "P %", "R %", "overlap F", argv[2]);
    std::printf("%-28s %8.2f %8.2f %10.3f\n", "structural (11)", 100 * a.precision(), 100 * a.recall(), a.mean(a.overlap_f));
    std::printf("%-28s %8.2f %8.2f %10.3f\n", "structural + normal angle", 100 * b.precision(), 100 * b.recall(), b.mean(b.overlap_f));
    return 0;
  }
  const std::string train_dir = argc > 2 ? argv[1] : "", test_dir = argc > 2 ? argv[2] : "";
  const auto train = load(train_dir, 100, 40), test = load(test_dir, 1, 15);
  const auto a = train_and_test<Standard>(train, test);
  const auto b = train_and_test<Extended>(train, test);
  std::printf("%-28s %8s %8s %10s\n", "relations", "P %", "R %", "overlap F");
  std::printf("%-28s %8.2f %8.2f %10.3f\n", "structural (11)", 100 * a.precision(), 100 * a.recall(), a.mean(a.overlap_f));
  std::printf("%-28s %8.2f %8.2f %10.3f\n", "structural + normal angle", 100 * b.precision(), 100 * b.recall(), b.mean(b.overlap_f));
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
