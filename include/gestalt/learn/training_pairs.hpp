#pragma once
/// \file training_pairs.hpp
/// Training data of the structural level from ground truth (seed §4.7.4): the labelled
/// 3D-neighbour pairs of surfaces of a frame, and the depth-step pairs behind
/// Segmenter::Params::depth_step_same. Works with any segmenter type that has
/// compute_relations(frame, workspace) and a Workspace holding graph, result and edge_features.
#include <cstdint>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/mosd.hpp"
#include "gestalt/core/surface_set.hpp"

namespace gestalt {

namespace detail {
/// The majority mOSD object id of every surface (0: unlabelled, 1: table, >= 2: objects).
inline void surface_owners(const SurfaceSet& S, const LabelImage& gt, std::vector<std::uint32_t>& owner) {
  owner.assign(S.size(), 0);
  std::vector<std::uint32_t> count;
  for (std::size_t k = 0; k < S.size(); ++k) {
    std::uint32_t best = 0, best_n = 0;
    count.clear();
    for (auto it = S.map.begin(k); it != S.map.end(k); ++it) {
      const std::uint32_t g = gt_object_id(gt[*it]);
      if (g >= count.size()) count.resize(g + 1, 0);
      if (++count[g] > best_n) {
        best_n = count[g];
        best = g;
      }
    }
    owner[k] = best;
  }
}
/// Whether a pair of surface owners is labelled for training (see append_training_pairs).
inline bool labelled_pair(std::uint32_t a, std::uint32_t b, std::uint32_t only_object) {
  if (a == 0 || b == 0) return false;
  if (a == 1 && b == 1) return false;
  return only_object == 0 || a == only_object || b == only_object;
}
}  // namespace detail

/// Training pairs of one frame from ground truth (§4.7.4): every surface takes its majority
/// mOSD object id; a 3D-neighbour pair of surfaces on the same object is positive (1), on two
/// different objects or on an object and the table negative (0); pairs involving only the table,
/// or unlabelled surfaces, are skipped. Appends rows to X (as a vector of vectors) and y. With
/// only_object > 0, only pairs with a surface of that object are taken (the pasted object of a
/// composite, see learn/composite.hpp: the rest of the frame repeats its source).
template <class Seg>
void append_training_pairs(const Seg& seg, const RgbdFrame& f, const LabelImage& gt, typename Seg::Workspace& ws,
                           std::vector<typename Seg::RelationVector>& X, std::vector<int>& y, std::uint32_t only_object = 0) {
  detail::require(gt.width() == f.width() && gt.height() == f.height(), "append_training_pairs: labels and frame differ in size");
  seg.compute_relations(f, ws);
  std::vector<std::uint32_t> owner;
  detail::surface_owners(ws.result.surfaces, gt, owner);
  for (std::size_t k = 0; k < ws.graph.edges.size(); ++k) {
    const auto& e = ws.graph.edges[k];
    if (!e.neighbors_3d) continue;
    const std::uint32_t a = owner[std::size_t(e.a)], b = owner[std::size_t(e.b)];
    if (!detail::labelled_pair(a, b, only_object)) continue;
    X.push_back(ws.edge_features[k]);
    y.push_back(a == b && a >= 2 ? 1 : 0);
  }
}

/// Counts of the depth-step pairs of one frame whose relations ws holds (after compute_relations
/// or append_training_pairs on that frame): 2D neighbours that are not 3D neighbours, labelled
/// by the rules of append_training_pairs; `same` of the `total` lie on one object.
struct DepthStepCounts {
  std::size_t same = 0;   ///< pairs on one object
  std::size_t total = 0;  ///< depth-step pairs
  /// Adds o's counts.
  DepthStepCounts& operator+=(const DepthStepCounts& o) {
    same += o.same;
    total += o.total;
    return *this;
  }
};
/// The depth-step pairs of the frame ws last segmented, against ground truth gt; only_object:
/// only pairs touching that object (label / 10), 0 for all.
template <class Workspace>
DepthStepCounts count_depth_step_pairs(const Workspace& ws, const LabelImage& gt, std::uint32_t only_object = 0) {
  const SurfaceSet& S = ws.result.surfaces;
  detail::require(gt.width() == S.map.labels.width() && gt.height() == S.map.labels.height(),
                  "count_depth_step_pairs: labels and the workspace's frame differ in size");
  std::vector<std::uint32_t> owner;
  detail::surface_owners(S, gt, owner);
  DepthStepCounts c;
  for (const auto& e : ws.graph.edges) {
    if (e.neighbors_3d) continue;
    const std::uint32_t a = owner[std::size_t(e.a)], b = owner[std::size_t(e.b)];
    if (!detail::labelled_pair(a, b, only_object)) continue;
    ++c.total;
    c.same += a == b ? 1 : 0;
  }
  return c;
}
/// Segmenter::Params::depth_step_same from counts: the share on one object, smoothed as
/// (same + 1) / (total + 2) so that few pairs give a value near 1/2, never 0 or 1.
inline double depth_step_estimate(const DepthStepCounts& c) { return (double(c.same) + 1.0) / (double(c.total) + 2.0); }

}  // namespace gestalt
