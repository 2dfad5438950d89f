// The support rule on a frame of another scene type (the TUM sample, no ground truth): the floor
// 2.5 m away is the support plane and the desk above it a further support, so what stands on
// the desk comes out as objects and the desk top and the floor do not.
#include "gestalt/opencv/frame.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "test_util.hpp"

using namespace gestalt;

TEST_CASE("support: TUM's floor and desk are supports, the things on the desk objects", "[pipeline][support][dataset]") {
  const auto color = test::data_file("tum-sample/TUM_color.png");
  const auto depth = test::data_file("tum-sample/TUM_depth.png");
  if (!color || !depth) return;
  const RgbdFrame f = cv_adapter::read_rgbd_png(*color, *depth, 5000.0, Intrinsics::kinect());
  Segmenter<> seg;
  load_model_folder(seg, GESTALT_SOURCE_DIR "/models/structural");
  Segmenter<>::Workspace ws;
  const ObjectHypotheses& r = seg.segment(f, ws);
  REQUIRE(r.has_support);
  CHECK(r.support_planes.size() >= 2);
  // Pixels picked by eye on the colour image.
  CHECK(r.labels(300, 450) == 0u);  // floor
  CHECK(r.labels(300, 228) == 0u);  // desk top, middle
  CHECK(r.labels(470, 232) == 0u);  // desk top, right
  const std::uint32_t globe = r.labels(105, 55), dice = r.labels(147, 222), bag = r.labels(500, 140), bottle = r.labels(350, 160);
  CHECK(globe != 0u);
  CHECK(dice != 0u);
  CHECK(bag != 0u);
  CHECK(bottle != 0u);
  CHECK(globe != dice);
  CHECK(dice != bag);
  CHECK(bag != bottle);
}
