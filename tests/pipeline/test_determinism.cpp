// The same frame gives bit-identical results: run after run, with a fresh or a reused Workspace,
// and whatever the normals' thread count.
#include <cstring>
#include <vector>

#include "gestalt/io/pcd.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
struct Outcome {
  LabelImage labels;
  std::vector<float> numbers;  // every object's centroid and box, every surface's plane
};

Outcome segment_outcome(const Segmenter<>& seg, const RgbdFrame& f, Segmenter<>::Workspace& ws) {
  const ObjectHypotheses& r = seg.segment(f, ws);
  Outcome o{r.labels, {}};
  for (const auto& ob : r.objects) {
    for (int k = 0; k < 3; ++k) o.numbers.insert(o.numbers.end(), {ob.centroid[k], ob.box.center[k], ob.box.half_extents[k]});
    o.numbers.push_back(float(ob.pixels));
  }
  for (const auto& s : r.surfaces.surfaces) o.numbers.insert(o.numbers.end(), s.plane.data(), s.plane.data() + 4);
  return o;
}

bool bit_identical(const Outcome& a, const Outcome& b) {
  if (a.labels.size() != b.labels.size() || a.numbers.size() != b.numbers.size()) return false;
  for (std::size_t i = 0; i < a.labels.size(); ++i)
    if (a.labels[i] != b.labels[i]) return false;
  return a.numbers.empty() || std::memcmp(a.numbers.data(), b.numbers.data(), a.numbers.size() * sizeof(float)) == 0;
}
}  // namespace

TEST_CASE("determinism: runs, Workspaces and normals thread counts give bit-identical results", "[pipeline][determinism]") {
  Segmenter<> seg;
  load_model_folder(seg, GESTALT_SOURCE_DIR "/models/structural");
  std::vector<RgbdFrame> frames;
  frames.push_back(synth_frame(1001).frame);
  if (const auto p = test::data_file("mOSD/learn/learn30.pcd")) frames.push_back(read_pcd_frame(*p).frame);
  for (const RgbdFrame& f : frames) {
    Segmenter<>::Workspace reused;
    const Outcome first = segment_outcome(seg, f, reused);
    REQUIRE(!first.numbers.empty());
    CHECK(bit_identical(first, segment_outcome(seg, f, reused)));  // the same Workspace again
    segment_outcome(seg, synth_frame(1002).frame, reused);         // another frame in between
    CHECK(bit_identical(first, segment_outcome(seg, f, reused)));
    for (int threads : {2, 3, 0}) {
      INFO("normals threads " << threads);
      Segmenter<> threaded = seg;
      threaded.normals.params.threads = threads;
      Segmenter<>::Workspace fresh;
      CHECK(bit_identical(first, segment_outcome(threaded, f, fresh)));
    }
  }
}
