#include <cstdio>
#include <filesystem>
#include <map>

#include "args.hpp"
#include "commands.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/io/png.hpp"
#include "gestalt/synth/scene.hpp"

namespace gestalt::cli {

int cmd_synth(int argc, char** argv) {
  Args a("synth",
         "Render a synthetic table-top RGB-D scene (Kinect-like noise, mOSD ground-truth labels).\n"
         "Writes DIR/synth_<seed>.pcd (x y z rgba label) and PNG previews of colour and labels.");
  a.option("seed", "N", "scene seed", "0")
      .option("count", "N", "number of consecutive seeds to render", "1")
      .option("out", "DIR", "output folder (created)", ".")
      .option("objects", "MIN,MAX", "objects per scene", "2,4")
      .option("noise", "X", "noise scale (0 = noiseless)", "1")
      .option("cup-share", "X", "probability that an object is a cup (open-topped hollow cylinder)", "0")
      .option("bowl-share", "X", "probability that an object is a bowl (lower half of a hollow sphere)", "0")
      .option("occluder-share", "X", "probability that a scene has a thin pole in front of an object, cutting it in two", "0")
      .option("encoding", "E", "PCD encoding: ascii, binary, binary_compressed", "binary_compressed");
  if (!a.parse(argc, argv)) return 0;
  SynthParams p;
  const long seed0 = a.get_int("seed"), count = a.get_int("count");
  if (seed0 < 0) throw UsageError("--seed must be >= 0");
  if (count < 1 || count > 10000) throw UsageError("--count must be in [1, 10000]");
  {
    const std::string s = a.get("objects");
    int lo = 0, hi = 0;
    if (std::sscanf(s.c_str(), "%d,%d", &lo, &hi) != 2 || lo < 0 || hi < lo || hi > 12)
      throw UsageError("--objects expects MIN,MAX with 0 <= MIN <= MAX <= 12, got '" + s + "'");
    p.min_objects = lo;
    p.max_objects = hi;
  }
  p.cup_share = a.get_double("cup-share");
  if (!(p.cup_share >= 0 && p.cup_share <= 1)) throw UsageError("--cup-share must be in [0, 1]");
  p.bowl_share = a.get_double("bowl-share");
  if (!(p.bowl_share >= 0 && p.bowl_share <= 1)) throw UsageError("--bowl-share must be in [0, 1]");
  p.occluder_share = a.get_double("occluder-share");
  if (!(p.occluder_share >= 0 && p.occluder_share <= 1)) throw UsageError("--occluder-share must be in [0, 1]");
  p.noise_scale = a.get_double("noise");
  if (p.noise_scale < 0) throw UsageError("--noise must be >= 0");
  const std::string enc_s = a.get("encoding");
  PcdEncoding enc;
  if (enc_s == "ascii")
    enc = PcdEncoding::ascii;
  else if (enc_s == "binary")
    enc = PcdEncoding::binary;
  else if (enc_s == "binary_compressed")
    enc = PcdEncoding::binary_compressed;
  else
    throw UsageError("--encoding must be ascii, binary or binary_compressed, got '" + enc_s + "'");
  const std::string dir = a.get("out");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir, "cannot create output folder: " + ec.message());
  for (long k = 0; k < count; ++k) {
    const std::uint64_t seed = std::uint64_t(seed0 + k);
    const LabeledFrame lf = synth_frame(seed, p);
    const std::string base = dir + "/synth_" + std::to_string(seed);
    write_pcd(base + ".pcd", to_pcd_cloud(lf.frame, &lf.labels), enc);
    write_png_rgb(base + "_color.png", color_image(lf.frame));
    write_png_rgb(base + "_labels.png", label_overlay(lf.frame, lf.labels, 0.7));
    std::map<std::uint32_t, std::size_t> hist;
    for (auto l : lf.labels.storage()) ++hist[l];
    std::printf("%s.pcd  %dx%d, %zu valid, labels", base.c_str(), lf.frame.width(), lf.frame.height(), lf.frame.valid_count());
    for (const auto& [l, n] : hist) std::printf(" %u:%zu", l, n);
    std::printf("\n");
  }
  return 0;
}

}  // namespace gestalt::cli
