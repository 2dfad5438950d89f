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

/// Calls fn(i, j, a, b) for every 4-neighbour pixel pair (j right of or below i) whose labels a = labels[i] and b = labels[j] are two different patches (both >= 0), in raster
/// order of i, right neighbour before lower neighbour. The one scan behind all border data.
template <class Fn>
void for_each_border_pair(const Image<std::int32_t>& labels, Fn&& fn) {
  const int W = labels.width(), H = labels.height();
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
      const std::int32_t a = labels[i];
      if (a < 0) continue;
      for (int dir = 0; dir < 2; ++dir) {
        if (dir == 0 ? u + 1 >= W : v + 1 >= H) continue;
        const std::size_t j = dir == 0 ? i + 1 : i + std::size_t(W);
        const std::int32_t b = labels[j];
        if (b < 0 || b == a) continue;
        fn(i, j, a, b);
      }
    }
}

/// From pixel i, steps up to `reach` pixels in image direction (sx, sy) while the pixels keep i's
/// label (and, when `valid` is given, are valid); returns the last such pixel (i itself at least).
/// Used to look at a surface a few pixels away from its border, beyond the normal kernel.
inline std::size_t walk_into_patch(const Image<std::int32_t>& labels, const std::vector<std::uint8_t>* valid, std::size_t i, int sx,
                                   int sy, int reach) {
  const int W = labels.width(), H = labels.height();
  const std::int32_t lab = labels[i];
  int x = int(i % std::size_t(W)), y = int(i / std::size_t(W));
  std::size_t best = i;
  for (int step = 1; step <= reach; ++step) {
    x += sx;
    y += sy;
    if (x < 0 || y < 0 || x >= W || y >= H) break;
    const std::size_t q = std::size_t(y) * std::size_t(W) + std::size_t(x);
    if (labels[q] != lab || (valid && !(*valid)[q])) break;
    best = q;
  }
  return best;
}

/// Fills pm.patches, pm.pixels and pm.adjacency from pm.labels (patch ids 0..num_patches-1, -1
/// none). unknown[k] marks leftover patches (may be empty). neighbor_3d_factor: border pairs
/// closer than factor·z count as 3D neighbours (0.007 in §4.7).
inline void finalize_patch_map(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, std::size_t num_patches,
                               const std::vector<std::uint8_t>& unknown, double neighbor_3d_factor = 0.007) {
  const int W = f.width(), H = f.height();
  const std::size_t n = f.size();
  const bool with_normals = nm.valid.size() == n;
  pm.patches.assign(num_patches, Patch{});
  // Pass 1 (raster order, no divisions): counts, sums of points and normals, bounding boxes.
  auto& counts = pm.scratch.counts;
  counts.assign(num_patches + 1, 0);
  auto& sums = pm.scratch.sums;
  sums.assign(num_patches * 12, 0.0);  // point sum (3), normal sum (3), centred second moments (6)
  for (std::size_t k = 0; k < num_patches; ++k) {
    Patch& P = pm.patches[k];
    P.u_min = W; P.v_min = H; P.u_max = -1; P.v_max = -1;
    P.unknown = k < unknown.size() && unknown[k];
  }
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
      const std::int32_t l = pm.labels[i];
      if (l < 0) continue;
      const std::size_t k = std::size_t(l);
      ++counts[k + 1];
      double* S = &sums[12 * k];
      const auto p = f.point(i);
      S[0] += p.x(); S[1] += p.y(); S[2] += p.z();
      if (with_normals && nm.valid[i]) { S[3] += nm.normals[i].x(); S[4] += nm.normals[i].y(); S[5] += nm.normals[i].z(); }
      Patch& P = pm.patches[k];
      P.u_min = std::min(P.u_min, u); P.u_max = std::max(P.u_max, u);
      P.v_min = std::min(P.v_min, v); P.v_max = std::max(P.v_max, v);
    }
  for (std::size_t k = 0; k < num_patches; ++k) {
    Patch& P = pm.patches[k];
    P.count = counts[k + 1];
    if (P.count == 0) continue;
    const double* S = &sums[12 * k];
    P.centroid = Eigen::Vector3f(float(S[0] / P.count), float(S[1] / P.count), float(S[2] / P.count));
    const Eigen::Vector3d ns(S[3], S[4], S[5]);
    if (ns.squaredNorm() > 0) P.mean_normal = ns.normalized().cast<float>();
  }
  // Pass 2: centred second moments (numerically sound plane fits) and pixel lists.
  for (std::size_t k = 0; k < num_patches; ++k) counts[k + 1] += counts[k];
  pm.pixels.resize(counts[num_patches]);
  for (std::size_t k = 0; k < num_patches; ++k) pm.patches[k].first = counts[k];
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t l = pm.labels[i];
    if (l < 0) continue;
    const std::size_t k = std::size_t(l);
    pm.pixels[counts[k]++] = std::uint32_t(i);
    const Eigen::Vector3f d = f.point(i) - pm.patches[k].centroid;
    double* C = &sums[12 * k + 6];
    C[0] += double(d.x()) * d.x(); C[1] += double(d.x()) * d.y(); C[2] += double(d.x()) * d.z();
    C[3] += double(d.y()) * d.y(); C[4] += double(d.y()) * d.z(); C[5] += double(d.z()) * d.z();
  }
  for (std::size_t k = 0; k < num_patches; ++k) {
    Patch& P = pm.patches[k];
    if (P.count == 0) continue;
    const double* C = &sums[12 * k + 6];
    const double inv = 1.0 / double(P.count);
    double l0 = 0, tr = 0;
    Eigen::Vector3d nv;
    const Eigen::Vector3d mean = P.centroid.cast<double>();
    if (P.count >= 3 && detail::smallest_eigen_sym3(C[0] * inv, C[1] * inv, C[2] * inv, C[3] * inv, C[4] * inv, C[5] * inv, l0, nv, tr)) {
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
  // Adjacency from right and down neighbours: a dense pair table for the usual few hundred
  // patches, sorted pair keys beyond that.
  const float f3 = float(neighbor_3d_factor);
  pm.adjacency.clear();
  constexpr std::size_t kDense = 512;
  const bool dense = num_patches <= kDense;
  auto& table = pm.scratch.pair_table;
  auto& keys = pm.scratch.pair_keys;
  if (dense) table.assign(num_patches * num_patches * 2, 0);
  else keys.clear();
  for_each_border_pair(pm.labels, [&](std::size_t i, std::size_t j, std::int32_t a, std::int32_t b) {
    const auto pa = f.point(i), pb = f.point(j);
    const float z = std::min(pa.z(), pb.z());
    const bool close = (pa - pb).squaredNorm() < (f3 * z) * (f3 * z);
    const std::uint32_t lo = std::uint32_t(std::min(a, b)), hi = std::uint32_t(std::max(a, b));
    if (dense) {
      std::uint32_t* e = &table[2 * (std::size_t(lo) * num_patches + hi)];
      ++e[0];
      e[1] += close ? 1u : 0u;
    } else {
      keys.push_back((std::uint64_t(lo) << 33) | (std::uint64_t(hi) << 1) | (close ? 1u : 0u));
    }
  });
  if (dense) {
    for (std::size_t a = 0; a < num_patches; ++a)
      for (std::size_t b = a + 1; b < num_patches; ++b) {
        const std::uint32_t* e = &table[2 * (a * num_patches + b)];
        if (e[0] == 0) continue;
        PatchAdjacency adj;
        adj.a = std::int32_t(a);
        adj.b = std::int32_t(b);
        adj.border_2d = e[0];
        adj.border_3d = e[1];
        pm.adjacency.push_back(adj);
      }
    return;
  }
  std::sort(keys.begin(), keys.end());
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
