#pragma once
/// \file training_pairs.hpp
/// Training data of the assembly level from ground truth (thesis §4.7.4): the candidate pairs
/// of a frame (assembly/candidates.hpp) between the structural groups that the segmenter's own
/// structural level gives it — the pairs the level judges at run time — labelled by the surfaces'
/// majority mOSD objects. mOSD gives the disjoint visible parts of one object one object id
/// (label / 10), so a pair on one object is positive (1); a pair on two objects, or on an object
/// and the table, negative (0); pairs of table surfaces or of unlabelled surfaces are skipped, as
/// for the structural pairs (learn/training_pairs.hpp).
#include <cstdint>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/learn/training_pairs.hpp"
#include "gestalt/structural/features.hpp"

namespace gestalt {

/// Appends the labelled assembly pairs of one frame to X and y; seg's structural classifier must
/// be trained. With only_object > 0 only pairs with a surface of that object are taken
/// (composites).
template <class Seg>
void append_assembly_pairs(const Seg& seg, const RgbdFrame& f, const LabelImage& gt, typename Seg::Workspace& ws,
                           std::vector<typename decltype(Seg::assembly)::RelationVector>& X, std::vector<int>& y, std::uint32_t only_object = 0) {
  detail::require(gt.width() == f.width() && gt.height() == f.height(), "append_assembly_pairs: labels and frame differ in size");
  seg.structural_groups(f, ws);
  const SurfaceSet& S = ws.result.surfaces;
  const RelationContext ctx{f, ws.normal_map, S, ws.graph, ws.features};
  seg.assembly.compute_relations(ctx, ws.components, ws.assembly);
  std::vector<std::uint32_t> owner;
  detail::surface_owners(S, gt, owner);
  const auto& pairs = ws.assembly.candidates.pairs;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const std::uint32_t a = owner[std::size_t(pairs[k].a)], b = owner[std::size_t(pairs[k].b)];
    if (!detail::labelled_pair(a, b, only_object)) continue;
    X.push_back(ws.assembly.pair_features[k]);
    y.push_back(a == b && a >= 2 ? 1 : 0);
  }
}

}  // namespace gestalt
