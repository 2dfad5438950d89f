#include <catch2/catch.hpp>

#include "gestalt/eval/shapes.hpp"

using namespace gestalt;
using namespace gestalt::grouping2d;

TEST_CASE("shape scoring: IoU >= 0.5 detects, class-aware where expected", "[eval]") {
  LabelImage L(100, 100, 0);
  for (int v = 20; v < 60; ++v)
    for (int u = 20; u < 60; ++u) L(u, v) = 20;  // object 1
  for (int v = 70; v < 90; ++v)
    for (int u = 70; u < 90; ++u) L(u, v) = 31;  // object 2 (a part label)
  auto objects = gt_objects(L);
  REQUIRE(objects.size() == 2);
  CHECK(objects[0].pixels == 1600);
  objects[0].expected = ShapeClass::cuboid;
  Shape good;
  good.cls = ShapeClass::cuboid;
  good.outline = {{19.5, 19.5}, {59.5, 19.5}, {59.5, 59.5}, {19.5, 59.5}};
  Shape wrong_class = good;
  wrong_class.cls = ShapeClass::cylinder;
  Shape small;
  small.cls = ShapeClass::sphere;
  small.outline = {{70, 70}, {75, 70}, {75, 75}, {70, 75}};  // IoU 36/400 with object 2
  const auto s = score_shapes({good, small}, objects, L);
  CHECK(s.detected == 1);
  CHECK(s.correct == 1);
  CHECK(s.precision() == Approx(0.5));
  CHECK(s.detection_rate() == Approx(0.5));
  const auto w = score_shapes({wrong_class}, objects, L);
  CHECK(w.detected == 0);
  CHECK(w.detected_any_class == 1);
  CHECK(w.precision_any_class() == Approx(1.0));
  const auto iou = shape_object_iou({good}, objects, L);
  CHECK(iou[0][0] == Approx(1.0));
  CHECK(iou[0][1] == 0.0);
}
