// gestalt/io/overlay.hpp: outlines in each object's colour on its border pixels only, its label
// number drawn inside it, and clear errors for mismatched sizes.
#include <cstdint>

#include "gestalt/io/overlay.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
bool same(Rgb8 a, Rgb8 b) { return a.r == b.r && a.g == b.g && a.b == b.b; }

/// Pixels of colour c inside the box [u0, u1) × [v0, v1).
int count(const Image<Rgb8>& img, Rgb8 c, int u0, int v0, int u1, int v1) {
  int n = 0;
  for (int v = v0; v < v1; ++v)
    for (int u = u0; u < u1; ++u) n += same(img(u, v), c);
  return n;
}
}  // namespace

TEST_CASE("outlines: an object's border pixels take its colour, its inside and the background do not", "[io][overlay]") {
  LabelImage labels(40, 30, 0);
  for (int v = 5; v < 15; ++v)
    for (int u = 10; u < 30; ++u) labels(u, v) = 3;
  Image<Rgb8> img(40, 30, Rgb8{10, 20, 30});
  draw_label_outlines(img, labels);
  const Rgb8 c = label_color(3);
  CHECK(same(img(10, 5), c));
  CHECK(same(img(29, 14), c));
  CHECK(same(img(20, 5), c));
  CHECK(same(img(10, 10), c));
  CHECK(same(img(20, 10), Rgb8{10, 20, 30}));  // inside
  CHECK(same(img(9, 10), Rgb8{10, 20, 30}));   // background next to it
  CHECK(count(img, c, 0, 0, 40, 30) == 2 * 20 + 2 * 8);
}

TEST_CASE("ids: each label's number is drawn on the object, white on a black halo", "[io][overlay]") {
  LabelImage labels(120, 60, 0);
  for (int v = 10; v < 50; ++v)
    for (int u = 5; u < 45; ++u) labels(u, v) = 7;
  for (int v = 10; v < 50; ++v)
    for (int u = 60; u < 110; ++u) labels(u, v) = 12;
  Image<Rgb8> img(120, 60, Rgb8{100, 100, 100});
  draw_label_ids(img, labels, 2);
  const Rgb8 white{255, 255, 255}, black{0, 0, 0};
  const int one = count(img, white, 0, 0, 50, 60), two = count(img, white, 50, 0, 120, 60);
  CHECK(one > 10);   // "7" inside the first object
  CHECK(two > one);  // "12" has two digits
  CHECK(count(img, black, 0, 0, 120, 60) > one);
  CHECK(count(img, white, 0, 0, 120, 8) == 0);  // nothing above the objects
  // The digits sit around each object's centroid.
  CHECK(count(img, white, 15, 20, 35, 40) == one);
  CHECK(count(img, white, 75, 20, 95, 40) == two);
}

TEST_CASE("ids: a ring's number is drawn on the ring, not in its hole", "[io][overlay]") {
  LabelImage labels(60, 60, 0);
  for (int v = 0; v < 60; ++v)
    for (int u = 0; u < 60; ++u) {
      const int du = u - 30, dv = v - 30, r2 = du * du + dv * dv;
      if (r2 >= 20 * 20 && r2 < 28 * 28) labels(u, v) = 1;
    }
  const auto at = label_anchors(labels);
  REQUIRE(at.size() == 2);
  CHECK(labels(at[1].first, at[1].second) == 1u);
}

TEST_CASE("object_overlay draws outlines and ids over a frame, and sizes must agree", "[io][overlay][errors]") {
  const LabeledFrame lf = synth_frame(1);
  const Image<Rgb8> plain = label_overlay(lf.frame, lf.labels, 0.6);
  const Image<Rgb8> img = object_overlay(lf.frame, lf.labels);
  int differ = 0;
  for (std::size_t i = 0; i < img.size(); ++i) differ += !same(img[i], plain[i]);
  CHECK(differ > 100);
  Image<Rgb8> small(4, 4);
  CHECK_THROWS_WITH(draw_label_outlines(small, lf.labels), Catch::Contains("differ in size"));
  CHECK_THROWS_WITH(draw_label_ids(small, lf.labels), Catch::Contains("differ in size"));
  CHECK_THROWS_WITH(object_overlay(lf.frame, LabelImage(3, 3, 0)), Catch::Contains("labels must have the frame's size"));
  CHECK_THROWS_WITH(draw_number(small, 0, 0, 5, 0), Catch::Contains("scale must be in 1..64"));
}
