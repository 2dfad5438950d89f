#pragma once
/// \file patch_stats.hpp
/// Turns a patch label image into a complete PatchMap (pixel lists, centroids, mean normals,
/// total-least-squares planes, 2D/3D adjacency). Shared by every Clusterer.
#include <algorithm>
#include <cmath>

#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/core/patch_map.hpp"
#include "gestalt/signal/detail/eigen3.hpp"

namespace gestalt {

/// Fills pm.patches, pm.pixels and pm.adjacency from pm.labels (patch ids 0..num_patches-1, -1
/// none). unknown[k] marks leftover patches (may be empty). neighbor_3d_factor: border pairs
/// closer than factor·z count as 3D neighbours (0.007 in §4.7).
inline void finalize_patch_map(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, std::size_t num_patches,
                               const std::vector<std::uint8_t>& unknown, double neighbor_3d_factor = 0.007) {
  const int W = f.width(), H = f.height();
  const std::size_t n = f.size();
  pm.patches.assign(num_patches, Patch{});
  auto& counts = pm.scratch.counts;
  counts.assign(num_patches + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (pm.labels[i] >= 0) ++counts[std::size_t(pm.labels[i]) + 1];
  for (std::size_t k = 0; k < num_patches; ++k) counts[k + 1] += counts[k];
  pm.pixels.resize(counts[num_patches]);
  for (std::size_t k = 0; k < num_patches; ++k) {
    pm.patches[k].first = counts[k];
    pm.patches[k].count = counts[k + 1] - counts[k];
    pm.patches[k].unknown = k < unknown.size() && unknown[k];
  }
  for (std::size_t i = 0; i < n; ++i)
    if (pm.labels[i] >= 0) pm.pixels[counts[std::size_t(pm.labels[i])]++] = std::uint32_t(i);
  for (std::size_t k = 0; k < num_patches; ++k) {
    Patch& P = pm.patches[k];
    if (P.count == 0) continue;
    // Two passes for numerically sound covariance: mean, then centred sums.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero(), nsum = Eigen::Vector3d::Zero();
    P.u_min = W; P.v_min = H; P.u_max = -1; P.v_max = -1;
    for (auto it = pm.begin(k); it != pm.end(k); ++it) {
      mean += f.point(std::size_t(*it)).cast<double>();
      if (nm.valid.size() == n && nm.valid[*it]) nsum += nm.normals[*it].cast<double>();
      const int u = int(*it % std::uint32_t(W)), v = int(*it / std::uint32_t(W));
      P.u_min = std::min(P.u_min, u); P.u_max = std::max(P.u_max, u);
      P.v_min = std::min(P.v_min, v); P.v_max = std::max(P.v_max, v);
    }
    mean /= double(P.count);
    double c[6] = {0, 0, 0, 0, 0, 0};
    for (auto it = pm.begin(k); it != pm.end(k); ++it) {
      const Eigen::Vector3d d = f.point(std::size_t(*it)).cast<double>() - mean;
      c[0] += d.x() * d.x(); c[1] += d.x() * d.y(); c[2] += d.x() * d.z();
      c[3] += d.y() * d.y(); c[4] += d.y() * d.z(); c[5] += d.z() * d.z();
    }
    for (double& x : c) x /= double(P.count);
    P.centroid = mean.cast<float>();
    if (nsum.squaredNorm() > 0) P.mean_normal = nsum.normalized().cast<float>();
    double l0 = 0, tr = 0;
    Eigen::Vector3d nv;
    if (P.count >= 3 && detail::smallest_eigen_sym3(c[0], c[1], c[2], c[3], c[4], c[5], l0, nv, tr)) {
      if (nv.dot(mean) > 0) nv = -nv;
      P.plane = Eigen::Vector4f(float(nv.x()), float(nv.y()), float(nv.z()), float(-nv.dot(mean)));
      P.plane_rms = float(std::sqrt(std::max(l0, 0.0)));
      P.curvature = float(l0 / tr);
    } else {
      // Too few or collinear points: fall back to the mean normal, else face the camera.
      Eigen::Vector3f nn = P.mean_normal;
      if (nn.squaredNorm() == 0) nn = -P.centroid.normalized();
      P.plane = Eigen::Vector4f(nn.x(), nn.y(), nn.z(), -nn.dot(P.centroid));
    }
  }
  // Adjacency from right and down neighbours; one key per border pixel pair, then run-length.
  auto& keys = pm.scratch.pair_keys;
  keys.clear();
  const float f3 = float(neighbor_3d_factor);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
      const std::int32_t a = pm.labels[i];
      if (a < 0) continue;
      for (int dir = 0; dir < 2; ++dir) {
        if (dir == 0 ? u + 1 >= W : v + 1 >= H) continue;
        const std::size_t j = dir == 0 ? i + 1 : i + std::size_t(W);
        const std::int32_t b = pm.labels[j];
        if (b < 0 || b == a) continue;
        const auto pa = f.point(i), pb = f.point(j);
        const float z = std::min(pa.z(), pb.z());
        const bool close = (pa - pb).squaredNorm() < (f3 * z) * (f3 * z);
        const std::uint32_t lo = std::uint32_t(std::min(a, b)), hi = std::uint32_t(std::max(a, b));
        keys.push_back((std::uint64_t(lo) << 33) | (std::uint64_t(hi) << 1) | (close ? 1u : 0u));
      }
    }
  std::sort(keys.begin(), keys.end());
  pm.adjacency.clear();
  for (std::size_t s = 0; s < keys.size();) {
    const std::uint64_t pair = keys[s] >> 1;
    PatchAdjacency e;
    e.a = std::int32_t(pair >> 32);
    e.b = std::int32_t(pair & 0xffffffffu);
    while (s < keys.size() && (keys[s] >> 1) == pair) {
      ++e.border_2d;
      e.border_3d += std::uint32_t(keys[s] & 1u);
      ++s;
    }
    pm.adjacency.push_back(e);
  }
}

}  // namespace gestalt
