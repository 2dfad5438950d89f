#pragma once
/// \file depth_edge_clusterer.hpp
/// A second, deliberately simple Clusterer: connected components of 4-neighbours that are
/// 3D-close (‖p − q‖ < close_factor·z) and whose normals differ by less than max_angle. It has no
/// running model, so it chains slowly curving surfaces into one patch; it exists to prove the
/// Clusterer seam and as a fast baseline.
#include <cmath>
#include <vector>

#include "gestalt/core/constants.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/signal/normals_clustering.hpp"
#include "gestalt/signal/patch_stats.hpp"

namespace gestalt {

/// A simpler Clusterer than NormalsClusterer: connected components of 4-neighbours that are
/// close in 3D and have similar normals (the seed's depth-edge segmentation).
struct DepthEdgeClusterer {
  /// When two neighbours join.
  struct Params {
    double close_factor = 0.01;  ///< neighbours closer than close_factor·z (metres) are connected
    double max_angle = 0.35;     ///< and their normals differ by less than this (radians)
    int min_patch_size = 50;     ///< smaller components are kept but flagged unknown
    double neighbor_3d_factor = kNeighbor3dFactor;  ///< 3D adjacency: border points closer than factor·z
  };
  /// Its parameters, checked at each call that uses them.
  Params params;

  /// Buffers reused across frames (one per thread).
  struct Workspace {
    ///@{
    /// Scratch kept only for its allocations: contents are not part of the API.
    std::vector<std::uint32_t> queue;
    std::vector<std::uint8_t> unknown;
    PatchStatsScratch stats;
    ///@}
  };

  /// As below with buffers of its own (allocates).
  void cluster(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm) const {
    Workspace ws;
    cluster(f, nm, pm, ws);
  }

  /// Labels every valid pixel of f with a patch and fills pm, with the buffers of ws.
  void cluster(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, Workspace& ws) const {
    detail::require(params.close_factor > 0 && std::isfinite(params.close_factor), "DepthEdgeClusterer::Params::close_factor must be finite and > 0");
    detail::require(params.max_angle > 0 && std::isfinite(params.max_angle), "DepthEdgeClusterer::Params::max_angle must be finite and > 0");
    detail::require(params.min_patch_size >= 0, "DepthEdgeClusterer::Params::min_patch_size must be >= 0");
    detail::require(params.neighbor_3d_factor > 0 && std::isfinite(params.neighbor_3d_factor),
                    "DepthEdgeClusterer::Params::neighbor_3d_factor must be finite and > 0");
    detail::require(nm.width == f.width() && nm.height == f.height(), "DepthEdgeClusterer::cluster: normal map and frame differ in size");
    const int W = f.width(), H = f.height();
    const std::size_t n = f.size();
    pm.labels.resize(W, H, -1);
    auto& queue = ws.queue;
    queue.resize(n);
    auto& unknown = ws.unknown;
    unknown.clear();
    const float cos_max = float(std::cos(params.max_angle));
    const float cf = float(params.close_factor);
    std::int32_t next = 0;
    auto connected = [&](std::size_t i, std::size_t j) {
      if (!f.valid(j)) return false;
      const auto p = f.point(i), q = f.point(j);
      const float d = cf * std::min(p.z(), q.z());
      if ((p - q).squaredNorm() >= d * d) return false;
      if (nm.valid[i] && nm.valid[j]) return nm.normals[i].dot(nm.normals[j]) > cos_max;
      return true;  // pixels without a normal join by proximity alone
    };
    for (std::size_t s = 0; s < n; ++s) {
      if (!f.valid(s) || pm.labels[s] >= 0) continue;
      std::size_t head = 0, tail = 0;
      queue[tail++] = std::uint32_t(s);
      pm.labels[s] = next;
      while (head < tail) {
        const std::uint32_t i = queue[head++];
        const int u = int(i % std::uint32_t(W)), v = int(i / std::uint32_t(W));
        const std::uint32_t nb[4] = {i - 1, i + 1, i - std::uint32_t(W), i + std::uint32_t(W)};
        const bool ok[4] = {u > 0, u + 1 < W, v > 0, v + 1 < H};
        for (int q = 0; q < 4; ++q)
          if (ok[q] && pm.labels[nb[q]] < 0 && connected(i, nb[q])) {
            pm.labels[nb[q]] = next;
            queue[tail++] = nb[q];
          }
      }
      unknown.push_back(tail < std::size_t(params.min_patch_size) ? 1 : 0);
      ++next;
    }
    finalize_patch_map(f, nm, pm, std::size_t(next), unknown, params.neighbor_3d_factor, ws.stats);
  }
};

}  // namespace gestalt
