// The CLI on image pairs (colour PNG + 16-bit depth PNG + camera): a real TUM frame segments and is
// described; a synthetic scene written as a pair evaluates as its .pcd does; missing pieces are
// usage errors that name the option.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>

#include "gestalt/io/pcd.hpp"
#include "gestalt/io/png.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

namespace {
namespace fs = std::filesystem;

using gestalt::test::CliRun;
using gestalt::test::run_cli;
using gestalt::test::slurp;
fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string q(const fs::path& p) { return "\"" + p.string() + "\""; }

/// The first number after `"key":` in a JSON text (-1 when there is none).
double json_number(const std::string& json, const std::string& key) {
  const std::string k = "\"" + key + "\":";
  const auto at = json.find(k);
  if (at == std::string::npos) return -1;
  return std::strtod(json.c_str() + at + k.size(), nullptr);  // strtod skips the blank after ':'
}
}  // namespace

TEST_CASE("cli: a TUM colour + depth pair segments and is described", "[cli][opencv][image-pair]") {
  const auto color = gestalt::test::data_file("tum-sample/TUM_color.png");
  const auto depth = gestalt::test::data_file("tum-sample/TUM_depth.png");
  if (!color || !depth) {
    WARN("tum-sample not found under the data folder; skipped");
    return;
  }
  const fs::path dir = fresh_dir("gestalt_cli_image_pair_tum");
  {
    std::ofstream cam(dir / "tum.json");
    cam << R"({"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480, "depth_scale": 5000})"
        << "\n";
  }
  const std::string pair = q(*color) + " --depth " + q(*depth) + " --camera " + q(dir / "tum.json");
  const CliRun info = run_cli("info " + pair, dir);
  INFO(info.err);
  REQUIRE(info.rc == 0);
  CHECK(info.out.find("size        640 x 480") != std::string::npos);
  // SOURCE.md: about 19 % of the depth image is missing; values 7320..46655 at 1/5000 m.
  CHECK(info.out.find("depth range 1.464 .. 9.331 m") != std::string::npos);
  CHECK(info.out.find("valid       248250 points (80.8 %)") != std::string::npos);

  const CliRun seg = run_cli("segment " + pair + " --out " + q(dir / "out"), dir);
  INFO(seg.err);
  REQUIRE(seg.rc == 0);
  CHECK(fs::file_size(dir / "out" / "TUM_color_labels.png") > 0);
  CHECK(slurp(dir / "out" / "TUM_color_labels.ply").rfind("ply\nformat binary_little_endian 1.0\n", 0) == 0);
  const std::string objects = slurp(dir / "out" / "TUM_color_objects.json");
  CHECK(objects.find("\"objects\"") != std::string::npos);

  // The flags say the same as the file, and override it.
  const CliRun flags = run_cli("info " + q(*color) + " --depth " + q(*depth) + " --fx 525 --fy 525 --cx 319.5 --cy 239.5 --depth-scale 5000", dir);
  REQUIRE(flags.rc == 0);
  CHECK(flags.out == info.out);
  const CliRun half = run_cli("info " + pair + " --depth-scale 10000", dir);
  REQUIRE(half.rc == 0);
  CHECK(half.out.find("depth range 0.732 .. 4.666 m") != std::string::npos);

  SECTION("what is missing is named") {
    CliRun r = run_cli("segment " + q(*color) + " --out " + q(dir / "x"), dir);
    CHECK(r.rc == 2);
    CHECK(r.err.find("--depth DEPTH.png") != std::string::npos);
    r = run_cli("segment " + q(*color) + " --depth " + q(*depth) + " --out " + q(dir / "x"), dir);
    CHECK(r.rc == 2);
    CHECK(r.err.find("--camera FILE, or all of --fx --fy --cx --cy") != std::string::npos);
    r = run_cli("segment " + q(*color) + " --depth " + q(*depth) + " --fx 525 --fy 525 --cx 319.5 --cy 239.5 --out " + q(dir / "x"), dir);
    CHECK(r.rc == 2);
    CHECK(r.err.find("--depth-scale N") != std::string::npos);
    {
      std::ofstream cam(dir / "wrong_size.json");
      cam << R"({"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "width": 1280, "height": 720, "depth_scale": 5000})";
    }
    r = run_cli("segment " + q(*color) + " --depth " + q(*depth) + " --camera " + q(dir / "wrong_size.json"), dir);
    CHECK(r.rc != 0);
    CHECK(r.err.find("the camera file states 1280x720") != std::string::npos);
    r = run_cli("eval --data " + q(*color) + " --depth " + q(*depth) + " --camera " + q(dir / "tum.json"), dir);
    CHECK(r.rc == 2);
    CHECK(r.err.find("--labels LABELS.png") != std::string::npos);
  }
}

TEST_CASE("cli: a scene written as an image pair evaluates as its .pcd does", "[cli][opencv][image-pair]") {
  using namespace gestalt;
  const fs::path dir = fresh_dir("gestalt_cli_image_pair_synth");
  const LabeledFrame lf = synth_frame(4);
  const int W = lf.frame.width(), H = lf.frame.height();
  // 0.1 mm depth steps: the pair holds the scene to well below the sensor noise the scene has.
  const double scale = 10000;
  Image<std::uint16_t> depth(W, H), labels(W, H);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      depth(u, v) = lf.frame.valid(u, v) ? std::uint16_t(std::lround(lf.frame.point(u, v).z() * scale)) : 0;
      labels(u, v) = std::uint16_t(lf.labels(u, v));
    }
  write_png_rgb((dir / "c.png").string(), color_image(lf.frame));
  write_png_gray16((dir / "d.png").string(), depth);
  write_png_gray16((dir / "l.png").string(), labels);
  write_pcd((dir / "s.pcd").string(), to_pcd_cloud(lf.frame, &lf.labels), PcdEncoding::binary);
  const auto& K = lf.frame.intrinsics;
  char cam[256];
  std::snprintf(cam, sizeof cam, " --fx %.17g --fy %.17g --cx %.17g --cy %.17g --depth-scale %g", K.fx, K.fy, K.cx, K.cy, scale);

  const CliRun a = run_cli("eval --data " + q(dir / "s.pcd") + " --json " + q(dir / "pcd.json"), dir);
  INFO(a.err);
  REQUIRE(a.rc == 0);
  const CliRun b = run_cli(
      "eval --data " + q(dir / "c.png") + " --depth " + q(dir / "d.png") + " --labels " + q(dir / "l.png") + cam + " --json " + q(dir / "pair.json"),
      dir);
  INFO(b.err);
  REQUIRE(b.rc == 0);
  const std::string ja = slurp(dir / "pcd.json"), jb = slurp(dir / "pair.json");
  for (const char* key : {"precision", "recall"}) {
    INFO(key);
    const double pa = json_number(ja, key), pb = json_number(jb, key);
    REQUIRE(pa > 0.5);
    CHECK(std::abs(pa - pb) < 0.01);
  }
}
