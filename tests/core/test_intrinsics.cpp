#include "gestalt/core/frame.hpp"
#include "gestalt/core/intrinsics.hpp"
#include "test_util.hpp"

using namespace gestalt;

TEST_CASE("intrinsics: project inverts back_project", "[core][intrinsics]") {
  const Intrinsics K{600, 610, 300.5, 200.25};
  for (double u : {0.0, 17.5, 640.0})
    for (double z : {0.3, 1.0, 4.0}) {
      const auto q = K.project(K.back_project(u, 33.0, z));
      CHECK(q.x() == Approx(u));
      CHECK(q.y() == Approx(33.0));
    }
  CHECK_THROWS_AS((Intrinsics{0, 1, 0, 0}.validate()), InvalidArgument);
  CHECK_THROWS_AS((Intrinsics{1, 1, std::nan(""), 0}.validate()), InvalidArgument);
}

TEST_CASE("intrinsics: fitted from an organized cloud", "[core][intrinsics]") {
  const Intrinsics K{964.4, 964.3, 319.8, 223.4};
  RgbdFrame f = RgbdFrame::allocate(160, 120, false);
  for (int v = 0; v < 120; ++v)
    for (int u = 0; u < 160; ++u) f.set_point(u, v, K.back_project(u, v, 1.0 + 0.002 * (u + v)).cast<float>());
  f.update_validity();
  const auto fit = fit_intrinsics(160, 120, [&](int u, int v) { return Eigen::Vector3f(f.point(u, v)); });
  REQUIRE(fit);
  CHECK(fit->intrinsics.fx == Approx(964.4).epsilon(1e-4));
  CHECK(fit->intrinsics.cy == Approx(223.4).epsilon(1e-4));
  CHECK(fit->rms_px < 0.01);
  const RgbdFrame empty = RgbdFrame::allocate(10, 10, false);
  CHECK_FALSE(fit_intrinsics(10, 10, [&](int u, int v) { return Eigen::Vector3f(empty.point(u, v)); }));
}
