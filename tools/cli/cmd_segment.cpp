#include <cstdio>
#include <filesystem>

#include "args.hpp"
#include "frame_input.hpp"
#include "commands.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/io/overlay.hpp"
#include "gestalt/io/ply.hpp"
#include "gestalt/io/png.hpp"
#include "gestalt/synth/scene.hpp"
#include "json.hpp"
#include "model.hpp"

namespace gestalt::cli {

inline void write_objects_json(const std::string& path, const std::string& source, const ObjectHypotheses& r, const StageTimings& t) {
  Json j;
  j.begin_object().field("source", source).field("objects_found", double(r.objects.size()));
  j.key("support").begin_object().field("found", r.has_support).field("pixels", double(r.support_pixels));
  j.key("plane").begin_array();
  for (int k = 0; k < 4; ++k) j.value(double(r.support_plane[k]));
  j.end_array();
  j.key("planes").begin_array();  // the support plane, then further supports at other heights
  for (const auto& pl : r.support_planes) {
    j.begin_array();
    for (int k = 0; k < 4; ++k) j.value(double(pl[k]));
    j.end_array();
  }
  j.end_array().end_object();
  j.key("objects").begin_array();
  for (std::size_t o = 0; o < r.objects.size(); ++o) {
    const auto& ob = r.objects[o];
    j.begin_object().field("label", double(o + 1)).field("pixels", double(ob.pixels));
    j.key("centroid_m").begin_array().value(double(ob.centroid.x())).value(double(ob.centroid.y())).value(double(ob.centroid.z())).end_array();
    j.key("box").begin_object();
    j.key("center_m").begin_array().value(double(ob.box.center.x())).value(double(ob.box.center.y())).value(double(ob.box.center.z())).end_array();
    j.key("half_extents_m").begin_array();
    for (int k = 0; k < 3; ++k) j.value(double(ob.box.half_extents[k]));
    j.end_array().key("axes").begin_array();
    for (int c = 0; c < 3; ++c) {
      j.begin_array();
      for (int k = 0; k < 3; ++k) j.value(double(ob.box.axes(k, c)));
      j.end_array();
    }
    j.end_array().end_object();
    j.key("surfaces").begin_array();
    for (int s : ob.surfaces) {
      const auto& S = r.surfaces.surfaces[std::size_t(s)];
      j.begin_object()
          .field("model", S.kind == Surface::Kind::plane ? "plane" : "bspline")
          .field("pixels", double(r.surfaces.map.patches[std::size_t(s)].count))
          .field("rms_m", double(S.rms));
      j.key("plane").begin_array();
      for (int k = 0; k < 4; ++k) j.value(double(S.plane[k]));
      j.end_array().end_object();
    }
    j.end_array().end_object();
  }
  j.end_array();
  j.key("ms")
      .begin_object()
      .field("normals", t.normals)
      .field("clustering", t.clustering)
      .field("surfaces", t.surfaces)
      .field("relations", t.relations)
      .field("classification", t.classification)
      .field("partition", t.partition)
      .field("assembly", t.assembly)
      .field("total", t.total)
      .end_object();
  j.end_object();
  detail::write_text_file(path, j.str() + "\n");
}

int cmd_segment(int argc, char** argv) {
  Args a("segment",
         "Segment an RGB-D frame into object hypotheses (the embedded synthetic scene when FILE is omitted).\n"
         "Writes DIR/<name>_labels.png (16-bit object labels), DIR/<name>_overlay.png (each object's outline and label\n"
         "number over the colour image), DIR/<name>_objects.json and\n"
         "DIR/<name>_labels.ply (the points with a return, coloured by object, with their label).");
  a.positional("FILE", "a .pcd file (organized, or unorganized with Kinect intrinsics), or a colour PNG with --depth", false)
      .option("model", "DIR", "model folder written by gestalt train", default_model_dir())
      .option("out", "DIR", "output folder (created)", ".")
      .option("seed", "N", "synthetic scene seed when FILE is omitted", "1");
  add_frame_input_options(a);
  add_no_assembly_flag(a);
  if (!a.parse(argc, argv)) return 0;
  DefaultSegmenter seg;
  load_model(seg, a.get("model"));
  apply_no_assembly_flag(a, seg);
  LabeledFrame lf;
  std::string name;
  if (a.has("FILE")) {
    lf = read_frame_input(a, a.get("FILE"));
    name = std::filesystem::path(a.get("FILE")).stem().string();
  } else {
    const long seed = a.get_int("seed");
    if (seed < 0) throw UsageError("--seed must be >= 0");
    lf = synth_frame(std::uint64_t(seed));
    name = "synth_" + std::to_string(seed);
  }
  DefaultSegmenter::Workspace ws;
  const ObjectHypotheses& r = seg.segment(lf.frame, ws);
  const std::string dir = a.get("out");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir, "cannot create output folder: " + ec.message());
  Image<std::uint16_t> lab16(r.labels.width(), r.labels.height());
  for (std::size_t i = 0; i < lab16.size(); ++i) lab16[i] = std::uint16_t(std::min<std::uint32_t>(r.labels[i], 65535));
  write_png_gray16(dir + "/" + name + "_labels.png", lab16);
  write_png_rgb(dir + "/" + name + "_overlay.png", object_overlay(lf.frame, r.labels, 0.6));
  write_labeled_ply(dir + "/" + name + "_labels.ply", lf.frame, r.labels);
  write_objects_json(dir + "/" + name + "_objects.json", a.has("FILE") ? a.get("FILE") : name, r, ws.timings);
  std::printf("%s: %zu objects, support plane %s, %zu surfaces, %.1f ms\n", name.c_str(), r.objects.size(), r.has_support ? "found" : "not found",
              r.surfaces.size(), ws.timings.total);
  for (std::size_t o = 0; o < r.objects.size(); ++o)
    std::printf("  object %zu: %zu px, %zu surfaces, centroid (%.3f, %.3f, %.3f) m, box %.3f x %.3f x %.3f m\n", o + 1, r.objects[o].pixels,
                r.objects[o].surfaces.size(), r.objects[o].centroid.x(), r.objects[o].centroid.y(), r.objects[o].centroid.z(),
                2 * r.objects[o].box.half_extents.x(), 2 * r.objects[o].box.half_extents.y(), 2 * r.objects[o].box.half_extents.z());
  return 0;
}

}  // namespace gestalt::cli
