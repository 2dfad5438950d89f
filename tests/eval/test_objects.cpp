#include "gestalt/core/mosd.hpp"
#include "gestalt/eval/objects.hpp"
#include "test_util.hpp"

using namespace gestalt;

TEST_CASE("hungarian: maximum-weight assignment", "[eval]") {
  const std::vector<std::vector<double>> w = {{0.9, 0.8, 0.0}, {0.85, 0.1, 0.0}};
  const auto m = gestalt::detail::hungarian_max(w, 3);
  CHECK(m == std::vector<int>{1, 0});  // 0.8 + 0.85 beats 0.9 + 0.1
  CHECK(gestalt::detail::hungarian_max({}, 0).empty());
  const auto tall = gestalt::detail::hungarian_max({{0.2}, {0.7}, {0.1}}, 1);
  CHECK(tall == std::vector<int>{-1, 0, -1});
}

TEST_CASE("object scores: perfect, merged and split segmentations", "[eval]") {
  // 1 × 8 image: table, object A (20, 21 parts) × 3, object B (30) × 3, table.
  LabelImage gt(8, 1), pred(8, 1);
  const std::uint32_t g[8] = {1, 20, 21, 20, 30, 30, 30, 1};
  for (int i = 0; i < 8; ++i) gt[std::size_t(i)] = g[i];
  SECTION("perfect") {
    const std::uint32_t p[8] = {0, 5, 5, 5, 9, 9, 9, 0};
    for (int i = 0; i < 8; ++i) pred[std::size_t(i)] = p[i];
    const auto s = score_objects(pred, gt, 0);
    CHECK(s.precision() == 1.0);
    CHECK(s.recall() == 1.0);
    CHECK(s.overlap_f == Approx(1.0));
    CHECK(s.share_f75() == 1.0);
  }
  SECTION("A and B merged") {
    const std::uint32_t p[8] = {0, 1, 1, 1, 1, 1, 1, 0};
    for (int i = 0; i < 8; ++i) pred[std::size_t(i)] = p[i];
    const auto s = score_objects(pred, gt, 0);
    // Seed metric: both objects take the merged segment: tp 3 + 3, fp 3 + 3.
    CHECK(s.precision() == Approx(0.5));
    CHECK(s.recall() == Approx(1.0));
    // Hungarian: one object matched (3 px of 6 predicted), the other not.
    CHECK(s.overlap_p == Approx(0.5));
    CHECK(s.overlap_r == Approx(0.5));
  }
  SECTION("A split in two") {
    const std::uint32_t p[8] = {0, 1, 2, 2, 3, 3, 3, 0};
    for (int i = 0; i < 8; ++i) pred[std::size_t(i)] = p[i];
    const auto s = score_objects(pred, gt, 0);
    CHECK(s.precision() == Approx(1.0));
    CHECK(s.recall() == Approx(5.0 / 6.0));
  }
  SECTION("nothing predicted") {
    const auto s = score_objects(pred, gt, 0);
    CHECK(s.precision() == 0);
    CHECK(s.recall() == 0);
    CHECK(s.overlap_f == 0);
  }
  CHECK_THROWS_AS(score_objects(LabelImage(2, 2), gt), InvalidArgument);
}

TEST_CASE("mOSD categories follow the index ranges", "[eval]") {
  CHECK(mosd_category("x/learn16.pcd") == "boxes");
  CHECK(mosd_category("learn17.pcd") == "stacked");
  CHECK(mosd_category("learn44.pcd") == "cylindric");
  CHECK(mosd_category("test15.pcd") == "boxes");
  CHECK(mosd_category("test30.pcd") == "occluded");
  CHECK(mosd_category("test43.pcd") == "mixed");
  CHECK(mosd_category("test64.pcd") == "complex");
  CHECK(mosd_category("synth_3.pcd") == "unknown");
}
