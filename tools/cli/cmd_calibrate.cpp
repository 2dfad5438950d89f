// gestalt calibrate: a depth sensor's noise from frames of a flat surface, and the
// depth-dependent thresholds suggested for it (eval/sensor_noise.hpp, docs/parameters.md).
#include <cstdio>
#include <string>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "frame_input.hpp"
#include "json.hpp"
#include "gestalt/core/mosd.hpp"
#include "gestalt/core/text.hpp"
#include "gestalt/eval/sensor_noise.hpp"

namespace gestalt::cli {

int cmd_calibrate(int argc, char** argv) {
  Args a("calibrate",
         "Measure a depth sensor's noise on frames of a flat surface (a wall, a floor, a bare table;\n"
         "at several distances, or one surface seen obliquely, to cover the depths the robot works at)\n"
         "and suggest the depth-dependent thresholds for it, against the Kinect of mOSD the defaults\n"
         "were chosen on. Clutter on the surface is tolerated as long as the surface holds most points.");
  a.positional("INPUT", "a .pcd frame, a folder of them, or a colour PNG with --depth")
      .option("frames", "N", "use at most N frames of a folder (0 = all)", "0")
      .option("bin", "M", "width of a depth range (metres)", "0.25")
      .option("min-points", "N", "depth ranges with fewer surface points are not reported", "500")
      .option("json", "FILE", "also write the measurements and suggestions as JSON");
  add_frame_input_options(a);
  if (!a.parse(argc, argv)) return 0;
  const std::string input = a.get("INPUT");
  SensorNoiseMeter::Options o;
  o.bin_m = a.get_double("bin");
  if (!(o.bin_m > 0 && o.bin_m <= 10)) throw UsageError("--bin must be in (0, 10] metres");
  const long min_points = a.get_int("min-points"), frames = a.get_int("frames");
  if (min_points < 1) throw UsageError("--min-points must be >= 1");
  if (frames < 0) throw UsageError("--frames must be >= 0");
  o.min_points = std::size_t(min_points);
  SensorNoiseMeter meter(o);
  std::vector<std::string> paths;
  if (is_image_input(input)) {
    paths.push_back(input);
  } else {
    paths = list_pcd_files(input);
    if (paths.empty()) throw IoError(input, "contains no .pcd files");
    if (frames > 0 && std::size_t(frames) < paths.size()) paths.resize(std::size_t(frames));
  }
  std::size_t without = 0;
  for (const auto& p : paths)
    if (!meter.add(read_frame_input(a, p).frame)) {
      std::fprintf(stderr, "%s: no plane holds %.0f %% of the valid points; frame left out\n", p.c_str(), 100 * o.min_plane_share);
      ++without;
    }
  const SensorNoiseProfile prof = meter.profile();
  if (prof.bins.empty())
    throw UsageError("no depth range has " + std::to_string(o.min_points) + " points on a plane (" + std::to_string(without) + " of " +
                     std::to_string(paths.size()) + " frames without a plane): give frames of a flat surface");
  const SensorSuggestion s = suggest_parameters(prof);
  std::printf("%zu frames, %zu with a plane; fx %.1f px\n\n", prof.frames, prof.planes, prof.fx);
  std::printf("  depth (m)   points   sigma (mm)  kinect model (mm)  ratio   normal p50 / p95 (deg)\n");
  for (const auto& b : prof.bins)
    std::printf("  %4.2f-%4.2f %9zu %10.2f %14.2f %12.2f   %6.1f / %5.1f\n", b.z_lo, b.z_hi, b.points, 1e3 * b.sigma, 1e3 * b.kinect_sigma,
                b.sigma / b.kinect_sigma, b.normal_p50 * 57.29578, b.normal_p95 * 57.29578);
  std::printf("\nnoise ratio rho %.3f against the Kinect model; mOSD's Kinect measures %.3f: this sensor is %.2f x as noisy\n", s.measured_ratio,
              kReferenceNoiseRatio, s.noise_ratio);
  std::printf("fx ratio %.3f (fx / 525)\n", s.fx_ratio);
  std::printf("normals' 95th-percentile deviation %.1f deg, %.2f x mOSD's (reported, not applied: docs/parameters.md)\n\n",
              prof.normal_p95() * 57.29578, s.angle_ratio);
  std::printf("suggested parameters:\n");
  for (const auto& v : s.values) std::printf("  %-48s %9.5g -> %9.5g   %s\n", v.field, v.current, v.suggested, v.why);
  for (double z : s.angle_warnings)
    std::printf(
        "warning: at %.2f m the 95th-percentile normal deviation reaches the clustering's angle threshold: raise "
        "NormalsClusterer::Params::angle_offset\n",
        z);
  if (a.has("json")) {
    Json j;
    j.begin_object().field("frames", double(prof.frames)).field("planes", double(prof.planes)).field("fx", prof.fx);
    j.key("bins").begin_array();
    for (const auto& b : prof.bins)
      j.begin_object()
          .field("z_lo", b.z_lo)
          .field("z_hi", b.z_hi)
          .field("z_median", b.z_median)
          .field("points", double(b.points))
          .field("sigma_m", b.sigma)
          .field("kinect_sigma_m", b.kinect_sigma)
          .field("normal_p50_rad", b.normal_p50)
          .field("normal_p95_rad", b.normal_p95)
          .end_object();
    j.end_array();
    j.field("measured_ratio", s.measured_ratio).field("reference_ratio", kReferenceNoiseRatio).field("noise_ratio", s.noise_ratio);
    j.field("fx_ratio", s.fx_ratio).field("angle_ratio", s.angle_ratio).key("suggested").begin_object();
    for (const auto& v : s.values) j.key(v.field).begin_object().field("current", v.current).field("suggested", v.suggested).end_object();
    j.end_object().key("angle_warnings_m").begin_array();
    for (double z : s.angle_warnings) j.value(z);
    j.end_array().end_object();
    detail::write_text_file(a.get("json"), j.str() + "\n");
  }
  return 0;
}

}  // namespace gestalt::cli
