#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "gestalt/signal/normals.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
/// Straightforward per-pixel implementation of §4.5.1, the reference for the vectorised one.
void reference_normals(const RgbdFrame& f, const DepthAdaptiveNormals& ne, NormalMap& out) {
  out.resize(f.width(), f.height());
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(f.width()) + std::size_t(u);
      out.valid[i] = 0;
      if (!f.valid(i)) continue;
      const Eigen::Vector3f p = f.point(u, v);
      const int kr = ne.radius_for_depth(p.z());
      Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
      Eigen::Vector3d m = Eigen::Vector3d::Zero();
      int cnt = 0;
      for (int dv = -kr; dv <= kr; ++dv)
        for (int du = -kr; du <= kr; ++du) {
          const int qu = u + du, qv = v + dv;
          if (qu < 0 || qv < 0 || qu >= f.width() || qv >= f.height() || !f.valid(qu, qv)) continue;
          const Eigen::Vector3f q = f.point(qu, qv);
          const double r = std::max(std::abs(du), std::abs(dv));
          if (r > 0 && (q - p).norm() >= ne.params.kappa * r * q.z()) continue;
          const Eigen::Vector3d d = (q - p).cast<double>();
          m += d;
          S += d * d.transpose();
          ++cnt;
        }
      if (cnt < ne.params.min_inliers) continue;
      m /= cnt;
      const Eigen::Matrix3d C = S / cnt - m * m.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
      Eigen::Vector3d n = es.eigenvectors().col(0);
      if (n.dot(p.cast<double>()) > 0) n = -n;
      out.normals[i] = n.cast<float>();
      out.curvature[i] = float(es.eigenvalues()(0) / es.eigenvalues().sum());
      out.valid[i] = 1;
    }
}

RgbdFrame plane_frame(int W, int H, const Eigen::Vector3d& n, double d, const Intrinsics& K = Intrinsics::kinect()) {
  // n·p + d = 0 seen through pixel rays: z = -d / (n·ray).
  RgbdFrame f = RgbdFrame::allocate(W, H, false);
  f.intrinsics = K;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const Eigen::Vector3d ray = K.ray(u, v);
      const double z = -d / n.dot(ray);
      if (z > 0) f.set_point(u, v, (ray * z).cast<float>());
    }
  f.update_validity();
  return f;
}
}  // namespace



TEST_CASE("normals: kernel radius follows the depth steps", "[signal][normals]") {
  DepthAdaptiveNormals ne;
  CHECK(ne.radius_for_depth(0.5f) == 3);
  CHECK(ne.radius_for_depth(1.99f) == 3);
  CHECK(ne.radius_for_depth(2.0f) == 4);
  CHECK(ne.radius_for_depth(2.7f) == 5);
  CHECK(ne.radius_for_depth(3.2f) == 6);
  CHECK(ne.radius_for_depth(3.6f) == 7);
  CHECK(ne.radius_for_depth(9.0f) == 7);
}

TEST_CASE("normals: a tilted plane gives its normal, towards the camera, zero curvature", "[signal][normals]") {
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.6, -0.7).normalized();
  const RgbdFrame f = plane_frame(160, 120, n, 1.2);
  DepthAdaptiveNormals ne;
  NormalMap nm;
  ne.compute(f, nm);
  std::size_t checked = 0;
  for (std::size_t i = 0; i < nm.size(); ++i) {
    if (!f.valid(i)) continue;
    REQUIRE(nm.valid[i]);
    CHECK(nm.normals[i].cast<double>().dot(n) > 0.99999);
    CHECK(nm.normals[i].dot(f.point(i)) < 0);
    CHECK(nm.curvature[i] < 1e-5f);
    ++checked;
  }
  CHECK(checked > 15000);
}

TEST_CASE("normals: sphere normals are radial", "[signal][normals]") {
  SynthParams p;
  p.noise_scale = 0;
  p.quantize = false;
  p.min_objects = p.max_objects = 1;
  SynthScene s = make_synth_scene(3, p);
  s.objects[0].kind = SynthObject::Kind::sphere;
  s.objects[0].size = {0.08, 0.08, 0.08};
  s.objects[0].center = {0, 0.03, 0.08};
  const LabeledFrame lf = render_synth_scene(s, 3, p);
  DepthAdaptiveNormals ne;
  NormalMap nm;
  ne.compute(lf.frame, nm);
  const Eigen::Vector3d c = s.to_camera(s.objects[0].center);
  double worst = 1;
  std::size_t n = 0;
  for (std::size_t i = 0; i < nm.size(); ++i) {
    if (lf.labels[i] < 20 || !nm.valid[i]) continue;
    // Interior pixels only: the kernel must see the sphere alone.
    const int u = int(i % 640), v = int(i / 640);
    bool interior = true;
    for (int dv = -4; dv <= 4 && interior; ++dv)
      for (int du = -4; du <= 4; ++du)
        if (lf.labels(std::clamp(u + du, 0, 639), std::clamp(v + dv, 0, 479)) != lf.labels[i]) interior = false;
    if (!interior) continue;
    const Eigen::Vector3d radial = (lf.frame.point(i).cast<double>() - c).normalized();
    worst = std::min(worst, radial.dot(nm.normals[i].cast<double>()));
    ++n;
  }
  CHECK(n > 2000);
  CHECK(worst > std::cos(0.03));  // within 1.7 degrees
}

TEST_CASE("normals: vectorised kernel equals the per-pixel reference on a noisy scene", "[signal][normals]") {
  const LabeledFrame lf = synth_frame(9);
  DepthAdaptiveNormals ne;
  NormalMap a, b;
  ne.compute(lf.frame, a);
  reference_normals(lf.frame, ne, b);
  std::size_t mismatched = 0, compared = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a.valid[i] == b.valid[i]);
    if (!a.valid[i] || !b.valid[i]) continue;
    ++compared;
    // Sums run in a different order than in Eigen's solver; normals agree to float precision
    // except where λ0 ≈ λ1 makes the direction ill-conditioned.
    if (std::abs(a.normals[i].dot(b.normals[i])) < 0.9999f) ++mismatched;
    CHECK(a.curvature[i] == Approx(b.curvature[i]).margin(1e-4));
  }
  CHECK(compared > 100000);
  CHECK(double(mismatched) / double(compared) < 1e-3);
}

TEST_CASE("normals: threads give bit-identical output, buffers are reused", "[signal][normals]") {
  // Thread counts that split the rows at different places (blocks of 8 or 16 centres are solved
  // four at a time; the grouping must not depend on where a thread's rows start).
  const LabeledFrame lf = synth_frame(2);
  DepthAdaptiveNormals one;
  NormalMap a, b;
  one.compute(lf.frame, a);
  for (int threads : {2, 3, 5, 7}) {
    DepthAdaptiveNormals many;
    many.params.threads = threads;
    many.compute(lf.frame, b);
    CHECK(a.valid == b.valid);
    CHECK(a.curvature == b.curvature);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < a.size(); ++i) differ += !(a.normals[i] == b.normals[i]);
    CHECK(differ == 0);
  }
  const Eigen::Vector3f* before = a.normals.data();
  one.compute(lf.frame, a);
  CHECK(a.normals.data() == before);
}

TEST_CASE("normals: degenerate input gives defined results", "[signal][normals]") {
  DepthAdaptiveNormals ne;
  NormalMap nm;
  const float inf = std::numeric_limits<float>::infinity();
  SECTION("all NaN") {
    const RgbdFrame f = RgbdFrame::allocate(33, 17);
    ne.compute(f, nm);
    CHECK(nm.valid_count() == 0);
  }
  SECTION("all zero depth and inf") {
    RgbdFrame f = RgbdFrame::allocate(21, 13);
    for (int v = 0; v < 13; ++v)
      for (int u = 0; u < 21; ++u) f.set_point(u, v, {0.f, 0.f, (u + v) % 2 ? 0.f : inf});
    f.update_validity();
    ne.compute(f, nm);
    CHECK(nm.valid_count() == 0);
  }
  SECTION("one valid pixel") {
    RgbdFrame f = RgbdFrame::allocate(9, 9);
    f.set_point(4, 4, {0, 0, 1});
    f.update_validity();
    ne.compute(f, nm);
    CHECK(nm.valid_count() == 0);
  }
  SECTION("1x1 and odd sizes") {
    for (auto [w, h] : {std::pair{1, 1}, std::pair{7, 3}, std::pair{1, 50}, std::pair{50, 1}}) {
      const RgbdFrame f = plane_frame(w, h, {0, 0, -1}, 1.0);
      ne.compute(f, nm);
      CHECK(nm.width == w);
      if (w >= 4 && h >= 3) CHECK(nm.valid_count() > 0);
      if (w * h < 4) CHECK(nm.valid_count() == 0);
    }
  }
  SECTION("collinear points: no normal") {
    RgbdFrame f = RgbdFrame::allocate(20, 20);
    for (int u = 0; u < 20; ++u) f.set_point(u, 10, {0.002f * float(u), 0.f, 1.f});
    f.update_validity();
    ne.compute(f, nm);
    CHECK(nm.valid_count() == 0);
  }
  SECTION("bad parameters") {
    ne.params.kappa = -1;
    CHECK_THROWS_AS(ne.compute(RgbdFrame::allocate(4, 4), nm), InvalidArgument);
  }
}
