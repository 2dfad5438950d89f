#include <cstdio>
#include <fstream>
#include <map>
#include <optional>

#include "args.hpp"
#include "commands.hpp"
#include "frame_input.hpp"
#include "gestalt/core/mosd.hpp"
#include "gestalt/eval/ground_truth.hpp"
#include "gestalt/eval/presegmentation.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/signal/normals.hpp"
#include "gestalt/signal/normals_clustering.hpp"
#include "gestalt/eval/objects.hpp"
#include "gestalt/primitive/mdl_surface_model.hpp"
#include "shape_options.hpp"
#include "eval_report.hpp"
#include "json.hpp"
#include "model.hpp"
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
  DepthAdaptiveNormals::Workspace normals_ws;  // buffers reused across frames, as the Segmenter does
  NormalsClusterer::Workspace clusterer_ws;
  PatchMap pm;
  PresegmentationCounts total;
  std::map<std::string, PresegmentationCounts> per_cat;
  StageTimes times;
  Progress progress(files.size());
  Json j;
  j.begin_object()
      .field("stage", "presegment")
      .key("params")
      .begin_object()
      .field("angle_offset", clusterer.params.angle_offset)
      .field("angle_gain", clusterer.params.angle_gain)
      .field("dist_offset", clusterer.params.dist_offset)
      .field("dist_gain", clusterer.params.dist_gain)
      .end_object();
  j.key("per_frame").begin_array();
  for (const auto& file : files) {
    const LabeledFrame lf = read_frame_input(a, file);
    if (lf.labels.empty()) throw IoError(file, "has no label field: presegmentation needs ground truth");
    times.time("normals", [&] { normals.compute(lf.frame, nm, normals_ws); });
    times.time("clustering", [&] { clusterer.cluster(lf.frame, nm, pm, clusterer_ws); });
    const auto c = score_presegmentation(pm, scored_labels(lf));
    total += c;
    per_cat[mosd_category(file)] += c;
    j.begin_object()
        .field("file", std::filesystem::path(file).filename().string())
        .field("fos", c.fos())
        .field("fus", c.fus())
        .field("patches", double(c.patches))
        .end_object();
    progress.step(std::filesystem::path(file).filename().string());
  }
  j.end_array();
  j.field("frames", double(total.frames)).field("fos", total.fos()).field("fus", total.fus()).field("patches_per_frame", total.patches_per_frame());
  j.key("per_category").begin_object();
  for (const auto& [cat, c] : per_cat)
    j.key(cat)
        .begin_object()
        .field("frames", double(c.frames))
        .field("fos", c.fos())
        .field("fus", c.fus())
        .field("patches_per_frame", c.patches_per_frame())
        .end_object();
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

inline int eval_surfaces(const Args& a) {
  DepthAdaptiveNormals normals;
  NormalsClusterer clusterer;
  MdlSurfaceModel mdl;
  MdlSurfaceModel::Workspace mdl_ws;
  const auto files = list_pcd_files(a.get("data"));
  if (files.empty()) throw IoError(a.get("data"), "contains no .pcd files");
  NormalMap nm;
  DepthAdaptiveNormals::Workspace normals_ws;  // buffers reused across frames, as the Segmenter does
  NormalsClusterer::Workspace clusterer_ws;
  PatchMap pm;
  SurfaceSet ss;
  PresegmentationCounts before, after;
  std::size_t bsplines = 0, surfaces = 0;
  StageTimes times;
  Progress progress(files.size());
  Json j;
  j.begin_object()
      .field("stage", "surfaces")
      .key("params")
      .begin_object()
      .field("kappa1", mdl.params.kappa1)
      .field("kappa2", mdl.params.kappa2)
      .field("normalizer", mdl.params.normalizer)
      .end_object();
  j.key("per_frame").begin_array();
  for (const auto& file : files) {
    const LabeledFrame lf = read_frame_input(a, file);
    if (lf.labels.empty()) throw IoError(file, "has no label field");
    times.time("normals", [&] { normals.compute(lf.frame, nm, normals_ws); });
    times.time("clustering", [&] { clusterer.cluster(lf.frame, nm, pm, clusterer_ws); });
    times.time("surfaces", [&] { mdl.fit(lf.frame, nm, pm, ss, mdl_ws); });
    const LabelImage truth = scored_labels(lf);
    const auto c0 = score_presegmentation(pm, truth);
    const auto c1 = score_presegmentation(ss.map, truth);
    before += c0;
    after += c1;
    std::size_t nb = 0;
    for (const auto& s : ss.surfaces) nb += s.kind == Surface::Kind::bspline;
    bsplines += nb;
    surfaces += ss.size();
    j.begin_object()
        .field("file", std::filesystem::path(file).filename().string())
        .field("patches", double(c0.patches))
        .field("surfaces", double(ss.size()))
        .field("bsplines", double(nb))
        .field("fos", c1.fos())
        .field("fus", c1.fus())
        .end_object();
    progress.step(std::filesystem::path(file).filename().string());
  }
  j.end_array();
  const double reduction = before.patches ? 1.0 - double(after.patches) / double(before.patches) : 0.0;
  j.field("frames", double(after.frames))
      .field("fos", after.fos())
      .field("fus", after.fus())
      .field("patches_per_frame", before.patches_per_frame())
      .field("surfaces_per_frame", after.patches_per_frame())
      .field("patch_reduction", reduction)
      .field("bspline_share", surfaces ? double(bsplines) / double(surfaces) : 0.0)
      .field("fos_presegment", before.fos())
      .field("fus_presegment", before.fus());
  j.key("ms_median").begin_object();
  for (const auto& s : times.stages()) j.field(s, times.median(s));
  j.end_object().end_object();
  std::printf("patches/frame %.1f -> surfaces/frame %.1f (%.2f %% fewer), B-spline share %.1f %%\n", before.patches_per_frame(),
              after.patches_per_frame(), 100 * reduction, surfaces ? 100.0 * double(bsplines) / double(surfaces) : 0.0);
  std::printf("F_os %.2f %% -> %.2f %%, F_us %.2f %% -> %.2f %%\n", 100 * before.fos(), 100 * after.fos(), 100 * before.fus(), 100 * after.fus());
  std::printf("median ms:");
  for (const auto& s : times.stages()) std::printf(" %s %.2f", s.c_str(), times.median(s));
  std::printf("\n");
  if (a.has("json")) write_text(a.get("json"), j.str());
  return 0;
}

inline int eval_objects(const Args& a) {
  DefaultSegmenter seg;
  load_model(seg, a.get("model"));
  apply_partition_options(a, seg);
  apply_no_assembly_flag(a, seg);
  const auto files = list_pcd_files(a.get("data"));
  if (files.empty()) throw IoError(a.get("data"), "contains no .pcd files");
  DefaultSegmenter::Workspace ws;
  ObjectScores total;
  double unscored = 0;  // object-labelled pixels without depth, left out of every figure
  std::map<std::string, ObjectScores> per_cat;
  StageTimes times;
  Progress progress(files.size());
  Json j;
  j.begin_object().field("stage", "objects").field("model", a.get("model"));
  partition_fields(j, seg.partitioner, seg.params.depth_step_same);
  j.field("assembly", seg.assembly.active());
  std::optional<ObjectsReport> report;
  if (a.get_int("report-frames") < 0) throw UsageError("--report-frames must be 0 (all) or more, got " + a.get("report-frames"));
  if (a.has("report")) report.emplace(a.get("report"), std::size_t(a.get_int("report-frames")));
  std::vector<ObjectMatch> matches;
  j.key("per_frame").begin_array();
  for (const auto& file : files) {
    const LabeledFrame lf = read_frame_input(a, file);
    if (lf.labels.empty()) throw IoError(file, "has no label field: evaluation needs ground truth");
    const ObjectHypotheses& r = seg.segment(lf.frame, ws);
    const auto& t = ws.timings;
    times.add_ms("normals", t.normals);
    times.add_ms("clustering", t.clustering);
    times.add_ms("surfaces", t.surfaces);
    times.add_ms("relations", t.relations);
    times.add_ms("classification", t.classification);
    times.add_ms("partition", t.partition);
    if (seg.assembly.active()) {
      const auto& at = ws.assembly.timings;
      times.add_ms("assembly", t.assembly);
      times.add_ms("assembly_candidates", at.candidates);
      times.add_ms("contour_grouping", at.grouping);
      times.add_ms("assembly_relations", at.relations);
      times.add_ms("assembly_svm", at.classification);
    }
    times.add_ms("total", t.total);
    const LabelImage truth = scored_labels(lf);
    const ObjectScores s = score_objects(r.labels, truth, 2, kMinScoredObjectPixels, &matches);
    if (report) report->add(file, s, matches, lf.frame, r.labels, truth, t.total);
    unscored += double(unscored_object_pixels(lf));
    total += s;
    per_cat[mosd_category(file)] += s;
    j.begin_object()
        .field("file", std::filesystem::path(file).filename().string())
        .field("category", mosd_category(file))
        .field("precision", s.precision())
        .field("recall", s.recall())
        .field("precision_with_spurious", s.precision_with_spurious())
        .field("overlap_f", s.overlap_f)
        .field("boundary_f", s.boundary_f)
        .field("objects_gt", s.objects)
        .field("objects_found", double(r.objects.size()))
        .field("spurious", s.spurious)
        .field("unscored_object_pixels", double(unscored_object_pixels(lf)))
        .field("ms_total", t.total)
        .end_object();
    progress.step(std::filesystem::path(file).filename().string());
  }
  j.end_array();
  auto put = [&](const ObjectScores& s) {
    j.field("frames", double(s.frames))
        .field("precision", s.precision())
        .field("recall", s.recall())
        .field("precision_with_spurious", s.precision_with_spurious())
        .field("spurious", s.spurious)
        .field("spurious_fragments", s.fragments)
        .field("predicted", s.predicted)
        .field("overlap_p", s.mean(s.overlap_p))
        .field("overlap_r", s.mean(s.overlap_r))
        .field("overlap_f", s.mean(s.overlap_f))
        .field("boundary_p", s.mean(s.boundary_p))
        .field("boundary_r", s.mean(s.boundary_r))
        .field("boundary_f", s.mean(s.boundary_f))
        .field("objects_f75", s.share_f75());
  };
  put(total);
  j.field("unscored_object_pixels", unscored).field("min_object_pixels", double(kMinScoredObjectPixels));
  j.key("per_category").begin_object();
  for (const auto& [cat, s] : per_cat) {
    j.key(cat).begin_object();
    put(s);
    j.end_object();
  }
  j.end_object();
  j.key("ms_median").begin_object();
  for (const auto& st : times.stages()) j.field(st, times.median(st));
  j.end_object().end_object();
  std::printf("%-10s %6s %7s %7s %8s %9s %9s %7s %9s\n", "category", "frames", "P %", "R %", "P+sp %", "overlapF", "boundF", "F>=.75", "spurious");
  auto row = [](const std::string& name, const ObjectScores& s) {
    std::printf("%-10s %6zu %7.2f %7.2f %8.2f %9.3f %9.3f %7.3f %9.0f\n", name.c_str(), s.frames, 100 * s.precision(), 100 * s.recall(),
                100 * s.precision_with_spurious(), s.mean(s.overlap_f), s.mean(s.boundary_f), s.share_f75(), s.spurious);
  };
  for (const auto& [cat, s] : per_cat) row(cat, s);
  row("all", total);
  std::printf("object pixels without depth, left out: %.0f\n", unscored);
  std::printf("median ms:");
  for (const auto& st : times.stages()) std::printf(" %s %.2f", st.c_str(), times.median(st));
  std::printf("\n");
  if (a.has("json")) write_text(a.get("json"), j.str());
  if (report) {
    const std::string title =
        "gestalt eval: " + std::to_string(total.frames) + " frames of " + a.get("data") + (seg.assembly.active() ? "" : " (--no-assembly)");
    std::printf("report: %s\n", report->write(title, total, per_cat, times).c_str());
  }
  return 0;
}

int cmd_eval(int argc, char** argv) {
  Args a("eval",
         "Evaluate a stage on a folder of labelled mOSD scenes; prints a table and writes JSON.\n"
         "Stages: presegment (normals + clustering: F_os, F_us, patches per frame);\n"
         "surfaces (MDL plane/B-spline selection and merging: patch reduction, F_os, F_us);\n"
         "objects (the whole segmenter: precision/recall of the seed's metric, overlap and boundary F);\n"
         "shapes (2D anytime grouping: detection rate and precision of cuboids, cylinders, cones, spheres\n"
         "against the time budget, IoU >= 0.5, class-aware for boxes/stacked (cuboid) and cylindric (cylinder);\n"
         "median 3D centroid and size error of lifted cuboids and cylinders).");
  a.option("stage", "NAME", "stage to evaluate: presegment, surfaces, objects or shapes", "objects")
      .option("model", "DIR", "model folder (stage objects)", default_model_dir())
      .option("data", "DIR", "folder of .pcd scenes with labels, one such file, or a colour PNG with --depth and --labels")
      .option("json", "FILE", "write the report as JSON")
      .option("report", "DIR",
              "stages objects and shapes: also write an HTML report to DIR/index.html (objects: tables, per-object scatter, overlays, timings; "
              "shapes: the budget curve, tables, shapes drawn over the frames)")
      .option("report-frames", "N", "frames the report's strip shows, worst first (0 = all)", "16")
      .option("angle-offset", "RAD", "override the clusterer's epsilon_c")
      .option("dist-offset", "M", "override the clusterer's omega_c")
      .option("budget-ms", "LIST", "stage shapes: ascending budgets in ms, polled from one anytime run", "50,100,150,200,300,500,1000")
      .option("steps", "N", "stage shapes: one poll after N grouping steps instead of the time budgets (reproducible; reported as budget 0)")
      .flag("roi-from-gt", "stage shapes: one run per object with attention on its ground-truth box")
      .option("synth", "N", "stage shapes: evaluate on N synthetic scenes (classes and boxes known exactly) instead of --data")
      .option("synth-first", "SEED",
              "stage shapes: the first synthetic scene's seed (seeds SEED..SEED+N-1; docs/protocol.md: 1-1000 to choose, 1001- to report)", "1")
      .option("categories", "LIST", "stage shapes: only these mOSD categories (e.g. boxes,stacked,cylindric)");
  add_shape_options(a, "stage shapes: ");
  add_partition_options(a, " (stage objects)");
  add_no_assembly_flag(a);
  add_frame_input_options(a, true);
  if (!a.parse(argc, argv)) return 0;
  const std::string stage = a.get("stage");
  if (stage == "shapes") {
    if (a.has("data") && is_image_input(a.get("data")))
      throw UsageError("--stage shapes reads labelled mOSD .pcd scenes (their categories name the shape classes), not an image pair");
    return eval_shapes(a);
  }
  if (!a.has("data")) throw UsageError("--data DIR is required");
  if (is_image_input(a.get("data")) && !a.has("labels"))
    throw UsageError("evaluating the image pair " + a.get("data") + " needs its ground truth: --labels LABELS.png");
  if (stage == "presegment") return eval_presegment(a);
  if (stage == "objects") return eval_objects(a);
  if (stage == "surfaces") return eval_surfaces(a);
  throw UsageError("unknown --stage '" + stage + "' (available: presegment, surfaces, objects, shapes)");
}

}  // namespace gestalt::cli
