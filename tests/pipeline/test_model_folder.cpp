#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "gestalt/core/text.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/synth/scene.hpp"

using namespace gestalt;

namespace {
const std::string kModel = std::string(GESTALT_SOURCE_DIR) + "/models/structural";
std::filesystem::path temp_dir(const char* name) {
  const auto d = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}
/// The depth-step P the committed folder's manifest records (what its trainer estimated).
double manifest_depth_step() {
  std::ifstream in(kModel + "/manifest.txt");
  std::string key;
  double v = -1;
  while (in >> key)
    if (key == "depth_step_same") in >> v;
  return v;
}
}  // namespace

TEST_CASE("model folder: loading sets classifier and the folder's own depth_step_same, and saving round-trips", "[pipeline]") {
  Segmenter<> seg;
  seg.params.depth_step_same = 0.5;  // not the folder's
  const double step = manifest_depth_step();
  REQUIRE(step > 0);
  REQUIRE(step != Approx(0.5));
  load_model_folder(seg, kModel);
  CHECK(seg.params.depth_step_same == Approx(step));
  CHECK(seg.classifier.dim() == StructuralRelations::size);
  // Same labels as loading the classifier by hand with the folder's depth step.
  Segmenter<> by_hand;
  by_hand.classifier.load(kModel + "/structural");
  by_hand.params.depth_step_same = step;
  by_hand.assembly.classifier.load(kModel + "/assembly");
  const LabeledFrame lf = synth_frame(1);
  CHECK(seg.segment(lf.frame).labels.storage() == by_hand.segment(lf.frame).labels.storage());

  const auto dir = temp_dir("gestalt_model_folder_rt");
  seg.partitioner.params.prior = 0.8;
  seg.partitioner.params.min_pixels = 500;
  save_model_folder(seg, dir.string());
  Segmenter<> back;
  load_model_folder(back, dir.string());
  CHECK(back.partitioner.params.prior == 0.8);
  CHECK(back.partitioner.params.min_pixels == 500);
  CHECK(back.params.depth_step_same == Approx(step));
  CHECK(back.segment(lf.frame).labels.storage() == seg.segment(lf.frame).labels.storage());
  std::filesystem::remove_all(dir);
}

TEST_CASE("model folder: a bad manifest throws IoError naming the line, and leaves the segmenter as it was", "[pipeline]") {
  const auto dir = temp_dir("gestalt_model_folder_bad");
  for (const char* f : {"structural.model", "structural.scale", "assembly.model", "assembly.scale"})
    std::filesystem::copy_file(kModel + "/" + f, dir / f);
  const std::string good = gestalt::detail::read_text_file(kModel + "/manifest.txt");
  auto with = [&](const std::string& text) {
    gestalt::detail::write_text_file((dir / "manifest.txt").string(), text);
    Segmenter<> seg;
    seg.params.depth_step_same = 0.3;
    try {
      load_model_folder(seg, dir.string());
    } catch (const IoError& e) {
      CHECK(seg.params.depth_step_same == 0.3);
      CHECK(seg.classifier.dim() == 0);
      return std::string(e.what());
    }
    return std::string("loaded");
  };
  CHECK(with(good) == "loaded");
  CHECK_THAT(with(good + "depth_step_same 7\n"), Catch::Contains("depth_step_same 7") && Catch::Contains("[0, 1)"));
  CHECK_THAT(with(good + "partition_prior 1.5\n"), Catch::Contains("partition_prior"));
  CHECK_THAT(with(good + "colour blue\n"), Catch::Contains("unknown key 'colour'"));
  CHECK_THAT(with(good + "depth_step_same 0.2 0.3\n"), Catch::Contains("key value"));
  CHECK_THAT(with("gestalt-model 1\nrelations r_co r_rs\n"), Catch::Contains("other relations"));
  CHECK_THAT(with(""), Catch::Contains("other relations"));
  std::filesystem::remove(dir / "structural.model");
  CHECK_THAT(with(good), Catch::Contains("structural.model"));
  std::filesystem::remove_all(dir);
}
