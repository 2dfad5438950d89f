// The sensor-noise meter and gestalt calibrate's suggestions (eval/sensor_noise.hpp).
#include <filesystem>
#include <random>
#include <string>

#include <unistd.h>

#include "gestalt/eval/sensor_noise.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
// Four frames of the synthetic sensor at noise_scale: a bare table seen from 0.9 to 1.8 m.
SensorNoiseProfile bare_table_profile(double noise_scale) {
  SensorNoiseMeter m;
  for (std::uint64_t s = 1; s <= 4; ++s) {
    SynthParams p;
    p.min_objects = p.max_objects = 0;
    p.noise_scale = noise_scale;
    p.camera_distance = 0.6 + 0.3 * double(s);
    REQUIRE(m.add(synth_frame(s, p).frame));
  }
  return m.profile();
}
// A profile whose noise is the reference sensor's at every depth.
SensorNoiseProfile reference_profile(double fx) {
  SensorNoiseProfile p;
  p.frames = p.planes = 1;
  p.fx = fx;
  for (double z : {0.7, 1.0, 1.3}) {
    SensorNoiseBin b;
    b.z_median = z;
    b.points = 1000;
    b.kinect_sigma = kinect_depth_sigma(z);
    b.sigma = kReferenceNoiseRatio * b.kinect_sigma;
    b.normals = 100;
    b.normal_p95 = kReferenceNormalP95;
    p.bins.push_back(b);
  }
  return p;
}
}  // namespace

TEST_CASE("sensor noise: the measured noise follows the sensor's, range by range", "[noise]") {
  const SensorNoiseProfile quiet = bare_table_profile(1.0), loud = bare_table_profile(2.0);
  REQUIRE(quiet.planes == 4);
  REQUIRE(quiet.bins.size() >= 4);
  CHECK(quiet.fx == Approx(525.0));
  for (std::size_t k = 1; k < quiet.bins.size(); ++k) CHECK(quiet.bins[k].z_median > quiet.bins[k - 1].z_median);
  // Twice the synthetic noise (plus the same disparity quantisation) measures about twice as noisy.
  const double r = loud.noise_ratio() / quiet.noise_ratio();
  CHECK(r > 1.6);
  CHECK(r < 2.05);
  // The synthetic sensor is the kinect_depth_sigma model with quantisation: ρ a little above 1.
  CHECK(quiet.noise_ratio() > 0.95);
  CHECK(quiet.noise_ratio() < 1.4);
  // Noisier depth, noisier normals.
  CHECK(loud.normal_p95() > 1.5 * quiet.normal_p95());
}

TEST_CASE("sensor noise: the reference sensor keeps the defaults, another scales them", "[noise]") {
  const SensorSuggestion same = suggest_parameters(reference_profile(525.0));
  CHECK(same.noise_ratio == Approx(1.0));
  CHECK(same.fx_ratio == Approx(1.0));
  CHECK(same.values.size() == 11);
  for (const auto& v : same.values) CHECK(v.suggested == Approx(v.current).epsilon(1e-6));
  CHECK(same.angle_warnings.empty());

  SensorNoiseProfile noisy = reference_profile(1050.0);
  for (auto& b : noisy.bins) b.sigma *= 2;
  const SensorSuggestion s = suggest_parameters(noisy);
  CHECK(s.noise_ratio == Approx(2.0));
  auto value = [&](const std::string& f) {
    for (const auto& v : s.values)
      if (f == v.field) return v.suggested;
    FAIL("no suggestion for " << f);
    return 0.0;
  };
  const NormalsClusterer::Params nc;
  CHECK(value("NormalsClusterer::Params::dist_gain") == Approx(2 * nc.dist_gain));
  CHECK(value("MdlSurfaceModel::Params::sigma_scale") == Approx(2.0));
  CHECK(value("DepthAdaptiveNormals::Params::kappa") == Approx(DepthAdaptiveNormals::Params{}.kappa / 2));
  // Four times the normals' noise (twice the depth noise, half the pixel spacing): the kernel
  // grows nearer, in order; no step nearer than 0.9 m, where σ(z) / z is least (several may
  // fall there).
  for (int k = 0; k < 4; ++k) {
    const double z = value("DepthAdaptiveNormals::Params::radius_steps[" + std::to_string(k) + "]");
    CHECK(z < DepthAdaptiveNormals::Params{}.radius_steps[std::size_t(k)]);
    CHECK(z >= 0.9);
    if (k > 0) CHECK(z >= value("DepthAdaptiveNormals::Params::radius_steps[" + std::to_string(k - 1) + "]"));
  }
  CHECK(value("NormalsClusterer::Params::neighbor_3d_factor") == Approx(nc.neighbor_3d_factor));  // finer pixels: not lowered
  CHECK(suggest_parameters(reference_profile(262.5)).values.size() == 11);
  for (const auto& v : suggest_parameters(reference_profile(262.5)).values)
    if (std::string(v.field) == "NormalsClusterer::Params::neighbor_3d_factor") CHECK(v.suggested == Approx(2 * nc.neighbor_3d_factor));
  // apply_suggestion sets them in a segmenter.
  Segmenter<> seg;
  apply_suggestion(s, seg);
  CHECK(seg.clusterer.params.dist_gain == Approx(2 * nc.dist_gain));
  CHECK(seg.params.support_rms_sigmas == Approx(2 * Segmenter<>::Params{}.support_rms_sigmas));
  CHECK(seg.normals.params.kappa == Approx(DepthAdaptiveNormals::Params{}.kappa / 2));

  // Normals as noisy as the clustering's angle threshold: a warning at each such depth.
  for (auto& b : noisy.bins) b.normal_p95 = 1.2;
  CHECK(suggest_parameters(noisy).angle_warnings.size() == 3);
}

TEST_CASE("sensor noise: frames without a plane and bad options are refused", "[noise]") {
  RgbdFrame f = RgbdFrame::allocate(64, 48, false);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> side(-1, 1), depth(0.5f, 3);
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) {
      const float x = side(rng), y = side(rng), z = depth(rng);
      f.set_point(u, v, Eigen::Vector3f(x, y, z));
    }
  f.update_validity();
  SensorNoiseMeter m;
  CHECK_FALSE(m.add(f));
  CHECK_FALSE(m.add(RgbdFrame::allocate(8, 8, false)));  // no valid point
  const SensorNoiseProfile p = m.profile();
  CHECK(p.frames == 2);
  CHECK(p.planes == 0);
  CHECK(p.bins.empty());
  CHECK_THROWS_AS(suggest_parameters(p), InvalidArgument);
  // A point at an absurd depth is not binned (it would otherwise size the bins).
  SynthParams bare;
  bare.min_objects = bare.max_objects = 0;
  RgbdFrame g = synth_frame(1, bare).frame;
  g.set_point(0, 0, Eigen::Vector3f(0, 0, 1e30f));
  g.update_validity();
  SensorNoiseMeter far;
  CHECK(far.add(g));
  CHECK(far.profile().bins.size() < 20);
  SensorNoiseMeter bad;
  bad.options.bin_m = 0;
  CHECK_THROWS_WITH(bad.add(f), Catch::Contains("bin_m"));
  bad.options = {};
  bad.options.min_plane_share = 2;
  CHECK_THROWS_WITH(bad.add(f), Catch::Contains("min_plane_share"));
}

TEST_CASE("sensor noise: mOSD's own Kinect keeps the defaults", "[noise][dataset]") {
  const auto dir = test::data_file("mOSD/learn");
  if (!dir) return;
  SensorNoiseMeter m;
  for (int k : {1, 10, 20, 30, 40}) REQUIRE(m.add(read_pcd_frame(*dir + "/learn" + std::to_string(k) + ".pcd").frame));
  const SensorSuggestion s = suggest_parameters(m.profile());
  // kReferenceNoiseRatio was measured on all 45 learn frames; five of them agree within 15 %.
  CHECK(s.noise_ratio > 0.85);
  CHECK(s.noise_ratio < 1.15);
  CHECK(s.angle_warnings.empty());
}

#ifdef GESTALT_CLI
TEST_CASE("cli: gestalt calibrate reports the noise and the suggestion", "[cli][noise]") {
  const auto dir = std::filesystem::temp_directory_path() / ("gestalt_cli_calibrate_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  REQUIRE(test::run_cli("synth --seed 5 --objects 0,0 --noise 2 --out \"" + dir.string() + "\"", dir).rc == 0);
  const auto json = dir / "c.json";
  const test::CliRun r = test::run_cli("calibrate \"" + (dir / "synth_5.pcd").string() + "\" --json \"" + json.string() + "\"", dir);
  REQUIRE(r.rc == 0);
  CHECK(r.out.find("suggested parameters") != std::string::npos);
  CHECK(r.out.find("NormalsClusterer::Params::dist_gain") != std::string::npos);
  const std::string j = test::slurp(json);
  CHECK(j.find("\"noise_ratio\"") != std::string::npos);
  CHECK(j.find("\"DepthAdaptiveNormals::Params::kappa\"") != std::string::npos);
  // A folder without frames, and a frame without a plane, are errors that say so.
  std::filesystem::create_directories(dir / "empty");
  const test::CliRun e = test::run_cli("calibrate \"" + (dir / "empty").string() + "\"", dir);
  CHECK(e.rc != 0);
  CHECK(e.err.find("no .pcd files") != std::string::npos);
  std::filesystem::remove_all(dir);
}
#endif
