#pragma once
/// \file level.hpp
/// The assembly level as a Segmenter policy (thesis §4.7.2): the Segmenter's last template
/// argument. AssemblyLevel<> (the default) finds the candidate pairs between structural groups,
/// groups their contours once, evaluates the assembly relations and gives each pair P(same) from
/// its own classifier (the second SVM), which the partition takes beside the structural edges.
/// NoAssembly compiles the level out (the structural-only segmenter, SVM_st).
///
///   gestalt::Segmenter<> seg;                              // SVM_st+as
///   gestalt::load_model_folder(seg, "models/structural");  // both SVMs
///   seg.assembly.params.enabled = false;                   // SVM_st at run time
///   gestalt::Segmenter<NormalsClusterer, PlaneSurfaceModel, StructuralRelations, SvmClassifier,
///                      GreedyContractionPartitioner, gestalt::NoAssembly> st;  // compiled out
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "gestalt/assembly/candidates.hpp"
#include "gestalt/assembly/contour_grouping.hpp"
#include "gestalt/assembly/contours.hpp"
#include "gestalt/assembly/relations.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/core/policies.hpp"
#include "gestalt/core/thread_pool.hpp"
#include "gestalt/learn/classifier.hpp"

namespace gestalt {

/// How the candidate pairs between two structural groups speak together in the partition
/// (AssemblyLevel::Params::join).
enum class AssemblyJoin {
  sum,   ///< every pair an edge of its own: the partition adds their log-odds
  mean,  ///< one edge of the pairs' mean log-odds
  max    ///< one edge of the most confident pair's P
};
/// The join's name as a manifest and the CLI write it: "sum", "mean" or "max".
inline const char* to_string(AssemblyJoin j) { return j == AssemblyJoin::mean ? "mean" : j == AssemblyJoin::max ? "max" : "sum"; }
/// Parses "sum", "mean" or "max" (a manifest value, a command-line option); false for anything else.
inline bool parse_assembly_join(const std::string& s, AssemblyJoin& out) {
  for (AssemblyJoin j : {AssemblyJoin::sum, AssemblyJoin::mean, AssemblyJoin::max})
    if (s == to_string(j)) {
      out = j;
      return true;
    }
  return false;
}

/// Wall-clock milliseconds of the assembly level's parts in the last frame. On more than one
/// thread the grouping runs beside the candidates' nearest contour points, so candidates and
/// grouping together can exceed the level's wall clock.
struct AssemblyTimings {
  double candidates = 0;      ///< contours, the candidate pairs and their nearest points
  double grouping = 0;        ///< the 2D grouping of the patch contours
  double relations = 0;       ///< the assembly relations of every candidate pair
  double classification = 0;  ///< the assembly classifier's P(same) per pair
};

/// Level 4 (thesis §4.7): relations between surfaces that are not 3D neighbours — the parts of
/// an occluded object, an object's sides seen apart — and a second classifier of P(same). The
/// Segmenter adds its pairs as edges between the structural groups of the partition.
template <class Relations = AssemblyRelations, class Classifier = SvmClassifier>
struct AssemblyLevel {
  static_assert(check_classifier<Classifier>());
  static constexpr bool compiled = true;  ///< the level is compiled in (NoAssembly: false)
  /// The assembly relations' values for one candidate pair.
  using RelationVector = typename Relations::Vector;

  /// The level's parameters: candidates, 2D grouping, and how its P(same) enters the partition.
  struct Params {
    bool enabled = true;  ///< false: the segmenter runs as without the level (SVM_st)
    AssemblyCandidates::Params candidates{};  ///< which surface pairs are candidates
    ContourGrouping::Params grouping{};       ///< the 2D grouping of the patch contours
    /// P(same) of the assembly classifier at which a pair is neutral in the partition: its
    /// probability p enters as the P' with logit P' = logit p − logit neutral_p + logit p0
    /// (p0: the partition's prior), so the level's own calibration (it is trained with weighted
    /// classes) meets the structural one's. Chosen on mOSD learn, leave-one-category-out
    /// (docs/assembly.md).
    double neutral_p = 0.4;
    /// How the candidate pairs between two structural groups speak together in the partition:
    /// mean (one edge of their mean log-odds: the evidence does not grow with the number of
    /// surfaces the groups happen to be cut into), sum (every pair an edge of its own; the
    /// partition adds their log-odds) or max (one edge of the most confident pair's P). Chosen on
    /// mOSD learn, leave-one-category-out (docs/assembly.md).
    using Join = AssemblyJoin;
    Join join = Join::mean;  ///< see Join
  };

  /// Its parameters, checked at each call that uses them.
  Params params;
  Relations relations;    ///< the relations of a candidate pair
  Classifier classifier;  ///< P(same object) from the relation vector

  /// Per-thread buffers of the level, reused across frames.
  struct Workspace {
    SurfaceContours contours;                   ///< the last frame's surface contours
    AssemblyCandidates candidates;              ///< the last frame's candidate pairs
    ContourGrouping grouping;                   ///< the last frame's contour grouping
    AssemblyFeatures features;                  ///< per-surface normal statistics
    std::vector<RelationVector> pair_features;  ///< relation vector of every candidate pair
    std::vector<double> probability;            ///< P(same) of every candidate pair (after classify)
    AssemblyTimings timings;                    ///< the last frame's part times
    std::vector<double> near_ms;                ///< scratch: each pair's nearest-point search time
  };

  /// Whether segment() runs the level (Params::enabled).
  bool active() const { return params.enabled; }

  /// Candidates and their relations. groups: a structural group per surface, or empty (all
  /// pairs, for training). With a pool, the contours, the candidates' searches, the contour
  /// chains and the pairs' relations are spread over its threads, with the same result.
  void compute_relations(const RelationContext& base, const std::vector<int>& groups, Workspace& ws, ThreadPool* pool = nullptr) const {
    using clock = std::chrono::steady_clock;
    auto ms = [](clock::time_point a, clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    const auto t0 = clock::now();
    ws.contours.compute(base.frame, base.normals, base.surfaces, pool);
    ws.candidates.find_pairs(base.surfaces, ws.contours, groups, params.candidates, pool);
    const auto t1 = clock::now();
    // Only surfaces in some candidate pair need their contours grouped. The grouping is one
    // sequence of steps: on a pool it runs as one item (its own contour splitting then on that
    // thread alone, as a pool's loops do not nest) while the other threads find the pairs'
    // nearest points, which it does not read. Each part's time is its own work's (the nearest
    // points' summed over their items), so on more than one thread the two overlap.
    std::vector<char> use(base.surfaces.size(), 0);
    for (const auto& e : ws.candidates.pairs) use[std::size_t(e.a)] = use[std::size_t(e.b)] = 1;
    const std::size_t pairs = ws.candidates.pairs.size();
    ws.near_ms.assign(pairs, 0.0);
    double grouping_ms = 0;
    parallel_for(pool, pairs + 1, [&](std::size_t i) {
      const auto s0 = clock::now();
      if (i == 0)
        ws.grouping.compute(base.surfaces, ws.contours, use, params.grouping, nullptr);
      else
        ws.candidates.find_near(ws.contours, i - 1);
      (i == 0 ? grouping_ms : ws.near_ms[i - 1]) = ms(s0, clock::now());
    });
    ws.candidates.join_near();
    double near_ms = 0;
    for (double t : ws.near_ms) near_ms += t;
    const auto t2 = clock::now();
    ws.features.compute(base.normals, base.surfaces, pool);
    // The closures' areas are counted once, before the pairs share them; each block of pairs
    // keeps its own memo of the pair being evaluated.
    assembly_relations::detail::EvidenceMemo frame_memo;
    assembly_relations::detail::count_closure_areas(AssemblyContext{base, ws.contours, ws.candidates, ws.grouping, ws.features, frame_memo}, pool);
    const std::size_t n = ws.candidates.pairs.size(), block = 8;
    ws.pair_features.resize(n);
    parallel_for(pool, (n + block - 1) / block, [&](std::size_t b) {
      assembly_relations::detail::EvidenceMemo memo;
      memo.counted = &frame_memo.closure_area;
      const AssemblyContext ctx{base, ws.contours, ws.candidates, ws.grouping, ws.features, memo};
      for (std::size_t k = b * block; k < std::min(n, (b + 1) * block); ++k) relations.evaluate(ctx, ws.candidates.pairs[k], ws.pair_features[k]);
    });
    const auto t3 = clock::now();
    ws.timings.candidates = ms(t0, t1) + near_ms;
    ws.timings.grouping = grouping_ms;
    ws.timings.relations = ms(t2, t3);
  }

  /// P(same) of every candidate pair of ws, mapped for a partition of prior p0 (see neutral_p);
  /// with a pool, by blocks of pairs on its threads (the same values).
  void classify(double p0, Workspace& ws, ThreadPool* pool = nullptr) const {
    const auto t0 = std::chrono::steady_clock::now();
    if (classifier.dim() != Relations::size)
      throw InvalidArgument("AssemblyLevel: classifier expects " + std::to_string(classifier.dim()) + " features but the assembly RelationSet has " +
                            std::to_string(Relations::size) +
                            " (load a model folder with an assembly model, or set assembly.params.enabled = false)");
    if (!(params.neutral_p > 0 && params.neutral_p < 1))
      throw InvalidArgument("AssemblyLevel::Params::neutral_p must be in (0, 1), got " + std::to_string(params.neutral_p));
    auto logit = [](double p) { return std::log(p / (1 - p)); };
    const double shift = logit(p0) - logit(params.neutral_p);
    ws.probability.resize(ws.pair_features.size());
    parallel_for_blocks(pool, ws.pair_features.size(), 8, [&](std::size_t k) {
      const double p = std::clamp(classifier.probability(ws.pair_features[k].data(), Relations::size), 1e-6, 1 - 1e-6);
      ws.probability[k] = 1.0 / (1.0 + std::exp(-(logit(p) + shift)));
    });
    ws.timings.classification = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
};

/// No assembly level: the Segmenter is the structural-only SVM_st, with nothing of the level compiled in.
struct NoAssembly {
  static constexpr bool compiled = false;  ///< nothing of the level is compiled in
  /// No parameters.
  struct Params {};
  /// Its parameters, checked at each call that uses them.
  Params params;
  bool active() const { return false; }  ///< never runs
};

}  // namespace gestalt
