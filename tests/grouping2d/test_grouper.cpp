#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <thread>

#include "gestalt/grouping2d/detail/geometry.hpp"
#include "gestalt/grouping2d/detect_shapes.hpp"
#include "gestalt/grouping2d/grouper.hpp"
#include "grouping2d/images.hpp"

using namespace gestalt;
using namespace gestalt::grouping2d;
namespace gd = gestalt::grouping2d::detail;

namespace {
double best_iou(const GroupingResult& r, ShapeClass cls, const std::vector<Vec2>& truth) {
  double best = 0;
  for (const auto& s : r.shapes)
    if (s.cls == cls) best = std::max(best, gd::convex_iou(gd::convex_hull(s.outline), gd::convex_hull(truth)));
  return best;
}
// A small cube printed on the front face of a large one (a picture on a box).
struct CubeOnCube {
  Image<float> img{560, 420, 30.f};
  std::vector<Vec2> big = test::draw_cube(img, {0, 0}, 2.0);
  std::vector<Vec2> small = test::draw_cube(img, {290, 200}, 0.5);
};
// Whether s is a cuboid with (about) the outline hex.
bool is_cube(const Shape& s, const std::vector<Vec2>& hex) { return s.cls == ShapeClass::cuboid && gd::convex_iou(s.outline, hex) > 0.7; }
// The grouping of img run to exhaustion.
AnytimeGrouper exhausted(const Image<float>& img, const GroupingParams& p) {
  AnytimeGrouper g(img, p);
  g.run_steps(2000000);
  REQUIRE(g.exhausted());
  return g;
}
Line line(Vec2 a, Vec2 b) {
  Line l;
  l.p[0] = a;
  l.p[1] = b;
  return l;
}
}  // namespace

TEST_CASE("grouping: a bright rectangle gives a closure and a rectangle at its corners", "[grouping2d]") {
  Image<float> img(200, 160, 20.f);
  const std::vector<Vec2> quad{{40, 30}, {160, 30}, {160, 120}, {40, 120}};
  test::fill_polygon(img, quad, 200.f);
  AnytimeGrouper g(img);
  g.run_steps(100000);
  const auto r = g.results();
  REQUIRE(r.rectangles.size() >= 1);
  const auto& R = r.rectangles.front();
  for (const auto& q : quad) {
    double d = 1e9;
    for (const auto& c : R.corners) d = std::min(d, (c - q).norm());
    CHECK(d < 3.0);
  }
  REQUIRE(r.closures.size() >= 1);
  CHECK(std::abs(gd::polygon_area(r.closures.front().polygon)) == Approx(120 * 90).epsilon(0.08));
}

TEST_CASE("grouping: three faces of a cube give a cuboid with the cube's outline", "[grouping2d]") {
  Image<float> img(320, 240, 30.f);
  const auto hex = test::draw_cube(img);
  AnytimeGrouper g(img);
  g.run_steps(200000);
  const auto r = g.results();
  CHECK(g.flaps().size() >= 1);
  CHECK(best_iou(r, ShapeClass::cuboid, hex) > 0.85);
  bool three = false;
  for (const auto& s : r.shapes) three |= s.cls == ShapeClass::cuboid && s.faces == 3;
  CHECK(three);
}

TEST_CASE("grouping: closures_only stops at closures, with the lines, junctions and closures of a full run", "[grouping2d]") {
  Image<float> img(320, 240, 30.f);
  test::draw_cube(img);
  GroupingParams p;
  AnytimeGrouper full(img, p);
  p.closures_only = true;
  AnytimeGrouper cut(img, p);
  CHECK(full.run_steps(20000) == cut.run_steps(20000));
  REQUIRE(full.flaps().size() >= 1);  // the full run built on its closures...
  CHECK(cut.rectangles().empty());    // ...this one did not
  CHECK(cut.flaps().empty());
  REQUIRE(cut.lines().size() == full.lines().size());
  for (std::size_t k = 0; k < cut.lines().size(); ++k)
    CHECK((cut.lines()[k].p[0] == full.lines()[k].p[0] && cut.lines()[k].p[1] == full.lines()[k].p[1]));
  REQUIRE(cut.junctions().size() == full.junctions().size());
  for (std::size_t k = 0; k < cut.junctions().size(); ++k) {
    const Junction &a = cut.junctions()[k], &b = full.junctions()[k];
    CHECK((a.kind == b.kind && a.a == b.a && a.b == b.b && a.ea == b.ea && a.eb == b.eb && a.point == b.point));
  }
  REQUIRE(cut.closures().size() == full.closures().size());
  REQUIRE(!cut.closures().empty());
  for (std::size_t k = 0; k < cut.closures().size(); ++k) CHECK(cut.closures()[k].lines == full.closures()[k].lines);
}

TEST_CASE("grouping: an upright cylinder gives a cylinder from its ellipse and side lines", "[grouping2d]") {
  const auto img = test::cylinder_image();
  AnytimeGrouper g(img);
  g.run_steps(200000);
  const auto r = g.results();
  REQUIRE(!g.ellipses().empty());
  std::vector<Vec2> truth;
  for (int k = 0; k < 64; ++k) {
    const double t = 2 * M_PI * k / 64;
    truth.emplace_back(160 + 50 * std::cos(t), 80 + 18 * std::sin(t));
    truth.emplace_back(160 + 50 * std::cos(t), 170 + 18 * std::sin(t));
  }
  CHECK(best_iou(r, ShapeClass::cylinder, truth) > 0.75);
}

TEST_CASE("grouping: with the support plane known, cylinders need a rim shaped like a horizontal circle on it", "[grouping2d]") {
  // The top rim has axes 50 and 30 (ratio 0.6; the fit gives about 0.61) around (160, 80).
  const auto img = test::cylinder_image(30);
  Intrinsics K;
  K.fx = K.fy = 300;
  K.cx = 159.5;
  K.cy = 119.5;
  const Eigen::Vector3d ray = Eigen::Vector3d((160 - K.cx) / K.fx, (80 - K.cy) / K.fy, 1).normalized();
  // An "up" at which a horizontal circle there is seen with axis ratio c = |ray . up|.
  const Eigen::Vector3d side = ray.cross(Eigen::Vector3d::UnitX()).normalized();
  auto up_for = [&](double c) { return Eigen::Vector3d(-c * ray + std::sqrt(1 - c * c) * side); };
  // Cylinders made from the top rim (the bottom one's view ray differs).
  auto top_cylinders = [&](const std::optional<Eigen::Vector3d>& up) {
    GroupingParams p;
    if (up) p.upright = GroupingParams::Upright{K, *up};
    AnytimeGrouper g(img, p);
    g.run_steps(200000);
    std::size_t n = 0;
    for (const auto& s : g.candidate_shapes()) n += s.cls == ShapeClass::cylinder && s.ellipse.centre.y() < 120 ? 1 : 0;
    return n;
  };
  const std::size_t without = top_cylinders(std::nullopt);
  REQUIRE(without > 0);
  CHECK(top_cylinders(up_for(0.6)) == without);  // the rim fits: every cylinder stays
  CHECK(top_cylinders(up_for(0.5)) == without);  // 0.61 is within 30 % of 0.5
  CHECK(top_cylinders(up_for(0.45)) == 0);       // but not of 0.45
  CHECK(top_cylinders(up_for(0.95)) == 0);       // seen from above the rim would be nearly round
  GroupingParams bad;
  bad.upright = GroupingParams::Upright{K, Eigen::Vector3d::Zero()};
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
  bad.upright = GroupingParams::Upright{K, up_for(0.6)};
  bad.upright_tolerance = 0;
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
  bad.upright_tolerance = 0.3;
  bad.upright->K.fx = 0;
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
}

TEST_CASE("grouping: shapes rank by significance and by how many hypotheses agree with them", "[grouping2d]") {
  Image<float> img(320, 240, 30.f);
  test::draw_cube(img);
  test::draw_cube(img, {150, 110}, 0.5);  // a second, smaller cube
  GroupingParams p;
  p.agreement_weight = 0.25;
  AnytimeGrouper g(img, p);
  g.run_steps(400000);
  const auto& C = g.candidate_shapes();
  REQUIRE(C.size() > 2);
  // Shape::agreeing against its definition, counted by brute force.
  auto mean = [](const std::vector<Vec2>& poly) {
    Vec2 c(0, 0);
    for (const auto& q : poly) c += q;
    return Vec2(c / double(poly.size()));
  };
  int most = 0;
  for (const auto& a : C) {
    const double A = std::abs(gd::polygon_area(a.outline));
    int n = 0;
    for (const auto& b : C) {
      const double B = std::abs(gd::polygon_area(b.outline));
      n += a.cls == b.cls && std::abs(A - B) <= 0.3 * A && (mean(a.outline) - mean(b.outline)).squaredNorm() <= 0.0225 * A ? 1 : 0;
    }
    CHECK(a.agreeing == n);
    most = std::max(most, n);
  }
  CHECK(most > 1);
  // The reported score is (significance × size^area_weight)^(1 / (1 + area_weight)) ×
  // agreeing^agreement_weight, size = outline area / image area.
  const auto r = g.results();
  REQUIRE(!r.shapes.empty());
  auto score = [&](const Shape& a, double aw) {
    const double size = std::abs(gd::polygon_area(a.outline)) / (320.0 * 240.0);
    return std::pow(a.significance * std::pow(size, aw), 1 / (1 + aw)) * std::pow(double(a.agreeing), g.params.agreement_weight);
  };
  double best = 0;
  for (const auto& a : C) best = std::max(best, score(a, g.params.area_weight));
  CHECK(r.shapes.front().significance == Approx(best));
  // With area_weight 0 the score is significance × agreeing^agreement_weight alone.
  GroupingParams p0;  // built afresh: GCC 12 warns (maybe-uninitialized) on copying the empty optional upright
  p0.agreement_weight = p.agreement_weight;
  p0.area_weight = 0;
  AnytimeGrouper ga(img, p0);
  ga.run_steps(400000);
  best = 0;
  for (const auto& a : ga.candidate_shapes()) best = std::max(best, a.significance * std::pow(double(a.agreeing), p0.agreement_weight));
  REQUIRE(!ga.results().shapes.empty());
  CHECK(ga.results().shapes.front().significance == Approx(best));
  CHECK(best != Approx(r.shapes.front().significance));
  // Without the weight nothing is counted (the count would only cost steps).
  AnytimeGrouper g0(img, GroupingParams{});
  g0.run_steps(400000);
  REQUIRE(g0.candidate_shapes().size() > 2);
  for (const auto& a : g0.candidate_shapes()) CHECK(a.agreeing == 1);
  GroupingParams bad;
  bad.agreement_weight = -1;
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
  bad = GroupingParams{};
  bad.area_weight = std::nan("");
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
  bad = GroupingParams{};
  bad.min_relative_significance = 1.5;
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
}

TEST_CASE("grouping: a shape lying inside a more significant one is masked", "[grouping2d]") {
  // A small cube printed on the front face of a large one (a picture on a box): with
  // max_shape_containment 0.8 only the large cube is reported; with 1 the small one is too.
  const CubeOnCube c;
  const Image<float>& img = c.img;
  const auto &big = c.big, &small = c.small;
  auto found = [&](double containment, const std::vector<Vec2>& hex) {
    GroupingParams p;
    p.min_relative_significance = 0;  // not the relative cut: masking alone
    p.max_shape_containment = containment;
    const auto r = exhausted(img, p).results();
    return std::any_of(r.shapes.begin(), r.shapes.end(), [&](const Shape& s) { return is_cube(s, hex); });
  };
  CHECK(found(0.8, big));
  CHECK_FALSE(found(0.8, small));
  CHECK(found(1.0, big));
  CHECK(found(1.0, small));
  GroupingParams bad;
  bad.max_shape_containment = -0.1;
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
}

TEST_CASE("grouping: a shape the check rejects is not reported and masks nothing", "[grouping2d]") {
  // The cube printed on a large one's face is masked by the large cube (containment); when a
  // check rejects the large cube, the printed one is reported in its place.
  const CubeOnCube c;
  const auto &big = c.big, &small = c.small;
  GroupingParams p;
  p.min_relative_significance = 0;
  const AnytimeGrouper g = exhausted(c.img, p);
  auto has = [](const GroupingResult& r, const std::vector<Vec2>& hex) {
    return std::any_of(r.shapes.begin(), r.shapes.end(), [&](const Shape& s) { return is_cube(s, hex); });
  };
  const GroupingResult all = g.results();
  CHECK(has(all, big));
  CHECK_FALSE(has(all, small));
  std::size_t calls = 0;
  bool indices_ok = true;
  const GroupingResult r = g.results([&](std::size_t i, const Shape& s) {
    ++calls;
    indices_ok = indices_ok && i < g.candidate_shapes().size() && g.candidate_shapes()[i].cls == s.cls;
    return !is_cube(s, big);
  });
  CHECK(indices_ok);
  CHECK(calls >= r.shapes.size());
  CHECK_FALSE(has(r, big));
  CHECK(has(r, small));
  CHECK(g.results([](std::size_t, const Shape&) { return false; }).shapes.empty());
  CHECK(g.results([](std::size_t, const Shape&) { return true; }).shapes.size() == all.shapes.size());
}

TEST_CASE("grouping: a check returning a weight re-ranks shapes", "[grouping2d]") {
  // The large cube outranks and masks the one printed on its face. A check that weighs the
  // large cube down to a hundredth, below the printed one, ranks the printed cube above it, and
  // both are reported (the large one lies inside nothing). Weights of 1 change nothing, 0
  // rejects, and a weight outside [0, 1] throws.
  const CubeOnCube c;
  const auto &big = c.big, &small = c.small;
  GroupingParams p;
  p.min_relative_significance = 0;
  const AnytimeGrouper g = exhausted(c.img, p);
  const auto is = is_cube;
  const GroupingResult all = g.results();
  REQUIRE(!all.shapes.empty());
  CHECK(is(all.shapes[0], big));
  const double big_score = all.shapes[0].significance;
  const GroupingResult same = g.results([](std::size_t, const Shape&) { return 1.0; });
  REQUIRE(same.shapes.size() == all.shapes.size());
  for (std::size_t k = 0; k < all.shapes.size(); ++k) CHECK(same.shapes[k].significance == Approx(all.shapes[k].significance));
  CHECK(std::none_of(all.shapes.begin(), all.shapes.end(), [&](const Shape& s) { return is(s, small); }));
  const GroupingResult r = g.results([&](std::size_t, const Shape& s) { return is(s, big) ? 0.01 : 1.0; });
  const auto sm = std::find_if(r.shapes.begin(), r.shapes.end(), [&](const Shape& s) { return is(s, small); });
  const auto b = std::find_if(r.shapes.begin(), r.shapes.end(), [&](const Shape& s) { return is(s, big); });
  REQUIRE(sm != r.shapes.end());
  REQUIRE(b != r.shapes.end());
  CHECK(sm < b);
  CHECK(b->significance == Approx(0.01 * big_score));
  const GroupingResult none = g.results([&](std::size_t, const Shape& s) { return is(s, big) ? 0.0 : 1.0; });
  CHECK(std::none_of(none.shapes.begin(), none.shapes.end(), [&](const Shape& s) { return is(s, big); }));
  CHECK(std::any_of(none.shapes.begin(), none.shapes.end(), [&](const Shape& s) { return is(s, small); }));
  CHECK_THROWS_AS(g.results([](std::size_t, const Shape&) { return 1.5; }), Error);
  CHECK_THROWS_AS(g.results([](std::size_t, const Shape&) { return -0.5; }), Error);
  CHECK_THROWS_AS(g.results([](std::size_t, const Shape&) { return std::numeric_limits<double>::quiet_NaN(); }), Error);
}

namespace {
// The reference of a weighing check: every candidate weighed (weight w(i)), ranked by
// ranking_score × weight (ties by score, then index), cut at min_relative_significance of the
// best, and masked greedily by the rules of GroupingParams (shared elements, overlap,
// containment). Returns the kept candidates' indices and weighted scores.
std::vector<std::pair<int, double>> weigh_all(const AnytimeGrouper& g, const std::function<double(std::size_t)>& w) {
  const auto& C = g.candidate_shapes();
  const GroupingParams& p = g.params;
  std::vector<std::tuple<double, double, int>> order;  // (−weighted, −score, index)
  for (std::size_t i = 0; i < C.size(); ++i) {
    const double sc = g.ranking_score(i);
    if (sc >= 0 && w(i) > 0) order.emplace_back(-sc * w(i), -sc, int(i));
  }
  std::sort(order.begin(), order.end());
  std::vector<std::pair<int, double>> kept;
  auto area = [&](int i) { return std::abs(gd::polygon_area(C[std::size_t(i)].outline)); };
  for (const auto& [nws, nsc, i] : order) {
    if (!kept.empty() && -nws < p.min_relative_significance * kept.front().second) break;
    const Shape& s = C[std::size_t(i)];
    const bool masked = std::any_of(kept.begin(), kept.end(), [&](const std::pair<int, double>& k) {
      const Shape& o = C[std::size_t(k.first)];
      const double inter = gd::convex_intersection_area(o.outline, s.outline);
      const bool shares = std::any_of(s.elements.begin(), s.elements.end(),
                                      [&](int e) { return std::find(o.elements.begin(), o.elements.end(), e) != o.elements.end(); });
      return (shares && (p.shared_border_overlap <= 0 || inter > p.shared_border_overlap * std::min(area(k.first), area(i)))) ||
             gd::convex_iou(o.outline, s.outline) > p.max_shape_overlap || (p.max_shape_containment < 1 && inter > p.max_shape_containment * area(i));
    });
    if (!masked) kept.emplace_back(i, -nws);
  }
  return kept;
}
}  // namespace

TEST_CASE("grouping: a weighing check weighs only the candidates that can matter, with the result of weighing all", "[grouping2d]") {
  // results(weigh) weighs candidates lazily, best score first: not those below the relative cut
  // of the best weighted one, nor those a kept shape masks whatever their weight; a check's
  // cheaper bound (bound(index, shape)) ranks first, and only candidates coming to the top are
  // weighed in full. Against the reference that weighs every candidate, the shapes are the
  // same, in the same order, with the same scores, for pseudo-random weights, with and
  // without a cut and a bound.
  Image<float> two(480, 240, 30.f);
  test::draw_cube(two);
  test::draw_cube(two, {145, 30});
  const CubeOnCube c;
  for (const Image<float>* img : std::vector<const Image<float>*>{&c.img, &two})
    for (double cut : {0.0, 0.3}) {
      GroupingParams p;
      p.min_relative_significance = cut;
      const AnytimeGrouper g = exhausted(*img, p);
      const std::size_t n = g.candidate_shapes().size();
      REQUIRE(n > 20);
      auto w = [](std::size_t i) {  // 0 (rejected) for a fifth, else in (0, 1]
        const std::uint64_t h = (std::uint64_t(i) + 1) * 0x9E3779B97F4A7C15ull >> 40;
        return h % 5 == 0 ? 0.0 : double(h % 997 + 1) / 997.0;
      };
      const auto ref = weigh_all(g, w);
      REQUIRE(!ref.empty());
      auto same = [&](const GroupingResult& r) {
        REQUIRE(r.shapes.size() == ref.size());
        for (std::size_t k = 0; k < ref.size(); ++k) {
          const Shape& want = g.candidate_shapes()[std::size_t(ref[k].first)];
          CHECK(r.shapes[k].cls == want.cls);
          CHECK(r.shapes[k].significance == Approx(ref[k].second));
          CHECK(gd::convex_iou(r.shapes[k].outline, want.outline) > 0.999);
        }
      };
      std::set<std::size_t> weighed;
      same(g.results([&](std::size_t i, const Shape& s) {
        CHECK(s.significance == Approx(g.ranking_score(i)));  // the shape comes with its unweighted score
        weighed.insert(i);
        return w(i);
      }));
      CHECK(weighed.size() < n);
      // With a bound: fewer weighed in full than bounded, and the same result.
      struct Bounded {
        std::function<double(std::size_t)> w;
        std::size_t full = 0, bounded = 0;
        double operator()(std::size_t i, const Shape&) { return ++full, w(i); }
        double bound(std::size_t i, const Shape&) { return ++bounded, std::min(1.0, w(i) + 0.3); }
      } b{w};
      same(g.results(b));
      CHECK(b.full < b.bounded);
      // A bound below the weight is refused.
      struct Below {
        double operator()(std::size_t, const Shape&) { return 1.0; }
        double bound(std::size_t, const Shape&) { return 0.5; }
      } below;
      CHECK_THROWS_AS(g.results(below), Error);
    }
  AnytimeGrouper g(c.img);
  CHECK_THROWS_AS(g.ranking_score(0), Error);
}

TEST_CASE("grouping: a weighing check may set its own relative cut", "[grouping2d]") {
  // An accept with min_relative_significance() cuts the shapes it weighs there, in place of
  // GroupingParams::min_relative_significance (DepthCheck: DepthCheckOptions::min_relative_significance).
  const CubeOnCube c;
  GroupingParams p;
  p.min_relative_significance = 0.5;
  p.max_shape_containment = 1;  // the printed cube is not masked by containment
  const AnytimeGrouper g = exhausted(c.img, p);
  struct Cut {
    double cut;
    double operator()(std::size_t, const Shape&) const { return 1.0; }
    double min_relative_significance() const { return cut; }
  };
  const auto plain = g.results([](std::size_t, const Shape&) { return 1.0; });
  const auto same = g.results(Cut{0.5});
  const auto low = g.results(Cut{0.0});
  REQUIRE(!plain.shapes.empty());
  CHECK(same.shapes.size() == plain.shapes.size());
  CHECK(low.shapes.size() > plain.shapes.size());
  for (const auto& s : low.shapes) CHECK(s.significance <= low.shapes.front().significance);
  CHECK(std::any_of(low.shapes.begin(), low.shapes.end(), [&](const Shape& s) { return s.significance < 0.5 * low.shapes.front().significance; }));
  CHECK_THROWS_AS(g.results(Cut{1.5}), Error);
  CHECK_THROWS_AS(g.results(Cut{std::nan("")}), Error);
}

TEST_CASE("grouping: two boxes side by side share their common border line", "[grouping2d]") {
  // The first cube's right edge (235, 90)-(235, 170) runs on as the second cube's left edge
  // (235, 100)-(235, 180): both cuboids use that line, on either side of it, and both are
  // reported; with shared_border_overlap 0 any shared line masks, and one cube is lost.
  // Ranked by significance alone (area_weight 0): with size in the score, a cuboid whose far
  // corner was predicted onto an L-junction of the other cube outranks the first one, and
  // masks it by overlap (IoU 0.8 with it), whatever the shared-border rule.
  Image<float> img(480, 240, 30.f);
  const auto h1 = test::draw_cube(img);
  const auto h2 = test::draw_cube(img, {145, 30});
  auto found = [&](double share) {
    GroupingParams p;
    p.area_weight = 0;
    p.min_relative_significance = 0.5;
    p.shared_border_overlap = share;
    AnytimeGrouper g(img, p);
    g.run_steps(1000000);
    const auto r = g.results();
    int n = 0;
    for (const auto* hex : {&h1, &h2})
      n += std::any_of(r.shapes.begin(), r.shapes.end(), [&](const Shape& s) { return s.cls == ShapeClass::cuboid && gd::convex_iou(s.outline, *hex) > 0.8; }) ? 1 : 0;
    return n;
  };
  CHECK(found(0.1) == 2);
  CHECK(found(0.0) == 1);
  GroupingParams bad;
  bad.shared_border_overlap = 1.5;
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
}

TEST_CASE("grouping: with a support region, shapes must stand on it", "[grouping2d]") {
  // The cube's bottom outline point is (135, 180).
  Image<float> img(320, 240, 30.f);
  const auto hex = test::draw_cube(img);
  auto best = [&](const std::vector<Vec2>& region, double margin) {
    GroupingParams p;
    p.support_region = region;
    p.support_margin = margin;
    AnytimeGrouper g(img, p);
    g.run_steps(200000);
    return best_iou(g.results(), ShapeClass::cuboid, hex);
  };
  const std::vector<Vec2> table{{0, 150}, {320, 150}, {320, 240}, {0, 240}};
  const std::vector<Vec2> near{{0, 200}, {320, 200}, {320, 240}, {0, 240}};  // 20 px below the cube
  CHECK(best({}, 8) > 0.85);
  CHECK(best(table, 8) > 0.85);
  CHECK(best(near, 8) == 0.0);
  CHECK(best(near, 25) > 0.85);
  GroupingParams bad;
  bad.support_region = {{0, 0}, {10, 10}};
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
  bad.support_region = {{0, 0}, {10, 10}, {20, 20}};
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
  bad.support_region = {{0, 0}, {10, 0}, {0, std::nan("")}};
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
  bad.support_region = table;
  bad.support_margin = -1;
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
}

TEST_CASE("grouping: a box silhouette without inner edges is a cuboid", "[grouping2d]") {
  // One grey level: the faces never close on their own (no flap), only the outline hexagon.
  Image<float> img(320, 240, 30.f);
  const std::vector<Vec2> hex{{90, 70}, {190, 60}, {235, 90}, {235, 170}, {135, 180}, {90, 150}};
  test::fill_polygon(img, hex, 170.f);
  for (bool on : {true, false}) {
    GroupingParams p;
    p.silhouette_cuboids = on;
    AnytimeGrouper g(img, p);
    g.run_steps(200000);
    CHECK(g.flaps().empty());
    const double iou = best_iou(g.results(), ShapeClass::cuboid, hex);
    if (on) {
      CHECK(iou > 0.9);
      bool six = false;
      for (const auto& s : g.candidate_shapes()) six |= s.cls == ShapeClass::cuboid && s.faces == 3 && s.outline.size() == 6;
      CHECK(six);
    } else {
      CHECK(iou < 0.5);
    }
  }
  // A hexagon whose opposite sides are not parallel is no box outline.
  Image<float> odd(320, 240, 30.f);
  test::fill_polygon(odd, {{100, 60}, {200, 70}, {240, 130}, {200, 190}, {110, 170}, {80, 120}}, 170.f);
  AnytimeGrouper g(odd);
  g.run_steps(200000);
  REQUIRE(!g.closures().empty());
  for (const auto& s : g.candidate_shapes()) CHECK(s.cls != ShapeClass::cuboid);
}

namespace {
/// The candidate cylinders made from an ellipse alone (the rim search), not from side lines.
std::vector<Shape> rim_cylinders(const AnytimeGrouper& g) {
  std::vector<Shape> out;
  for (const auto& s : g.candidate_shapes())
    if (s.cls == ShapeClass::cylinder && s.elements.size() == 1) out.push_back(s);
  return out;
}
}  // namespace

TEST_CASE("grouping: the bottom rim of a cylinder is found from edge support alone", "[grouping2d]") {
  // Top rim at v = 80, bottom at v = 170 (b = 30: with the default 18 our ellipse fit of the
  // top rim is off by several pixels, too much for the moved rim to meet the bottom edge).
  const auto img = test::cylinder_image(30);
  for (bool on : {true, false}) {
    GroupingParams p;
    p.rim_cylinders = on;
    AnytimeGrouper g(img, p);
    g.run_steps(200000);
    const auto rims = rim_cylinders(g);
    if (!on) {
      CHECK(rims.empty());
      continue;
    }
    REQUIRE(!rims.empty());
    const auto& c = rims.front();  // from the top ellipse, the first found
    CHECK(std::abs(c.ellipse.centre.y() - 80) < 3);
    // Corners: the top vertices, then the bottom ones, 90 px lower.
    CHECK(std::abs((c.corners[2] - c.corners[0]).y() - 90) < 4);
    CHECK(std::abs((c.corners[3] - c.corners[1]).y() - 90) < 4);
    CHECK(std::abs(std::abs((c.corners[1] - c.corners[0]).x()) - 100) < 5);
  }
}

TEST_CASE("grouping: a rim cylinder with one side hidden needs min_rim_sides 1", "[grouping2d]") {
  // Random 3 x 3 blocks over the right side (u = 206..229, v = 92..166: a handle or a
  // neighbour's texture) leave that side no edge that stands out; the left side, the top rim
  // and the bottom rim are intact.
  auto img = test::cylinder_image(30);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> grey(40.f, 200.f);
  for (int v = 92; v < 167; v += 3)
    for (int u = 206; u < 230; u += 3) {
      const float x = grey(rng);
      for (int dv = 0; dv < 3; ++dv)
        for (int du = 0; du < 3; ++du) img(u + du, v + dv) = x;
    }
  auto found = [&](int sides) {
    GroupingParams p;
    p.min_rim_sides = sides;
    AnytimeGrouper g(img, p);
    g.run_steps(200000);
    const auto rims = rim_cylinders(g);
    return std::any_of(rims.begin(), rims.end(), [](const Shape& c) {
      return std::abs(c.ellipse.centre.y() - 80) < 4 && std::abs((c.corners[2] - c.corners[0]).y() - 90) < 5;
    });
  };
  CHECK_FALSE(found(2));
  CHECK(found(1));
  GroupingParams bad;
  bad.min_rim_sides = 3;
  CHECK_THROWS_AS(AnytimeGrouper(img, bad), Error);
}

TEST_CASE("grouping: an ellipse printed on texture makes no rim cylinder", "[grouping2d]") {
  // Random 3 x 3 blocks below and around the ellipse: edges everywhere, so any curve finds edge
  // pixels, but none stands out from the same curve moved aside.
  Image<float> img(320, 240, 30.f);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> grey(40.f, 200.f);
  for (int v = 0; v < 240; v += 3)
    for (int u = 0; u < 320; u += 3) {
      const float x = grey(rng);
      for (int dv = 0; dv < 3 && v + dv < 240; ++dv)
        for (int du = 0; du < 3 && u + du < 320; ++du) img(u + du, v + dv) = x;
    }
  std::vector<Vec2> top;
  for (int k = 0; k < 90; ++k) top.emplace_back(160 + 50 * std::cos(2 * M_PI * k / 90), 80 + 30 * std::sin(2 * M_PI * k / 90));
  test::fill_polygon(img, top, 250.f);
  GroupingParams p;
  p.min_rim_contrast = 0;  // without the contrast test the texture passes for a rim and sides...
  AnytimeGrouper loose(img, p);
  loose.run_steps(100000);
  bool ellipse = false;
  for (const auto& e : loose.ellipses()) ellipse |= (e.centre - Vec2(160, 80)).norm() < 6 && std::abs(e.a - 50) < 6;
  REQUIRE(ellipse);
  CHECK(!rim_cylinders(loose).empty());
  AnytimeGrouper g(img);  // ...with it, it does not
  g.run_steps(100000);
  CHECK(rim_cylinders(g).empty());
}

TEST_CASE("grouping: a step budget is reproducible per seed and can be continued", "[grouping2d]") {
  const auto img = test::cube_image();
  GroupingParams p;
  p.seed = 42;
  AnytimeGrouper a(img, p), b(img, p), c(img, p);
  a.run_steps(1500);
  b.run_steps(1000);
  b.run_steps(500);
  c.run_steps(300);
  CHECK(a.steps() == 1500);
  CHECK(b.steps() == 1500);
  CHECK(a.junctions().size() == b.junctions().size());
  CHECK(a.closures().size() == b.closures().size());
  CHECK(c.junctions().size() <= a.junctions().size());
  const auto ra = a.results(), rb = b.results();
  REQUIRE(ra.shapes.size() == rb.shapes.size());
  for (std::size_t i = 0; i < ra.shapes.size(); ++i) CHECK(ra.shapes[i].significance == rb.shapes[i].significance);
  // Exhaustion: once every search line has reached the border, steps stop.
  AnytimeGrouper d(img, p);
  const std::size_t n = d.run_steps(10000000);
  CHECK(d.exhausted());
  CHECK(n < 10000000);
  CHECK(d.run_steps(10) == 0);
}

TEST_CASE("grouping: attention ranks the shape in the region of interest first", "[grouping2d]") {
  Image<float> img(640, 240, 30.f);
  test::draw_cube(img, {0, 0}, 1.0);          // large, left
  test::draw_cube(img, {380, 40}, 0.7);       // small, right
  GroupingParams all;
  all.min_relative_significance = 0;  // report both cubes; this test is about their ranking
  AnytimeGrouper plain(img, all);
  plain.run_steps(400000);
  const auto r0 = plain.results();
  REQUIRE(r0.shapes.size() >= 2);
  auto cx = [](const Shape& s) {
    double x = 0;
    for (const auto& q : s.outline) x += q.x();
    return x / double(s.outline.size());
  };
  CHECK(cx(r0.shapes.front()) < 320);  // the larger cube is more significant
  GroupingParams p = all;
  p.attention = Roi{430, 60, 140, 130};
  AnytimeGrouper focused(img, p);
  focused.run_steps(400000);
  const auto r1 = focused.results();
  REQUIRE(!r1.shapes.empty());
  CHECK(cx(r1.shapes.front()) > 320);
}

TEST_CASE("grouping: degenerate images return within the budget with a valid result", "[grouping2d]") {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> U(0, 255);
  Image<float> noise(320, 240);
  for (std::size_t i = 0; i < noise.size(); ++i) noise[i] = U(rng);
  Image<float> large(4000, 3000, 90.f);
  test::fill_polygon(large, {{800, 600}, {3000, 600}, {3000, 2400}, {800, 2400}}, 200.f);
  const std::vector<std::pair<const char*, Image<float>>> cases{
      {"blank", Image<float>(320, 240, 0.f)}, {"one colour", Image<float>(320, 240, 128.f)}, {"noise", noise},
      {"1x1", Image<float>(1, 1, 7.f)},        {"empty", Image<float>()},                   {"4000x3000", large}};
  for (const auto& [name, img] : cases) {
    INFO(name);
    const double budget = 100;
    const auto t0 = std::chrono::steady_clock::now();
    const GroupingResult r = detect_shapes(img, budget);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    for (const auto& s : r.shapes) {
      CHECK(s.outline.size() >= 3);
      for (const auto& q : s.outline) CHECK(q.allFinite());
    }
#if !defined(__SANITIZE_ADDRESS__) && !defined(__OPTIMIZE__)
    (void)ms;  // unoptimised builds are not timed
#elif defined(__SANITIZE_ADDRESS__)
    (void)ms;  // sanitizers slow everything several-fold
#else
    CHECK(ms < budget * 1.5 + 15);
#endif
    if (std::string(name) == "blank" || std::string(name) == "one colour" || std::string(name) == "1x1") CHECK(r.shapes.empty());
  }
}

TEST_CASE("grouping: a poll stops checking at its deadline, and detect_shapes_anytime's polls fit the budget", "[grouping2d]") {
  // A slow check (20 ms a call): a poll with a deadline already past checks nothing and says
  // it was cut; without one it checks what it must. detect_shapes_anytime leaves the poll part
  // of the budget and stops it at the budget, where checking every candidate that matters
  // would take far longer.
  const CubeOnCube c;
  GroupingParams p;
  p.min_relative_significance = 0;
  const AnytimeGrouper g = exhausted(c.img, p);
  std::size_t calls = 0;
  auto slow = [&](std::size_t, const Shape&) {
    ++calls;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return 0.01;  // weighs every shape far down: nothing is final until most are weighed
  };
  const GroupingResult past = g.results(slow, AnytimeGrouper::Clock::now());
  CHECK(past.poll_cut);
  CHECK(past.shapes.empty());
  CHECK(calls == 0);
  const auto full = g.results([&](std::size_t, const Shape&) { return ++calls, 0.01; });
  CHECK_FALSE(full.poll_cut);
  const std::size_t needed = calls;
  REQUIRE(needed > 15);  // more than 300 ms of slow checking
  CHECK(!g.results([](std::size_t, const Shape&) { return true; }, AnytimeGrouper::Clock::now()).shapes.size());
  // A cut poll keeps what an earlier one found (carry_over): all of it after an empty cut
  // poll; after a cut poll that settled one of the shapes, the others, that one not twice; a
  // shape the settled ones overlap, or share an element with, is masked; a poll that was not
  // cut is left alone.
  auto square = [](double x, std::vector<int> el) {
    Shape s;
    s.outline = {{x, 0}, {x + 40, 0}, {x + 40, 40}, {x, 40}};
    s.elements = std::move(el);
    return s;
  };
  GroupingResult all;
  all.shapes = {square(0, {1, 2}), square(100, {3, 4}), square(200, {5, 6})};
  GroupingResult empty_cut = past;
  g.carry_over(empty_cut, all);
  CHECK(empty_cut.shapes.size() == 3);
  CHECK(empty_cut.carried == 3);
  GroupingResult one = past;
  one.shapes = {all.shapes[1]};
  g.carry_over(one, all);
  REQUIRE(one.shapes.size() == 3);
  CHECK(one.carried == 2);
  CHECK(one.shapes[1].elements == all.shapes[0].elements);  // after the settled one, in their order
  CHECK(one.shapes[2].elements == all.shapes[2].elements);
  GroupingResult overlapping = past;
  // Overlapping the first; sharing an element with the third and overlapping it by a quarter
  // (IoU 0.14: without the shared element that would not mask).
  overlapping.shapes = {square(2, {-5}), square(230, {6})};
  g.carry_over(overlapping, all);
  REQUIRE(overlapping.carried == 1);
  CHECK(overlapping.shapes.back().elements == all.shapes[1].elements);
  GroupingResult unshared = past;
  unshared.shapes = {square(230, {-7})};
  g.carry_over(unshared, all);
  CHECK(unshared.carried == 3);
  GroupingResult whole = all;
  g.carry_over(whole, full);
  CHECK(whole.shapes.size() == 3);
  CHECK(whole.carried == 0);
#if defined(__OPTIMIZE__) && !defined(__SANITIZE_ADDRESS__)  // timed only where the grouping runs at speed
  calls = 0;
  const double budget = 300;
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = detect_shapes_anytime(c.img, {budget}, p, nullptr, slow);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  REQUIRE(r.size() == 1);
  CHECK(r[0].poll_cut);
  CHECK(calls < needed);
  CHECK(calls >= 1);
  CHECK(r[0].shapes.size() <= calls);
  CHECK(ms < budget + 20 + 60);  // one call past the deadline, and slack for a loaded machine
#endif
}

TEST_CASE("grouping: bad parameters are rejected with gestalt::Error", "[grouping2d]") {
  const Image<float> img(64, 64, 0.f);
  GroupingParams p;
  p.rank_share = 0;
  CHECK_THROWS_AS(AnytimeGrouper(img, p), Error);
  p = {};
  p.attention = Roi{std::nan(""), 0, 10, 10};
  CHECK_THROWS_AS(AnytimeGrouper(img, p), Error);
  CHECK_THROWS_AS(detect_shapes(img, -1.0), Error);
  CHECK_THROWS_AS(detect_shapes_anytime(img, {100.0, 50.0}, GroupingParams{}), Error);
  CHECK_THROWS_AS(AnytimeGrouper(std::vector<Line>{}, 0, 10), Error);
  // Given lines are drawn pixel by pixel: an end point far off the image (a line of 10^9 px
  // took 20 s to build) or not finite is rejected; four image sizes off is still taken.
  CHECK_THROWS_AS(AnytimeGrouper(std::vector<Line>{line({10, 10}, {1e9, 1e9})}, 100, 100), Error);
  CHECK_THROWS_AS(AnytimeGrouper(std::vector<Line>{line({10, 10}, {std::nan(""), 5})}, 100, 100), Error);
  AnytimeGrouper near(std::vector<Line>{line({-380, 10}, {410, 90}), line({10, 50}, {60, 50})}, 100, 100);
  CHECK(near.lines().size() == 2);
  CHECK(near.lines()[0].significance == Approx(std::hypot(790.0, 80.0)));  // no significance given: the length
}

TEST_CASE("grouping on given lines: collinearities, L-junctions and a closure of patch contours", "[grouping2d]") {
  // A square of four lines with small gaps at the corners, its top side in two collinear pieces.
  std::vector<Line> L{line({55, 50}, {95, 50}), line({105, 50}, {145, 50}), line({150, 55}, {150, 145}), line({145, 150}, {55, 150}),
                      line({50, 145}, {50, 55})};
  AnytimeGrouper g(L, 200, 200);
  g.run_steps(1000000);
  int coll = 0, ljn = 0;
  for (const auto& j : g.junctions()) {
    coll += j.kind == Junction::Kind::collinearity;
    ljn += j.kind == Junction::Kind::l_junction;
  }
  CHECK(coll >= 1);
  CHECK(ljn >= 4);
  const auto r = g.results();
  REQUIRE(!r.closures.empty());
  CHECK(r.closures.front().lines.size() == 5);
  CHECK(std::abs(gd::polygon_area(r.closures.front().polygon)) == Approx(100 * 100).epsilon(0.02));
}

TEST_CASE("grouping on given lines: a face closes through a T-junction on a longer line", "[grouping2d]") {
  // The top line runs on past the face's right side, which meets it in a T: the face's closure
  // needs the top line's left half, which shares the top line's left end and its L-junction.
  std::vector<Line> L{line({40, 40}, {260, 40}), line({150, 46}, {150, 140}), line({144, 146}, {46, 146}), line({40, 140}, {40, 46})};
  AnytimeGrouper g(L, 300, 200);
  g.run_steps(1000000);
  bool t = false;
  for (const auto& j : g.junctions()) t |= j.kind == Junction::Kind::t_junction && j.b == 0;
  CHECK(t);
  double best = 0;
  for (const auto& c : g.closures()) best = std::max(best, gd::convex_iou(gd::convex_hull(c.polygon), {{40, 40}, {150, 40}, {150, 146}, {40, 146}}));
  CHECK(best > 0.9);
}

TEST_CASE("polygon helpers: hull, IoU of convex polygons", "[grouping2d]") {
  const std::vector<Vec2> a{{0, 0}, {10, 0}, {10, 10}, {0, 10}}, b{{5, 0}, {15, 0}, {15, 10}, {5, 10}};
  CHECK(gd::convex_iou(a, b) == Approx(50.0 / 150.0));
  CHECK(gd::convex_iou(a, a) == Approx(1.0));
  CHECK(gd::convex_hull({{0, 0}, {10, 0}, {5, 5}, {10, 10}, {0, 10}}).size() == 4);
}

TEST_CASE("grouping on given lines: a flap and an L-junction at its predicted far corner make a three-face cuboid", "[grouping2d]") {
  // Front face (50..150 × 100..200) and top face (back edge at y = 60, 40 px to the right) of a
  // box, each edge one line with 5 px gaps at the corners: a flap. Of the side face only two
  // stubs meeting at its far corner (190, 160) are drawn: the L-junction the flap predicts there
  // (A + B − E) closes the cuboid, whichever of the two is found first.
  const std::vector<Line> flap{line({55, 100}, {145, 100}),       line({150, 105}, {150, 195}),     line({145, 200}, {55, 200}),
                               line({50, 195}, {50, 105}),        line({95, 60}, {185, 60}),        line({153.5, 96.5}, {186.5, 63.5}),
                               line({53.5, 96.5}, {86.5, 63.5})};
  const std::vector<Vec2> hex{{50, 100}, {90, 60}, {190, 60}, {190, 160}, {150, 200}, {50, 200}};
  auto best_three_face = [&](const Vec2& shift) {
    std::vector<Line> L = flap;
    L.push_back(line(Vec2(190, 125) + shift, Vec2(190, 155) + shift));
    L.push_back(line(Vec2(175, 175) + shift, Vec2(186.5, 163.5) + shift));
    double best = 0;
    for (const std::uint64_t seed : {1u, 2u, 3u}) {
      GroupingParams p;
      p.seed = seed;
      AnytimeGrouper g(L, 300, 300, p);
      g.run_steps(1000000);
      REQUIRE(g.flaps().size() >= 1);
      for (const auto& s : g.candidate_shapes())
        if (s.cls == ShapeClass::cuboid && s.faces == 3) best = std::max(best, gd::convex_iou(s.outline, hex));
    }
    return best;
  };
  CHECK(best_three_face({0, 0}) > 0.9);
  // The L-junction 60 px off the predicted corner closes nothing.
  CHECK(best_three_face({60, 60}) < 0.9);
}
