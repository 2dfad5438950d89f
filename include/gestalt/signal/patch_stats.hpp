#pragma once
/// \file patch_stats.hpp
/// Turns a patch label image into a complete PatchMap (pixel lists, centroids, mean normals,
/// total-least-squares planes, 2D/3D adjacency). Shared by every Clusterer.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "gestalt/core/constants.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/core/patch_map.hpp"
#include "gestalt/signal/detail/eigen3.hpp"
#include "gestalt/signal/detail/label_rows.hpp"
#include "gestalt/signal/detail/run_moments.hpp"

namespace gestalt {

/// Calls fn(i, j, a, b) for every 4-neighbour pixel pair (j right of or below i) whose labels a = labels[i] and b = labels[j] are two different patches (both >= 0), in raster
/// order of i, right neighbour before lower neighbour. The one scan behind all border data.
template <class Fn>
void for_each_border_pair(const Image<std::int32_t>& labels, Fn&& fn) {
  const int W = labels.width(), H = labels.height();
  const std::int32_t* const L = labels.data();
  std::uint8_t marks[detail::kLabelSegment];
  for (int v = 0; v < H; ++v) {
    const std::size_t row = std::size_t(v) * std::size_t(W);
    const std::int32_t* const cur = L + row;
    const std::int32_t* const below = v + 1 < H ? cur + W : nullptr;
    // Most pixels lie inside a patch: only those whose label differs from the right or lower
    // neighbour's are looked at.
    for (int u0 = 0; u0 < W; u0 += detail::kLabelSegment) {
      const int n = std::min(detail::kLabelSegment, W - u0);
      detail::label_changes(cur, below, W, u0, n, marks);
      detail::for_each_mark(marks, n, [&](int k) {
        const int u = u0 + k;
        const std::int32_t a = cur[u];
        if (a < 0) return;
        const std::size_t i = row + std::size_t(u);
        if (u + 1 < W && cur[u + 1] != a && cur[u + 1] >= 0) fn(i, i + 1, a, cur[u + 1]);
        if (below && below[u] != a && below[u] >= 0) fn(i, i + std::size_t(W), a, below[u]);
      });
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

namespace detail {
/// Least-squares plane, RMS and curvature of a patch from its covariance C (xx, xy, xz, yy, yz,
/// zz, divided by the count) and centroid; with too few or collinear points the plane falls back
/// to the mean normal, else faces the camera.
inline void set_patch_plane(Patch& P, const double C[6]) {
  double l0 = 0, tr = 0;
  Eigen::Vector3d nv;
  const Eigen::Vector3d mean = P.centroid.cast<double>();
  if (P.count >= 3 && smallest_eigen_sym3(C[0], C[1], C[2], C[3], C[4], C[5], l0, nv, tr)) {
    if (nv.dot(mean) > 0) nv = -nv;
    P.plane = Eigen::Vector4f(float(nv.x()), float(nv.y()), float(nv.z()), float(-nv.dot(mean)));
    P.plane_rms = float(std::sqrt(std::max(l0, 0.0)));
    P.curvature = float(l0 / tr);
  } else {
    Eigen::Vector3f nn = P.mean_normal;
    if (nn.squaredNorm() == 0) nn = -P.centroid.normalized();
    P.plane = Eigen::Vector4f(nn.x(), nn.y(), nn.z(), -nn.dot(P.centroid));
  }
}
}  // namespace detail

/// Buffers of finalize_patch_map and merge_patches, reused across frames (a clusterer's or
/// surface model's Workspace holds one).
struct PatchStatsScratch {
  ///@{
  /// Scratch kept only for its allocations: contents are not part of the API.
  std::vector<std::uint32_t> counts;
  std::vector<double> sums;
  std::vector<std::uint64_t> runs, pair_keys;
  std::vector<std::uint32_t> pair_table;
  std::vector<std::uint32_t> pixels_alt, merge_a, merge_b;
  ///@}
};

/// Fills pm.patches, pm.pixels and pm.adjacency from pm.labels (patch ids 0..num_patches-1, -1
/// none). unknown[k] marks leftover patches (may be empty). neighbor_3d_factor: border pairs
/// closer than factor·z count as 3D neighbours (kNeighbor3dFactor, §4.7).
inline void finalize_patch_map(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, std::size_t num_patches,
                               const std::vector<std::uint8_t>& unknown, double neighbor_3d_factor, PatchStatsScratch& scratch) {
  const int W = f.width(), H = f.height();
  const std::size_t n = f.size();
  const bool with_normals = nm.valid.size() == n;
  pm.patches.assign(num_patches, Patch{});
  // Pass 1 over runs of equal labels along each row (labels are piecewise constant, so a run is
  // the unit of work): counts, bounding boxes, and sums of points and normals, with the second
  // moments taken about a reference point per patch (its first point in raster order). Shifted
  // moments in double are as sound as centred ones for patches a few metres across, and save the
  // second pass over the points.
  auto& counts = scratch.counts;
  counts.assign(num_patches + 1, 0);
  auto& sums = scratch.sums;
  // Per patch: reference point (3), point sum (3), normal sum (3), shifted second moments (6).
  constexpr std::size_t kS = 15;
  sums.assign(num_patches * kS, 0.0);
  for (std::size_t k = 0; k < num_patches; ++k) {
    Patch& P = pm.patches[k];
    P.u_min = W; P.v_min = H; P.u_max = -1; P.v_max = -1;
    P.unknown = k < unknown.size() && unknown[k];
  }
  const std::int32_t* const L = pm.labels.data();
  const Eigen::Vector3f* const normals = with_normals ? nm.normals.data() : nullptr;
  const std::uint8_t* const nvalid = with_normals ? nm.valid.data() : nullptr;
  // Runs of patch pixels, (first pixel << 16) | length, in raster order, for the pixel lists.
  auto& runs = scratch.runs;
  runs.clear();
  // One run [u, e) of row v, of label l.
  auto add_run = [&](int v, std::size_t row, int u, int e, std::int32_t l) {
    if (l >= 0) {
      const std::size_t k = std::size_t(l);
      runs.push_back((std::uint64_t(row + std::size_t(u)) << 16) | std::uint64_t(e - u));
      double* S = &sums[kS * k];
      if (counts[k + 1] == 0) {  // first run of the patch: its first point is the reference
        const auto r = f.point(row + std::size_t(u));
        S[0] = r.x();
        S[1] = r.y();
        S[2] = r.z();
      }
      // The run's sums about the reference point, then added to the patch's in raster order.
      detail::RunMoments rm;
      detail::run_moments(reinterpret_cast<const unsigned char*>(f.point_ptr(u, v)), f.point_stride(),
                          normals ? normals + row + std::size_t(u) : nullptr, nvalid ? nvalid + row + std::size_t(u) : nullptr, e - u, S, rm);
      S[3] += rm.d[0];
      S[4] += rm.d[1];
      S[5] += rm.d[2];
      S[6] += rm.n[0];
      S[7] += rm.n[1];
      S[8] += rm.n[2];
      for (int c = 0; c < 6; ++c) S[9 + c] += rm.m[c];
      counts[k + 1] += std::uint32_t(e - u);
      Patch& P = pm.patches[k];
      P.u_min = std::min(P.u_min, u);
      P.u_max = std::max(P.u_max, e - 1);
      P.v_min = std::min(P.v_min, v);
      P.v_max = v;
    }
  };
  std::uint8_t marks[detail::kLabelSegment];
  for (int v = 0; v < H; ++v) {
    const std::size_t row = std::size_t(v) * std::size_t(W);
    const std::int32_t* const cur = L + row;
    // A run ends where a label differs from its right neighbour, and at the row's end.
    int start = 0;
    for (int u0 = 0; u0 < W; u0 += detail::kLabelSegment) {
      const int seg = std::min(detail::kLabelSegment, W - u0);
      detail::label_changes(cur, nullptr, W, u0, seg, marks);
      detail::for_each_mark(marks, seg, [&](int k) {
        const int e = u0 + k + 1;
        add_run(v, row, start, e, cur[start]);
        start = e;
      });
    }
    add_run(v, row, start, W, cur[start]);
  }
  for (std::size_t k = 0; k < num_patches; ++k) {
    Patch& P = pm.patches[k];
    P.count = counts[k + 1];
    if (P.count == 0) continue;
    double* S = &sums[kS * k];
    const double inv = 1.0 / double(P.count);
    const double mx = S[3] * inv, my = S[4] * inv, mz = S[5] * inv;  // mean − reference
    P.centroid = Eigen::Vector3f(float(S[0] + mx), float(S[1] + my), float(S[2] + mz));
    const Eigen::Vector3d ns(S[6], S[7], S[8]);
    if (ns.squaredNorm() > 0) P.mean_normal = ns.normalized().cast<float>();
    // Covariance (divided by the count) into S[9..14].
    S[9] = S[9] * inv - mx * mx; S[10] = S[10] * inv - mx * my; S[11] = S[11] * inv - mx * mz;
    S[12] = S[12] * inv - my * my; S[13] = S[13] * inv - my * mz; S[14] = S[14] * inv - mz * mz;
  }
  // Pass 2: pixel lists.
  for (std::size_t k = 0; k < num_patches; ++k) counts[k + 1] += counts[k];
  pm.pixels.resize(counts[num_patches]);
  for (std::size_t k = 0; k < num_patches; ++k) pm.patches[k].first = counts[k];
  std::uint32_t* const pix = pm.pixels.data();
  for (const std::uint64_t r : runs) {
    const std::uint32_t first = std::uint32_t(r >> 16), len = std::uint32_t(r & 0xffffu);
    std::uint32_t* out = pix + counts[std::size_t(L[first])];
    for (std::uint32_t t = 0; t < len; ++t) out[t] = first + t;
    counts[std::size_t(L[first])] += len;
  }
  for (std::size_t k = 0; k < num_patches; ++k) {
    Patch& P = pm.patches[k];
    if (P.count == 0) continue;
    const double* C = &sums[kS * k + 9];
    detail::set_patch_plane(P, C);
  }
  // Adjacency from right and down neighbours: a dense pair table for the usual few hundred
  // patches, sorted pair keys beyond that.
  const float f3 = float(neighbor_3d_factor);
  pm.adjacency.clear();
  constexpr std::size_t kDense = 512;
  const bool dense = num_patches <= kDense;
  auto& table = scratch.pair_table;
  auto& keys = scratch.pair_keys;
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

/// Merges the patches of a finalized map into groups without a pass over the whole frame's
/// statistics: group_of[k] is the new index (0..groups−1, every index used) of patch k. Labels are
/// rewritten; a patch alone in its group keeps its statistics (and `unknown` flag); a merged group
/// gets them recomputed from its pixels as finalize_patch_map would (same reference-point
/// moments, pixels in raster order; sums in another order, so they may differ in the last bits),
/// and is unknown only when all its members were; adjacency is the sum of the members' border
/// counts. Equal to finalize_patch_map on the relabelled map up to that rounding (tested).
inline void merge_patches(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, const std::vector<int>& group_of, std::size_t groups,
                          PatchStatsScratch& scratch) {
  const std::size_t n_old = pm.patches.size();
  detail::require(group_of.size() == n_old, "merge_patches: group_of needs one entry per patch");
  std::vector<std::vector<std::uint32_t>> members(groups);
  for (std::size_t k = 0; k < n_old; ++k) {
    const int g = group_of[k];
    detail::require(g >= 0 && std::size_t(g) < groups, "merge_patches: group index out of range");
    members[std::size_t(g)].push_back(std::uint32_t(k));
  }
  for (std::size_t i = 0; i < pm.labels.size(); ++i)
    if (pm.labels[i] >= 0) pm.labels[i] = group_of[std::size_t(pm.labels[i])];
  const bool with_normals = nm.valid.size() == f.size() && nm.normals.size() == f.size();
  std::vector<Patch> patches(groups);
  // The new pixel list and the merge buffers live in scratch (swapped with pm.pixels at the
  // end), so a map reused across frames merges without fresh allocations.
  auto& pixels = scratch.pixels_alt;
  pixels.clear();
  pixels.reserve(std::max(pm.pixels.size(), f.size()));
  auto& merged = scratch.merge_a;
  auto& tmp = scratch.merge_b;
  merged.reserve(f.size());
  tmp.reserve(f.size());
  for (std::size_t g = 0; g < groups; ++g) {
    const auto& M = members[g];
    detail::require(!M.empty(), "merge_patches: every group needs a member");
    if (M.size() == 1) {
      const Patch& P = pm.patches[M[0]];
      patches[g] = P;
      patches[g].first = std::uint32_t(pixels.size());
      pixels.insert(pixels.end(), pm.pixels.begin() + P.first, pm.pixels.begin() + P.first + P.count);
      continue;
    }
    // Raster order: merge the members' (sorted) pixel lists.
    merged.clear();
    for (std::uint32_t k : M) {
      const Patch& P = pm.patches[k];
      tmp.resize(merged.size() + P.count);
      std::merge(merged.begin(), merged.end(), pm.pixels.begin() + P.first, pm.pixels.begin() + P.first + P.count, tmp.begin());
      merged.swap(tmp);
    }
    Patch Q;
    Q.first = std::uint32_t(pixels.size());
    Q.count = std::uint32_t(merged.size());
    Q.unknown = true;
    for (std::uint32_t k : M) Q.unknown = Q.unknown && pm.patches[k].unknown;
    Q.u_min = f.width(); Q.v_min = f.height(); Q.u_max = -1; Q.v_max = -1;
    for (std::uint32_t k : M) {
      const Patch& P = pm.patches[k];
      Q.u_min = std::min(Q.u_min, P.u_min); Q.v_min = std::min(Q.v_min, P.v_min);
      Q.u_max = std::max(Q.u_max, P.u_max); Q.v_max = std::max(Q.v_max, P.v_max);
    }
    const auto r0 = f.point(merged.front());
    const double rx = r0.x(), ry = r0.y(), rz = r0.z();
    double px = 0, py = 0, pz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0, nx = 0, ny = 0, nz = 0;
    for (std::uint32_t i : merged) {
      const auto p = f.point(i);
      const double dx = double(p.x()) - rx, dy = double(p.y()) - ry, dz = double(p.z()) - rz;
      px += dx; py += dy; pz += dz;
      xx += dx * dx; xy += dx * dy; xz += dx * dz; yy += dy * dy; yz += dy * dz; zz += dz * dz;
      if (with_normals && nm.valid[i]) { nx += nm.normals[i].x(); ny += nm.normals[i].y(); nz += nm.normals[i].z(); }
    }
    const double inv = 1.0 / double(Q.count);
    const double mx = px * inv, my = py * inv, mz = pz * inv;
    Q.centroid = Eigen::Vector3f(float(rx + mx), float(ry + my), float(rz + mz));
    const Eigen::Vector3d ns(nx, ny, nz);
    if (ns.squaredNorm() > 0) Q.mean_normal = ns.normalized().cast<float>();
    const double C[6] = {xx * inv - mx * mx, xy * inv - mx * my, xz * inv - mx * mz, yy * inv - my * my, yz * inv - my * mz, zz * inv - mz * mz};
    detail::set_patch_plane(Q, C);
    patches[g] = Q;
    pixels.insert(pixels.end(), merged.begin(), merged.end());
  }
  // Adjacency: border counts of member pairs add up; pairs inside a group vanish.
  std::vector<PatchAdjacency> adj;
  adj.reserve(pm.adjacency.size());
  for (const auto& e : pm.adjacency) {
    const int a = group_of[std::size_t(e.a)], b = group_of[std::size_t(e.b)];
    if (a == b) continue;
    PatchAdjacency x = e;
    x.a = std::min(a, b);
    x.b = std::max(a, b);
    adj.push_back(x);
  }
  std::sort(adj.begin(), adj.end(), [](const PatchAdjacency& p, const PatchAdjacency& q) { return p.a != q.a ? p.a < q.a : p.b < q.b; });
  pm.adjacency.clear();
  for (const auto& e : adj) {
    if (!pm.adjacency.empty() && pm.adjacency.back().a == e.a && pm.adjacency.back().b == e.b) {
      pm.adjacency.back().border_2d += e.border_2d;
      pm.adjacency.back().border_3d += e.border_3d;
    } else {
      pm.adjacency.push_back(e);
    }
  }
  pm.patches.swap(patches);
  pm.pixels.swap(pixels);
}

/// finalize_patch_map with buffers of its own (allocates; pass a PatchStatsScratch per thread to reuse them).
inline void finalize_patch_map(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, std::size_t num_patches,
                               const std::vector<std::uint8_t>& unknown, double neighbor_3d_factor = kNeighbor3dFactor) {
  PatchStatsScratch scratch;
  finalize_patch_map(f, nm, pm, num_patches, unknown, neighbor_3d_factor, scratch);
}

/// merge_patches with buffers of its own (allocates).
inline void merge_patches(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, const std::vector<int>& group_of, std::size_t groups) {
  PatchStatsScratch scratch;
  merge_patches(f, nm, pm, group_of, groups, scratch);
}

}  // namespace gestalt
