#include <catch2/catch.hpp>

#include <random>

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

TEST_CASE("objects_reached: a candidate with IoU >= 0.5 of the expected class reaches an object, as shape_object_iou counts", "[eval]") {
  LabelImage L(120, 100, 0);
  for (int v = 20; v < 60; ++v)
    for (int u = 20; u < 60; ++u) L(u, v) = 20;  // object 1: 40 x 40
  for (int v = 70; v < 90; ++v)
    for (int u = 80; u < 100; ++u) L(u, v) = 30;  // object 2: 20 x 20
  auto objects = gt_objects(L);
  REQUIRE(objects.size() == 2);
  objects[0].expected = ShapeClass::cuboid;
  auto square = [](double x, double y, double w, double h, ShapeClass c) {
    Shape s;
    s.cls = c;
    s.outline = {{x, y}, {x + w, y}, {x + w, y + h}, {x, y + h}};
    return s;
  };
  // Object 1: only a cylinder matches it (wrong class), and a cuboid of half its size (IoU 0.5
  // exactly counts) or less.
  const Shape cyl = square(19.5, 19.5, 40, 40, ShapeClass::cylinder);
  const Shape half = square(19.5, 19.5, 40, 20, ShapeClass::cuboid);      // 800 / 1600 = 0.5
  const Shape less = square(19.5, 19.5, 40, 19, ShapeClass::cuboid);      // 760 / 1600 < 0.5
  const Shape wide = square(0.5, 69.5, 119, 20, ShapeClass::sphere);      // object 2: 400 / 2380
  auto r = objects_reached({cyl, less, wide}, objects, L);
  CHECK_FALSE(r[0]);
  CHECK_FALSE(r[1]);
  r = objects_reached({cyl, less, wide, half}, objects, L);
  CHECK(r[0]);
  CHECK_FALSE(r[1]);
  r = objects_reached({square(84.5, 69.5, 20, 20, ShapeClass::cone)}, objects, L);  // IoU 300 / 500 with object 2, any class
  CHECK_FALSE(r[0]);
  CHECK(r[1]);
  // The bounds that skip shapes must not change the verdict: random convex shapes agree with
  // shape_object_iou.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> J(-12, 12);
  std::vector<Shape> shapes;
  for (int k = 0; k < 300; ++k) {
    // Quadrilaterals about either object, corners jittered: some match it, some do not.
    const bool first = k % 3 != 0;
    const double x = first ? 19.5 : 79.5, y = first ? 19.5 : 69.5, w = first ? 40 : 20;
    Shape s = square(x, y, w, w, k % 2 ? ShapeClass::cuboid : ShapeClass::cylinder);
    for (auto& q : s.outline) q += Vec2(J(rng), J(rng));
    s.outline = grouping2d::detail::convex_hull(s.outline);
    shapes.push_back(s);
  }
  const auto iou = shape_object_iou(shapes, objects, L);
  for (std::size_t o = 0; o < objects.size(); ++o) {
    bool any = false;
    for (std::size_t s = 0; s < shapes.size(); ++s)
      any = any || ((!objects[o].expected || *objects[o].expected == shapes[s].cls) && iou[s][o] >= 0.5);
    std::vector<Shape> one;
    for (std::size_t s = 0; s < shapes.size(); ++s) {
      one = {shapes[s]};
      const bool hit = (!objects[o].expected || *objects[o].expected == shapes[s].cls) && iou[s][o] >= 0.5;
      CHECK(objects_reached(one, objects, L)[o] == hit);
    }
    CHECK(objects_reached(shapes, objects, L)[o] == any);
  }
  std::size_t hits = 0, pairs = 0;
  for (std::size_t s = 0; s < shapes.size(); ++s)
    for (std::size_t o = 0; o < objects.size(); ++o) pairs += 1, hits += iou[s][o] >= 0.5 ? 1 : 0;
  CHECK(hits > 20);          // the comparison saw matches...
  CHECK(pairs - hits > 20);  // ...and misses
}
