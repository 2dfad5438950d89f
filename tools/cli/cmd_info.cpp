#include <algorithm>
#include <cstdio>
#include <limits>
#include <map>

#include "args.hpp"
#include "commands.hpp"
#include "frame_input.hpp"
#include "gestalt/io/pcd.hpp"

namespace gestalt::cli {
namespace {

int info_image_pair(const Args& a, const std::string& path) {
  const LabeledFrame lf = read_frame_input(a, path);
  const RgbdFrame& f = lf.frame;
  float zmin = std::numeric_limits<float>::infinity(), zmax = -zmin;
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u)
      if (f.valid(u, v)) zmin = std::min(zmin, f.point(u, v).z()), zmax = std::max(zmax, f.point(u, v).z());
  const double share = 100.0 * double(f.valid_count()) / double(std::max<std::size_t>(1, std::size_t(f.width()) * std::size_t(f.height())));
  std::printf("colour      %s\n", path.c_str());
  std::printf("depth       %s\n", a.get("depth").c_str());
  std::printf("size        %d x %d\n", f.width(), f.height());
  std::printf("intrinsics  fx=%.3f fy=%.3f cx=%.3f cy=%.3f\n", f.intrinsics.fx, f.intrinsics.fy, f.intrinsics.cx, f.intrinsics.cy);
  std::printf("valid       %zu points (%.1f %%)\n", f.valid_count(), share);
  if (f.valid_count() > 0) std::printf("depth range %.3f .. %.3f m\n", double(zmin), double(zmax));
  if (!lf.labels.empty()) {
    std::map<std::uint32_t, std::size_t> hist;
    for (std::size_t i = 0; i < lf.labels.size(); ++i) ++hist[lf.labels[i]];
    std::printf("labels     ");
    for (const auto& [l, n] : hist) std::printf(" %u:%zu", l, n);
    std::printf("\n");
  }
  return 0;
}

}  // namespace

int cmd_info(int argc, char** argv) {
  Args a("info",
         "Describe a PCD file: size, fields, encoding, valid points, label histogram, fitted intrinsics;\n"
         "or an image pair (a colour PNG with --depth): size, intrinsics, depth range, valid points.");
  a.positional("FILE", "a .pcd file, or a colour PNG with --depth");
  add_frame_input_options(a, true);
  if (!a.parse(argc, argv)) return 0;
  const std::string path = a.get("FILE");
  if (is_image_input(path)) return info_image_pair(a, path);
  const PcdCloud c = read_pcd(path);
  std::printf("file        %s\n", path.c_str());
  std::printf("size        %u x %u (%zu points, %s)\n", c.width, c.height, c.points(), c.organized() ? "organized" : "unorganized");
  std::printf("encoding    %s\n", to_string(c.encoding));
  std::printf("fields     ");
  for (const auto& f : c.fields)
    std::printf(" %s(%c%d%s)", f.name.c_str(), f.type, f.size, f.count > 1 ? ("x" + std::to_string(f.count)).c_str() : "");
  std::printf("\n");
  if (!c.find("x") || !c.find("y") || !c.find("z")) {
    std::printf("valid       (no x y z fields)\n");
    return 0;
  }
  const LabeledFrame lf = to_labeled_frame(c, {}, path);
  std::printf("valid       %zu points\n", lf.frame.valid_count());
  if (!c.organized())
    std::printf("organized   to %dx%d with fx=fy=%.1f cx=%.1f cy=%.1f\n", lf.frame.width(), lf.frame.height(), lf.frame.intrinsics.fx,
                lf.frame.intrinsics.cx, lf.frame.intrinsics.cy);
  if (c.organized()) {
    const auto fit = fit_intrinsics(lf.frame.width(), lf.frame.height(), [&](int u, int v) { return Eigen::Vector3f(lf.frame.point(u, v)); });
    if (fit)
      std::printf("intrinsics  fx=%.3f fy=%.3f cx=%.3f cy=%.3f (rms %.4f px over %zu points)\n", fit->intrinsics.fx, fit->intrinsics.fy,
                  fit->intrinsics.cx, fit->intrinsics.cy, fit->rms_px, fit->points);
    else
      std::printf("intrinsics  (cannot be fitted)\n");
  }
  if (const PcdField* fl = c.find("label")) {
    std::map<double, std::size_t> hist;
    for (std::size_t i = 0; i < c.points(); ++i) ++hist[c.value(i, *fl)];
    std::printf("labels     ");
    for (const auto& [l, n] : hist) std::printf(" %.0f:%zu", l, n);
    std::printf("\n");
  }
  return 0;
}

}  // namespace gestalt::cli
