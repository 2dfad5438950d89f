#include <cmath>
#include <limits>

#include "gestalt/core/frame.hpp"
#include "test_util.hpp"

using namespace gestalt;

TEST_CASE("frame: validity mask treats NaN, inf, zero and negative depth as invalid", "[core][frame]") {
  RgbdFrame f = RgbdFrame::allocate(3, 2);
  const float inf = std::numeric_limits<float>::infinity();
  f.set_point(0, 0, {0.1f, 0.2f, 1.0f});
  f.set_point(1, 0, {0.0f, 0.0f, 0.0f});
  f.set_point(2, 0, {0.0f, 0.0f, inf});
  f.set_point(0, 1, {-inf, 0.0f, 1.0f});
  f.set_point(1, 1, {0.0f, 0.0f, -1.0f});
  f.update_validity();
  CHECK(f.valid(0, 0));
  CHECK_FALSE(f.valid(1, 0));
  CHECK_FALSE(f.valid(2, 0));
  CHECK_FALSE(f.valid(0, 1));
  CHECK_FALSE(f.valid(1, 1));
  CHECK_FALSE(f.valid(2, 1));  // still NaN from allocate
  CHECK(f.valid_count() == 1);
}

TEST_CASE("frame: views caller memory with strides, without copying", "[core][frame]") {
  // PCL-like PointXYZRGB layout: x y z pad rgb-as-bytes pad...
  struct P { float x, y, z, pad; std::uint8_t b, g, r, a; float pad2[3]; };
  std::vector<P> pts(4 * 3);
  for (int i = 0; i < 12; ++i) pts[std::size_t(i)] = P{float(i), 2.0f * float(i), 1.0f + float(i), 0, std::uint8_t(i), std::uint8_t(2 * i), std::uint8_t(3 * i), 255, {0, 0, 0}};
  pts[5].z = std::numeric_limits<float>::quiet_NaN();
  const RgbdFrame f = RgbdFrame::view(4, 3, &pts[0].x, sizeof(P), 4 * sizeof(P), &pts[0].b, sizeof(P));
  CHECK(f.point(1, 2).x() == 9.0f);
  CHECK(f.point(1, 2).z() == 10.0f);
  CHECK(f.point_ptr(1, 2) == &pts[9].x);  // no copy
  CHECK_FALSE(f.valid(1, 1));
  CHECK(f.valid_count() == 11);
  CHECK(f.color(3, 0).r == 3);  // bytes are read in r, g, b order from the given pointer: b field first here
  RgbdFrame copy = f;
  CHECK(copy.point_ptr(0, 0) == &pts[0].x);  // a copied view still views
  RgbdFrame moved = std::move(copy);
  CHECK(moved.point(2, 0).y() == 4.0f);
  CHECK_THROWS_AS(moved.set_point(0, 0, {1, 1, 1}), InvalidArgument);
}

TEST_CASE("frame: copies of owning frames own their own storage", "[core][frame]") {
  RgbdFrame a = RgbdFrame::allocate(2, 2);
  a.set_point(0, 0, {1, 2, 3});
  a.update_validity();
  RgbdFrame b = a;
  b.set_point(0, 0, {4, 5, 6});
  CHECK(a.point(0, 0).x() == 1.0f);
  CHECK(b.point(0, 0).x() == 4.0f);
  CHECK(b.point_ptr(0, 0) != a.point_ptr(0, 0));
  RgbdFrame c = std::move(b);
  CHECK(c.point(0, 0).z() == 6.0f);
}

TEST_CASE("frame: bad sizes and strides are rejected", "[core][frame]") {
  float xyz[3] = {0, 0, 1};
  CHECK_THROWS_AS(RgbdFrame::allocate(-1, 3), InvalidArgument);
  CHECK_THROWS_AS(RgbdFrame::view(1, 1, nullptr, 12, 12), InvalidArgument);
  CHECK_THROWS_AS(RgbdFrame::view(2, 1, xyz, 8, 16), InvalidArgument);
  CHECK_THROWS_AS(RgbdFrame::view(2, 1, xyz, 12, 12), InvalidArgument);
  CHECK_THROWS_AS(RgbdFrame::allocate(1 << 15, 1 << 15), InvalidArgument);
  const RgbdFrame empty = RgbdFrame::allocate(0, 0);
  CHECK(empty.empty());
}

TEST_CASE("organize: projects an unorganized cloud exactly, nearer point wins", "[core][frame]") {
  const Intrinsics K = Intrinsics::kinect();
  std::vector<Eigen::Vector3f> pts;
  std::vector<std::uint32_t> labels;
  for (int v = 0; v < 480; v += 7)
    for (int u = 0; u < 640; u += 5) {
      pts.push_back(K.back_project(u, v, 1.0 + 0.001 * u).cast<float>());
      labels.push_back(std::uint32_t(u + v));
    }
  pts.push_back(K.back_project(10, 14, 0.5).cast<float>());  // collides with (10,14), nearer
  labels.push_back(7);
  pts.push_back(K.back_project(15, 14, 3.0).cast<float>());  // collides with (15,14), farther
  labels.push_back(8);
  pts.push_back({std::nanf(""), 0, 1});
  labels.push_back(9);
  pts.push_back({10, 0, 1});  // outside the image
  labels.push_back(9);
  const LabeledFrame lf = organize(pts, {}, labels, K, 640, 480);
  CHECK(lf.frame.valid_count() == pts.size() - 4);
  CHECK(lf.labels(10, 14) == 7);
  CHECK(lf.frame.point(10, 14).z() == Approx(0.5));
  CHECK(lf.labels(15, 14) == 29);
  CHECK(lf.labels(635, 476) == 635 + 476);
  CHECK_THROWS_AS(organize(pts, {}, {1, 2}, K, 640, 480), InvalidArgument);
}
