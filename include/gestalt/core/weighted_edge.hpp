#pragma once
/// \file weighted_edge.hpp
/// The data between classification and partition.

namespace gestalt {

/// An edge of the patch graph with weight w ∈ [0, 1] (1 − P(same)) and the length of the
/// border it stands for (the Segmenter sets the number of 3D border pixel pairs; a partitioner may
/// ignore it).
struct WeightedEdge {
  int a = 0;          ///< one node (surface)
  int b = 0;          ///< the other node
  double w = 1;       ///< 1 − P(same), in [0, 1]
  double length = 1;  ///< the border it stands for (pixel pairs)
};

}  // namespace gestalt
