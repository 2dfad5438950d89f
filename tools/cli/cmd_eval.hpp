#pragma once
#include <cstdio>
#include <fstream>
#include <map>

#include "args.hpp"
#include "gestalt/eval/mosd.hpp"
#include "gestalt/eval/presegmentation.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/signal/normals.hpp"
#include "gestalt/signal/normals_clustering.hpp"
#include "json.hpp"
#include "progress.hpp"
#include "timing.hpp"

namespace gestalt::cli {

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  if (!f) throw IoError(path, "cannot open for writing");
  f << text << '\n';
  if (!f) throw IoError(path, "write failed");
}

inline int eval_presegment(const Args& a) {
  DepthAdaptiveNormals normals;
  NormalsClusterer clusterer;
  if (a.has("angle-offset")) clusterer.params.angle_offset = a.get_double("angle-offset");
  if (a.has("dist-offset")) clusterer.params.dist_offset = a.get_double("dist-offset");
  clusterer.validate();
  const auto files = list_pcd_files(a.get("data"));
  if (files.empty()) throw IoError(a.get("data"), "contains no .pcd files");
  NormalMap nm;
  PatchMap pm;
  PresegmentationCounts total;
  std::map<std::string, PresegmentationCounts> per_cat;
  StageTimes times;
  Progress progress(files.size());
  Json j;
  j.begin_object().field("stage", "presegment").key("params").begin_object()
      .field("angle_offset", clusterer.params.angle_offset).field("angle_gain", clusterer.params.angle_gain)
      .field("dist_offset", clusterer.params.dist_offset).field("dist_gain", clusterer.params.dist_gain).end_object();
  j.key("per_frame").begin_array();
  for (const auto& file : files) {
    const LabeledFrame lf = read_pcd_frame(file);
    if (lf.labels.empty()) throw IoError(file, "has no label field: presegmentation needs ground truth");
    times.time("normals", [&] { normals.compute(lf.frame, nm); });
    times.time("clustering", [&] { clusterer.cluster(lf.frame, nm, pm); });
    const auto c = score_presegmentation(pm, lf.labels);
    total += c;
    per_cat[mosd_category(file)] += c;
    j.begin_object().field("file", std::filesystem::path(file).filename().string()).field("fos", c.fos()).field("fus", c.fus())
        .field("patches", double(c.patches)).end_object();
    progress.step(std::filesystem::path(file).filename().string());
  }
  j.end_array();
  j.field("frames", double(total.frames)).field("fos", total.fos()).field("fus", total.fus())
      .field("patches_per_frame", total.patches_per_frame());
  j.key("per_category").begin_object();
  for (const auto& [cat, c] : per_cat)
    j.key(cat).begin_object().field("frames", double(c.frames)).field("fos", c.fos()).field("fus", c.fus())
        .field("patches_per_frame", c.patches_per_frame()).end_object();
  j.end_object();
  j.key("ms_median").begin_object();
  for (const auto& s : times.stages()) j.field(s, times.median(s));
  j.end_object().end_object();
  std::printf("%-12s %7s %8s %8s %10s\n", "category", "frames", "F_os %", "F_us %", "patches");
  for (const auto& [cat, c] : per_cat)
    std::printf("%-12s %7zu %8.2f %8.2f %10.1f\n", cat.c_str(), c.frames, 100 * c.fos(), 100 * c.fus(), c.patches_per_frame());
  std::printf("%-12s %7zu %8.2f %8.2f %10.1f\n", "all", total.frames, 100 * total.fos(), 100 * total.fus(), total.patches_per_frame());
  std::printf("median ms:");
  for (const auto& s : times.stages()) std::printf(" %s %.2f", s.c_str(), times.median(s));
  std::printf("\n");
  if (a.has("json")) write_text(a.get("json"), j.str());
  return 0;
}

inline int cmd_eval(int argc, char** argv) {
  Args a("eval", "Evaluate a stage on a folder of labelled mOSD scenes; prints a table and writes JSON.\n"
                 "Stages: presegment (normals + clustering: F_os, F_us, patches per frame).");
  a.option("stage", "NAME", "stage to evaluate", "presegment")
      .option("data", "DIR", "folder of .pcd scenes with labels (or one file)")
      .option("json", "FILE", "write the report as JSON")
      .option("angle-offset", "RAD", "override the clusterer's epsilon_c")
      .option("dist-offset", "M", "override the clusterer's omega_c");
  if (!a.parse(argc, argv)) return 0;
  if (!a.has("data")) throw UsageError("--data DIR is required");
  const std::string stage = a.get("stage");
  if (stage == "presegment") return eval_presegment(a);
  throw UsageError("unknown --stage '" + stage + "' (available: presegment)");
}

}  // namespace gestalt::cli
