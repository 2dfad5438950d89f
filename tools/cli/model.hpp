#pragma once
// The default segmenter of the CLI, its model folder (pipeline/model_folder.hpp) and partition options.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "args.hpp"
#include "json.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"

namespace gestalt::cli {

/// The library's default stages, with the partitioner chosen at run time (--partitioner).
using DefaultSegmenter = Segmenter<NormalsClusterer, PlaneSurfaceModel, StructuralRelations, SvmClassifier, RuntimePartitioner>;

inline void save_model(const DefaultSegmenter& seg, const std::string& dir) { save_model_folder(seg, dir); }
inline void load_model(DefaultSegmenter& seg, const std::string& dir) { load_model_folder(seg, dir); }

inline const char* size_measure_name(const FelzenszwalbPartitioner& p) {
  return p.params.size == FelzenszwalbPartitioner::SizeMeasure::pixels ? "pixels" : "patches";
}

inline const char* partitioner_name(const RuntimePartitioner& p) {
  switch (p.params.kind) {
    case RuntimePartitioner::Kind::greedy_contraction: return "greedy";
    case RuntimePartitioner::Kind::felzenszwalb: return "fh";
    case RuntimePartitioner::Kind::threshold: return "threshold";
  }
  return "?";
}

/// One line for reports, e.g. "greedy contraction, p0 = 0.85, fragments < 1000 px absorbed".
/// step: the Segmenter's depth_step_same (0: depth steps left out; < 0: estimated per fold).
inline std::string partition_description(const RuntimePartitioner& p, double step) {
  char buf[200];
  switch (p.params.kind) {
    case RuntimePartitioner::Kind::greedy_contraction: {
      const auto& g = p.greedy_contraction.params;
      char weight[64] = "";
      if (g.border_exponent != 0) std::snprintf(weight, sizeof weight, ", evidence x (3D border px)^%g", g.border_exponent);
      if (g.min_pixels > 0)
        std::snprintf(buf, sizeof buf, "greedy contraction, p0 = %g%s, fragments < %g px absorbed", g.prior, weight, g.min_pixels);
      else
        std::snprintf(buf, sizeof buf, "greedy contraction, p0 = %g%s, no fragment absorption", g.prior, weight);
      if (step > 0) std::snprintf(buf + std::strlen(buf), sizeof buf - std::strlen(buf), ", depth steps P = %.3g", step);
      if (step < 0) std::snprintf(buf + std::strlen(buf), sizeof buf - std::strlen(buf), ", depth steps P from each fold's training data");
      break;
    }
    case RuntimePartitioner::Kind::felzenszwalb:
      std::snprintf(buf, sizeof buf, "Felzenszwalb-Huttenlocher, k = %g over %s", p.felzenszwalb.params.k, size_measure_name(p.felzenszwalb));
      break;
    case RuntimePartitioner::Kind::threshold:
      std::snprintf(buf, sizeof buf, "connected components of edges with w < %g", p.threshold.params.threshold);
      break;
  }
  return buf;
}

/// The partition options shared by eval and train, for Args::option.
inline void add_partition_options(Args& a, const char* where) {
  const std::string w = where;
  a.option("partitioner", "NAME",
           "global decision" + w + ": greedy (correlation clustering by greedy contraction), fh (Felzenszwalb-Huttenlocher) or threshold", "greedy")
      .option("prior", "P", "greedy: P(same) at which an edge is neutral (default 0.85)")
      .option("min-pixels", "N", "greedy: components below N pixels join their best neighbour (default 1000)")
      .option("border-exponent", "E", "greedy: each edge's log-odds count (3D border length in px)^E times, E in [0, 2] (default 0: once)")
      .option("depth-step-p", "P",
              "2D neighbours without a 3D border enter the partition as edges of P(same) = P, in [0, 1) (default: the model folder's, else 0.2133; "
              "0: left out)")
      .option("partition-k", "K", "fh: k in tau = k/|C| (default 1000 with pixels)")
      .option("size-measure", "M", "fh: |C| in tau = k/|C|: patches or pixels (default pixels)");
}

/// Applies --partitioner and its parameters, where given, to the segmenter's partition.
inline void apply_partition_options(const Args& a, DefaultSegmenter& seg) {
  auto& p = seg.partitioner;
  const std::string kind = a.get("partitioner");
  if (kind == "greedy") p.params.kind = RuntimePartitioner::Kind::greedy_contraction;
  else if (kind == "fh") p.params.kind = RuntimePartitioner::Kind::felzenszwalb;
  else if (kind == "threshold") p.params.kind = RuntimePartitioner::Kind::threshold;
  else throw UsageError("--partitioner must be greedy, fh or threshold");
  if (a.has("prior")) {
    p.greedy_contraction.params.prior = a.get_double("prior");
    if (!(p.greedy_contraction.params.prior > 0 && p.greedy_contraction.params.prior < 1)) throw UsageError("--prior must be in (0, 1)");
  }
  if (a.has("min-pixels")) {
    p.greedy_contraction.params.min_pixels = a.get_double("min-pixels");
    if (!(p.greedy_contraction.params.min_pixels >= 0)) throw UsageError("--min-pixels must be >= 0");
  }
  if (a.has("border-exponent")) {
    p.greedy_contraction.params.border_exponent = a.get_double("border-exponent");
    if (!(p.greedy_contraction.params.border_exponent >= 0 && p.greedy_contraction.params.border_exponent <= 2))
      throw UsageError("--border-exponent must be in [0, 2]");
  }
  if (a.has("depth-step-p")) {
    seg.params.depth_step_same = a.get_double("depth-step-p");
    if (!(seg.params.depth_step_same >= 0 && seg.params.depth_step_same < 1)) throw UsageError("--depth-step-p must be in [0, 1)");
  }
  if (a.has("partition-k")) {
    p.felzenszwalb.params.k = a.get_double("partition-k");
    if (!(p.felzenszwalb.params.k >= 0)) throw UsageError("--partition-k must be >= 0");
  }
  if (a.has("size-measure")) {
    const std::string m = a.get("size-measure");
    if (m == "pixels") p.felzenszwalb.params.size = FelzenszwalbPartitioner::SizeMeasure::pixels;
    else if (m == "patches") p.felzenszwalb.params.size = FelzenszwalbPartitioner::SizeMeasure::patches;
    else throw UsageError("--size-measure must be patches or pixels");
  }
}

/// --no-assembly (segment, eval, train): the assembly level off at run time. A model folder
/// without an assembly model turns it off too (pipeline/model_folder.hpp).
inline void add_no_assembly_flag(Args& a) {
  a.flag("no-assembly", "run without the assembly level (structural only, SVM_st); also off when the model folder has no assembly model");
}
inline void apply_no_assembly_flag(const Args& a, DefaultSegmenter& seg) {
  if (a.has("no-assembly")) seg.assembly.params.enabled = false;
}

/// gestalt train's assembly options (a.has("assembly-C") etc. are declared there): the level's
/// classifier weighs its classes (few candidate pairs lie on one object) and its parameters.
inline void apply_assembly_options(const Args& a, DefaultSegmenter& seg) {
  auto& A = seg.assembly;
  A.params.enabled = !a.has("no-assembly");
  A.classifier.params.balance_classes = true;
  A.classifier.params.svm.C = a.get_double("assembly-C");
  A.classifier.params.svm.gamma = a.get_double("assembly-gamma");
  if (!(A.classifier.params.svm.C > 0)) throw UsageError("--assembly-C must be > 0");
  if (!(A.classifier.params.svm.gamma >= 0)) throw UsageError("--assembly-gamma must be >= 0");
  A.params.neutral_p = a.get_double("assembly-neutral-p");
  if (!(A.params.neutral_p > 0 && A.params.neutral_p < 1)) throw UsageError("--assembly-neutral-p must be in (0, 1)");
  const double mp = a.get_double("assembly-min-pixels");
  if (!(mp >= 0 && mp <= 1e7)) throw UsageError("--assembly-min-pixels must be in [0, 1e7]");
  A.params.candidates.min_pixels = std::size_t(mp);
  const double steps = a.get_double("assembly-grouping-steps");
  if (!(steps >= 0 && steps <= 1e7)) throw UsageError("--assembly-grouping-steps must be in [0, 1e7]");
  A.params.grouping.steps = std::size_t(steps);
  const std::string join = a.get("assembly-join");
  if (!parse_assembly_join(join, A.params.join)) throw UsageError("--assembly-join must be sum, mean or max, got '" + join + "'");
  A.params.candidates.max_distance = a.get_double("assembly-max-distance");
  if (!(A.params.candidates.max_distance > 0 && A.params.candidates.max_distance <= 10))
    throw UsageError("--assembly-max-distance must be in (0, 10]");
}

/// JSON fields describing the partition.
inline void partition_fields(Json& j, const RuntimePartitioner& p, double step) {
  j.field("partitioner", partitioner_name(p)).field("partition", partition_description(p, step))
      .field("depth_step_same", step)
      .field("prior", p.greedy_contraction.params.prior).field("min_pixels", p.greedy_contraction.params.min_pixels)
      .field("border_exponent", p.greedy_contraction.params.border_exponent)
      .field("partition_k", p.felzenszwalb.params.k).field("size_measure", size_measure_name(p.felzenszwalb));
}

/// The committed model (trained on mOSD learn by `gestalt train`): GESTALT_MODEL_DIR when set;
/// else where `cmake --install` puts it beside this executable (PREFIX/bin/gestalt →
/// PREFIX/share/gestalt/models/structural); else, for a build tree, the source tree's models/.
inline std::string default_model_dir() {
  if (const char* env = std::getenv("GESTALT_MODEL_DIR"); env && *env) return env;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path installed = exe.parent_path().parent_path() / GESTALT_INSTALL_DATADIR / "gestalt/models/structural";
    if (std::filesystem::exists(installed / "manifest.txt", ec)) return installed.string();
  }
#ifdef GESTALT_DEFAULT_MODEL_DIR
  return GESTALT_DEFAULT_MODEL_DIR;
#else
  return "models/structural";
#endif
}

}  // namespace gestalt::cli
