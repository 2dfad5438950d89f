// The support rule (pipeline/support.hpp) in the segmenter: a table seen from 3 m is flat for
// its depth, a gravity hint restricts the support plane to surfaces facing up, frames of other
// sizes and focal lengths work alike, mOSD learn keeps one support per frame, and bad values of
// the rule's parameters are refused by name.
#include <cmath>
#include <limits>

#include "gestalt/io/pcd.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
Segmenter<> make_segmenter() {
  Segmenter<> s;
  load_model_folder(s, GESTALT_SOURCE_DIR "/models/structural");
  return s;
}
}  // namespace

TEST_CASE("support: a table 3 m away is found, its flatness judged against the noise at its depth", "[pipeline][support]") {
  Segmenter<> seg = make_segmenter();
  Segmenter<>::Workspace ws;
  int found = 0, found_fixed = 0;
  // Reporting seeds (docs/protocol.md), the camera tilted 0.55..1.0 rad below the horizontal.
  for (int seed = 1001; seed <= 1010; ++seed) {
    SynthParams p;
    p.camera_distance = 3.0;
    p.camera_tilt = 0.5 + 0.05 * (seed - 1000);
    const LabeledFrame lf = synth_frame(std::uint64_t(seed), p);
    seg.params.support_rms_sigmas = 3.0;
    found += seg.segment(lf.frame, ws).has_support;
    seg.params.support_rms_sigmas = 0;  // the fixed 1 cm alone
    found_fixed += seg.segment(lf.frame, ws).has_support;
  }
  CHECK(found == 10);
  CHECK(found_fixed < 10);  // kinect_depth_sigma(3 m) is 1.4 cm: a fixed 1 cm misses tables
}

TEST_CASE("support: with a gravity hint only a surface facing up can be the support plane", "[pipeline][support]") {
  Segmenter<> seg = make_segmenter();
  Segmenter<>::Workspace ws;
  const LabeledFrame lf = synth_frame(1001);
  const ObjectHypotheses r = seg.segment(lf.frame, ws);
  REQUIRE(r.has_support);
  const Eigen::Vector3f table_normal = r.support_plane.head<3>();
  seg.params.up = table_normal;  // the table faces up: the same support
  const ObjectHypotheses same = seg.segment(lf.frame, ws);
  REQUIRE(same.has_support);
  CHECK(same.support_plane.isApprox(r.support_plane));
  CHECK(same.objects.size() == r.objects.size());
  // Up at right angles to the table's normal: no surface of the scene faces that way.
  seg.params.up = table_normal.unitOrthogonal();
  CHECK_FALSE(seg.segment(lf.frame, ws).has_support);
}

TEST_CASE("support: nothing assumes 640 x 480 or fx = 525", "[pipeline][support]") {
  Segmenter<> seg = make_segmenter();
  Segmenter<>::Workspace ws;
  SynthParams p;
  p.width = 848;
  p.height = 480;
  p.intrinsics = Intrinsics{613.0, 613.0, 423.5, 239.5};
  p.camera_distance = 1.5;
  for (std::uint64_t seed : {1001u, 1002u, 1003u}) {
    const LabeledFrame lf = synth_frame(seed, p);
    const ObjectHypotheses& r = seg.segment(lf.frame, ws);
    CHECK(r.has_support);
    CHECK(r.objects.size() >= 1);
    CHECK(r.labels.width() == 848);
  }
}

TEST_CASE("support: mOSD learn frames have one support each, object tops stay objects", "[pipeline][support][dataset]") {
  Segmenter<> seg = make_segmenter();
  Segmenter<>::Workspace ws;
  // learn26 has the largest object top parallel to the table in learn (support_survey).
  for (const char* name : {"mOSD/learn/learn26.pcd", "mOSD/learn/learn30.pcd", "mOSD/learn/learn41.pcd"}) {
    const auto path = test::data_file(name);
    if (!path) continue;
    const LabeledFrame lf = read_pcd_frame(*path);
    const ObjectHypotheses& r = seg.segment(lf.frame, ws);
    INFO(name);
    CHECK(r.has_support);
    CHECK(r.support_planes.size() == 1);
    CHECK(r.support_planes.front().isApprox(r.support_plane));
  }
}

TEST_CASE("support: bad values of the rule's parameters are refused by name", "[pipeline][support][errors]") {
  const LabeledFrame lf = synth_frame(1001);
  Segmenter<>::Workspace ws;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Bad {
    const char* field;
    void (*set)(Segmenter<>::Params&, double);
  };
  const Bad bad[] = {
      {"support_min_share", [](Segmenter<>::Params& q, double v) { q.support_min_share = v; }},
      {"support_max_rms", [](Segmenter<>::Params& q, double v) { q.support_max_rms = v; }},
      {"support_rms_sigmas", [](Segmenter<>::Params& q, double v) { q.support_rms_sigmas = v; }},
      {"support_max_angle", [](Segmenter<>::Params& q, double v) { q.support_max_angle = v; }},
      {"support_max_distance", [](Segmenter<>::Params& q, double v) { q.support_max_distance = v; }},
      {"support_min_area", [](Segmenter<>::Params& q, double v) { q.support_min_area = v; }},
      {"support_max_tilt", [](Segmenter<>::Params& q, double v) { q.support_max_tilt = v; }},
  };
  for (const Bad& b : bad)
    for (double v : {-1.0, nan}) {
      Segmenter<> seg = make_segmenter();
      b.set(seg.params, v);
      INFO(b.field << " = " << v);
      CHECK_THROWS_WITH(seg.segment(lf.frame, ws), Catch::Contains(b.field) && Catch::Contains("must be finite and >= 0"));
    }
  Segmenter<> seg = make_segmenter();
  seg.params.up = Eigen::Vector3f(0, float(nan), 0);
  CHECK_THROWS_WITH(seg.segment(lf.frame, ws), Catch::Contains("Params::up must be finite"));
}
