#include <chrono>

#include "gestalt/primitive/bspline.hpp"
#include "gestalt/primitive/mdl_surface_model.hpp"
#include "gestalt/signal/normals.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
/// Points of an analytic surface seen from the origin, noise N(0, σ) along the viewing ray (the
/// Kinect's error is axial).
template <class F>
std::vector<Eigen::Vector3d> kinect_sample(F&& surface, int n, double sigma, std::uint64_t seed) {
  gestalt::detail::Rng r(seed);
  std::vector<Eigen::Vector3d> pts;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d p = surface(r.uniform(), r.uniform());
    pts.push_back(p + sigma * r.normal() * p.normalized());
  }
  return pts;
}
const double kSigma = 0.0015;
auto plane = [](double a, double b) { return Eigen::Vector3d(-0.05 + 0.1 * a, -0.05 + 0.1 * b, 0.8 + 0.02 * a); };
auto cylinder = [](double a, double b) {  // r = 4 cm, axis vertical, front ±60° facing the camera
  const double t = (a - 0.5) * 2.0 * 1.047;
  return Eigen::Vector3d(0.04 * std::sin(t), -0.05 + 0.1 * b, 0.8 - 0.04 * std::cos(t));
};
auto sphere = [](double a, double b) {  // r = 5 cm, cap within 55° of the view direction
  const double th = (a - 0.5) * 1.9, ph = (b - 0.5) * 1.9;
  const Eigen::Vector3d d = Eigen::Vector3d(std::tan(th), std::tan(ph), -1).normalized();
  return Eigen::Vector3d(Eigen::Vector3d(0, 0, 0.9) + 0.05 * d);
};
auto saddle = [](double a, double b) {
  const double x = -0.03 + 0.06 * a, y = -0.03 + 0.06 * b;
  return Eigen::Vector3d(x, y, 0.8 + (x * x - y * y) / 0.2);
};
template <class F>
double true_distance_rms(const BSplineFit& fit, const std::vector<Eigen::Vector3d>&, F&& dist) {
  double s = 0;
  for (std::size_t k = 0; k < fit.s.size(); ++k) {
    const double d = dist(fit.surface->point(fit.s[k], fit.t[k]));
    s += d * d;
  }
  return std::sqrt(s / double(fit.s.size()));
}
}  // namespace

TEST_CASE("bspline: basis functions form a partition of unity with correct derivatives", "[primitive][bspline]") {
  const auto knots = gestalt::detail::clamped_knots(5, 2);
  for (double x : {0.0, 0.1, 0.33, 0.5, 0.77, 0.999, 1.0}) {
    double d[3][8], dp[3][8], dm[3][8];
    gestalt::detail::basis_derivatives(knots, 5, 2, x, d);
    double sum = 0, dsum = 0;
    for (int j = 0; j <= 2; ++j) { sum += d[0][j]; dsum += d[1][j]; }
    CHECK(sum == Approx(1.0));
    CHECK(dsum == Approx(0.0).margin(1e-9));
    // First derivative against central differences inside a span.
    if (x > 0.01 && x < 0.99 && std::abs(x * 3 - std::round(x * 3)) > 0.02) {
      const int s0 = gestalt::detail::basis_derivatives(knots, 5, 2, x + 1e-6, dp);
      const int s1 = gestalt::detail::basis_derivatives(knots, 5, 2, x - 1e-6, dm);
      REQUIRE(s0 == s1);
      for (int j = 0; j <= 2; ++j) CHECK(d[1][j] == Approx((dp[0][j] - dm[0][j]) / 2e-6).margin(1e-4));
    }
  }
}

TEST_CASE("bspline: the power-form basis tables agree with the Cox-de Boor recursion", "[primitive][bspline]") {
  // Uniform clamped knots of several degrees and grids, and a non-uniform vector as knot
  // insertion leaves it; values, first and second derivatives at span borders and inside.
  std::vector<std::pair<std::vector<double>, int>> cases;  // (knots, degree)
  for (int d = 1; d <= 4; ++d)
    for (int n : {d + 1, d + 2, d + 4}) cases.push_back({gestalt::detail::clamped_knots(n, d), d});
  cases.push_back({{0, 0, 0, 0.1, 0.25, 0.8, 1, 1, 1}, 2});
  for (const auto& [knots, d] : cases) {
    const int n = int(knots.size()) - d - 1;
    gestalt::detail::SpanPolynomials P;
    P.build(knots, n, d);
    REQUIRE(P.matches(n, d));
    for (int k = 0; k <= 200; ++k) {
      const double x = k / 200.0;
      double a[3][8], b[3][8];
      const int sa = gestalt::detail::basis_derivatives(knots, n, d, x, a, 2);
      const int sb = P.eval<0, 2>(x, b);
      REQUIRE(sa == sb);
      for (int j = 0; j <= d; ++j) {
        CHECK(b[0][j] == Approx(a[0][j]).margin(1e-12));
        CHECK(b[1][j] == Approx(a[1][j]).margin(1e-9));
        CHECK(b[2][j] == Approx(a[2][j]).margin(1e-7));
      }
    }
  }
  // A surface evaluates the same through its tables and without them (fresh knots, no tables).
  BSplineFitter fitter;
  const auto fit = fitter.fit(kinect_sample(cylinder, 2000, kSigma, 7));
  BSplineSurface bare;
  bare.degree = fit.surface->degree;
  bare.nu = fit.surface->nu;
  bare.nv = fit.surface->nv;
  bare.knots_u = fit.surface->knots_u;
  bare.knots_v = fit.surface->knots_v;
  bare.ctrl = fit.surface->ctrl;
  for (double s : {0.0, 0.3, 0.5, 1.0})
    for (double t : {0.0, 0.45, 0.9}) {
      Eigen::Vector3d p0, u0, v0, uu0, uv0, vv0, p1, u1, v1, uu1, uv1, vv1;
      fit.surface->evaluate(s, t, &p0, &u0, &v0, &uu0, &uv0, &vv0);
      bare.evaluate(s, t, &p1, &u1, &v1, &uu1, &uv1, &vv1);
      CHECK((p0 - p1).norm() < 1e-12);
      CHECK((u0 - u1).norm() < 1e-9);
      CHECK((uv0 - uv1).norm() < 1e-8);
      CHECK((vv0 - vv1).norm() < 1e-8);
    }
}

TEST_CASE("bspline: fits analytic surfaces to within the noise", "[primitive][bspline]") {
  BSplineFitter fitter;
  SECTION("plane") {
    const auto pts = kinect_sample(plane, 3000, kSigma, 1);
    const auto fit = fitter.fit(pts);
    CHECK(fit.rms <= 1.2 * kSigma);
  }
  SECTION("cylinder r = 4 cm") {
    const auto pts = kinect_sample(cylinder, 5000, kSigma, 2);
    const auto fit = fitter.fit(pts);
    CHECK(fit.rms <= 1.2 * kSigma);
    CHECK(true_distance_rms(fit, pts, [](const Eigen::Vector3d& p) { return std::hypot(p.x(), p.z() - 0.8) - 0.04; }) < 1e-3);
    // Per-point distances are those of the final parameters, and their RMS is fit.rms.
    REQUIRE(fit.distance.size() == pts.size());
    double ss = 0;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      CHECK(fit.distance[k] == Approx((fit.surface->point(fit.s[k], fit.t[k]) - pts[k]).norm()).margin(1e-12));
      ss += fit.distance[k] * fit.distance[k];
    }
    CHECK(std::sqrt(ss / double(pts.size())) == Approx(fit.rms).epsilon(1e-12));
  }
  SECTION("sphere r = 5 cm") {
    const auto pts = kinect_sample(sphere, 5000, kSigma, 3);
    const auto fit = fitter.fit(pts);
    CHECK(fit.rms <= 1.2 * kSigma);
    CHECK(true_distance_rms(fit, pts, [](const Eigen::Vector3d& p) { return (p - Eigen::Vector3d(0, 0, 0.9)).norm() - 0.05; }) < 1e-3);
  }
  SECTION("saddle") {
    const auto pts = kinect_sample(saddle, 4000, kSigma, 4);
    const auto fit = fitter.fit(pts);
    CHECK(fit.rms <= 1.2 * kSigma);
  }
}

TEST_CASE("bspline: degenerate input", "[primitive][bspline]") {
  BSplineFitter fitter;
  std::vector<Eigen::Vector3d> few(5, Eigen::Vector3d(0, 0, 1));
  CHECK_THROWS_WITH(fitter.fit(few), Catch::Contains("5 points for 9 control points"));
  std::vector<Eigen::Vector3d> same(50, Eigen::Vector3d(0.1, 0.2, 1));
  CHECK_THROWS_WITH(fitter.fit(same), Catch::Contains("identical"));
  std::vector<Eigen::Vector3d> line;
  for (int k = 0; k < 50; ++k) line.push_back({0.001 * k, 0.002 * k, 1.0});
  CHECK_THROWS_WITH(fitter.fit(line), Catch::Contains("collinear"));
  line[3].x() = std::nan("");
  CHECK_THROWS_AS(fitter.fit(line), InvalidArgument);
  fitter.params.nu = 2;
  CHECK_THROWS_AS(fitter.fit(kinect_sample(plane, 100, kSigma, 5)), InvalidArgument);
}

namespace {
/// A rendered cylinder (r = 4 cm) standing on the table; patches: table, left and right half.
struct CylinderScene {
  LabeledFrame lf;
  NormalMap nm;
  PatchMap pm;
  CylinderScene() {
    SynthParams p;
    p.min_objects = p.max_objects = 1;
    SynthScene s = make_synth_scene(31, p);
    s.objects[0].kind = SynthObject::Kind::cylinder;
    s.objects[0].size = {0.04, 0.04, 0.08};
    s.objects[0].center = {0, 0.03, 0.08};
    lf = render_synth_scene(s, 31, p);
    DepthAdaptiveNormals().compute(lf.frame, nm);
    pm.labels.resize(lf.frame.width(), lf.frame.height(), -1);
    long usum = 0, n = 0;
    for (std::size_t i = 0; i < lf.labels.size(); ++i)
      if (lf.labels[i] >= 20) { usum += long(i % 640); ++n; }
    const long umid = usum / std::max(n, 1L);
    for (std::size_t i = 0; i < lf.labels.size(); ++i) {
      if (!lf.frame.valid(i)) continue;
      pm.labels[i] = lf.labels[i] == 1 ? 0 : (long(i % 640) < umid ? 1 : 2);
    }
    // The flat top (normals parallel to the table's) is a patch of its own: 3.
    Eigen::Vector3f tn = Eigen::Vector3f::Zero();
    for (std::size_t i = 0; i < lf.labels.size(); ++i)
      if (lf.labels[i] == 1 && nm.valid[i]) tn += nm.normals[i];
    tn.normalize();
    for (std::size_t i = 0; i < lf.labels.size(); ++i)
      if (lf.labels[i] >= 20 && nm.valid[i] && std::abs(nm.normals[i].dot(tn)) > 0.9) pm.labels[i] = 3;
    finalize_patch_map(lf.frame, nm, pm, 4, {});
  }
};
}  // namespace

TEST_CASE("mdl: planes stay planes, cylinders become B-splines, the table is never merged with them", "[primitive][mdl]") {
  CylinderScene sc;
  MdlSurfaceModel mdl;
  SECTION("model selection without merging") {
    mdl.params.merge = false;
    SurfaceSet out;
    mdl.fit(sc.lf.frame, sc.nm, sc.pm, out);
    REQUIRE(out.size() == 4);
    CHECK(out.surfaces[0].kind == Surface::Kind::plane);    // the table
    CHECK(out.surfaces[1].kind == Surface::Kind::bspline);  // half cylinders
    CHECK(out.surfaces[2].kind == Surface::Kind::bspline);
    CHECK(out.surfaces[3].kind == Surface::Kind::plane);    // the top
  }
  SECTION("the two halves of the cylinder merge into one B-spline; table and top stay planes") {
    SurfaceSet out;
    mdl.fit(sc.lf.frame, sc.nm, sc.pm, out);
    REQUIRE(out.size() == 3);
    const std::int32_t side = out.map.labels[std::size_t(sc.pm.begin(1)[0])];
    CHECK(out.map.labels[std::size_t(sc.pm.begin(2)[0])] == side);
    CHECK(out.surfaces[std::size_t(side)].kind == Surface::Kind::bspline);
    CHECK(out.surfaces[std::size_t(out.map.labels[std::size_t(sc.pm.begin(0)[0])])].kind == Surface::Kind::plane);
    CHECK(out.surfaces[std::size_t(out.map.labels[std::size_t(sc.pm.begin(3)[0])])].kind == Surface::Kind::plane);
    // Without the fold criterion (plane normals of the halves are ~90° apart) they stay apart.
    mdl.params.merge_max_fold = 0;
    mdl.fit(sc.lf.frame, sc.nm, sc.pm, out);
    CHECK(out.size() == 4);
  }
  SECTION("merging never joins the cylinder and the table it stands on") {
    SurfaceSet out;
    mdl.fit(sc.lf.frame, sc.nm, sc.pm, out);
    REQUIRE(out.size() >= 2);
    for (std::size_t k = 0; k < out.size(); ++k) {
      std::size_t table = 0, cyl = 0;
      for (auto it = out.map.begin(k); it != out.map.end(k); ++it) (sc.lf.labels[*it] >= 20 ? cyl : table) += 1;
      CHECK(double(std::min(table, cyl)) < 0.02 * double(table + cyl));
    }
  }
}

TEST_CASE("mdl: small fragments are absorbed by the surface they lie on", "[primitive][mdl]") {
  CylinderScene sc;
  // Cut a 5 × 5 pixel fragment out of the middle of one half cylinder (patch 1) and one out of
  // the table (patch 0): patches 4 and 5, each far below absorb_ratio of its parent.
  PatchMap pm = sc.pm;
  auto centre_of = [&](int k) {
    long us = 0, vs = 0, n = 0;
    for (auto it = sc.pm.begin(std::size_t(k)); it != sc.pm.end(std::size_t(k)); ++it) { us += long(*it % 640); vs += long(*it / 640); ++n; }
    return std::make_pair(int(us / n), int(vs / n));
  };
  const auto [cu, cv] = centre_of(1);
  int tu = 0, tv = 0;  // a table pixel well away from the cylinder
  for (auto it = sc.pm.begin(0); it != sc.pm.end(0); ++it) {
    const int u = int(*it % 640), v = int(*it / 640);
    if (std::abs(u - cu) > 120 && v > 400 && v < 470 && u > 50 && u < 590) { tu = u; tv = v; break; }
  }
  REQUIRE(tu > 0);
  std::size_t cut = 0;
  for (int dv = -2; dv <= 2; ++dv)
    for (int du = -2; du <= 2; ++du)
      if (pm.labels(cu + du, cv + dv) == 1) { pm.labels(cu + du, cv + dv) = 4; ++cut; }
  REQUIRE(cut >= 20);
  // Two 15 × 15 table fragments (large enough that their own plane is worth its parameters):
  // patch 5 lies on the table, patch 6 is moved 5 mm towards the camera (still a 3D neighbour).
  RgbdFrame frame = sc.lf.frame;
  const int su = tu + 40 < 590 ? tu + 40 : tu - 40;
  for (int dv = -7; dv <= 7; ++dv)
    for (int du = -7; du <= 7; ++du) {
      REQUIRE(pm.labels(tu + du, tv + dv) == 0);
      REQUIRE(pm.labels(su + du, tv + dv) == 0);
      pm.labels(tu + du, tv + dv) = 5;
      pm.labels(su + du, tv + dv) = 6;
      const Eigen::Vector3f q = frame.point(su + du, tv + dv);
      frame.set_point(su + du, tv + dv, q * (1.0f - 0.005f / q.norm()));
    }
  NormalMap nm;
  DepthAdaptiveNormals().compute(frame, nm);
  finalize_patch_map(frame, nm, pm, 7, {});
  REQUIRE(pm.size() == 7);
  const PatchAdjacency* a6 = pm.find_adjacency(0, 6);
  REQUIRE(a6 != nullptr);
  REQUIRE(a6->border_3d > 0);  // a merge candidate: only the model's error keeps it apart
  MdlSurfaceModel mdl;
  SurfaceSet out;
  mdl.fit(frame, nm, pm, out);
  const auto label = [&](int k) { return out.map.labels[std::size_t(pm.begin(std::size_t(k))[0])]; };
  CHECK(label(4) == label(1));  // the fragment rejoined its half cylinder...
  CHECK(label(2) == label(1));  // ...which merged with the other half
  CHECK(label(5) == label(0));  // the table fragment rejoined the table...
  CHECK(label(6) != label(0));  // ...the one 5 mm off it did not
  CHECK(label(0) != label(1));
  const Surface& cyl = out.surfaces[std::size_t(label(1))];
  REQUIRE(cyl.kind == Surface::Kind::bspline);
  // The surface's extent covers the fragment: its points project into covered parameter cells.
  int covered = 0, total = 0;
  for (auto it = pm.begin(4); it != pm.end(4); ++it) {
    const Eigen::Vector3d q = frame.point(*it).cast<double>();
    double best = 1e300, u = 0.5, v = 0.5;
    for (int i = 0; i <= 20; ++i)
      for (int j = 0; j <= 20; ++j) {
        const double d = (cyl.bspline->point(i / 20.0, j / 20.0) - q).squaredNorm();
        if (d < best) { best = d; u = i / 20.0; v = j / 20.0; }
      }
    cyl.bspline->closest(q, u, v, 8);
    CHECK((cyl.bspline->point(u, v) - q).norm() < 0.01);
    covered += cyl.bspline->covers(u, v);
    ++total;
  }
  CHECK(covered == total);
  // Refitting every pair (absorb_ratio 0) reaches the same grouping here.
  mdl.params.absorb_ratio = 0;
  SurfaceSet refit;
  mdl.fit(frame, nm, pm, refit);
  CHECK(refit.map.labels[std::size_t(pm.begin(2)[0])] == refit.map.labels[std::size_t(pm.begin(1)[0])]);
  CHECK(refit.map.labels[std::size_t(pm.begin(5)[0])] == refit.map.labels[std::size_t(pm.begin(0)[0])]);
  mdl.params.absorb_ratio = 1.5;
  CHECK_THROWS_AS(mdl.fit(frame, nm, pm, refit), InvalidArgument);
  mdl.params.absorb_ratio = -0.1;
  CHECK_THROWS_AS(mdl.fit(frame, nm, pm, refit), InvalidArgument);
}

TEST_CASE("mdl: a plane patch never becomes a B-spline", "[primitive][mdl]") {
  SynthParams p;
  p.min_objects = p.max_objects = 0;
  const LabeledFrame lf = synth_frame(8, p);
  NormalMap nm;
  DepthAdaptiveNormals().compute(lf.frame, nm);
  PatchMap pm;
  pm.labels.resize(lf.frame.width(), lf.frame.height(), -1);
  // Cut the table into a 4 × 4 grid of patches.
  for (int v = 0; v < lf.frame.height(); ++v)
    for (int u = 0; u < lf.frame.width(); ++u)
      if (lf.frame.valid(u, v)) pm.labels(u, v) = (u * 4 / lf.frame.width()) + 4 * (v * 4 / lf.frame.height());
  finalize_patch_map(lf.frame, nm, pm, 16, {});
  MdlSurfaceModel mdl;
  mdl.params.merge = false;
  SurfaceSet out;
  mdl.fit(lf.frame, nm, pm, out);
  for (const auto& s : out.surfaces) CHECK(s.kind == Surface::Kind::plane);
}

TEST_CASE("bspline: knot insertion keeps the surface and refines a fit that needs it", "[primitive][bspline]") {
  BSplineFitter fitter;
  const auto pts = kinect_sample(cylinder, 3000, kSigma, 7);
  BSplineFit fit = fitter.fit(pts);
  BSplineSurface s = *fit.surface;
  const BSplineSurface before = s;
  BSplineFitter::insert_knot(s, true, 0.3);
  BSplineFitter::insert_knot(s, false, 0.6);
  BSplineFitter::insert_knot(s, true, 0.3);  // a double knot
  CHECK(s.nu == before.nu + 2);
  CHECK(s.nv == before.nv + 1);
  CHECK(s.knots_u.size() == before.knots_u.size() + 2);
  for (double u = 0; u <= 1.0; u += 0.0625)
    for (double v = 0; v <= 1.0; v += 0.0625) CHECK((s.point(u, v) - before.point(u, v)).norm() < 1e-12);

  // A corrugated sheet (one full sine period of 1 cm amplitude across 20 cm, straight along its
  // 10 cm height) is beyond one quadratic span: the fit with refinement inserts knots across the
  // waves and reaches the noise; the 3 × 3 fit does not.
  std::vector<Eigen::Vector3d> wave;
  gestalt::detail::Rng r(9);
  for (int k = 0; k < 4000; ++k) {
    const double x = r.uniform(-0.1, 0.1), y = r.uniform(-0.05, 0.05);
    wave.push_back({x, y, 0.8 + 0.01 * std::sin(2 * M_PI * x / 0.2) + kSigma * r.normal()});
  }
  const BSplineFit plain = fitter.fit(wave);
  fitter.params.refine_rms = 1.2 * kSigma;
  fitter.params.max_refinements = 4;
  const BSplineFit refined = fitter.fit(wave);
  CHECK(plain.rms > 1.5 * kSigma);
  CHECK(plain.refinements == 0);
  CHECK(refined.refinements >= 1);
  CHECK(refined.rms <= 1.2 * kSigma);
  CHECK(refined.surface->parameters() == std::size_t(3 * refined.surface->nu * refined.surface->nv));
  // PCA puts ξ along the 20 cm width (the largest extent): the knots go there, not along η.
  CHECK(refined.surface->nu > 3);
  CHECK(refined.surface->nv == 3);
}
