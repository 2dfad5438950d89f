#pragma once
/// \file presegmentation.hpp
/// Pre-segmentation quality (§4.5.3): every patch is assigned to the ground-truth object, or the
/// table, it overlaps most. Over all ground-truth objects (mOSD labels >= 20, parts merged by L/10;
/// the table is not an object): tp = object pixels in patches assigned to that object, fn = object
/// pixels in patches assigned elsewhere (over-segmentation), fp = pixels of something else in
/// patches assigned to an object (under-segmentation). F_os = fn / (tp + fn), F_us = fp / (tp + fn).
/// Pixels labelled kUnscoredLabel (no valid depth; eval/ground_truth.hpp) count nowhere: their
/// object id is 0, which no count includes.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/core/mosd.hpp"
#include "gestalt/core/patch_map.hpp"

namespace gestalt {

/// Pixel counts of one or many frames.
struct PresegmentationCounts {
  double tp = 0;                                                     ///< object pixels in patches assigned to that object
  double fp = 0;                                                     ///< pixels of something else in patches assigned to an object
  double fn = 0;                                                     ///< object pixels in patches assigned elsewhere
  std::size_t patches = 0;                                           ///< patches counted
  std::size_t frames = 0;                                            ///< frames counted
  double fos() const { return tp + fn > 0 ? fn / (tp + fn) : 0.0; }  ///< F_os: over-segmentation
  double fus() const { return tp + fn > 0 ? fp / (tp + fn) : 0.0; }  ///< F_us: under-segmentation
  double patches_per_frame() const { return frames ? double(patches) / double(frames) : 0.0; }  ///< mean patches per frame
  /// Adds o's counts.
  PresegmentationCounts& operator+=(const PresegmentationCounts& o) {
    tp += o.tp; fp += o.fp; fn += o.fn; patches += o.patches; frames += o.frames;
    return *this;
  }
};

/// Scores a label image of segments (any ids; negative = none) against mOSD ground truth.
template <class SegmentLabelAt>
PresegmentationCounts score_segments(std::size_t num_segments, SegmentLabelAt&& segment_of, const LabelImage& gt) {
  std::uint32_t max_id = 1;
  for (auto l : gt.storage()) max_id = std::max(max_id, gt_object_id(l));
  // overlap[s * (max_id + 1) + g]
  const std::size_t G = std::size_t(max_id) + 1;
  std::vector<std::uint32_t> overlap(num_segments * G, 0);
  for (std::size_t i = 0; i < gt.size(); ++i) {
    const long s = segment_of(i);
    if (s < 0) continue;
    ++overlap[std::size_t(s) * G + gt_object_id(gt[i])];
  }
  PresegmentationCounts c;
  c.frames = 1;
  for (std::size_t s = 0; s < num_segments; ++s) {
    std::size_t best = 0;
    std::uint32_t best_n = 0, total = 0;
    for (std::size_t g = 1; g < G; ++g) {
      total += overlap[s * G + g];
      if (overlap[s * G + g] > best_n) { best_n = overlap[s * G + g]; best = g; }
    }
    if (total == 0) continue;
    ++c.patches;
    for (std::size_t g = 2; g < G; ++g) {
      const double n = overlap[s * G + g];
      if (g == best) c.tp += n;
      else c.fn += n;
    }
    if (best >= 2) c.fp += double(total - best_n);
  }
  // Object pixels in no segment at all are lost too.
  for (std::size_t i = 0; i < gt.size(); ++i)
    if (gt_object_id(gt[i]) >= 2 && segment_of(i) < 0) c.fn += 1;
  return c;
}

/// Scores a PatchMap against mOSD ground truth labels of the same size.
inline PresegmentationCounts score_presegmentation(const PatchMap& pm, const LabelImage& gt) {
  detail::require(pm.labels.width() == gt.width() && pm.labels.height() == gt.height(),
                  "score_presegmentation: patch labels and ground truth differ in size");
  return score_segments(pm.size(), [&](std::size_t i) { return long(pm.labels[i]); }, gt);
}

}  // namespace gestalt
