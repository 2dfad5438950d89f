// The same frame gives bit-identical results: run after run, with a fresh or a reused Workspace,
// and whatever the normals' thread count.
#include <vector>

#include "gestalt/io/pcd.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/synth/scene.hpp"
#include "pipeline/outcome.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
using test::bit_identical;
using test::Outcome;

Outcome segment_outcome(const Segmenter<>& seg, const RgbdFrame& f, Segmenter<>::Workspace& ws) { return test::outcome_of(seg.segment(f, ws)); }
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
