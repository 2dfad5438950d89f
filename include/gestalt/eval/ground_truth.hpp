#pragma once
/// \file ground_truth.hpp
/// The ground truth every metric scores against: a labelled frame's labels with the points that
/// have no valid depth set to kUnscoredLabel. Such a point is in no cloud a segmenter sees, so
/// whatever its annotation says, it is neither an object pixel to find nor a pixel a prediction
/// can be wrong on (docs/protocol.md). The metrics in eval/ skip kUnscoredLabel pixels.
#include <cstddef>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/core/mosd.hpp"

namespace gestalt {

/// lf.labels with kUnscoredLabel on every pixel whose point is not valid.
inline LabelImage scored_labels(const LabeledFrame& lf) {
  detail::require(lf.labels.width() == lf.frame.width() && lf.labels.height() == lf.frame.height(), "scored_labels: labels and frame differ in size");
  LabelImage out = lf.labels;
  for (std::size_t i = 0; i < out.size(); ++i)
    if (!lf.frame.valid(i)) out[i] = kUnscoredLabel;
  return out;
}

/// Pixels that carry an object label (>= 10) but no valid depth: what scored_labels removes from
/// the ground truth.
inline std::size_t unscored_object_pixels(const LabeledFrame& lf) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < lf.labels.size() && i < lf.frame.size(); ++i)
    n += lf.labels[i] >= 10 && lf.labels[i] != kUnscoredLabel && !lf.frame.valid(i);
  return n;
}

}  // namespace gestalt
