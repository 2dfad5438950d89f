#pragma once
/// \file patch_map.hpp
/// The result of pre-segmentation: every valid pixel belongs to one patch; per patch its pixels,
/// centroid, mean normal and least-squares plane; and the 2D/3D adjacency between patches.
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/image.hpp"

namespace gestalt {

/// One patch of a PatchMap. Its pixels are PatchMap::pixels[first, first + count).
struct Patch {
  std::uint32_t first = 0;                                ///< its first pixel in PatchMap::pixels
  std::uint32_t count = 0;                                ///< its pixels
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();     ///< mean point (metres)
  Eigen::Vector3f mean_normal = Eigen::Vector3f::Zero();  ///< normalised mean of pixel normals (zero if none valid)
  /// Total-least-squares plane (n, d) with n·p + d = 0, |n| = 1, n towards the camera.
  Eigen::Vector4f plane = Eigen::Vector4f::Zero();
  float plane_rms = 0;      ///< RMS point-to-plane distance (metres)
  float curvature = 0;      ///< λ0 / (λ0 + λ1 + λ2) of the patch's point covariance
  bool unknown = false;     ///< made of leftover pixels that no planar patch took
  ///@{
  int u_min = 0, v_min = 0, u_max = -1, v_max = -1;  ///< pixel bounding box (inclusive)
  ///@}
};

/// Adjacency of two patches a < b: border_2d counts 4-neighbour pixel pairs across their border,
/// border_3d those of them whose points are closer than the 3D neighbour distance (kNeighbor3dFactor·z, core/constants.hpp).
struct PatchAdjacency {
  std::int32_t a = 0;                                  ///< the lower patch index
  std::int32_t b = 0;                                  ///< the higher patch index
  std::uint32_t border_2d = 0;                         ///< 4-neighbour pixel pairs across the border
  std::uint32_t border_3d = 0;                         ///< of them, those close in 3D
  bool neighbors_3d() const { return border_3d > 0; }  ///< some border pair is close in 3D
};

/// Pre-segmentation of one frame. labels holds the patch index per pixel, -1 for pixels in no
/// patch (invalid depth). Buffers are reused across frames; the clusterer that fills it keeps its
/// scratch in its own Workspace.
struct PatchMap {
  Image<std::int32_t> labels;              ///< patch index per pixel, −1 in no patch
  std::vector<Patch> patches;              ///< the patches
  std::vector<std::uint32_t> pixels;       ///< pixel indices grouped by patch
  std::vector<PatchAdjacency> adjacency;   ///< sorted by (a, b), one entry per 2D-neighbouring pair

  std::size_t size() const { return patches.size(); }  ///< patches
  /// The pixel indices of patch k.
  const std::uint32_t* begin(std::size_t k) const { return pixels.data() + patches[k].first; }
  /// Past the last pixel index of patch k.
  const std::uint32_t* end(std::size_t k) const { return pixels.data() + patches[k].first + patches[k].count; }
  /// The adjacency entry of patches a and b, or nullptr when they do not touch in the image.
  const PatchAdjacency* find_adjacency(int a, int b) const {
    if (a > b) std::swap(a, b);
    std::size_t lo = 0, hi = adjacency.size();
    while (lo < hi) {
      const std::size_t mid = (lo + hi) / 2;
      const auto& e = adjacency[mid];
      if (e.a < a || (e.a == a && e.b < b)) lo = mid + 1;
      else hi = mid;
    }
    return (lo < adjacency.size() && adjacency[lo].a == a && adjacency[lo].b == b) ? &adjacency[lo] : nullptr;
  }
};

}  // namespace gestalt
