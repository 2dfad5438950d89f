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
#include "gestalt/learn/classifier.hpp"

namespace gestalt {

/// How the candidate pairs between two structural groups speak together in the partition
/// (AssemblyLevel::Params::join).
enum class AssemblyJoin { sum, mean, max };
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

/// Wall-clock milliseconds of the assembly level's parts in the last frame.
struct AssemblyTimings {
  double candidates = 0, grouping = 0, relations = 0, classification = 0;
};

template <class Relations = AssemblyRelations, class Classifier = SvmClassifier>
struct AssemblyLevel {
  static_assert(check_classifier<Classifier>());
  static constexpr bool compiled = true;
  using RelationVector = typename Relations::Vector;

  struct Params {
    bool enabled = true;  ///< false: the segmenter runs as without the level (SVM_st)
    AssemblyCandidates::Params candidates{};
    ContourGrouping::Params grouping{};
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
    Join join = Join::mean;
  };

  Params params;
  Relations relations;
  Classifier classifier;

  struct Workspace {
    SurfaceContours contours;
    AssemblyCandidates candidates;
    ContourGrouping grouping;
    AssemblyFeatures features;
    std::vector<RelationVector> pair_features;  ///< relation vector of every candidate pair
    std::vector<double> probability;            ///< P(same) of every candidate pair (after classify)
    AssemblyTimings timings;
  };

  bool active() const { return params.enabled; }

  /// Candidates and their relations. groups: a structural group per surface, or empty (all
  /// pairs, for training).
  void compute_relations(const RelationContext& base, const std::vector<int>& groups, Workspace& ws) const {
    using clock = std::chrono::steady_clock;
    auto ms = [](clock::time_point a, clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    const auto t0 = clock::now();
    ws.contours.compute(base.frame, base.normals, base.surfaces);
    ws.candidates.find(base.surfaces, ws.contours, groups, params.candidates);
    const auto t1 = clock::now();
    // Only surfaces in some candidate pair need their contours grouped.
    std::vector<char> use(base.surfaces.size(), 0);
    for (const auto& e : ws.candidates.pairs) use[std::size_t(e.a)] = use[std::size_t(e.b)] = 1;
    ws.grouping.compute(base.surfaces, ws.contours, use, params.grouping);
    const auto t2 = clock::now();
    ws.features.compute(base.normals, base.surfaces);
    assembly_relations::detail::EvidenceMemo evidence;
    const AssemblyContext ctx{base, ws.contours, ws.candidates, ws.grouping, ws.features, evidence};
    ws.pair_features.resize(ws.candidates.pairs.size());
    for (std::size_t k = 0; k < ws.candidates.pairs.size(); ++k) relations.evaluate(ctx, ws.candidates.pairs[k], ws.pair_features[k]);
    const auto t3 = clock::now();
    ws.timings.candidates = ms(t0, t1);
    ws.timings.grouping = ms(t1, t2);
    ws.timings.relations = ms(t2, t3);
  }

  /// P(same) of every candidate pair of ws, mapped for a partition of prior p0 (see neutral_p).
  void classify(double p0, Workspace& ws) const {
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
    for (std::size_t k = 0; k < ws.pair_features.size(); ++k) {
      const double p = std::clamp(classifier.probability(ws.pair_features[k].data(), Relations::size), 1e-6, 1 - 1e-6);
      ws.probability[k] = 1.0 / (1.0 + std::exp(-(logit(p) + shift)));
    }
    ws.timings.classification = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
};

/// No assembly level: the Segmenter is the structural-only SVM_st, with nothing of the level compiled in.
struct NoAssembly {
  static constexpr bool compiled = false;
  struct Params {};
  Params params;
  bool active() const { return false; }
};

}  // namespace gestalt
