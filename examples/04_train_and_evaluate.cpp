// Train the structural level on mOSD and evaluate it on scenes it has not seen — one fold of the
// leave-one-category-out protocol (docs/protocol.md), the way every trained choice is made here.
//
//   example_04_train_and_evaluate LEARN_DIR [HELD_OUT_CATEGORY] [MAX_TRAIN_FRAMES] [OUT_MODEL_DIR]
//   example_04_train_and_evaluate            (synthetic scenes: train seeds 100..119, evaluate 1..5)
// It trains on the learn scenes outside HELD_OUT_CATEGORY (default occluded; at most
// MAX_TRAIN_FRAMES of them, 0 = all), saves the model folder, loads it into a fresh Segmenter and
// scores the held-out scenes. The test split is never used: it is for reporting, not for choosing.
// `gestalt train` does the same for both levels with the committed settings.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gestalt/core/mosd.hpp>
#include <gestalt/eval/ground_truth.hpp>
#include <gestalt/eval/objects.hpp>
#include <gestalt/io/pcd.hpp>
#include <gestalt/learn/training_pairs.hpp>
#include <gestalt/pipeline/model_folder.hpp>
#include <gestalt/pipeline/segmenter.hpp>
#include <gestalt/synth/scene.hpp>

int main(int argc, char** argv) try {
  const std::string held_out = argc > 2 ? argv[2] : "occluded";
  const long max_train = argc > 3 ? std::strtol(argv[3], nullptr, 10) : 0;
  const std::string out = argc > 4 ? argv[4] : (std::filesystem::temp_directory_path() / "gestalt_example_model").string();
  std::vector<gestalt::LabeledFrame> train, test;
  if (argc > 1) {
    for (const auto& file : gestalt::list_pcd_files(argv[1])) {
      const bool held = gestalt::mosd_category(file) == held_out;
      if (!held && max_train > 0 && long(train.size()) >= max_train) continue;
      (held ? test : train).push_back(gestalt::read_pcd_frame(file));
    }
    if (test.empty()) throw gestalt::InvalidArgument("no scene of category '" + held_out + "' in " + argv[1]);
  } else {
    for (std::uint64_t s = 100; s < 120; ++s) train.push_back(gestalt::synth_frame(s));
    for (std::uint64_t s = 1; s <= 5; ++s) test.push_back(gestalt::synth_frame(s));
  }

  // 1. Training pairs: every 3D-neighbouring pair of surfaces, labelled same/different object
  //    from the ground truth, with its relation vector; and the depth-step pairs' share.
  gestalt::Segmenter<> seg;
  seg.assembly.params.enabled = false;  // the structural level alone (gestalt train also trains the assembly SVM)
  gestalt::Segmenter<>::Workspace ws;
  std::vector<gestalt::Segmenter<>::RelationVector> rows;
  std::vector<int> y;
  gestalt::DepthStepCounts steps;
  for (const auto& lf : train) {
    gestalt::append_training_pairs(seg, lf.frame, lf.labels, ws, rows, y);
    steps += gestalt::count_depth_step_pairs(ws, lf.labels);
  }
  gestalt::FeatureMatrix X(Eigen::Index(rows.size()), Eigen::Index(gestalt::Segmenter<>::RelationVector().size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t k = 0; k < rows[i].size(); ++k) X(Eigen::Index(i), Eigen::Index(k)) = rows[i][k];

  // 2. Train: the SMO RBF SVM with Platt probabilities, at the committed C and gamma (docs/tuning.md).
  seg.classifier.params.svm.C = 8;
  seg.classifier.params.svm.gamma = 0.3;
  seg.classifier.train(X, y);
  seg.params.depth_step_same = gestalt::depth_step_estimate(steps);
  std::printf("trained on %zu scenes: %zu pairs, %.1f %% positive; depth-step P(same) %.3f\n", train.size(), y.size(),
              100.0 * double(std::count(y.begin(), y.end(), 1)) / double(y.size()), seg.params.depth_step_same);

  // 3. Save, and load into a fresh segmenter, as a deployed node would.
  gestalt::save_model_folder(seg, out);
  gestalt::Segmenter<> deployed;
  gestalt::load_model_folder(deployed, out);

  // 4. Evaluate on the held-out scenes with the seed's metric and the unseen-object metrics.
  gestalt::ObjectScores s;
  for (const auto& lf : test) s += gestalt::score_objects(deployed.segment(lf.frame, ws).labels, gestalt::scored_labels(lf));
  std::printf("held out %s (%zu scenes): P %.2f %%  R %.2f %%  overlap F %.3f  boundary F %.3f  (model in %s)\n",
              argc > 1 ? held_out.c_str() : "synthetic", test.size(), 100 * s.precision(), 100 * s.recall(), s.mean(s.overlap_f),
              s.mean(s.boundary_f), out.c_str());
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
