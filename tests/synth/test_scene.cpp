#include <map>
#include <set>

#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
/// Largest distance of a rendered point from its ground-truth surface, relative to the bound
/// allowed by the sensor model (5 σ(z) + one disparity quantization step).
double worst_relative_error(const SynthScene& s, const LabeledFrame& lf, const SynthParams& p, std::size_t& checked) {
  double worst = 0;
  checked = 0;
  for (int v = 0; v < lf.frame.height(); ++v)
    for (int u = 0; u < lf.frame.width(); ++u) {
      if (!lf.frame.valid(u, v)) continue;
      const std::uint32_t l = lf.labels(u, v);
      REQUIRE(l != 0);
      const Eigen::Vector3d pc = lf.frame.point(u, v).cast<double>();
      const Eigen::Vector3d pw = s.to_world(pc);
      const double z = pc.z();
      const double d = l == 1 ? std::abs(pw.z()) : s.objects[l / 10 - 2].surface_distance(pw);
      const double bound = 5 * p.noise_scale * kinect_sigma(z) + (p.quantize ? z * z / (0.075 * p.intrinsics.fx * 8) : 0) + 2e-5;
      worst = std::max(worst, d / bound);
      ++checked;
    }
  return worst;
}
}  // namespace

TEST_CASE("synth: rendered points lie on the analytic surfaces within the noise model", "[synth]") {
  for (std::uint64_t seed : {0u, 1u, 2u, 3u, 4u, 5u, 6u, 7u}) {
    SynthParams p;
    const SynthScene s = make_synth_scene(seed, p);
    const LabeledFrame lf = render_synth_scene(s, seed, p);
    std::size_t n = 0;
    INFO("seed " << seed);
    CHECK(worst_relative_error(s, lf, p, n) < 1.0);
    CHECK(n > 50000);
  }
  SynthParams clean;
  clean.noise_scale = 0;
  clean.quantize = false;
  const SynthScene s = make_synth_scene(11, clean);
  const LabeledFrame lf = render_synth_scene(s, 11, clean);
  std::size_t n = 0;
  CHECK(worst_relative_error(s, lf, clean, n) < 1.0);  // bound is 2e-5 m here: float precision only
}

TEST_CASE("synth: noise really is there and grows with depth", "[synth]") {
  SynthParams p;
  p.quantize = false;
  const SynthScene s = make_synth_scene(4, p);
  const LabeledFrame lf = render_synth_scene(s, 4, p);
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < lf.frame.size(); ++i) {
    if (!lf.frame.valid(i) || lf.labels[i] != 1) continue;
    const Eigen::Vector3d pc = lf.frame.point(i).cast<double>();
    const Eigen::Vector3d nt = s.table_plane_camera().head<3>();
    const double e = s.to_world(pc).z() / nt.dot(pc / pc.z()) / kinect_sigma(pc.z());  // depth error in σ units
    sum += e * e;
    ++n;
  }
  // The depth error, recovered from the distance to the table along the viewing ray, has RMS σ(z).
  CHECK(std::sqrt(sum / double(n)) == Approx(1.0).epsilon(0.1));
}

TEST_CASE("synth: labels follow the mOSD scheme", "[synth]") {
  std::set<SynthScene::Layout> layouts;
  for (std::uint64_t seed = 0; seed < 16; ++seed) {
    SynthParams p;
    const SynthScene s = make_synth_scene(seed, p);
    layouts.insert(s.layout);
    const LabeledFrame lf = render_synth_scene(s, seed, p);
    std::map<std::uint32_t, std::size_t> hist;
    for (std::size_t i = 0; i < lf.labels.size(); ++i) {
      ++hist[lf.labels[i]];
      CHECK((lf.labels[i] == 0) == !lf.frame.valid(i));
    }
    CHECK(hist.count(1) == 1);
    for (const auto& [l, cnt] : hist) {
      if (l <= 1) continue;
      CHECK(l >= 20);
      CHECK(l / 10 - 1 <= s.objects.size());
    }
    // Parts are numbered from 10k+10 without gaps, largest first.
    for (std::size_t k = 1; k <= s.objects.size(); ++k) {
      std::uint32_t base = std::uint32_t(10 * k + 10);
      for (std::uint32_t q = 1; q < 10 && hist.count(base + q); ++q) {
        CHECK(hist.count(base + q - 1) == 1);
        CHECK(hist[base + q - 1] >= hist[base + q]);
      }
    }
  }
  CHECK(layouts.size() == 4);  // all layouts are exercised by the first seeds
}

TEST_CASE("synth: deterministic per seed", "[synth]") {
  const LabeledFrame a = synth_frame(42), b = synth_frame(42), c = synth_frame(43);
  CHECK(a.labels.storage() == b.labels.storage());
  bool same = true, differs = false;
  for (std::size_t i = 0; i < a.frame.size(); ++i) {
    if (a.frame.valid(i) != b.frame.valid(i) || (a.frame.valid(i) && a.frame.point(i) != b.frame.point(i)) || a.frame.color(i) != b.frame.color(i)) same = false;
    if (a.frame.valid(i) != c.frame.valid(i) || a.frame.color(i) != c.frame.color(i)) differs = true;
  }
  CHECK(same);
  CHECK(differs);
}

TEST_CASE("synth: shadows make NaN holes beside depth discontinuities", "[synth]") {
  SynthParams with, without;
  without.holes = false;
  const LabeledFrame a = synth_frame(5, with), b = synth_frame(5, without);
  CHECK(a.frame.valid_count() < b.frame.valid_count());
  SynthParams bad;
  bad.width = 0;
  CHECK_THROWS_AS(synth_frame(1, bad), InvalidArgument);
  bad = SynthParams{};
  bad.max_objects = 40;
  CHECK_THROWS_AS(synth_frame(1, bad), InvalidArgument);
}

TEST_CASE("synth: cups and bowls are open-topped hollow bodies whose inside is seen, and leave other scenes alone", "[synth]") {
  SynthParams p;
  p.cup_share = 0.5;
  p.bowl_share = 0.5;
  p.noise_scale = 0;
  p.quantize = false;
  std::size_t inside = 0, cups = 0, bowls = 0, inside_bowls = 0;
  for (std::uint64_t seed : {3u, 7u, 12u, 20u}) {
    const SynthScene s = make_synth_scene(seed, p);
    const LabeledFrame lf = render_synth_scene(s, seed, p);
    std::size_t n = 0;
    INFO("seed " << seed);
    CHECK(worst_relative_error(s, lf, p, n) < 1.0);  // every point on the analytic surfaces
    for (const auto& o : s.objects) cups += o.kind == SynthObject::Kind::cup, bowls += o.kind == SynthObject::Kind::bowl;
    // Points inside a cup's inner radius below its rim: its inner wall or bottom, seen through the opening.
    for (std::size_t i = 0; i < lf.frame.size(); ++i) {
      if (!lf.frame.valid(i) || lf.labels[i] < 20) continue;
      const SynthObject& o = s.objects[lf.labels[i] / 10 - 2];
      const Eigen::Vector3d q = s.to_world(lf.frame.point(i).cast<double>()) - o.center;
      if (o.kind == SynthObject::Kind::cup && std::hypot(q.x(), q.y()) < o.size.x() - o.wall + 1e-4 && q.z() < o.size.z() - 1e-4) ++inside;
      if (o.kind == SynthObject::Kind::bowl && q.norm() < o.size.x() - o.wall + 1e-4 && q.z() < -1e-4) ++inside_bowls;
    }
  }
  CHECK(cups >= 3);
  CHECK(bowls >= 3);
  CHECK(inside > 1000);
  CHECK(inside_bowls > 1000);
  // By default no cups (and no extra random draw: tools/compare_outputs.sh shows the synthetic scenes unchanged).
  for (std::uint64_t seed = 0; seed < 20; ++seed)
    for (const auto& o : make_synth_scene(seed).objects) CHECK((o.kind != SynthObject::Kind::cup && o.kind != SynthObject::Kind::bowl));
  SynthParams bad;
  bad.cup_share = 2;
  CHECK_THROWS_AS(make_synth_scene(1, bad), InvalidArgument);
}
