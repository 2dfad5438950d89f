#pragma once
/// \file normals_clustering.hpp
/// Greedy clustering of normals into planar patches (§4.5.2) and the Clusterer policy.
///
/// Seeds are taken in order of increasing curvature; a patch grows over 4-neighbours whose normal
/// is within γ(z) = ε_c + ε_g·z of the patch's running mean normal and whose point lies within
/// d(z) = max(floor, ω_c + ω_g·z) of the plane through the running mean point, visiting the
/// 4-neighbourhood as a span fill (runs along rows, then the rows above and below each run, each
/// pixel tested and taken in turn, so the running means follow every pixel). Patches smaller than
/// min_patch_size release their pixels; leftover pixels form "unknown" patches (or join the
/// neighbouring patch when tiny); a clean-up hands thin, line-like pixels to the neighbour patch.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

#include "gestalt/core/policies.hpp"
#include "gestalt/core/constants.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/core/thread_pool.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/core/patch_map.hpp"
#include "gestalt/signal/detail/grow_runs.hpp"
#include "gestalt/signal/detail/label_rows.hpp"
#include "gestalt/core/target_clones.hpp"
#include "gestalt/signal/patch_stats.hpp"

namespace gestalt {

namespace detail {
/// The clusterer's first pass over n pixels: each pixel's curvature bin (of 4096 over [0, 1/3];
/// 4096 for a pixel without a normal; curvature at or below 0, or NaN, in bin 0) and its first
/// label (`free` with a normal, `no_normal` with a point only, −1 without a point). A plain loop
/// the compiler vectorises.
inline __attribute__((always_inline)) void seed_bins_impl(const std::uint8_t* nvalid, const std::uint8_t* fvalid, const float* curv, std::size_t n,
                                                          std::uint16_t* bins, std::int32_t* labels, std::int32_t free, std::int32_t no_normal) {
  for (std::size_t i = 0; i < n; ++i) {
    const float c = curv[i] * (3.0f * 4096);
    const std::int32_t b = c >= 4095.0f ? 4095 : c > 0.0f ? std::int32_t(c) : 0;
    bins[i] = std::uint16_t(nvalid[i] ? b : 4096);
    labels[i] = nvalid[i] ? free : fvalid[i] ? no_normal : -1;
  }
}
#if defined(GESTALT_TARGET_CLONES)
/// seed_bins_impl with AVX-512 or AVX2 where the CPU has them (the same bins: one float product
/// and its truncation).
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) inline void seed_bins_kernel(
    const std::uint8_t* nvalid, const std::uint8_t* fvalid, const float* curv, std::size_t n, std::uint16_t* bins, std::int32_t* labels,
    std::int32_t free, std::int32_t no_normal) {
  seed_bins_impl(nvalid, fvalid, curv, n, bins, labels, free, no_normal);
}
#else
/// seed_bins_impl, built for the compiler's target.
inline void seed_bins_kernel(const std::uint8_t* nvalid, const std::uint8_t* fvalid, const float* curv, std::size_t n, std::uint16_t* bins,
                             std::int32_t* labels, std::int32_t free, std::int32_t no_normal) {
  seed_bins_impl(nvalid, fvalid, curv, n, bins, labels, free, no_normal);
}
#endif
}  // namespace detail

/// Greedy normals clustering into planar patches with depth-linear thresholds (§4.5.2).
struct NormalsClusterer {
  /// The thresholds of region growing, linear in depth z, and the clean-up of what is left.
  struct Params {
    double angle_offset = 0.58;    ///< ε_c (radians)
    double angle_gain = 0.1;       ///< ε_g (radians per metre)
    double dist_offset = -0.004;   ///< ω_c (metres)
    double dist_gain = 0.015;      ///< ω_g (metres per metre)
    double dist_floor = 0.002;     ///< d(z) never below this (metres)
    int min_patch_size = 50;       ///< pixels; smaller grown patches are released
    int min_unknown_size = 50;     ///< leftover components smaller than this join a neighbour patch
    int cleanup_passes = 2;        ///< passes of the thin-pixel clean-up (0 = off)
    double neighbor_3d_factor = kNeighbor3dFactor;  ///< 3D adjacency: border points closer than factor·z
  };
  /// Its parameters, checked at each call that uses them.
  Params params;

  /// Angle threshold γ(z) in radians.
  double angle_threshold(double z) const { return params.angle_offset + params.angle_gain * z; }
  /// Point-to-plane threshold d(z) in metres.
  double distance_threshold(double z) const { return std::max(params.dist_floor, params.dist_offset + params.dist_gain * z); }

  /// The clusterer's buffers, reused across frames (one per thread; Segmenter::Workspace holds one).
  struct Workspace {
    ///@{
    /// Scratch of cluster(), kept only for its allocations: contents are not part of the API.
    std::vector<std::uint32_t> order, queue, bucket_start, counts, sizes;
    std::vector<float> cos_lut;
    std::vector<std::uint16_t> bins;
    std::vector<std::uint64_t> spans;
    std::vector<std::uint8_t> unknown, thin;
    std::vector<std::int32_t> remap;
    PatchStatsScratch stats;
    ///@}
    /// Threads for the seed ordering (its two halves), or null for the caller alone; the
    /// Segmenter sets its own pool here. The seeds' order is the same either way.
    ThreadPool* pool = nullptr;
  };

  /// Labels every valid pixel of f with a planar patch and fills pm (allocates its buffers; the
  /// overload with a Workspace reuses them).
  void cluster(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm) const {
    Workspace ws;
    cluster(f, nm, pm, ws);
  }

  /// The same with the buffers of sc, reused across frames.
  void cluster(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, Workspace& sc) const {
    validate();
    detail::require(nm.width == f.width() && nm.height == f.height(), "NormalsClusterer::cluster: normal map and frame differ in size");
    detail::require(f.width() <= 65535 && f.height() <= 65535, "NormalsClusterer::cluster: frames up to 65535 x 65535 pixels");
    pm.labels.resize_no_fill(f.width(), f.height());
    const std::size_t nseeds = order_seeds(f, nm, pm, sc);
    const std::size_t grown = grow_patches(f, nm, pm, sc, nseeds);
    const std::size_t num = collect_leftovers(f, pm, sc, grown);
    thin_cleanup(f, pm, sc);
    const std::size_t dense = drop_empty_ids(pm, sc, num);
    finalize_patch_map(f, nm, pm, dense, sc.unknown, params.neighbor_3d_factor, sc.stats);
  }

  /// Throws InvalidArgument naming the first bad field of params.
  void validate() const {
    detail::require(std::isfinite(params.angle_offset) && params.angle_offset > 0, "NormalsClusterer::Params::angle_offset must be > 0 radians");
    detail::require(std::isfinite(params.angle_gain) && params.angle_gain >= 0, "NormalsClusterer::Params::angle_gain must be >= 0");
    detail::require(std::isfinite(params.dist_offset) && std::isfinite(params.dist_gain) && params.dist_gain >= 0,
                    "NormalsClusterer::Params::dist_offset/dist_gain must be finite, dist_gain >= 0");
    detail::require(params.dist_floor > 0, "NormalsClusterer::Params::dist_floor must be > 0 metres");
    detail::require(params.min_patch_size >= 1, "NormalsClusterer::Params::min_patch_size must be >= 1");
    detail::require(params.min_unknown_size >= 1, "NormalsClusterer::Params::min_unknown_size must be >= 1");
    detail::require(params.neighbor_3d_factor > 0 && std::isfinite(params.neighbor_3d_factor),
                    "NormalsClusterer::Params::neighbor_3d_factor must be finite and > 0");
    detail::require(params.cleanup_passes >= 0, "NormalsClusterer::Params::cleanup_passes must be >= 0");
  }

private:
  // The steps of cluster(). Labels while clustering:
  // kFree: not yet taken; kLeft: released by a patch below min_patch_size (may be taken again);
  // kNoNormal: no valid normal (never grown into, handled with the leftovers); -1: no point,
  // already the final label, so no pass at the end turns markers into -1. Every label is
  // written by the first pass below.
  static constexpr std::int32_t kLeft = -6, kFree = -5, kNoNormal = -4;
  static_assert(kFree == kLeft + 1, "accept() tests both with one comparison");
  static constexpr int kLut = 1001;  // cos γ(z) in 1 cm depth steps up to 10 m

  /// Every pixel's first label (kFree, kNoNormal or −1) and the seeds (pixels with a normal) in
  /// sc.order by increasing curvature; returns their count.
  std::size_t order_seeds(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, Workspace& sc) const {
    const std::size_t n = f.size();
    std::int32_t* const Lp = pm.labels.data();
    // Seeds by increasing curvature: counting sort on 4096 curvature bins, ties by pixel index.
    // A vectorised pass computes the bins (kBins marks "no normal", counted in a bucket that is
    // not used) and the first labels. The image is counted and placed as two halves at once,
    // each with its own counters (a bin's pixels of the first half go before those of the
    // second), so that runs of pixels in one bin, common on smooth surfaces, make two chains of
    // counter updates instead of one.
    constexpr std::uint32_t kBins = 4096;
    constexpr std::size_t kStride = kBins + 2;
    sc.bucket_start.assign(2 * kStride, 0);
    sc.bins.resize(n);
    std::uint16_t* const bins = sc.bins.data();
    std::uint32_t* const cnt0 = sc.bucket_start.data();
    std::uint32_t* const cnt1 = cnt0 + kStride;
    const std::size_t half = n / 2;
    detail::seed_bins_kernel(nm.valid.data(), f.valid_mask().data(), nm.curvature.data(), n, bins, Lp, kFree, kNoNormal);
    if (sc.pool) {
      // The two halves on two threads: each half's counters are its own.
      sc.pool->parallel_for(2, [&](std::size_t h) {
        if (h == 0)
          for (std::size_t i = 0; i < half; ++i) ++cnt0[bins[i]];
        else
          for (std::size_t i = half; i < n; ++i) ++cnt1[bins[i]];
      });
    } else {
      for (std::size_t i = 0; i < half; ++i) {
        ++cnt0[bins[i]];
        ++cnt1[bins[half + i]];
      }
      for (std::size_t i = 2 * half; i < n; ++i) ++cnt1[bins[i]];
    }
    // Counts to start offsets: bin b of the first half, then bin b of the second half.
    std::uint32_t run = 0;
    for (std::uint32_t b = 0; b <= kBins; ++b) {
      const std::uint32_t c0 = cnt0[b], c1 = cnt1[b];
      cnt0[b] = run;
      cnt1[b] = run + c0;
      run += c0 + c1;
    }
    const std::size_t nseeds = cnt0[kBins];
    sc.order.resize(n);
    std::uint32_t* const order = sc.order.data();
    // Pixels without a normal (bin kBins) are not seeds: their places past nseeds stay unwritten.
    auto place = [&](std::size_t i, std::uint32_t* cnt) {
      const std::uint16_t b = bins[i];
      if (b < kBins) order[cnt[b]++] = std::uint32_t(i);
    };
    if (sc.pool) {
      sc.pool->parallel_for(2, [&](std::size_t h) {
        if (h == 0)
          for (std::size_t i = 0; i < half; ++i) place(i, cnt0);
        else
          for (std::size_t i = half; i < n; ++i) place(i, cnt1);
      });
    } else {
      for (std::size_t i = 0; i < half; ++i) {
        place(i, cnt0);
        place(half + i, cnt1);
      }
      for (std::size_t i = 2 * half; i < n; ++i) place(i, cnt1);
    }
    return nseeds;
  }

  /// Grows a patch from each seed still free, by spans (§4.5.2's region growing); patches below
  /// min_patch_size release their pixels (kLeft). Returns the number of patches; sc.sizes holds
  /// their pixel counts.
  std::size_t grow_patches(const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, Workspace& sc, std::size_t nseeds) const {
    const int W = f.width(), H = f.height();
    const std::size_t n = f.size();
    std::int32_t* const Lp = pm.labels.data();
    const std::uint32_t* const order = sc.order.data();
    // cos γ(z) in 1 cm depth steps up to 10 m.
    sc.cos_lut.resize(kLut);
    for (int k = 0; k < kLut; ++k) sc.cos_lut[std::size_t(k)] = float(std::cos(std::min(angle_threshold(0.01 * k), 3.14159265)));
    const float* const cos_lut = sc.cos_lut.data();
    auto cos_at = [cos_lut](float z) { return cos_lut[std::min(kLut - 1, std::max(0, int(z * 100.0f + 0.5f)))]; };
    sc.queue.resize(n);
    std::uint32_t* const queue = sc.queue.data();
    const Eigen::Vector3f* const normals = nm.normals.data();
    const float dist_gain = float(params.dist_gain), dist_offset = float(params.dist_offset), dist_floor = float(params.dist_floor);
    sc.spans.resize(3 * n + 2);  // each accepted run queues at most three spans
    // Pixels per patch id, kept up to date through the leftovers and the clean-up.
    auto& sizes = sc.sizes;
    sizes.clear();
    std::uint64_t* const spans = sc.spans.data();
    std::int32_t next = 0;
#if defined(GESTALT_TARGET_CLONES)
    // The eight-pixel test (detail::grow_right_v4) needs AVX-512 and points packed as three
    // floats a pixel, rows without gaps.
    const bool blocks = detail::cpu_has_x86_64_v4() && f.point_stride() == std::ptrdiff_t(3 * sizeof(float)) && H > 0 && W > 0 &&
                        f.point_ptr(0, H - 1) == f.point_ptr(0, 0) + 3 * std::ptrdiff_t(W) * (H - 1);
    static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "normals packed as three floats");
    const detail::GrowInput in{
        Lp, blocks ? f.point_ptr(0, 0) : nullptr, reinterpret_cast<const float*>(normals), cos_lut, kLut, dist_floor, dist_offset, dist_gain, kLeft};
#endif
    for (std::size_t s = 0; s < nseeds; ++s) {
      // Most seeds were taken by an earlier region; their labels are read out of raster order,
      // so fetch a few ahead.
#if defined(__GNUC__)
      if (s + 16 < nseeds) __builtin_prefetch(Lp + order[s + 16]);
#endif
      const std::uint32_t seed = order[s];
      if (Lp[seed] != kFree) continue;
      // Grow one region by spans: accept runs of pixels along a row, then look at the rows above
      // and below each run (a span fill over the 4-neighbourhood). Runs are tested pixel after
      // pixel in order, so the tests rarely change outcome and the data are read in rows.
      // queue[0, tail) holds the region's pixels; spans[sh, st) the runs still to look at.
      std::size_t tail = 0;
      queue[tail++] = seed;
      Lp[seed] = next;
      Eigen::Vector3f nsum = normals[seed];
      float nsq = nsum.squaredNorm();
      Eigen::Vector3f psum = f.point(std::size_t(seed));
      // Tests pixel j of the current region and takes it in. Both tests compare squares, so the
      // running normal needs no square root per pixel.
      auto accept = [&](std::uint32_t j) {
        // Only kFree and kLeft (= kFree - 1) may join.
        if (std::uint32_t(Lp[j] - kLeft) > 1u) return false;
        const auto pj = f.point(std::size_t(j));
        const float z = pj.z();
        // n_j·nsum > cos γ(z)·|nsum|
        const float dn = normals[j].dot(nsum), c = cos_at(z), r2 = c * c * nsq;
        if (!(c >= 0 ? (dn > 0 && dn * dn > r2) : (dn > 0 || dn * dn < r2))) return false;
        // |(p_j − psum/t)·nsum| < d(z)·|nsum|, multiplied by t to avoid the division.
        const float t = float(tail);
        const float dist = t * pj.dot(nsum) - psum.dot(nsum);
        const float lim = std::max(dist_floor, dist_offset + dist_gain * z) * t;
        if (dist * dist >= lim * lim * nsq) return false;
        Lp[j] = next;
        queue[tail++] = j;
        nsum += normals[j];
        nsq = nsum.squaredNorm();
        psum += pj;
        return true;
      };
      // Extends a run ending at column b of the row starting at pixel `row` to the right, as far
      // as pixels are accepted: eight pixels at a time where that form runs, then one by one.
      auto extend_right = [&](std::uint32_t row, int& b) {
#if defined(GESTALT_TARGET_CLONES)
        if (blocks && b + 9 <= W) {
          detail::GrowRegion R{{nsum.x(), nsum.y(), nsum.z()}, {psum.x(), psum.y(), psum.z()}, nsq, next, queue, tail};
          bool stopped = false;
          b += int(detail::grow_right_v4(in, R, row + std::uint32_t(b), row + std::uint32_t(W), &stopped));
          nsum = Eigen::Vector3f(R.n[0], R.n[1], R.n[2]);
          psum = Eigen::Vector3f(R.p[0], R.p[1], R.p[2]);
          nsq = R.nsq;
          tail = R.tail;
          if (stopped) return;
        }
#endif
        while (b + 1 < W && accept(row + std::uint32_t(b + 1))) ++b;
      };
      // A span: row v, columns [a, b], and the row it was found from (up: v + 1, down: v − 1,
      // both: a seed's run). Its columns are a run of that parent row, all of them taken by now,
      // so a run found in the span looks back at the parent row only where it sticks out of
      // [a, b]: the pixels beneath were tested already and would be rejected again.
      enum : std::uint64_t { kDown = 1ull << 48, kUp = 2ull << 48 };
      auto span = [](int v, int a, int b, std::uint64_t dir) {
        return dir | (std::uint64_t(v) << 32) | (std::uint64_t(a) << 16) | std::uint64_t(b);
      };
      std::size_t sh = 0, st = 0;
      {
        const int v = int(seed / std::uint32_t(W)), u = int(seed % std::uint32_t(W));
        const std::uint32_t row = std::uint32_t(v) * std::uint32_t(W);
        int a = u, b = u;
        while (a > 0 && accept(row + std::uint32_t(a - 1))) --a;
        extend_right(row, b);
        if (v > 0) spans[st++] = span(v - 1, a, b, kUp);
        if (v + 1 < H) spans[st++] = span(v + 1, a, b, kDown);
      }
      while (sh < st) {
        const std::uint64_t sp = spans[sh++];
        const int v = int((sp >> 32) & 0xffffu), lo = int((sp >> 16) & 0xffffu), hi = int(sp & 0xffffu);
        const bool down = (sp & kDown) != 0;  // found from row v − 1
        const std::uint32_t row = std::uint32_t(v) * std::uint32_t(W);
        for (int x = lo; x <= hi; ++x) {
          if (!accept(row + std::uint32_t(x))) continue;
          // A run through x: extend it left (only at the start of the span, inside it the
          // left neighbour was just rejected or taken) and right as far as pixels are accepted.
          int a = x, b = x;
          if (x == lo)
            while (a > 0 && accept(row + std::uint32_t(a - 1))) --a;
          extend_right(row, b);
          // Row above first, then row below, as for a seed; the parent row only outside [lo, hi].
          if (v > 0) {
            if (down) {
              if (a < lo) spans[st++] = span(v - 1, a, lo - 1, kUp);
              if (b > hi) spans[st++] = span(v - 1, hi + 1, b, kUp);
            } else {
              spans[st++] = span(v - 1, a, b, kUp);
            }
          }
          if (v + 1 < H) {
            if (!down) {
              if (a < lo) spans[st++] = span(v + 1, a, lo - 1, kDown);
              if (b > hi) spans[st++] = span(v + 1, hi + 1, b, kDown);
            } else {
              spans[st++] = span(v + 1, a, b, kDown);
            }
          }
          x = b + 1;
        }
      }
      if (tail < std::size_t(params.min_patch_size)) {
        for (std::size_t k = 0; k < tail; ++k) Lp[queue[k]] = kLeft;
      } else {
        sizes.push_back(std::uint32_t(tail));
        ++next;
      }
    }
    return std::size_t(next);
  }

  /// Leftover valid pixels (no valid normal, or in a released patch) as connected components:
  /// small ones join the neighbouring patch with most contacts, others become unknown patches.
  /// Returns the number of patch ids; sc.unknown flags the unknown ones.
  std::size_t collect_leftovers(const RgbdFrame& f, PatchMap& pm, Workspace& sc, std::size_t num) const {
    const int W = f.width(), H = f.height();
    const std::size_t n = f.size();
    auto& L = pm.labels;
    std::int32_t* const Lp = L.data();
    auto& sizes = sc.sizes;
    std::vector<std::uint8_t>& unknown = sc.unknown;
    unknown.assign(num, 0);
    // Leftover valid pixels (no valid normal, or in a released patch): connected components.
    // Such pixels still carry a marker below −1 (kNoNormal or kLeft; -1 is a pixel without a
    // point), so the scan skips to the next label below −1.
    for (std::size_t s = 0; s < n; ++s) {
      s = detail::first_label_below(Lp, s, n, -1);
      if (s >= n) break;
      if (L[s] >= -1 || !f.valid(s)) continue;
      std::size_t head = 0, tail = 0;
      constexpr std::int32_t mark = -3;  // pixels of the component being collected
      sc.queue[tail++] = std::uint32_t(s);
      L[s] = mark;
      while (head < tail) {
        const std::uint32_t i = sc.queue[head++];
        const int u = int(i % std::uint32_t(W)), v = int(i / std::uint32_t(W));
        const std::uint32_t nb[4] = {i - 1, i + 1, i - std::uint32_t(W), i + std::uint32_t(W)};
        const bool ok[4] = {u > 0, u + 1 < W, v > 0, v + 1 < H};
        for (int q = 0; q < 4; ++q)
          if (ok[q] && f.valid(std::size_t(nb[q])) && L[nb[q]] < 0 && L[nb[q]] != mark) {
            L[nb[q]] = mark;
            sc.queue[tail++] = nb[q];
          }
      }
      std::int32_t target = -1;
      if (tail < std::size_t(params.min_unknown_size)) {
        // Join the neighbouring patch with the most contacts (ties: lowest id).
        std::int32_t best = -1;
        std::uint32_t best_n = 0;
        sc.counts.clear();
        for (std::size_t k = 0; k < tail; ++k) {
          const std::uint32_t i = sc.queue[k];
          const int u = int(i % std::uint32_t(W)), v = int(i / std::uint32_t(W));
          const std::uint32_t nb[4] = {i - 1, i + 1, i - std::uint32_t(W), i + std::uint32_t(W)};
          const bool ok[4] = {u > 0, u + 1 < W, v > 0, v + 1 < H};
          for (int q = 0; q < 4; ++q)
            if (ok[q] && L[nb[q]] >= 0) sc.counts.push_back(std::uint32_t(L[nb[q]]));
        }
        std::sort(sc.counts.begin(), sc.counts.end());
        for (std::size_t a = 0; a < sc.counts.size();) {
          std::size_t b = a;
          while (b < sc.counts.size() && sc.counts[b] == sc.counts[a]) ++b;
          if (b - a > best_n) { best_n = std::uint32_t(b - a); best = std::int32_t(sc.counts[a]); }
          a = b;
        }
        target = best;
      }
      if (target < 0) {
        target = std::int32_t(num++);
        unknown.push_back(1);
        sizes.push_back(0);
      }
      sizes[std::size_t(target)] += std::uint32_t(tail);
      for (std::size_t k = 0; k < tail; ++k) L[sc.queue[k]] = target;
    }
    return num;
  }

  /// Thin clean-up: a pixel one pixel wide inside its patch joins a neighbouring patch.
  void thin_cleanup(const RgbdFrame& f, PatchMap& pm, Workspace& sc) const {
    const int W = f.width(), H = f.height();
    std::int32_t* const Lp = pm.labels.data();
    auto& sizes = sc.sizes;
    // a pixel that is one pixel wide horizontally or vertically inside its patch
    // joins the neighbouring patch that at least two of its 4-neighbours belong to (the most;
    // ties: lowest id). Pixels are visited in raster order and change in place. Before each row a
    // vectorisable pass marks the pixels that can be thin given the rows as they are; within the
    // row only a change of the left neighbour can make another pixel thin, so that one is checked
    // too. This visits exactly the pixels the plain raster scan would change.
    auto& maybe = sc.thin;
    maybe.resize(std::size_t(W));
    std::uint8_t* const mb = maybe.data();
    for (int pass = 0; pass < params.cleanup_passes; ++pass) {
      std::size_t changed = 0;
      for (int v = 0; v < H; ++v) {
        const std::size_t row = std::size_t(v) * std::size_t(W);
        const std::int32_t* const cur = Lp + row;
        if (v == 0 || v + 1 == H || W < 3) {
          std::memset(mb, 1, std::size_t(W));
        } else {
          const std::int32_t* const up = cur - W;
          const std::int32_t* const dn = cur + W;
          mb[0] = 1;
          mb[W - 1] = 1;
          detail::thin_marks(cur, up, dn, W, mb);
        }
        bool left_changed = false;
        for (int u = 0; u < W; ++u) {
          if (!mb[u] && !left_changed) {
            // Skip eight unmarked pixels at a time.
            while (u + 8 < W) {
              std::uint64_t w8;
              std::memcpy(&w8, mb + u + 1, sizeof w8);
              if (w8 != 0) break;
              u += 8;
            }
            continue;
          }
          left_changed = false;
          const std::size_t i = row + std::size_t(u);
          const std::int32_t a = Lp[i];
          if (a < 0) continue;
          const std::int32_t l = u > 0 ? Lp[i - 1] : -1, r = u + 1 < W ? Lp[i + 1] : -1;
          const std::int32_t t = v > 0 ? Lp[i - std::size_t(W)] : -1, b = v + 1 < H ? Lp[i + std::size_t(W)] : -1;
          const bool thin = (l != a && r != a) || (t != a && b != a);
          if (!thin) continue;
          const std::int32_t cand[4] = {l, r, t, b};
          std::int32_t best = -1;
          int best_n = 0;
          for (int x = 0; x < 4; ++x) {
            if (cand[x] < 0 || cand[x] == a) continue;
            int c = 0;
            for (int y = 0; y < 4; ++y) c += cand[y] == cand[x];
            if (c > best_n || (c == best_n && cand[x] < best)) { best_n = c; best = cand[x]; }
          }
          if (best < 0 || best_n < 2) continue;
          Lp[i] = best;
          --sizes[std::size_t(a)];
          ++sizes[std::size_t(best)];
          left_changed = true;
          ++changed;
        }
      }
      if (changed == 0) break;
    }
  }

  /// Drops ids left empty by the clean-up so patch ids are dense; returns their number.
  std::size_t drop_empty_ids(PatchMap& pm, Workspace& sc, std::size_t num) const {
    const std::size_t n = pm.labels.size();
    std::int32_t* const Lp = pm.labels.data();
    auto& sizes = sc.sizes;
    auto& unknown = sc.unknown;
    std::size_t dense = 0;
    for (std::size_t k = 0; k < num; ++k) dense += sizes[k] > 0 ? 1 : 0;
    if (dense < num) {
      std::vector<std::int32_t>& remap = sc.remap;
      remap.assign(num, -1);
      std::size_t d = 0;
      for (std::size_t k = 0; k < num; ++k)
        if (sizes[k] > 0) {
          remap[k] = std::int32_t(d);
          unknown[d] = unknown[k];
          ++d;
        }
      unknown.resize(dense);
      for (std::size_t i = 0; i < n; ++i) Lp[i] = Lp[i] >= 0 ? remap[std::size_t(Lp[i])] : -1;
    }
    return dense;
  }
};

}  // namespace gestalt
