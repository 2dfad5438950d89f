#include <catch2/catch.hpp>

#include <random>

#include "gestalt/grouping2d/ellipse_fit.hpp"

using namespace gestalt::grouping2d;

TEST_CASE("direct ellipse fit recovers centre, axes and angle from a noisy half ellipse", "[grouping2d]") {
  Ellipse truth;
  truth.centre = {120, 80};
  truth.a = 50;
  truth.b = 20;
  truth.angle = 0.4;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::vector<Eigen::Vector2d> pts;
  for (int k = 0; k < 200; ++k) pts.push_back(truth.point(M_PI * k / 199.0) + Eigen::Vector2d(noise(rng), noise(rng)));
  Ellipse e;
  REQUIRE(fit_ellipse(pts, e));
  CHECK((e.centre - truth.centre).norm() < 1.0);
  CHECK(e.a == Approx(50).margin(1.0));
  CHECK(e.b == Approx(20).margin(1.0));
  CHECK(std::abs(std::remainder(e.angle - truth.angle, M_PI)) < 0.03);
  for (const auto& q : pts) CHECK(e.distance(q) < 1.5);
}

TEST_CASE("direct ellipse fit rejects collinear and too few points", "[grouping2d]") {
  std::vector<Eigen::Vector2d> line;
  for (int k = 0; k < 20; ++k) line.emplace_back(k, 2 * k);
  Ellipse e;
  CHECK_FALSE(fit_ellipse(line, e));
  CHECK_FALSE(fit_ellipse({{0, 0}, {1, 0}, {0, 1}}, e));
}
