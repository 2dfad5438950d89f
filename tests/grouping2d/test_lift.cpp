#include <catch2/catch.hpp>

#include "gestalt/grouping2d/detail/geometry.hpp"
#include "gestalt/grouping2d/lift.hpp"
#include "gestalt/synth/scene.hpp"

using namespace gestalt;
using namespace gestalt::grouping2d;

namespace {
// A camera 0.8 m above a table, looking down at 45°: plane normal ("up") in camera coordinates.
SupportPlane table_plane() { return SupportPlane::from_camera(Eigen::Vector3d(0, -1, -1).normalized(), 0.8); }

// Point on the plane: start from the camera's optical axis hit point and move along plane axes.
Eigen::Vector3d on_plane(const SupportPlane& P, double x, double y) {
  const Eigen::Vector3d r(0, 0, 1);
  const Eigen::Vector3d o = r * (-P.d / P.n.dot(r));
  const Eigen::Vector3d ax = Eigen::Vector3d::UnitX(), ay = P.n.cross(ax).normalized();
  return o + x * ax + y * ay;
}
}  // namespace

TEST_CASE("lifting: a projected box comes back with its centroid and size", "[grouping2d]") {
  const Intrinsics K = Intrinsics::kinect();
  const SupportPlane P = table_plane();
  const Eigen::Vector3d up = P.n, ax = Eigen::Vector3d::UnitX(), ay = P.n.cross(ax).normalized();
  const Eigen::Vector3d base = on_plane(P, 0.05, 0.02);
  const double sx = 0.12, sy = 0.08, sz = 0.10;
  // Rotate the footprint by 30° so three faces show.
  const double c = std::cos(0.5), s = std::sin(0.5);
  const Eigen::Vector3d e1 = c * ax + s * ay, e2 = -s * ax + c * ay;
  std::vector<Vec2> img;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d X = base + ((i & 1) ? sx : 0) * e1 + ((i & 2) ? sy : 0) * e2 + ((i & 4) ? sz : 0) * up;
    img.push_back(K.project(X));
  }
  Shape sh;
  sh.cls = ShapeClass::cuboid;
  sh.faces = 3;
  sh.outline = grouping2d::detail::convex_hull(img);
  REQUIRE(sh.outline.size() == 6);
  const auto L = lift_shape(sh, K, P);
  REQUIRE(L);
  const Eigen::Vector3d truth = base + 0.5 * sx * e1 + 0.5 * sy * e2 + 0.5 * sz * up;
  CHECK((L->centroid - truth).norm() < 0.005);
  std::vector<double> got{L->size.x(), L->size.y()}, want{sx, sy};
  std::sort(got.begin(), got.end());
  std::sort(want.begin(), want.end());
  CHECK(got[0] == Approx(want[0]).margin(0.005));
  CHECK(got[1] == Approx(want[1]).margin(0.005));
  CHECK(L->size.z() == Approx(sz).margin(0.005));
  CHECK(std::abs(L->axes.col(2).dot(up)) == Approx(1.0));
}

TEST_CASE("lifting: a sphere resting on the plane", "[grouping2d]") {
  const Intrinsics K = Intrinsics::kinect();
  const SupportPlane P = table_plane();
  const double R = 0.04;
  const Eigen::Vector3d C = on_plane(P, -0.03, 0.05) + R * P.n;
  Shape sh;
  sh.cls = ShapeClass::sphere;
  const Vec2 c = K.project(C);
  sh.ellipse.centre = c;
  sh.ellipse.a = sh.ellipse.b = K.fx * R / C.z();
  const auto L = lift_shape(sh, K, P);
  REQUIRE(L);
  CHECK((L->centroid - C).norm() < 0.005);
  CHECK(L->size.x() == Approx(2 * R).margin(0.004));
}

TEST_CASE("lifting: bad planes and impossible geometry", "[grouping2d]") {
  Shape sh;
  sh.cls = ShapeClass::cuboid;
  sh.outline = {{10, 10}, {20, 10}, {20, 20}};  // not a hexagon
  const Intrinsics K = Intrinsics::kinect();
  CHECK_FALSE(lift_shape(sh, K, table_plane()));
  CHECK_THROWS_AS(lift_shape(sh, K, SupportPlane{Eigen::Vector3d(0, 0, 0), 1}), Error);
  CHECK_THROWS_AS(SupportPlane::from_camera(Eigen::Vector3d(0, -1, 0), -1.0), Error);
}

TEST_CASE("support plane estimate fits the table of a synthetic scene", "[grouping2d]") {
  const LabeledFrame lf = synth_frame(3);
  const auto P = estimate_support_plane(lf.frame);
  REQUIRE(P);
  std::vector<double> d;
  for (int v = 0; v < lf.frame.height(); v += 4)
    for (int u = 0; u < lf.frame.width(); u += 4)
      if (lf.labels(u, v) == 1 && lf.frame.valid(u, v)) d.push_back(std::abs(P->distance(lf.frame.point(u, v).cast<double>())));
  REQUIRE(d.size() > 100);
  std::nth_element(d.begin(), d.begin() + long(d.size() / 2), d.end());
  CHECK(d[d.size() / 2] < 0.005);
  CHECK(P->d > 0);
  const RgbdFrame empty = RgbdFrame::allocate(8, 8);
  CHECK_FALSE(estimate_support_plane(empty));
}

TEST_CASE("support region: where the table plane is seen in the image", "[grouping2d]") {
  const LabeledFrame lf = synth_frame(3);
  const auto P = estimate_support_plane(lf.frame);
  REQUIRE(P);
  const std::vector<Vec2> region = support_region(lf.frame, *P);
  REQUIRE(region.size() >= 3);
  std::size_t table = 0, inside = 0;
  for (int v = 0; v < lf.frame.height(); v += 4)
    for (int u = 0; u < lf.frame.width(); u += 4) {
      const bool in = gestalt::grouping2d::detail::point_in_polygon(region, Vec2(u, v));
      if (lf.labels(u, v) == 1) table += 1, inside += in ? 1 : 0;
    }
  REQUIRE(table > 100);
  CHECK(double(inside) / double(table) > 0.95);
  // A plane a metre further away is seen nowhere.
  CHECK(support_region(lf.frame, SupportPlane{P->n, P->d + 1.0}).empty());
  CHECK_THROWS_AS(support_region(lf.frame, *P, 0.0), Error);
}
