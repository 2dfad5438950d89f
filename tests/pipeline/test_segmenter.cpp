
#include "gestalt/eval/ground_truth.hpp"
#include "gestalt/eval/objects.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/learn/training_pairs.hpp"
#include "gestalt/primitive/mdl_surface_model.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
using Seg = Segmenter<>;

/// A segmenter trained on synthetic scenes (seeds 100..129), once per test run.
const Seg& synthetic_segmenter() {
  static const Seg seg = [] {
    Seg s;
    Seg::Workspace ws;
    std::vector<StructuralRelations::Vector> rows;
    std::vector<int> y;
    for (std::uint64_t seed = 100; seed < 130; ++seed) {
      const LabeledFrame lf = synth_frame(seed);
      append_training_pairs(s, lf.frame, lf.labels, ws, rows, y);
    }
    FeatureMatrix X(Eigen::Index(rows.size()), Eigen::Index(StructuralRelations::size));
    for (std::size_t i = 0; i < rows.size(); ++i)
      for (std::size_t k = 0; k < StructuralRelations::size; ++k) X(Eigen::Index(i), Eigen::Index(k)) = rows[i][k];
    s.classifier.params.svm.C = 8;
    s.classifier.params.svm.gamma = 0.3;
    s.classifier.train(X, y);
    s.assembly.params.enabled = false;  // the structural level alone (tests/assembly has the assembly level's)
    return s;
  }();
  return seg;
}
}  // namespace

TEST_CASE("segmenter: finds the objects of held-out synthetic scenes", "[pipeline][slow]") {
  const Seg& seg = synthetic_segmenter();
  Seg::Workspace ws;
  ObjectScores total;
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    const LabeledFrame lf = synth_frame(seed);
    const ObjectHypotheses& r = seg.segment(lf.frame, ws);
    CHECK(r.has_support);
    total += score_objects(r.labels, scored_labels(lf));
    for (const auto& o : r.objects) {
      CHECK(o.pixels >= seg.params.min_object_pixels);
      CHECK(Seg::Params{}.min_object_pixels == kMinScoredObjectPixels);  // every reported object can be scored spurious
      CHECK(o.box.half_extents.maxCoeff() < 0.5f);
      CHECK(std::abs(o.box.axes.determinant() - 1.0f) < 1e-3f);
    }
  }
  INFO("P " << total.precision() << " R " << total.recall() << " F " << total.mean(total.overlap_f));
  CHECK(total.precision() > 0.8);
  CHECK(total.recall() > 0.8);
}

// Several threads on one Segmenter: tests/threads/test_threads.cpp.
TEST_CASE("segmenter: a reused Workspace gives the same result in the same buffers", "[pipeline][slow]") {
  const Seg& seg = synthetic_segmenter();
  const LabeledFrame a = synth_frame(7);
  Seg::Workspace wa;
  const LabelImage la = seg.segment(a.frame, wa).labels;
  const std::uint32_t* before = wa.result.labels.data();
  const auto* normals_before = wa.normal_map.normals.data();
  CHECK(seg.segment(a.frame, wa).labels.storage() == la.storage());
  CHECK(wa.result.labels.data() == before);
  CHECK(wa.normal_map.normals.data() == normals_before);
}

TEST_CASE("segmenter: frames without objects give a valid empty result", "[pipeline]") {
  const Seg& seg = synthetic_segmenter();
  Seg::Workspace ws;
  SECTION("no valid points") {
    const RgbdFrame f = RgbdFrame::allocate(64, 48);
    const auto& r = seg.segment(f, ws);
    CHECK(r.empty());
    CHECK_FALSE(r.has_support);
  }
  SECTION("only the table") {
    SynthParams p;
    p.min_objects = p.max_objects = 0;
    const LabeledFrame lf = synth_frame(3, p);
    const auto& r = seg.segment(lf.frame, ws);
    CHECK(r.has_support);
    CHECK(r.objects.empty());  // table fragments the partition leaves apart are still table
    CHECK(double(r.support_pixels) > 0.95 * double(lf.frame.valid_count()));
  }
  SECTION("one patch") {
    RgbdFrame f = RgbdFrame::allocate(20, 20);
    for (int v = 0; v < 20; ++v)
      for (int u = 0; u < 20; ++u) f.set_point(u, v, {0.002f * float(u - 10), 0.002f * float(v - 10), 1.0f});
    f.update_validity();
    const auto& r = seg.segment(f, ws);
    CHECK(r.surfaces.size() == 1);
    CHECK(r.objects.size() <= 1);
  }
}

TEST_CASE("segmenter: a classifier for another relation set is rejected", "[pipeline]") {
  Seg seg;
  FeatureMatrix X(4, 3);
  X << 0, 0, 0, 1, 1, 1, 0, 1, 0, 1, 0, 1;
  seg.classifier.params.svm.probability_folds = 2;
  seg.classifier.train(X, {0, 1, 0, 1});
  Seg::Workspace ws;
  CHECK_THROWS_WITH(seg.segment(synth_frame(1).frame, ws), Catch::Contains("classifier expects 3 features") && Catch::Contains("has 11"));
  Seg untrained;
  CHECK_THROWS_AS(untrained.segment(synth_frame(1).frame, ws), InvalidArgument);
}

TEST_CASE("segmenter: the committed model segments mOSD learn scenes", "[pipeline][dataset][slow]") {
  if (!test::data_dir()) {
    WARN("skipped: ../shared/data not found");
    return;
  }
  Seg seg;
  load_model_folder(seg, std::string(GESTALT_SOURCE_DIR) + "/models/structural");
  Seg::Workspace ws;
  ObjectScores total;
  for (int k : {0, 5, 18, 27, 36, 41}) {
    auto path = test::data_file("mOSD/learn/learn" + std::to_string(k) + ".pcd");
    REQUIRE(path);
    const LabeledFrame lf = read_pcd_frame(*path);
    total += score_objects(seg.segment(lf.frame, ws).labels, scored_labels(lf));
  }
  INFO("P " << total.precision() << " R " << total.recall());
  CHECK(total.precision() > 0.9);
  CHECK(total.recall() > 0.9);
}

TEST_CASE("segmenter: with MDL surfaces a bent table is still the support", "[pipeline][dataset][slow]") {
  if (!test::data_dir()) {
    WARN("skipped: ../shared/data not found");
    return;
  }
  // On these learn scenes MDL models the table as a B-spline (a Kinect table is slightly bent);
  // the support must be found from the surface's least-squares plane, not from its model kind,
  // or the table is reported as an object and the overlap scores collapse.
  Segmenter<NormalsClusterer, MdlSurfaceModel> mdl;
  Seg plane;
  load_model_folder(mdl, std::string(GESTALT_SOURCE_DIR) + "/models/structural");
  load_model_folder(plane, std::string(GESTALT_SOURCE_DIR) + "/models/structural");
  Segmenter<NormalsClusterer, MdlSurfaceModel>::Workspace wm;
  Seg::Workspace wp;
  ObjectScores sm, sp;
  int bent_tables = 0;
  for (int k : {30, 34, 39, 40}) {
    auto path = test::data_file("mOSD/learn/learn" + std::to_string(k) + ".pcd");
    REQUIRE(path);
    const LabeledFrame lf = read_pcd_frame(*path);
    const ObjectHypotheses& rm = mdl.segment(lf.frame, wm);
    CHECK(rm.has_support);
    for (const auto& s : rm.surfaces.surfaces) bent_tables += s.kind == Surface::Kind::bspline && s.plane.head<3>().dot(rm.support_plane.head<3>()) > 0.99f;
    sm += score_objects(rm.labels, scored_labels(lf));
    sp += score_objects(plane.segment(lf.frame, wp).labels, scored_labels(lf));
  }
  CHECK(bent_tables >= 1);
  INFO("overlap F: MDL " << sm.mean(sm.overlap_f) << ", planes " << sp.mean(sp.overlap_f));
  CHECK(sm.mean(sm.overlap_f) > 0.8);
  CHECK(sm.mean(sm.overlap_f) > sp.mean(sp.overlap_f) - 0.1);
}

TEST_CASE("segmenter: every weighted edge names its patch-graph edge", "[pipeline][slow]") {
  Seg seg = synthetic_segmenter();
  seg.params.depth_step_same = 0;  // 3D neighbours only
  Seg::Workspace ws;
  seg.segment(synth_frame(2).frame, ws);
  REQUIRE(!ws.weighted.empty());
  REQUIRE(ws.edge_index.size() == ws.weighted.size());
  for (std::size_t k = 0; k < ws.weighted.size(); ++k) {
    const auto& e = ws.graph.edges[std::size_t(ws.edge_index[k])];
    CHECK(e.neighbors_3d);
    CHECK(e.a == ws.weighted[k].a);
    CHECK(e.b == ws.weighted[k].b);
  }
}

TEST_CASE("segmenter: training pairs restricted to one object are exactly its pairs", "[pipeline]") {
  Seg s;
  Seg::Workspace ws;
  const LabeledFrame lf = synth_frame(4);
  std::vector<StructuralRelations::Vector> all, some;
  std::vector<int> y_all, y_some;
  append_training_pairs(s, lf.frame, lf.labels, ws, all, y_all);
  append_training_pairs(s, lf.frame, lf.labels, ws, some, y_some, 2);
  REQUIRE(!some.empty());
  CHECK(some.size() < all.size());
  // Every restricted row is one of the unrestricted rows, with the same label.
  for (std::size_t i = 0; i < some.size(); ++i) {
    bool found = false;
    for (std::size_t j = 0; j < all.size() && !found; ++j) found = all[j] == some[i] && y_all[j] == y_some[i];
    CHECK(found);
  }
  std::vector<StructuralRelations::Vector> none;
  std::vector<int> y_none;
  append_training_pairs(s, lf.frame, lf.labels, ws, none, y_none, 999);
  CHECK(none.empty());
}

TEST_CASE("segmenter: depth steps enter the partition as edges of P(same) = depth_step_same", "[pipeline][slow]") {
  Seg seg = synthetic_segmenter();
  Seg::Workspace ws;
  std::size_t steps_seen = 0;
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    const LabeledFrame lf = synth_frame(seed);
    seg.params.depth_step_same = 0;
    seg.segment(lf.frame, ws);
    std::vector<double> w3(ws.graph.edges.size(), -1.0);
    for (std::size_t k = 0; k < ws.weighted.size(); ++k) w3[std::size_t(ws.edge_index[k])] = ws.weighted[k].w;
    seg.params.depth_step_same = 0.3;
    seg.segment(lf.frame, ws);
    // Now every 2D neighbour pair is an edge: 3D neighbours as before, the others with w = 0.7.
    REQUIRE(ws.weighted.size() == ws.graph.edges.size());
    for (std::size_t k = 0; k < ws.weighted.size(); ++k) {
      const auto& e = ws.graph.edges[std::size_t(ws.edge_index[k])];
      CHECK(e.a == ws.weighted[k].a);
      CHECK(e.b == ws.weighted[k].b);
      if (e.neighbors_3d) {
        CHECK(ws.weighted[k].w == w3[std::size_t(ws.edge_index[k])]);
      } else {
        CHECK(w3[std::size_t(ws.edge_index[k])] == -1.0);
        CHECK(ws.weighted[k].w == Approx(0.7));
        ++steps_seen;
      }
    }
  }
  REQUIRE(steps_seen > 0);  // the scenes have depth steps, so the checks above were exercised
  Seg::Workspace ws2;
  for (double bad : {-0.1, 1.0, std::nan("")}) {
    seg.params.depth_step_same = bad;
    CHECK_THROWS_AS(seg.segment(synth_frame(1).frame, ws2), InvalidArgument);
  }
}

TEST_CASE("segmenter: depth-step pairs are counted by their ground-truth objects", "[pipeline]") {
  Seg seg;
  Seg::Workspace ws;
  std::size_t seen = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const LabeledFrame lf = synth_frame(seed);
    seg.compute_relations(lf.frame, ws);
    const SurfaceSet& S = ws.result.surfaces;
    std::size_t steps = 0;
    for (const auto& e : ws.graph.edges) steps += e.neighbors_3d ? 0 : 1;
    // Every surface its own object: no depth-step pair is on one object.
    LabelImage own(lf.labels.width(), lf.labels.height(), 0u);
    for (std::size_t k = 0; k < S.size(); ++k)
      for (auto it = S.map.begin(k); it != S.map.end(k); ++it) own[*it] = std::uint32_t(20 + 10 * k);
    const DepthStepCounts c_own = count_depth_step_pairs(ws, own);
    CHECK(c_own.total == steps);
    CHECK(c_own.same == 0);
    // One object everywhere: all are.
    LabelImage one(lf.labels.width(), lf.labels.height(), 20u);
    const DepthStepCounts c_one = count_depth_step_pairs(ws, one);
    CHECK(c_one.total == steps);
    CHECK(c_one.same == steps);
    // Table only: no labelled pair; unlabelled: none either.
    CHECK(count_depth_step_pairs(ws, LabelImage(lf.labels.width(), lf.labels.height(), 1u)).total == 0);
    CHECK(count_depth_step_pairs(ws, LabelImage(lf.labels.width(), lf.labels.height(), 0u)).total == 0);
    // The real labels: between the two.
    const DepthStepCounts c = count_depth_step_pairs(ws, lf.labels);
    CHECK(c.same <= c.total);
    CHECK(c.total <= steps);
    seen += steps;
    CHECK_THROWS_AS(count_depth_step_pairs(ws, LabelImage(3, 3, 0u)), InvalidArgument);
  }
  REQUIRE(seen > 0);
  CHECK(depth_step_estimate({}) == 0.5);
  CHECK(depth_step_estimate({31, 148}) == Approx(32.0 / 150.0));
}
