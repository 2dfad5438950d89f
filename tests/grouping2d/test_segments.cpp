#include <catch2/catch.hpp>

#include <cmath>

#include "gestalt/grouping2d/segments.hpp"

using namespace gestalt;
using namespace gestalt::grouping2d;

namespace {
// Pixels of a polyline, 8-connected.
EdgeChain polyline(const std::vector<Vec2>& v) {
  EdgeChain c;
  for (std::size_t k = 0; k + 1 < v.size(); ++k) {
    const int n = int(std::ceil((v[k + 1] - v[k]).cwiseAbs().maxCoeff()));
    for (int i = 0; i < n; ++i) {
      const Vec2 q = v[k] + (v[k + 1] - v[k]) * (double(i) / n);
      c.points.emplace_back(int(std::lround(q.x())), int(std::lround(q.y())));
    }
  }
  c.points.emplace_back(int(std::lround(v.back().x())), int(std::lround(v.back().y())));
  return c;
}
}  // namespace

TEST_CASE("Rosin-West: an L-shaped chain splits into two lines at the corner", "[grouping2d]") {
  const auto S = segment_chains({polyline({{10, 10}, {80, 10}, {80, 60}})});
  REQUIRE(S.lines.size() == 2);
  CHECK(S.arcs.empty());
  // The shared end is the corner, within a pixel.
  const Vec2 corner(80, 10);
  CHECK(std::min((S.lines[0].p[1] - corner).norm(), (S.lines[0].p[0] - corner).norm()) <= 1.5);
  CHECK(S.lines[0].length() == Approx(70).margin(2));
  CHECK(S.lines[1].length() == Approx(50).margin(2));
}

TEST_CASE("Rosin-West: a circular arc of chain pixels becomes one arc", "[grouping2d]") {
  EdgeChain c;
  const Vec2 centre(100, 100);
  const double r = 40;
  Eigen::Vector2i last(-1, -1);
  for (int k = 0; k <= 2000; ++k) {
    const double t = 0.2 + 2.2 * k / 2000.0;
    const Eigen::Vector2i q(int(std::lround(centre.x() + r * std::cos(t))), int(std::lround(centre.y() + r * std::sin(t))));
    if (q != last) c.points.push_back(q);
    last = q;
  }
  const auto S = segment_chains({c});
  REQUIRE(S.arcs.size() == 1);
  CHECK(S.arcs[0].radius == Approx(r).margin(1.0));
  CHECK((S.arcs[0].centre - centre).norm() < 1.0);
  CHECK(std::abs(S.arcs[0].sweep) == Approx(2.2).margin(0.1));
  CHECK(S.arcs[0].significance == Approx(r * 2.2).epsilon(0.05));
}

TEST_CASE("Rosin-West: a straight chain is one line, significance is its length", "[grouping2d]") {
  const auto S = segment_chains({polyline({{5, 5}, {105, 30}})});
  REQUIRE(S.lines.size() == 1);
  CHECK(S.lines[0].significance == Approx(std::hypot(100, 25)).margin(1.5));
  CHECK(S.lines[0].straightness > 50);
}
