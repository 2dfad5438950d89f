#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <numeric>
#include <tuple>

#include "args.hpp"
#include "commands.hpp"
#include "json.hpp"
#include "gestalt/core/mosd.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/eval/ground_truth.hpp"
#include "gestalt/eval/objects.hpp"
#include "gestalt/eval/segmentation_errors.hpp"
#include "gestalt/learn/analysis.hpp"
#include "gestalt/assembly/training_pairs.hpp"
#include "gestalt/learn/composite.hpp"
#include "model.hpp"
#include "gestalt/learn/training_pairs.hpp"
#include "gestalt/synth/scene.hpp"
#include "progress.hpp"

namespace gestalt::cli {

/// Balanced error of the best single threshold on one feature (either direction).
inline double stump_ber(const FeatureMatrix& X, const std::vector<int>& y, Eigen::Index k) {
  std::vector<std::size_t> idx(y.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return X(Eigen::Index(a), k) < X(Eigen::Index(b), k); });
  double P = 0, N = 0;
  for (int v : y) (v ? P : N) += 1;
  double best = 0.5, pos_below = 0, neg_below = 0;
  for (std::size_t q = 0; q < idx.size(); ++q) {
    (y[idx[q]] ? pos_below : neg_below) += 1;
    if (q + 1 < idx.size() && X(Eigen::Index(idx[q + 1]), k) == X(Eigen::Index(idx[q]), k)) continue;
    // predict 1 above the threshold, or 1 below it
    const double ber_above = 0.5 * (pos_below / P + (N - neg_below) / N);
    const double ber_below = 0.5 * ((P - pos_below) / P + neg_below / N);
    best = std::min({best, ber_above, ber_below});
  }
  return best;
}

/// A training frame: a learn file, or a copy-paste composite of two (object `object` of frame
/// `src` pasted into frame `dst` with `seed`, against one of its objects, or in front of one,
/// cutting it in two; see gestalt/learn/composite.hpp).
struct TrainingFrame {
  std::size_t dst = 0;
  long src = -1;  ///< −1: the file itself
  std::uint32_t object = 0;
  std::uint64_t seed = 0;
  bool occlude = false;  ///< occlude_object() rather than paste_object()
};

/// The frame t stands for. *focus: of a composite, the object whose pairs are new (the pasted
/// object, or the one an occluder cuts in two); 0 for a file.
inline LabeledFrame materialize(const TrainingFrame& t, const std::vector<LabeledFrame>& frames, std::uint32_t* focus = nullptr) {
  if (focus) *focus = 0;
  if (t.src < 0) return frames[t.dst];
  auto r = t.occlude ? occlude_object(frames[t.dst], frames[std::size_t(t.src)], t.object, t.seed)
                     : paste_object(frames[t.dst], frames[std::size_t(t.src)], t.object, t.seed);
  if (!r) throw Error("train: a composite could not be rebuilt (internal error)");
  if (focus) *focus = t.occlude ? r->occluded : r->object_id;
  return std::move(r->frame);
}

/// Labelled pairs of one level, with the training frame each comes from.
struct TrainingSet {
  FeatureMatrix X;
  std::vector<int> y;
  std::vector<int> tframe_of;
};

/// The assembly pairs (assembly/training_pairs.hpp) of the training frames t with keep(t), between
/// the structural groups of seg's structural level (trained).
template <class Keep>
TrainingSet collect_assembly_pairs(const DefaultSegmenter& seg, const std::vector<LabeledFrame>& frames, const std::vector<TrainingFrame>& tframes,
                                   Keep&& keep) {
  TrainingSet s;
  std::vector<AssemblyRelations::Vector> rows;
  DefaultSegmenter::Workspace ws;
  for (std::size_t t = 0; t < tframes.size(); ++t) {
    if (!keep(t)) continue;
    std::uint32_t pasted = 0;
    const LabeledFrame lf = materialize(tframes[t], frames, &pasted);
    append_assembly_pairs(seg, lf.frame, lf.labels, ws, rows, s.y, pasted);
    s.tframe_of.resize(s.y.size(), int(t));
  }
  s.X.resize(Eigen::Index(rows.size()), Eigen::Index(AssemblyRelations::size));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t k = 0; k < AssemblyRelations::size; ++k) s.X(Eigen::Index(i), Eigen::Index(k)) = rows[i][k];
  return s;
}

using HeldOutErrors = std::vector<std::tuple<std::string, SegmentationErrors, SegmentationErrors>>;  // per category: frames, composites

/// Prints and writes (keys "errors" and "relations") where the held-out segmentations' errors
/// come from (eval/segmentation_errors.hpp), and which relations the wrong decisions look like
/// beside the training pairs X, y.
inline void report_errors(Json& j, const HeldOutErrors& errors, const FeatureMatrix& X, const std::vector<int>& y) {
  // Where the held-out errors come from (eval/segmentation_errors.hpp), in % of object pixels.
  std::printf(
      "errors of the held-out segmentations, %% of object pixels (frames | composites):\n%-10s %7s %7s %7s %7s %7s %7s %7s | %7s %7s %7s %7s %7s %7s "
      "%7s\n",
      "held out", "s:clf", "s:part", "s:step", "s:apart", "s:table", "m:clf", "m:part", "s:clf", "s:part", "s:step", "s:apart", "s:table", "m:clf",
      "m:part");
  auto err_cols = [](const SegmentationErrors& e) {
    const double d = e.object_pixels > 0 ? 100.0 / e.object_pixels : 0.0;
    std::printf(" %7.2f %7.2f %7.2f %7.2f %7.2f %7.2f %7.2f", d * e.split_classifier, d * e.split_partition, d * e.split_depth_step,
                d * e.split_not_adjacent, d * e.split_support, d * e.merge_classifier, d * e.merge_partition);
  };
  SegmentationErrors all_f, all_p;
  j.key("errors").begin_object();
  auto put_err = [&](const SegmentationErrors& e) {
    j.begin_object()
        .field("object_pixels", e.object_pixels)
        .field("split_classifier", e.split_classifier)
        .field("split_partition", e.split_partition)
        .field("split_depth_step", e.split_depth_step)
        .field("split_not_adjacent", e.split_not_adjacent)
        .field("split_support", e.split_support)
        .field("merge_classifier", e.merge_classifier)
        .field("merge_partition", e.merge_partition)
        .field("merge_table", e.merge_table)
        .end_object();
  };
  for (const auto& [c, ef, ecomp] : errors) {
    std::printf("%-10s", c.c_str());
    err_cols(ef);
    std::printf(" |");
    err_cols(ecomp);
    std::printf("\n");
    all_f += ef;
    all_p += ecomp;
    j.key(c).begin_object().key("frames");
    put_err(ef);
    j.key("composites");
    put_err(ecomp);
    j.end_object();
  }
  std::printf("%-10s", "pooled");
  err_cols(all_f);
  std::printf(" |");
  err_cols(all_p);
  std::printf("\n");
  j.end_object();
  // Which relations the wrong decisions look like: mean relation values of the held-out edges
  // (frames and composites) by how the classifier judged them, beside the training pairs'.
  {
    SegmentationErrors both = all_f;
    both += all_p;
    const auto names = StructuralRelations::names();
    std::vector<double> tr_same(names.size(), 0.0), tr_diff(names.size(), 0.0);
    double n_same = 0, n_diff = 0;
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      auto& acc = y[std::size_t(i)] ? tr_same : tr_diff;
      (y[std::size_t(i)] ? n_same : n_diff) += 1;
      for (std::size_t k = 0; k < names.size(); ++k) acc[k] += X(i, Eigen::Index(k));
    }
    const char* groups[] = {"same_joined", "same_apart", "different_apart", "different_joined"};
    j.key("relations").begin_object();
    j.key("names").begin_array();
    for (const auto& nm : names) j.value(nm);
    j.end_array();
    auto put_means = [&](const char* key, const std::vector<double>& sum, double n) {
      j.key(key).begin_object().field("edges", n).key("mean").begin_array();
      for (double v : sum) j.value(n > 0 ? v / n : 0.0);
      j.end_array().end_object();
    };
    put_means("train_same", tr_same, n_same);
    put_means("train_different", tr_diff, n_diff);
    for (int g = 0; g < SegmentationErrors::edge_groups; ++g) {
      std::vector<double> sum = both.relation_sum[g];
      sum.resize(names.size(), 0.0);
      put_means(groups[g], sum, both.edges[g]);
    }
    j.end_object();
  }
}

/// The category a training frame is held out with: its mOSD category, or "synthetic" for the
/// synthetic scenes --synth-train adds (in the training data of every fold, never held out).
inline std::string training_category(const std::vector<std::string>& files, std::size_t i, std::size_t n_mosd) {
  return i < n_mosd ? mosd_category(files[i]) : std::string("synthetic");
}

/// The configuration fields of the --cv-segment JSON: partition, depth steps, SVM, training data, assembly level.
inline void cv_header(Json& j, const DefaultSegmenter& proto, std::size_t n_mosd, const std::vector<TrainingFrame>& tframes,
                      const std::vector<TrainingFrame>& atframes, const std::vector<DepthStepCounts>& steps, double step_shown) {
  partition_fields(j, proto.partitioner, step_shown);
  DepthStepCounts all;
  for (const auto& c : steps) all += c;
  j.field("depth_step_pairs", double(all.total)).field("depth_step_pairs_same", double(all.same));
  const std::size_t n_frames = std::size_t(std::count_if(tframes.begin(), tframes.end(), [](const TrainingFrame& t) { return t.src < 0; }));
  j.field("C", proto.classifier.params.svm.C)
      .field("gamma", proto.classifier.params.svm.gamma)
      .field("training_composites", double(tframes.size() - n_frames))
      .field("synthetic_training_frames", double(n_frames - n_mosd))
      .field("assembly_occlusion_composites",
             double(std::count_if(atframes.begin(), atframes.end(), [](const TrainingFrame& t) { return t.occlude; })))
      .field("assembly_synthetic_frames", double(std::count_if(atframes.begin() + std::ptrdiff_t(tframes.size()), atframes.end(),
                                                               [](const TrainingFrame& t) { return t.src < 0; })))
      .field("assembly", proto.assembly.active());
  if (proto.assembly.active())
    j.field("assembly_neutral_p", proto.assembly.params.neutral_p)
        .field("assembly_min_pixels", double(proto.assembly.params.candidates.min_pixels))
        .field("assembly_max_distance", proto.assembly.params.candidates.max_distance);
}

/// Leave-one-category-out: for every mOSD category, train on the pairs of the other categories'
/// frames (and of composites made only of them) and segment the held-out frames; prints P/R per
/// held-out category and pooled. This is the honest estimate on learn of how the grouping carries
/// over to scene types it never saw (the test split has categories, complex and mixed, that learn
/// lacks). The held-out category's own composites in `scored` (objects of that category pasted
/// against each other; made with a fixed seed, apart from any training composites) are segmented
/// too: they measure how well touching objects are kept apart.
inline void cv_segment(const DefaultSegmenter& proto, const std::vector<std::string>& files, std::size_t n_mosd,
                       const std::vector<LabeledFrame>& frames, const std::vector<TrainingFrame>& tframes, const std::vector<TrainingFrame>& scored,
                       const FeatureMatrix& X, const std::vector<int>& y, const std::vector<int>& tframe_of,
                       const std::vector<DepthStepCounts>& steps, bool fixed_step, const std::vector<TrainingFrame>& atframes,
                       const std::string& json_path) {
  Json j;
  j.begin_object().field("stage", "objects_leave_one_category_out");
  const double step_shown = fixed_step || proto.params.depth_step_same == 0 ? proto.params.depth_step_same : -1.0;
  cv_header(j, proto, n_mosd, tframes, atframes, steps, step_shown);
  std::size_t assembly_pairs = 0;                                // over the folds
  double held_frames = 0, assembly_ms = 0, candidate_pairs = 0;  // of the held-out mOSD frames
  j.key("per_category").begin_object();
  std::vector<std::string> cat(files.size());
  std::map<std::string, int> cats;
  for (std::size_t i = 0; i < files.size(); ++i) cat[i] = training_category(files, i, n_mosd);
  for (std::size_t i = 0; i < n_mosd; ++i) cats[cat[i]] = 0;
  auto involves = [&](const TrainingFrame& t, const std::string& c) { return cat[t.dst] == c || (t.src >= 0 && cat[std::size_t(t.src)] == c); };
  auto only = [&](const TrainingFrame& t, const std::string& c) { return cat[t.dst] == c && (t.src < 0 || cat[std::size_t(t.src)] == c); };
  ObjectScores total, total_pasted;
  HeldOutErrors errors;
  std::printf("leave-one-category-out segmentation (%s; %s):\n%-10s %6s %7s %7s %9s | %9s %7s %7s %9s\n",
              proto.assembly.active() ? "structural + assembly" : "structural only", partition_description(proto.partitioner, step_shown).c_str(),
              "held out", "frames", "P %", "R %", "overlapF", "composit.", "P %", "R %", "overlapF");
  for (const auto& [c, unused] : cats) {
    std::vector<Eigen::Index> rows;
    for (std::size_t i = 0; i < y.size(); ++i)
      if (!involves(tframes[std::size_t(tframe_of[i])], c)) rows.push_back(Eigen::Index(i));
    FeatureMatrix Xs(Eigen::Index(rows.size()), X.cols());
    std::vector<int> ys(rows.size());
    for (std::size_t r = 0; r < rows.size(); ++r) {
      Xs.row(Eigen::Index(r)) = X.row(rows[r]);
      ys[r] = y[std::size_t(rows[r])];
    }
    DefaultSegmenter seg = proto;
    seg.classifier.train(Xs, ys);
    if (seg.assembly.active()) {
      const TrainingSet as = collect_assembly_pairs(seg, frames, atframes, [&](std::size_t t) { return !involves(atframes[t], c); });
      seg.assembly.classifier.train(as.X, as.y);
      assembly_pairs += as.y.size();
    }
    // The depth-step P from the training frames of this fold, as the trainer would estimate it.
    DepthStepCounts sc_steps;
    for (std::size_t t = 0; t < tframes.size(); ++t)
      if (!involves(tframes[t], c)) sc_steps += steps[t];
    if (!fixed_step && seg.params.depth_step_same > 0) seg.params.depth_step_same = depth_step_estimate(sc_steps);
    DefaultSegmenter::Workspace ws;
    ObjectScores sc, sp;
    SegmentationErrors ec, ep;
    for (std::size_t i = 0; i < files.size(); ++i)
      if (cat[i] == c) {
        const LabelImage truth = scored_labels(frames[i]);
        sc += score_objects(seg.segment(frames[i].frame, ws).labels, truth);
        ec += attribute_segmentation_errors(ws, truth);
        held_frames += 1;
        assembly_ms += ws.timings.assembly;
        if (seg.assembly.active()) candidate_pairs += double(ws.assembly.candidates.pairs.size());
      }
    for (const auto& t : scored) {
      if (!only(t, c)) continue;
      const LabeledFrame lf = materialize(t, frames);
      const LabelImage truth = scored_labels(lf);
      sp += score_objects(seg.segment(lf.frame, ws).labels, truth);
      ep += attribute_segmentation_errors(ws, truth);
    }
    errors.emplace_back(c, ec, ep);
    total += sc;
    total_pasted += sp;
    j.key(c)
        .begin_object()
        .field("frames", double(sc.frames))
        .field("precision", sc.precision())
        .field("precision_with_spurious", sc.precision_with_spurious())
        .field("recall", sc.recall())
        .field("overlap_f", sc.mean(sc.overlap_f));
    j.key("composites")
        .begin_object()
        .field("frames", double(sp.frames))
        .field("precision", sp.precision())
        .field("precision_with_spurious", sp.precision_with_spurious())
        .field("recall", sp.recall())
        .field("overlap_f", sp.mean(sp.overlap_f))
        .end_object()
        .end_object();
    std::printf("%-10s %6zu %7.2f %7.2f %9.3f | %9zu %7.2f %7.2f %9.3f\n", c.c_str(), sc.frames, 100 * sc.precision(), 100 * sc.recall(),
                sc.mean(sc.overlap_f), sp.frames, 100 * sp.precision(), 100 * sp.recall(), sp.mean(sp.overlap_f));
  }
  j.end_object()
      .field("frames", double(total.frames))
      .field("precision", total.precision())
      .field("precision_with_spurious", total.precision_with_spurious())
      .field("recall", total.recall())
      .field("overlap_f", total.mean(total.overlap_f));
  j.key("composites")
      .begin_object()
      .field("frames", double(total_pasted.frames))
      .field("precision", total_pasted.precision())
      .field("precision_with_spurious", total_pasted.precision_with_spurious())
      .field("recall", total_pasted.recall())
      .field("overlap_f", total_pasted.mean(total_pasted.overlap_f))
      .end_object();
  // Frames and composites together: the partition choice is made on this.
  ObjectScores all = total;
  all += total_pasted;
  j.key("frames_and_composites")
      .begin_object()
      .field("frames", double(all.frames))
      .field("precision", all.precision())
      .field("precision_with_spurious", all.precision_with_spurious())
      .field("recall", all.recall())
      .field("overlap_f", all.mean(all.overlap_f))
      .end_object();
  report_errors(j, errors, X, y);
  if (proto.assembly.active())
    j.field("assembly_training_pairs_over_folds", double(assembly_pairs))
        .field("assembly_ms_per_frame", held_frames > 0 ? assembly_ms / held_frames : 0.0)
        .field("assembly_candidates_per_frame", held_frames > 0 ? candidate_pairs / held_frames : 0.0);
  j.end_object();
  if (!json_path.empty()) detail::write_text_file(json_path, j.str() + "\n");
  std::printf("%-10s %6zu %7.2f %7.2f %9.3f | %9zu %7.2f %7.2f %9.3f\n", "pooled", total.frames, 100 * total.precision(), 100 * total.recall(),
              total.mean(total.overlap_f), total_pasted.frames, 100 * total_pasted.precision(), 100 * total_pasted.recall(),
              total_pasted.mean(total_pasted.overlap_f));
  std::printf("%-10s %6zu %7.2f %7.2f %9.3f   (held-out frames and composites together)\n", "all", all.frames, 100 * all.precision(),
              100 * all.recall(), all.mean(all.overlap_f));
}

/// Composites for training: for every frame, `per_frame` copies with one object of a frame of
/// the same or another category pasted against one of its objects (sources, objects and seeds
/// drawn from `seed`). Only composites whose objects come from one category are used to score a
/// held-out category, so every category gets some of its own: half of the sources are drawn
/// from the frame's own category. Only the first n_mosd frames (the mOSD scenes) take part.
inline std::vector<TrainingFrame> make_composites(const std::vector<std::string>& files, const std::vector<LabeledFrame>& frames, std::size_t n_mosd,
                                                  long per_frame, std::uint64_t seed) {
  std::vector<TrainingFrame> out;
  if (per_frame <= 0) return out;
  std::vector<std::vector<std::uint32_t>> pasteable(n_mosd);
  for (std::size_t i = 0; i < n_mosd; ++i) pasteable[i] = pasteable_objects(frames[i]);
  detail::Rng rng(seed);
  for (std::size_t d = 0; d < n_mosd; ++d) {
    std::vector<std::size_t> same, any;
    for (std::size_t s = 0; s < n_mosd; ++s) {
      if (pasteable[s].empty()) continue;
      any.push_back(s);
      if (mosd_category(files[s]) == mosd_category(files[d])) same.push_back(s);
    }
    for (long k = 0; k < per_frame; ++k) {
      for (int tries = 0; tries < 8; ++tries) {
        const auto& pool = (k % 2 == 0 && !same.empty()) ? same : any;
        if (pool.empty()) break;
        const std::size_t s = pool[std::size_t(rng.integer(0, int(pool.size()) - 1))];
        TrainingFrame t;
        t.dst = d;
        t.src = long(s);
        t.object = pasteable[s][std::size_t(rng.integer(0, int(pasteable[s].size()) - 1))];
        t.seed = rng.next();
        if (paste_object(frames[d], frames[s], t.object, t.seed)) {
          out.push_back(t);
          break;
        }
      }
    }
  }
  return out;
}

/// Occlusion composites for the assembly level: for every mOSD frame, `per_frame` copies with an
/// object of a frame of any category standing in front of one of its objects, cutting it in two
/// (occlude_object; sources, objects and seeds drawn from `seed`).
inline std::vector<TrainingFrame> make_occlusions(const std::vector<LabeledFrame>& frames, std::size_t n_mosd, long per_frame, std::uint64_t seed) {
  std::vector<TrainingFrame> out;
  if (per_frame <= 0) return out;
  std::vector<std::vector<std::uint32_t>> pasteable(n_mosd);
  std::vector<std::size_t> sources;
  for (std::size_t i = 0; i < n_mosd; ++i) {
    pasteable[i] = pasteable_objects(frames[i]);
    if (!pasteable[i].empty()) sources.push_back(i);
  }
  if (sources.empty()) return out;
  detail::Rng rng(seed);
  for (std::size_t d = 0; d < n_mosd; ++d)
    for (long k = 0; k < per_frame; ++k)
      for (int tries = 0; tries < 8; ++tries) {
        TrainingFrame t;
        t.dst = d;
        t.src = long(sources[std::size_t(rng.integer(0, int(sources.size()) - 1))]);
        t.object = pasteable[std::size_t(t.src)][std::size_t(rng.integer(0, int(pasteable[std::size_t(t.src)].size()) - 1))];
        t.seed = rng.next();
        t.occlude = true;
        if (occlude_object(frames[d], frames[std::size_t(t.src)], t.object, t.seed)) {
          out.push_back(t);
          break;
        }
      }
  return out;
}

/// --synth-train: synthetic scenes 1..n (with --synth-cup-share, --synth-bowl-share) after the
/// mOSD frames, named synth_<seed>.pcd.
inline void append_synthetic_frames(const Args& a, long n, std::vector<LabeledFrame>& frames, std::vector<std::string>& files) {
  SynthParams p;
  p.cup_share = a.get_double("synth-cup-share");
  if (!(p.cup_share >= 0 && p.cup_share <= 1)) throw UsageError("--synth-cup-share must be in [0, 1]");
  p.bowl_share = a.get_double("synth-bowl-share");
  if (!(p.bowl_share >= 0 && p.bowl_share <= 1)) throw UsageError("--synth-bowl-share must be in [0, 1]");
  p.occluder_share = a.get_double("synth-occluder-share");
  if (!(p.occluder_share >= 0 && p.occluder_share <= 1)) throw UsageError("--synth-occluder-share must be in [0, 1]");
  for (long k = 1; k <= n; ++k) {
    frames.push_back(synth_frame(std::uint64_t(k), p));
    files.push_back("synth_" + std::to_string(k) + ".pcd");
  }
}

/// --dump: the training pairs in libsvm text format (label 1 = same object).
inline void dump_pairs(const std::string& path, const FeatureMatrix& X, const std::vector<int>& y) {
  std::ofstream out(path);
  if (!out) throw IoError(path, "cannot open for writing");
  out.precision(9);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    out << y[std::size_t(i)];
    for (Eigen::Index k = 0; k < X.cols(); ++k) out << ' ' << k + 1 << ':' << X(i, k);
    out << '\n';
  }
  if (!out) throw IoError(path, "write failed");
}

/// The assembly training pairs (Table 4.6 of the thesis): how many, the prior of positives, the
/// F-score and best-stump balanced error of every relation, and the F-score and balanced error
/// of the class-weighted SVM in 5-fold cross-validation by frame.
inline void report_assembly_training(const DefaultSegmenter& seg, const TrainingSet& s, const std::vector<TrainingFrame>& tframes,
                                     const std::string& json_path) {
  Json j;
  j.begin_object().field("stage", "assembly_training");
  const std::size_t pos = std::size_t(std::count(s.y.begin(), s.y.end(), 1));
  std::printf("assembly pairs: %zu (%zu positive, %.2f %%)\n", s.y.size(), pos, s.y.empty() ? 0.0 : 100.0 * double(pos) / double(s.y.size()));
  if (pos == 0 || pos == s.y.size()) throw Error("train: the assembly pairs have only one class; train with --no-assembly");
  {
    // How often the contour grouping speaks: pairs with a collinearity (r_cs below its
    // no-collinearity value) and with a closure (r_ls > 0).
    const auto nm = AssemblyRelations::names();
    const auto col_k = Eigen::Index(std::find(nm.begin(), nm.end(), "r_cs") - nm.begin());
    const auto clo_k = Eigen::Index(std::find(nm.begin(), nm.end(), "r_ls") - nm.begin());
    double col = 0, clo = 0;
    for (Eigen::Index i = 0; i < s.X.rows(); ++i) {
      col += s.X(i, col_k) < 3.14159265358979 / 2 + 1 - 1e-9;
      clo += s.X(i, clo_k) > 0;
    }
    std::printf("pairs with a contour collinearity: %.1f %%, with a closure: %.1f %%\n", 100 * col / double(s.X.rows()),
                100 * clo / double(s.X.rows()));
  }
  const auto fs = feature_fscores(s.X, s.y);
  const auto names = AssemblyRelations::names();
  std::printf("%-8s %10s %10s\n", "relation", "F-score", "BER");
  j.field("pairs", double(s.y.size())).field("positive", double(pos)).key("relations").begin_array();
  for (std::size_t k = 0; k < names.size(); ++k) {
    const double ber = stump_ber(s.X, s.y, Eigen::Index(k));
    std::printf("%-8s %10.4f %10.4f\n", names[k].c_str(), fs[k], ber);
    j.begin_object().field("name", names[k]).field("fscore", fs[k]).field("ber", ber).end_object();
  }
  j.end_array();
  std::vector<int> frame_of(s.y.size());
  for (std::size_t i = 0; i < s.y.size(); ++i) frame_of[i] = int(tframes[std::size_t(s.tframe_of[i])].dst);
  const auto p = cross_validate(seg.assembly.classifier, s.X, s.y, 5, 1, frame_of);
  std::vector<int> pred(p.size());
  double tp = 0, fp = 0, fn = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    pred[i] = p[i] >= seg.assembly.params.neutral_p;
    tp += pred[i] && s.y[i];
    fp += pred[i] && !s.y[i];
    fn += !pred[i] && s.y[i];
  }
  const double ber = balanced_error_rate(s.y, pred), f = tp > 0 ? 2 * tp / (2 * tp + fp + fn) : 0.0;
  std::printf("5-fold cross-validated assembly SVM (folds by frame, P >= %g): BER %.4f, F-score %.4f\n", seg.assembly.params.neutral_p, ber, f);
  j.field("svm_threshold", seg.assembly.params.neutral_p).field("svm_cv_ber", ber).field("svm_cv_fscore", f).end_object();
  if (!json_path.empty()) detail::write_text_file(json_path, j.str() + "\n");
}

/// The assembly level's training frames: the structural level's, --assembly-occlusions
/// occlusion composites of the mOSD frames, and --assembly-synth synthetic scenes of its own with
/// poles cutting objects in two (seeds after the structural level's, within the development range
/// 1-1000), appended to frames and files; the structural level sees none of them.
inline std::vector<TrainingFrame> assembly_training_frames(const Args& a, std::size_t n_mosd, long n_synth, const std::vector<TrainingFrame>& tframes,
                                                           std::vector<LabeledFrame>& frames, std::vector<std::string>& files) {
  std::vector<TrainingFrame> atframes = tframes;
  if (a.has("no-assembly")) return atframes;
  const long n_occ = a.get_int("assembly-occlusions");
  if (n_occ < 0 || n_occ > 20) throw UsageError("--assembly-occlusions must be in [0, 20]");
  const auto occ = make_occlusions(frames, n_mosd, n_occ, std::uint64_t(a.get_int("assembly-occlusion-seed")));
  atframes.insert(atframes.end(), occ.begin(), occ.end());
  const long n_as = a.get_int("assembly-synth");
  if (n_as < 0 || n_as > 800) throw UsageError("--assembly-synth must be in [0, 800]");
  SynthParams sp;
  sp.bowl_share = a.get_double("synth-bowl-share");
  sp.occluder_share = a.get_double("assembly-synth-occluder-share");
  if (!(sp.occluder_share >= 0 && sp.occluder_share <= 1)) throw UsageError("--assembly-synth-occluder-share must be in [0, 1]");
  for (long k = 1; k <= n_as; ++k) {
    const std::uint64_t seed = std::uint64_t(n_synth + k);
    frames.push_back(synth_frame(seed, sp));
    files.push_back("synth_" + std::to_string(seed) + ".pcd");
    TrainingFrame t;
    t.dst = files.size() - 1;
    atframes.push_back(t);
  }
  return atframes;
}

/// Trains seg's assembly SVM on the candidate pairs between the structural groups of its (just
/// trained) structural model, and reports them (--assembly-json, --assembly-dump).
inline void train_assembly(const Args& a, DefaultSegmenter& seg, const std::vector<LabeledFrame>& frames, const std::vector<std::string>& files,
                           const std::vector<TrainingFrame>& atframes) {
  const TrainingSet as = collect_assembly_pairs(seg, frames, atframes, [](std::size_t) { return true; });
  report_assembly_training(seg, as, atframes, a.has("assembly-json") ? a.get("assembly-json") : std::string());
  if (a.has("assembly-dump")) {
    dump_pairs(a.get("assembly-dump"), as.X, as.y);
    std::string names;
    for (int t : as.tframe_of) names += std::filesystem::path(files[atframes[std::size_t(t)].dst]).filename().string() + "\n";
    detail::write_text_file(a.get("assembly-dump") + ".frames", names);
  }
  seg.assembly.classifier.train(as.X, as.y);
}

/// gestalt train's options.
inline void add_train_options(Args& a) {
  a.option("data", "DIR", "folder of labelled .pcd scenes (the learn split)")
      .option("out", "DIR", "model folder to write", "models/structural")
      .option("C", "X", "SVM C (ignored with --grid); the default is the committed model's", "8")
      .option("gamma", "X", "RBF gamma (ignored with --grid; 0 = 1/features); the default is the committed model's", "0.3")
      .flag("balance", "weight the classes by their inverse frequency")
      .flag("grid", "choose C and gamma by 5-fold cross-validated balanced error (folds by frame)")
      .option("dump", "FILE", "also write the training pairs in libsvm text format (label 1 = same object)")
      .option("assembly-dump", "FILE", "also write the assembly training pairs so, and their frames' names to FILE.frames")
      .option("assembly-json", "FILE", "write the assembly training pairs' relation table (F-score, BER per relation; the SVM's) as JSON")
      .flag("cv-segment", "also report leave-one-category-out segmentation P/R on --data (train on the other categories, segment the held-out one)")
      .option("cv-json", "FILE", "write the --cv-segment report as JSON")
      .option("augment", "N", "pre-segment every frame with N clusterer angle thresholds around the default (more, more varied pairs)", "3")
      .option(
          "paste", "N",
          "also train on N copy-paste composites per frame: an object of another frame stood against one of its objects (more touching-object pairs)",
          "0")
      .option("paste-seed", "N", "seed of the training composites", "1")
      .option("cv-paste", "N", "--cv-segment also scores N composites per frame of the held-out category (their own seed, the same for any --paste)",
              "2")
      .option("synth-train", "N",
              "also train on N synthetic scenes (seeds 1..N, the development range of docs/protocol.md), in every fold of --cv-segment; the "
              "default is the committed model's",
              "100")
      .option("synth-cup-share", "X", "--synth-train: probability that a synthetic object is a cup (open-topped: concave inside)", "0")
      .option("synth-bowl-share", "X",
              "--synth-train: probability that a synthetic object is a bowl (smoothly concave inside); the default is the committed model's", "0.15")
      .option(
          "synth-occluder-share", "X",
          "--synth-train: probability that a synthetic scene has a thin pole in front of an object, cutting it in two (the assembly level's case)",
          "0");
  a.flag("no-assembly", "train the structural level only (the model folder then has no assembly model) and run --cv-segment without it")
      .option("assembly-C", "X", "assembly SVM C; the default is the committed model's", "8")
      .option("assembly-gamma", "X", "assembly RBF gamma (0 = 1/features); the default is the committed model's", "0.1")
      .option("assembly-neutral-p", "P", "P(same) of the assembly SVM at which a pair is neutral in the partition, in (0, 1)", "0.4")
      .option("assembly-min-pixels", "N", "surfaces below N pixels take no part in the assembly level", "300")
      .option("assembly-max-distance", "M", "assembly candidates: contours at most M metres apart", "0.1")
      .option("assembly-join", "HOW", "how the candidate pairs between two structural groups enter the partition: mean, sum or max", "mean")
      .option("assembly-grouping-steps", "N", "search-line steps of the one contour grouping per frame", "3000")
      .option(
          "assembly-synth", "N",
          "the assembly level also trains on N synthetic scenes of its own (seeds after --synth-train's), which the structural level does not see",
          "0")
      .option("assembly-synth-occluder-share", "X", "--assembly-synth: probability that a scene has a pole in front of an object", "1")
      .option("assembly-occlusions", "N",
              "the assembly level also trains on N occlusion composites per mOSD frame: an object of a frame stood in front of one of its objects, "
              "cutting it in two (in --cv-segment, only those made of the fold's training frames); the default is the committed model's",
              "8")
      .option("assembly-occlusion-seed", "N", "seed of the occlusion composites", "1");
  add_partition_options(a, " for --cv-segment");
}

int cmd_train(int argc, char** argv) {
  Args a("train", "Train the structural and assembly SVMs on labelled mOSD scenes and write a model folder.");
  add_train_options(a);
  if (!a.parse(argc, argv)) return 0;
  if (!a.has("data")) throw UsageError("--data DIR is required");
  auto files = list_pcd_files(a.get("data"));
  if (files.empty()) throw IoError(a.get("data"), "contains no .pcd files");
  const std::size_t n_mosd = files.size();
  const long n_synth = a.get_int("synth-train");
  if (n_synth < 0 || n_synth > 1000) throw UsageError("--synth-train must be in [0, 1000]");
  const long n_aug = a.get_int("augment");
  if (n_aug < 1 || n_aug > 9) throw UsageError("--augment must be in [1, 9]");
  const long n_paste = a.get_int("paste");
  if (n_paste < 0 || n_paste > 20) throw UsageError("--paste must be in [0, 20]");
  DefaultSegmenter seg;
  seg.classifier.params.balance_classes = a.has("balance");
  apply_assembly_options(a, seg);
  DefaultSegmenter::Workspace ws;
  std::vector<LabeledFrame> frames;
  frames.reserve(files.size());
  for (const auto& file : files) {
    frames.push_back(read_pcd_frame(file));
    if (frames.back().labels.empty()) throw IoError(file, "has no label field: training needs ground truth");
  }
  append_synthetic_frames(a, n_synth, frames, files);
  std::vector<TrainingFrame> tframes(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) tframes[i].dst = i;
  {
    const auto comp = make_composites(files, frames, n_mosd, n_paste, std::uint64_t(a.get_int("paste-seed")));
    tframes.insert(tframes.end(), comp.begin(), comp.end());
  }
  const std::vector<TrainingFrame> atframes = assembly_training_frames(a, n_mosd, n_synth, tframes, frames, files);
  std::vector<StructuralRelations::Vector> rows;
  std::vector<int> y;
  std::vector<int> tframe_of;                          // training frame of every row
  std::vector<DepthStepCounts> steps(tframes.size());  // depth-step pairs of every training frame
  Progress progress(tframes.size());
  for (std::size_t t = 0; t < tframes.size(); ++t) {
    std::uint32_t pasted = 0;  // of a composite, only the pairs of the pasted object are new
    const LabeledFrame lf = materialize(tframes[t], frames, &pasted);
    for (long k = 0; k < n_aug; ++k) {
      // Angle offsets 0.58, 0.48, 0.68, 0.43, 0.73, ...: the default first, then alternating around it.
      DefaultSegmenter variant = seg;
      const double step = 0.1 * double((k + 1) / 2) * (k % 2 ? -1 : 1);
      variant.clusterer.params.angle_offset = seg.clusterer.params.angle_offset + (k == 0 ? 0.0 : step);
      append_training_pairs(variant, lf.frame, lf.labels, ws, rows, y, pasted);
      if (k == 0) steps[t] = count_depth_step_pairs(ws, lf.labels, pasted);
    }
    tframe_of.resize(y.size(), int(t));
    progress.step(std::filesystem::path(files[tframes[t].dst]).filename().string() + (tframes[t].src >= 0 ? " + pasted object" : ""));
  }
  // Cross-validation keeps a frame's pairs, and those of its composites, in one fold.
  std::vector<int> frame_of(y.size());
  for (std::size_t i = 0; i < y.size(); ++i) frame_of[i] = int(tframes[std::size_t(tframe_of[i])].dst);
  FeatureMatrix X(Eigen::Index(rows.size()), Eigen::Index(StructuralRelations::size));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t k = 0; k < StructuralRelations::size; ++k) X(Eigen::Index(i), Eigen::Index(k)) = rows[i][k];
  const std::size_t pos = std::size_t(std::count(y.begin(), y.end(), 1));
  const std::size_t n_frames = std::size_t(std::count_if(tframes.begin(), tframes.end(), [](const TrainingFrame& t) { return t.src < 0; }));
  std::printf("training pairs: %zu (%zu positive, %zu negative) from %zu frames and %zu composites\n", y.size(), pos, y.size() - pos, n_frames,
              tframes.size() - n_frames);
  {
    DepthStepCounts all;
    for (const auto& c : steps) all += c;
    seg.params.depth_step_same = depth_step_estimate(all);
    std::printf("depth-step pairs (2D but not 3D neighbours): %zu, %zu on one object: depth_step_same = (%zu + 1) / (%zu + 2) = %.4g\n", all.total,
                all.same, all.same, all.total, seg.params.depth_step_same);
  }
  if (a.has("dump")) dump_pairs(a.get("dump"), X, y);
  const auto fs = feature_fscores(X, y);
  const auto names = StructuralRelations::names();
  std::printf("%-8s %10s %10s\n", "relation", "F-score", "BER");
  for (std::size_t k = 0; k < names.size(); ++k) std::printf("%-8s %10.4f %10.4f\n", names[k].c_str(), fs[k], stump_ber(X, y, Eigen::Index(k)));
  if (a.has("grid")) {
    SvmClassifier proto;
    const auto grid = grid_search_svm(proto, X, y, {0.5, 2, 8, 32, 128, 512, 2048}, {0.01, 0.03, 0.09, 0.3, 1.0}, 5, frame_of);
    seg.classifier.params.svm.C = grid.front().C;
    seg.classifier.params.svm.gamma = grid.front().gamma;
    std::printf("grid search: best C = %g, gamma = %g, cross-validated BER = %.4f\n", grid.front().C, grid.front().gamma,
                grid.front().balanced_error);
  } else {
    seg.classifier.params.svm.C = a.get_double("C");
    seg.classifier.params.svm.gamma = a.get_double("gamma");
  }
  {
    SvmClassifier proto = seg.classifier;
    const auto p = cross_validate(proto, X, y, 5, 1, frame_of);
    std::vector<int> pred(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) pred[i] = p[i] >= 0.5;
    std::printf("5-fold cross-validated BER of the SVM (folds by frame): %.4f\n", balanced_error_rate(y, pred));
  }
  if (a.has("cv-segment")) {
    DefaultSegmenter cv = seg;
    apply_partition_options(a, cv);
    const long n_cv = a.get_int("cv-paste");
    if (n_cv < 0 || n_cv > 20) throw UsageError("--cv-paste must be in [0, 20]");
    const auto scored = make_composites(files, frames, n_mosd, n_cv, 0xC0FFEEull);
    cv_segment(cv, files, n_mosd, frames, tframes, scored, X, y, tframe_of, steps, a.has("depth-step-p"), atframes,
               a.has("cv-json") ? a.get("cv-json") : std::string());
  }
  seg.classifier.train(X, y);
  if (seg.assembly.active()) train_assembly(a, seg, frames, files, atframes);
  save_model(seg, a.get("out"));
  std::printf("model: %zu support vectors", seg.classifier.model.support_vectors());
  if (seg.assembly.active()) std::printf(", assembly %zu", seg.assembly.classifier.model.support_vectors());
  std::printf(", written to %s/\n", a.get("out").c_str());
  return 0;
}

}  // namespace gestalt::cli
