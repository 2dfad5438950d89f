#pragma once
/// \file normals.hpp
/// Depth-adaptive surface normals on an organized frame (Richtsfeld's thesis §4.5.1).
///
/// For every valid pixel p the kernel radius kr(z) is 3 px for z < 2.0 m, 4 for 2.0–2.5, 5 for
/// 2.5–3.0, 6 for 3.0–3.5 and 7 beyond. A neighbour q in the (2kr+1)² window counts only when
/// ‖p − q‖ < κ·r·z_q, with r = max(|Δu|, |Δv|) its ring index and κ = 0.005125. The normal is the
/// eigenvector of the smallest eigenvalue of the inliers' covariance (closed form), oriented
/// towards the camera; curvature = λ0 / (λ0 + λ1 + λ2). Fewer than 4 inliers (p included) → invalid.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <thread>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/core/thread_pool.hpp"
#include "gestalt/signal/detail/eigen3.hpp"
#include "gestalt/signal/detail/normals_dispatch.hpp"
#include "gestalt/signal/detail/normals_kernel.hpp"

// 32- and 64-byte vector-extension types are only passed between inline functions of this file,
// so the ABI note GCC and Clang give for them without AVX does not concern users.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace gestalt {

/// Normal estimator with the depth-adaptive kernel and inlier distance of §4.5.1.
struct DepthAdaptiveNormals {
  /// The kernel's radius by depth and the inlier test.
  struct Params {
    double kappa = 0.005125;  ///< inlier distance factor: ‖p − q‖ < κ·r·z_q (metres per pixel ring per metre)
    /// Depth limits (metres) above which the kernel radius grows by one pixel, from 3 px.
    std::array<float, 4> radius_steps{2.0f, 2.5f, 3.0f, 3.5f};
    int base_radius = 3;  ///< kernel radius below radius_steps[0]
    int min_inliers = 4;  ///< fewer inliers (centre included) → invalid normal
    int threads = 1;      ///< worker threads; 0 = hardware concurrency. Output is bit-identical for any value.
  };
  /// Its parameters, checked at each call that uses them.
  Params params;

  /// Kernel radius in pixels for a point at depth z (metres).
  int radius_for_depth(float z) const noexcept {
    int r = params.base_radius;
    for (float s : params.radius_steps) r += z >= s ? 1 : 0;
    return r;
  }

  /// The estimator's buffers, reused across frames (one per thread; Segmenter::Workspace holds
  /// one): the planes x, y, z and (κ·z)², interleaved by rows (k2 = −1 marks an invalid pixel, the
  /// border is zero), and the shape they were laid out for (padded row length, rows, border; the
  /// border is zeroed again only when it changes).
  struct Workspace {
    std::vector<float> planes;           ///< x, y, z and (κ·z)², interleaved by rows
    std::array<std::size_t, 3> shape{};  ///< padded row length, rows, border
  };

  /// Computes normals of every valid pixel of f into out (allocates its buffers; the overload
  /// with a Workspace reuses them).
  void compute(const RgbdFrame& f, NormalMap& out) const {
    Workspace ws;
    compute(f, out, ws);
  }

  /// Computes normals of every valid pixel of f into out, with ws's buffers; on params.threads
  /// threads started for the call.
  void compute(const RgbdFrame& f, NormalMap& out, Workspace& ws) const { compute(f, out, ws, nullptr); }

  /// The same on the threads of pool when one with more than one thread is given (params.threads
  /// is then not used): bands of kBandRows rows are the items, so the output is that of one
  /// thread, bit for bit.
  void compute(const RgbdFrame& f, NormalMap& out, Workspace& ws, ThreadPool* pool) const {
    detail::require(params.kappa > 0 && std::isfinite(params.kappa), "DepthAdaptiveNormals::Params::kappa must be finite and > 0");
    detail::require(params.base_radius >= 1 && params.base_radius <= 16, "DepthAdaptiveNormals::Params::base_radius must be in [1, 16]");
    detail::require(params.min_inliers >= 3, "DepthAdaptiveNormals::Params::min_inliers must be >= 3");
    detail::require(params.threads >= 0, "DepthAdaptiveNormals::Params::threads must be >= 0");
    for (std::size_t k = 0; k < params.radius_steps.size(); ++k)
      detail::require(
          params.radius_steps[k] > 0 && std::isfinite(params.radius_steps[k]) && (k == 0 || params.radius_steps[k] >= params.radius_steps[k - 1]),
          "DepthAdaptiveNormals::Params::radius_steps must be finite depths > 0 metres, ascending");
    const int W = f.width(), H = f.height();
    out.resize(W, H);
    const int P = max_radius();
    // One buffer, the four planes interleaved by rows (row y of plane c at (4·y + c)·PW): the
    // four loads of a neighbour are PW floats apart, never 4 KiB apart as separate allocations of
    // equal size would be (which makes them compete for the same L1 sets).
    const std::size_t PW = padded_width(W);
    const std::size_t RS = 4 * PW;
    // The border is zeroed when the shape changes; every interior value is written below, so a
    // frame of the same shape touches only the interior.
    const std::array<std::size_t, 3> shape{PW, std::size_t(H), std::size_t(P)};
    if (ws.shape != shape || ws.planes.size() != RS * std::size_t(H + 2 * P)) {
      ws.planes.assign(RS * std::size_t(H + 2 * P), 0.0f);
      ws.shape = shape;
    }
    // Planes x, y, z and k2 = (κ·z)². Invalid points have k2 = −1 and the border k2 = 0, so the
    // inlier test d² < r²·k2 fails for both, and being zero (finite) their coordinates contribute
    // exact zeros to the masked sums (no NaN propagation, no bounds checks, no branches).
    float* const B = ws.planes.data();
    const float kappa = float(params.kappa);
    // Rows of packed x, y, z floats (owned frames, PCL's PointXYZ-like views of 12 bytes) are
    // filled by a branch-free loop the compiler vectorises; other layouts point by point.
    const bool packed = W < 2 || reinterpret_cast<const char*>(f.point_ptr(1, 0)) - reinterpret_cast<const char*>(f.point_ptr(0, 0)) ==
                                     std::ptrdiff_t(3 * sizeof(float));
    const std::uint8_t* const vmask = f.valid_mask().data();
    const bool pooled = pool && pool->size() > 1;
    const std::size_t bands = std::size_t((H + kBandRows - 1) / kBandRows);
    if (packed && H > 0 && W > 0) {
      const std::ptrdiff_t src_row = H < 2 ? 0 : reinterpret_cast<const char*>(f.point_ptr(0, 1)) - reinterpret_cast<const char*>(f.point_ptr(0, 0));
      float* const dst = B + std::size_t(P) * RS + std::size_t(P);
      const auto fill = [&](std::size_t band) {
        const int v0 = int(band) * kBandRows, rows_in = std::min(kBandRows, H - v0);
        detail::normals_fill(f.point_ptr(0, v0), src_row, vmask + std::size_t(v0) * std::size_t(W), dst + std::size_t(v0) * RS, PW, W, rows_in,
                             kappa);
      };
      if (pooled)
        pool->parallel_for_rows(bands, fill);
      else
        detail::normals_fill(f.point_ptr(0, 0), src_row, vmask, dst, PW, W, H, kappa);
    } else {
      for (int v = 0; v < H; ++v) {
        const std::size_t jrow = std::size_t(v + P) * RS + std::size_t(P);
        for (int u = 0; u < W; ++u) {
          const std::size_t j = jrow + std::size_t(u);
          if (!f.valid(u, v)) {
            B[j] = B[j + PW] = B[j + 2 * PW] = 0.0f;
            B[j + 3 * PW] = -1.0f;  // marks an invalid centre; fails every inlier test as well
            continue;
          }
          const float* p = f.point_ptr(u, v);
          const float t = kappa * p[2];
          B[j] = p[0]; B[j + PW] = p[1]; B[j + 2 * PW] = p[2]; B[j + 3 * PW] = t * t;
        }
      }
    }
    if (pooled) {
      pool->parallel_for_rows(bands, [&](std::size_t band) {
        const int v0 = int(band) * kBandRows;
        rows(f, ws, out, v0, std::min(H, v0 + kBandRows));
      });
      return;
    }
    int threads = params.threads == 0 ? int(std::max(1u, std::thread::hardware_concurrency())) : params.threads;
    threads = std::max(1, std::min(threads, H / 8 + 1));
    if (threads == 1) {
      rows(f, ws, out, 0, H);
    } else {
      std::vector<std::thread> workers;
      workers.reserve(std::size_t(threads));
      for (int t = 0; t < threads; ++t) workers.emplace_back([&, t] { rows(f, ws, out, H * t / threads, H * (t + 1) / threads); });
      for (auto& th : workers) th.join();
    }
  }

  /// Largest kernel radius these parameters can use (pixels).
  int max_radius() const noexcept { return params.base_radius + int(params.radius_steps.size()); }

private:
  /// Rows per item on a ThreadPool: enough work to outweigh handing it out, few enough rows that
  /// the last items even out the threads.
  static constexpr int kBandRows = 16;

  template <class Kernel>
  typename Kernel::Input kernel_input(const Workspace& ws, int W) const {
    const std::size_t PW = padded_width(W);
    const float* X = ws.planes.data();
    return {X, X + PW, X + 2 * PW, X + 3 * PW, 4 * PW, W, max_radius(), float(params.base_radius),
            params.radius_steps.data(), int(params.radius_steps.size()), float(params.min_inliers)};
  }
  /// Normals of rows [v0, v1): sixteen centres per block where the CPU has AVX-512, else eight.
  void rows(const RgbdFrame& f, const Workspace& ws, NormalMap& out, int v0, int v1) const {
    const int W = f.width();
#if defined(GESTALT_NORMALS_DISPATCH)
    if (detail::cpu_has_x86_64_v4())
      detail::normals_rows_v4(kernel_input<detail::NormalsKernel<16, true>>(ws, W), out, v0, v1);
    else
      detail::normals_rows_v3(kernel_input<detail::NormalsKernel<8>>(ws, W), out, v0, v1);
#elif defined(__AVX512F__)
    detail::NormalsKernel<16, true>::rows(kernel_input<detail::NormalsKernel<16, true>>(ws, W), out, v0, v1);
#else
    detail::NormalsKernel<8>::rows(kernel_input<detail::NormalsKernel<8>>(ws, W), out, v0, v1);
#endif
  }

  /// Row length of the padded planes: P border columns left, P + 16 right (the last block of
  /// up to sixteen centres may run past the image).
  std::size_t padded_width(int W) const noexcept { return std::size_t(W + 2 * max_radius() + 16); }
};

}  // namespace gestalt

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
