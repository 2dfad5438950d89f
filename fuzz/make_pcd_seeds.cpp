// Writes small seed corpora for fuzz_pcd (seed_*) and fuzz_svm_model (model_*) into argv[1].
#include <cstdio>
#include <string>

#include "gestalt/io/pcd.hpp"
#include "gestalt/learn/svm_io.hpp"
#include "gestalt/synth/scene.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_pcd_seeds DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  gestalt::SynthParams p;
  p.width = 16;
  p.height = 12;
  p.intrinsics = {13.1, 13.1, 7.5, 5.5};
  int k = 0;
  for (std::uint64_t seed : {1u, 2u}) {
    const auto lf = gestalt::synth_frame(seed, p);
    const auto c = gestalt::to_pcd_cloud(lf.frame, &lf.labels);
    for (auto e : {gestalt::PcdEncoding::ascii, gestalt::PcdEncoding::binary, gestalt::PcdEncoding::binary_compressed})
      gestalt::write_pcd(dir + "/seed_" + std::to_string(k++), c, e);
  }
  gestalt::PcdCloud u;
  u.add_field("x", 4, 'F');
  u.add_field("y", 4, 'F');
  u.add_field("z", 4, 'F');
  u.add_field("rgb", 4, 'F');
  u.add_field("normal_x", 8, 'F', 2);
  u.add_field("i", 2, 'I');
  u.resize(5, 1);
  gestalt::write_pcd(dir + "/seed_" + std::to_string(k++), u, gestalt::PcdEncoding::ascii);
  gestalt::write_pcd(dir + "/seed_" + std::to_string(k++), u, gestalt::PcdEncoding::binary_compressed);
  // Model and scale seeds for fuzz_svm_model (written with a "model_" prefix).
  gestalt::FeatureMatrix X(8, 2);
  X << 0, 0, 1, 1, 0, 1, 1, 0, 0.2, 0.1, 0.9, 0.8, 0.1, 0.9, 0.8, 0.2;
  gestalt::SvmParams sp;
  sp.probability_folds = 2;
  const auto m = gestalt::train_svm(X, {0, 0, 1, 1, 0, 0, 1, 1}, sp);
  gestalt::write_svm_model(dir + "/model_0", m);
  gestalt::FeatureScaler sc;
  sc.fit(X);
  gestalt::write_scaler(dir + "/model_1", sc);
  return 0;
}
