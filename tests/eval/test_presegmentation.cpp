#include "gestalt/eval/presegmentation.hpp"
#include "test_util.hpp"

using namespace gestalt;

TEST_CASE("presegmentation score: hand-made example", "[eval]") {
  // 1 row of 10 pixels. GT: table x3, object A (20) x4, object B (30,31 parts) x3.
  LabelImage gt(10, 1);
  const std::uint32_t g[10] = {1, 1, 1, 20, 20, 20, 20, 30, 31, 31};
  for (int i = 0; i < 10; ++i) gt[std::size_t(i)] = g[i];
  // Segments: s0 = table + first A pixel (-> table, that A pixel is fn), s1 = 3 A + 1 B (-> A, fp 1),
  // s2 = 2 B (-> B).
  const long seg[10] = {0, 0, 0, 0, 1, 1, 1, 1, 2, 2};
  const auto c = score_segments(3, [&](std::size_t i) { return seg[i]; }, gt);
  CHECK(c.tp == 5);   // 3 of A + 2 of B
  CHECK(c.fn == 2);   // 1 of A in the table segment, 1 of B in A's segment
  CHECK(c.fp == 1);   // the B pixel in A's segment
  CHECK(c.fos() == Approx(2.0 / 7.0));
  CHECK(c.fus() == Approx(1.0 / 7.0));
  CHECK(c.patches == 3);
  CHECK(gt_object_id(31) == 3);
  CHECK(gt_object_id(5) == 1);
}

TEST_CASE("presegmentation score: perfect segmentation scores zero", "[eval]") {
  LabelImage gt(4, 1);
  gt[0] = 1; gt[1] = 20; gt[2] = 21; gt[3] = 30;
  const long seg[4] = {0, 1, 1, 2};
  const auto c = score_segments(3, [&](std::size_t i) { return seg[i]; }, gt);
  CHECK(c.fos() == 0);
  CHECK(c.fus() == 0);
  const long none[4] = {0, -1, -1, 2};
  const auto d = score_segments(3, [&](std::size_t i) { return none[i]; }, gt);
  CHECK(d.fn == 2);  // object pixels in no segment are lost
}
