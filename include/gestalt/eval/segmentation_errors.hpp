#pragma once
/// \file segmentation_errors.hpp
/// Where the structural level's errors come from, surface by surface: of every ground-truth
/// object's pixels that end up outside its best-matching predicted object (a split), and of every
/// predicted object's pixels that belong to another object than its own (a merge), which decision
/// is to blame — the classifier's P(same) on the edge that would have joined (or did join) them,
/// the partition that did not follow it, a depth step, no edge at all (two pieces that are not
/// neighbours: the assembly level's case), or the support plane taking the piece. Surfaces are
/// assigned to the ground-truth object most of their scored pixels belong to.
#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include "gestalt/core/image.hpp"
#include "gestalt/core/mosd.hpp"

namespace gestalt {

/// Pixel counts by cause (sums over frames).
struct SegmentationErrors {
  // Splits: pixels of a ground-truth object outside its best-matching predicted object, by the
  // strongest edge from their surface to that object's main part (or, lacking one, to another
  // surface of the same object).
  double split_classifier = 0;    ///< a 3D-neighbour edge with P(same) < 0.5
  double split_partition = 0;     ///< a 3D-neighbour edge with P(same) >= 0.5 the partition did not join
  double split_depth_step = 0;    ///< only edges across a depth step (2D but not 3D neighbours)
  double split_not_adjacent = 0;  ///< no edge at all: pieces apart in the image (occlusion)
  double split_support = 0;       ///< the surface went to the table or to no object
  // Merges: pixels of a predicted object belonging to another ground-truth object than its main one.
  double merge_classifier = 0;  ///< joined by an edge across the two objects with P(same) >= 0.5
  double merge_partition = 0;   ///< every such edge below 0.5: the partition joined them anyway
  double merge_table = 0;       ///< pixels of the table inside a predicted object
  double object_pixels = 0;     ///< scored ground-truth object pixels (the denominator of the splits)
  std::size_t frames = 0;       ///< frames summed
  /// Relation vectors of the 3D-neighbour edges between labelled surfaces (not table–table), summed
  /// by how the classifier judged them: which relations the wrong decisions look like.
  enum EdgeGroup {
    same_joined,       ///< same object, P(same) >= 0.5
    same_apart,        ///< same object, P(same) < 0.5
    different_apart,   ///< different objects, P(same) < 0.5
    different_joined,  ///< different objects, P(same) >= 0.5
    edge_groups        ///< the number of groups
  };
  std::vector<double> relation_sum[edge_groups];  ///< per group: the relation vectors' sum
  double edges[edge_groups] = {0, 0, 0, 0};       ///< per group: the edges summed
  /// Mean of relation k over the edges of group g (NaN where the group is empty).
  double relation_mean(int g, std::size_t k) const {
    return edges[g] > 0 && k < relation_sum[g].size() ? relation_sum[g][k] / edges[g] : std::numeric_limits<double>::quiet_NaN();
  }

  /// All split pixels.
  double splits() const { return split_classifier + split_partition + split_depth_step + split_not_adjacent + split_support; }
  /// All merged pixels (the table's not included).
  double merges() const { return merge_classifier + merge_partition; }
  /// Adds o's sums and counts.
  SegmentationErrors& operator+=(const SegmentationErrors& o) {
    split_classifier += o.split_classifier, split_partition += o.split_partition, split_depth_step += o.split_depth_step;
    split_not_adjacent += o.split_not_adjacent, split_support += o.split_support;
    merge_classifier += o.merge_classifier, merge_partition += o.merge_partition, merge_table += o.merge_table;
    object_pixels += o.object_pixels, frames += o.frames;
    for (int g = 0; g < edge_groups; ++g) {
      edges[g] += o.edges[g];
      if (relation_sum[g].size() < o.relation_sum[g].size()) relation_sum[g].resize(o.relation_sum[g].size(), 0.0);
      for (std::size_t k = 0; k < o.relation_sum[g].size(); ++k) relation_sum[g][k] += o.relation_sum[g][k];
    }
    return *this;
  }
};

/// Attributes the errors of one segmented frame. ws is a Segmenter::Workspace after segment()
/// (its surfaces, graph, weighted edges with their graph edges, and objects); truth the scored
/// labels (scored_labels).
template <class Workspace>
SegmentationErrors attribute_segmentation_errors(const Workspace& ws, const LabelImage& truth) {
  const auto& R = ws.result;
  const auto& S = R.surfaces;
  const std::size_t n = S.size();
  SegmentationErrors e;
  e.frames = 1;
  // Ground-truth object of every surface (0 none, 1 table, >= 2 objects) and its pixel count.
  std::uint32_t max_id = 1;
  for (std::size_t i = 0; i < truth.size(); ++i) max_id = std::max(max_id, gt_object_id(truth[i]));
  const std::size_t G = std::size_t(max_id) + 1;
  std::vector<double> count(n * G, 0.0);
  for (std::size_t i = 0; i < truth.size() && i < S.map.labels.size(); ++i) {
    const std::int32_t k = S.map.labels[i];
    if (k < 0 || truth[i] == kUnscoredLabel) continue;
    count[std::size_t(k) * G + gt_object_id(truth[i])] += 1;
  }
  for (std::size_t i = 0; i < truth.size(); ++i) e.object_pixels += gt_object_id(truth[i]) >= 2;
  std::vector<std::uint32_t> gt(n, 0);
  std::vector<double> px(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    double best = 0;
    for (std::size_t g = 0; g < G; ++g) {
      px[k] += count[k * G + g];
      if (g > 0 && count[k * G + g] > best) best = count[k * G + g], gt[k] = std::uint32_t(g);
    }
  }
  std::vector<int> obj(n, -1);
  for (std::size_t o = 0; o < R.objects.size(); ++o)
    for (int k : R.objects[o].surfaces) obj[std::size_t(k)] = int(o);
  // Best-matching predicted object of every ground-truth object, and main object of every prediction.
  const std::size_t P = R.objects.size();
  std::vector<double> overlap(G * (P + 1), 0.0);
  for (std::size_t k = 0; k < n; ++k)
    if (obj[k] >= 0)
      for (std::size_t g = 2; g < G; ++g) overlap[g * (P + 1) + std::size_t(obj[k])] += count[k * G + g];
  std::vector<int> best_of(G, -1), main_of(P, -1);
  for (std::size_t g = 2; g < G; ++g) {
    double b = 0;
    for (std::size_t o = 0; o < P; ++o)
      if (overlap[g * (P + 1) + o] > b) b = overlap[g * (P + 1) + o], best_of[g] = int(o);
  }
  for (std::size_t o = 0; o < P; ++o) {
    double b = 0;
    for (std::size_t g = 2; g < G; ++g)
      if (overlap[g * (P + 1) + o] > b) b = overlap[g * (P + 1) + o], main_of[o] = int(g);
  }
  // Edges by surface: P(same) of 3D neighbours (1 − w), −1 marks a depth step.
  std::vector<std::vector<std::pair<int, double>>> adj(n);
  for (std::size_t q = 0; q < ws.weighted.size(); ++q) {
    const auto& w = ws.weighted[q];
    // edge_index < 0: an assembly pair, judged by the assembly classifier like a 3D neighbour by
    // the structural one (its relation means are not kept: they are other relations).
    const bool assembly = ws.edge_index[q] < 0;
    const std::size_t k = assembly ? 0 : std::size_t(ws.edge_index[q]);
    const bool is3d = !assembly && ws.graph.edges[k].neighbors_3d;
    const double p = is3d || assembly ? 1.0 - w.w : -1.0;
    adj[std::size_t(w.a)].push_back({w.b, p});
    adj[std::size_t(w.b)].push_back({w.a, p});
    const std::uint32_t ga = gt[std::size_t(w.a)], gb = gt[std::size_t(w.b)];
    if (!is3d || ga == 0 || gb == 0 || (ga == 1 && gb == 1) || k >= ws.edge_features.size()) continue;
    const bool same = ga == gb, joined = p >= 0.5;
    const int g = same ? (joined ? SegmentationErrors::same_joined : SegmentationErrors::same_apart)
                       : (joined ? SegmentationErrors::different_joined : SegmentationErrors::different_apart);
    const auto& f = ws.edge_features[k];
    auto& sum = e.relation_sum[g];
    if (sum.size() < f.size()) sum.resize(f.size(), 0.0);
    for (std::size_t r = 0; r < f.size(); ++r) sum[r] += double(f[r]);
    e.edges[g] += 1;
  }
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t g = gt[k];
    if (g < 2) {
      if (g == 1 && obj[k] >= 0) e.merge_table += count[k * G + 1];
      continue;
    }
    const double mine = count[k * G + g];
    if (obj[k] >= 0 && main_of[std::size_t(obj[k])] >= 0 && std::uint32_t(main_of[std::size_t(obj[k])]) != g) {
      // A merge: this surface sits in another object's prediction.
      bool strong = false;
      for (const auto& [j, p] : adj[k])
        if (obj[std::size_t(j)] == obj[k] && gt[std::size_t(j)] != g && p >= 0.5) strong = true;
      (strong ? e.merge_classifier : e.merge_partition) += mine;
    }
    if (obj[k] >= 0 && obj[k] == best_of[g]) continue;
    if (obj[k] < 0) {
      e.split_support += mine;
      continue;
    }
    // A split: the strongest edge to the object's main part, else to any other surface of the object.
    auto strongest = [&](bool to_main) {
      double best = -2;
      for (const auto& [j, p] : adj[k]) {
        if (gt[std::size_t(j)] != g) continue;
        if (to_main ? obj[std::size_t(j)] != best_of[g] : obj[std::size_t(j)] == obj[k]) continue;
        best = std::max(best, p);
      }
      return best;
    };
    double p = strongest(true);
    if (p < -1.5) p = strongest(false);
    if (p < -1.5)
      e.split_not_adjacent += mine;
    else if (p < 0)
      e.split_depth_step += mine;
    else if (p < 0.5)
      e.split_classifier += mine;
    else
      e.split_partition += mine;
  }
  return e;
}

}  // namespace gestalt
