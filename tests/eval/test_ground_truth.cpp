// The evaluation fixes of issue #35, each on a hand-made frame: ground truth without depth counts
// in no metric, spurious predicted objects are reported and cost the second precision, 2D shapes
// and objects match one to one, and the lifted box is compared with an exact one.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>

#include "gestalt/eval/ground_truth.hpp"
#include "gestalt/eval/objects.hpp"
#include "gestalt/eval/presegmentation.hpp"
#include "gestalt/eval/segmentation_errors.hpp"
#include "gestalt/eval/shapes.hpp"
#include "gestalt/core/weighted_edge.hpp"

using namespace gestalt;
using grouping2d::Shape;
using grouping2d::ShapeClass;

namespace {
// W × 1 frame: every point valid at 1 m except those listed.
LabeledFrame row_frame(const std::vector<std::uint32_t>& labels, const std::vector<int>& invalid) {
  LabeledFrame lf;
  const int W = int(labels.size());
  lf.frame = RgbdFrame::allocate(W, 1);
  for (int u = 0; u < W; ++u) lf.frame.set_point(u, 0, Eigen::Vector3f(0.01f * float(u), 0, 1));
  for (int u : invalid) lf.frame.set_point(u, 0, Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  lf.frame.update_validity();
  lf.labels = LabelImage(W, 1);
  for (int u = 0; u < W; ++u) lf.labels[std::size_t(u)] = labels[std::size_t(u)];
  return lf;
}
}  // namespace

TEST_CASE("ground truth on points without depth counts in no metric", "[eval]") {
  // Table, object A (20) x4 of which the last two have no depth, object B (30) x2.
  const LabeledFrame lf = row_frame({1, 20, 20, 20, 20, 30, 30, 1}, {3, 4});
  CHECK(unscored_object_pixels(lf) == 2);
  const LabelImage truth = scored_labels(lf);
  CHECK(truth[3] == kUnscoredLabel);
  CHECK(truth[2] == 20);
  CHECK(gt_object_id(kUnscoredLabel) == 0);
  // A segmenter labels only points with depth: A's two valid pixels and B.
  LabelImage pred(8, 1, 0);
  pred[1] = pred[2] = 1;
  pred[5] = pred[6] = 2;
  const ObjectScores raw = score_objects(pred, lf.labels, 0);
  CHECK(raw.recall() == Approx(4.0 / 6.0));  // the pixels without depth counted as missed
  const ObjectScores s = score_objects(pred, truth, 0);
  CHECK(s.recall() == 1.0);
  CHECK(s.precision() == 1.0);
  CHECK(s.overlap_f == Approx(1.0));
  // A prediction on a pixel without depth is no false positive either.
  LabelImage wide = pred;
  wide[3] = wide[4] = 1;
  CHECK(score_objects(wide, truth, 0).precision() == 1.0);
  CHECK(score_objects(wide, lf.labels, 0).precision() == 1.0);
  // Pre-segmentation: the pixels without depth are in no segment, and are not lost.
  const long seg[8] = {0, 1, 1, -1, -1, 2, 2, 0};
  const auto c = score_segments(
      3, [&](std::size_t i) { return seg[i]; }, truth);
  CHECK(c.fn == 0);
  CHECK(score_segments(
            3, [&](std::size_t i) { return seg[i]; }, lf.labels)
            .fn == 2);
  // 2D: the object's mask and a shape's area leave them out.
  const auto objs = gt_objects(truth, 1);
  REQUIRE(objs.size() == 2);
  CHECK(objs[0].pixels == 2);
}

TEST_CASE("2D: ground truth without depth is outside objects and shape areas", "[eval]") {
  LabeledFrame lf;
  lf.frame = RgbdFrame::allocate(40, 40);
  lf.labels = LabelImage(40, 40, 1);
  for (int v = 0; v < 40; ++v)
    for (int u = 0; u < 40; ++u) {
      const bool obj = u >= 10 && u < 20 && v >= 10 && v < 30;  // 10 x 20, its right half without depth
      if (obj) lf.labels(u, v) = 20;
      if (!(obj && u >= 15)) lf.frame.set_point(u, v, Eigen::Vector3f(0, 0, 1));
    }
  lf.frame.update_validity();
  const LabelImage truth = scored_labels(lf);
  const auto objs = gt_objects(truth);
  REQUIRE(objs.size() == 1);
  CHECK(objs[0].pixels == 100);
  Shape left;  // the half with depth
  left.cls = ShapeClass::cuboid;
  left.outline = {{9.5, 9.5}, {14.5, 9.5}, {14.5, 29.5}, {9.5, 29.5}};
  Shape whole = left;
  whole.outline = {{9.5, 9.5}, {19.5, 9.5}, {19.5, 29.5}, {9.5, 29.5}};
  CHECK(shape_object_iou({left}, objs, truth)[0][0] == Approx(1.0));
  CHECK(shape_object_iou({whole}, objs, truth)[0][0] == Approx(1.0));  // its pixels without depth are no one's
  CHECK(shape_object_iou({left}, gt_objects(lf.labels), lf.labels)[0][0] == Approx(0.5));
  CHECK(objects_reached({whole}, objs, truth)[0]);
}

TEST_CASE("spurious objects: predicted objects no ground-truth object takes cost the second precision", "[eval]") {
  // 1 x 1200: object A 600 px, then 600 px of table.
  LabelImage gt(1200, 1, 1), pred(1200, 1, 0);
  for (int u = 0; u < 600; ++u) gt[std::size_t(u)] = 20, pred[std::size_t(u)] = 1;
  SECTION("a piece of table segmented as an object") {
    for (int u = 600; u < 1200; ++u) pred[std::size_t(u)] = 2;
    const ObjectScores s = score_objects(pred, gt, 0);
    CHECK(s.precision() == 1.0);  // the seed's metric does not see it
    CHECK(s.predicted == 2);
    CHECK(s.spurious == 1);
    CHECK(s.spurious_pixels == 600);
    CHECK(s.fragments == 0);
    CHECK(s.precision_with_spurious() == Approx(0.5));
  }
  SECTION("smaller than the minimum object size it is not counted") {
    for (int u = 600; u < 600 + int(kMinScoredObjectPixels) - 1; ++u) pred[std::size_t(u)] = 2;
    const ObjectScores s = score_objects(pred, gt, 0);
    CHECK(s.spurious == 0);
    CHECK(s.precision_with_spurious() == 1.0);
  }
  SECTION("an object's best match is not spurious") {
    const ObjectScores s = score_objects(pred, gt, 0);
    CHECK(s.spurious == 0);
    CHECK(s.precision_with_spurious() == s.precision());
  }
}

TEST_CASE("spurious objects: a fragment of an object is one, counted apart from background", "[eval]") {
  // Object A 1400 px split 800 + 600, then 600 px of table segmented with 100 px of A.
  LabelImage gt(2000, 1, 1), pred(2000, 1, 0);
  for (int u = 0; u < 1400; ++u) gt[std::size_t(u)] = 20;
  for (int u = 0; u < 800; ++u) pred[std::size_t(u)] = 1;
  for (int u = 800; u < 1300; ++u) pred[std::size_t(u)] = 2;
  for (int u = 1300; u < 2000; ++u) pred[std::size_t(u)] = 3;
  const ObjectScores s = score_objects(pred, gt, 0);
  CHECK(s.spurious == 2);
  CHECK(s.fragments == 1);  // segment 2 lies on A; segment 3 mostly on the table
  CHECK(s.spurious_pixels == 500 + 700);
  CHECK(s.precision() == 1.0);
  CHECK(s.precision_with_spurious() == Approx(800.0 / 2000.0));
}

TEST_CASE("2D shapes and objects match one to one", "[eval]") {
  LabelImage L(100, 100, 0);
  for (int v = 20; v < 60; ++v)
    for (int u = 20; u < 60; ++u) L(u, v) = 20;
  auto objects = gt_objects(L);
  REQUIRE(objects.size() == 1);
  objects[0].expected = ShapeClass::cuboid;
  Shape exact;
  exact.cls = ShapeClass::cuboid;
  exact.outline = {{19.5, 19.5}, {59.5, 19.5}, {59.5, 59.5}, {19.5, 59.5}};
  Shape slightly_off = exact;
  for (auto& q : slightly_off.outline) q.x() += 3;
  const ShapeScore s = score_shapes({slightly_off, exact}, objects, L);
  CHECK(s.detected == 1);
  CHECK(s.correct == 1);  // the second shape on the same object is not a second correct one
  CHECK(s.precision() == Approx(0.5));
  CHECK(s.object_shape[0] == 1);  // the better of the two
  CHECK(s.correct_any_class == 1);
  // A shape of the wrong class does not take the match from the right one.
  Shape wrong = exact;
  wrong.cls = ShapeClass::cylinder;
  const ShapeScore w = score_shapes({wrong, slightly_off}, objects, L);
  CHECK(w.detected == 1);
  CHECK(w.object_shape[0] == 1);
  CHECK(w.detected_any_class == 1);
  CHECK(w.correct_any_class == 1);
}

TEST_CASE("lift error against an exact box: centre, sorted sides, yaw modulo a quarter turn", "[eval]") {
  TrueBox T;
  T.centroid = {0.1, 0.0, 1.0};
  T.size = {0.06, 0.10, 0.08};
  const double yaw = 0.3;
  T.axes.col(0) = Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
  T.axes.col(1) = Eigen::Vector3d(-std::sin(yaw), std::cos(yaw), 0);
  T.axes.col(2) = Eigen::Vector3d(0, 0, 1);
  grouping2d::LiftedShape L;
  L.centroid = T.centroid + Eigen::Vector3d(0.003, 0.004, 0);
  // The same box described a quarter turn on and 0.05 rad off: sides swapped.
  const double a = yaw + M_PI / 2 + 0.05;
  L.axes.col(0) = Eigen::Vector3d(std::cos(a), std::sin(a), 0);
  L.axes.col(1) = Eigen::Vector3d(-std::sin(a), std::cos(a), 0);
  L.axes.col(2) = Eigen::Vector3d(0, 0, 1);
  L.size = {0.10, 0.065, 0.07};
  const ExactLiftError e = lift_error_exact(L, T);
  CHECK(e.centroid_m == Approx(0.005));
  CHECK(e.size_m == Approx(0.01));  // the height; the sides differ by 0.005 and 0
  CHECK(e.yaw_rad == Approx(0.05));
  T.has_yaw = false;
  CHECK(lift_error_exact(L, T).yaw_rad == 0);
}

namespace {
// The parts of a Segmenter::Workspace attribute_segmentation_errors reads.
struct FakeMap {
  std::vector<std::int32_t> labels;
};
struct FakeSurfaces {
  FakeMap map;
  std::size_t n = 0;
  std::size_t size() const { return n; }
};
struct FakeObject {
  std::vector<int> surfaces;
};
struct FakeResult {
  FakeSurfaces surfaces;
  std::vector<FakeObject> objects;
};
struct FakeEdge {
  bool neighbors_3d = true;
};
struct FakeGraph {
  std::vector<FakeEdge> edges;
};
struct FakeWorkspace {
  FakeResult result;
  std::vector<WeightedEdge> weighted;
  std::vector<int> edge_index;
  FakeGraph graph;
  std::vector<std::array<float, 2>> edge_features;
};
}  // namespace

TEST_CASE("segmentation errors: splits and merges by the decision to blame", "[eval]") {
  // Pixels: surface 0 (A, 2 px), 1 (A), 2 (B, 2 px), 3 (A, apart). Predicted objects {0}, {1, 2}, {3}.
  LabelImage truth(6, 1);
  const std::uint32_t g[6] = {20, 20, 20, 30, 30, 20};
  for (std::size_t i = 0; i < 6; ++i) truth[i] = g[i];
  FakeWorkspace ws;
  ws.result.surfaces.map.labels = {0, 0, 1, 2, 2, 3};
  ws.result.surfaces.n = 4;
  ws.result.objects = {{{0}}, {{1, 2}}, {{3}}};
  ws.graph.edges = {FakeEdge{true}, FakeEdge{true}};
  ws.weighted = {{0, 1, 0.7, 1.0}, {1, 2, 0.3, 1.0}};  // P(same) 0.3 between A's pieces, 0.7 across A and B
  ws.edge_index = {0, 1};
  ws.edge_features = {{1.0f, 2.0f}, {3.0f, 4.0f}};
  const SegmentationErrors e = attribute_segmentation_errors(ws, truth);
  CHECK(e.object_pixels == 6);
  CHECK(e.split_classifier == 1);    // surface 1: its edge to A's main part said "different"
  CHECK(e.split_not_adjacent == 1);  // surface 3: no edge at all
  CHECK(e.split_partition == 0);
  CHECK(e.merge_classifier == 1);  // surface 1 sits in B's object, joined by a confident edge
  CHECK(e.merge_partition == 0);
  // The edges by how they were judged, with their relations: A–A kept apart, A–B joined.
  CHECK(e.edges[SegmentationErrors::same_apart] == 1);
  CHECK(e.edges[SegmentationErrors::different_joined] == 1);
  CHECK(e.edges[SegmentationErrors::same_joined] == 0);
  CHECK(e.relation_mean(SegmentationErrors::same_apart, 1) == 2.0);
  CHECK(e.relation_mean(SegmentationErrors::different_joined, 0) == 3.0);
  CHECK(std::isnan(e.relation_mean(SegmentationErrors::same_joined, 0)));
  // The same edge confident about A, and the partition still keeping them apart: the partition's split.
  ws.weighted[0].w = 0.2;
  ws.weighted[1].w = 0.8;
  const SegmentationErrors f = attribute_segmentation_errors(ws, truth);
  CHECK(f.split_partition == 1);
  CHECK(f.merge_partition == 1);  // joined with B although the edge said "different"
}
