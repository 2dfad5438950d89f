#pragma once
/// \file features.hpp
/// Per-frame shared computations for relations: per-surface YUV histograms, Canny texture rate,
/// Gabor and Fourier descriptors. A relation declares what it needs with `needs` flags; the
/// RelationSet computes the union once per frame. RelationContext is what every relation sees.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/core/surface_set.hpp"
#include "gestalt/core/thread_pool.hpp"
#include "gestalt/signal/image_filters.hpp"
#include "gestalt/structural/detail/fourier_ring.hpp"
#include "gestalt/structural/detail/gabor_kernel.hpp"
#include "gestalt/structural/patch_graph.hpp"

namespace gestalt {

namespace features {
/// Flags of shared per-frame computations a relation may need.
enum : unsigned {
  none = 0,
  yuv_hist = 1u,
  edges = 2u,
  gabor = 4u,
  fourier = 8u,
  /// Per patch-graph edge, not per surface: FrameFeatures::border_curvature, which the Segmenter
  /// fills after compute() (relations::detail::fill_border_curvature).
  border_curvature = 16u
};
}  // namespace features

namespace detail {
inline std::array<int, 3> yuv_bins(Rgb8 c) {
  const double r = c.r, g = c.g, b = c.b;
  const double y = 0.299 * r + 0.587 * g + 0.114 * b;
  const double u = -0.14713 * r - 0.28886 * g + 0.436 * b + 128.0;
  const double v = 0.615 * r - 0.51499 * g - 0.10001 * b + 128.0;
  // clamp(int(x / 64), 0, 3), as thresholds (x / 64 is exact): no division, no conversion.
  auto bin = [](double x) { return int(x >= 64.0) + int(x >= 128.0) + int(x >= 192.0); };
  return {bin(y), bin(u), bin(v)};
}
inline int yuv_bin(Rgb8 c) {
  const auto b = yuv_bins(c);
  return b[0] * 16 + b[1] * 4 + b[2];
}
/// yuv_bin of W pixels of one row (colour bytes c, step bytes apart, red at c[ir], blue at c[ib])
/// into out, in float: 1000·Y and 10⁵·(U − 128), 10⁵·(V − 128) are whole numbers below 2²⁴ in
/// magnitude for 8-bit channels, so float computes them exactly in any order of operations, and
/// the doubles of yuv_bins lie within 10⁻¹² of them: the bins agree wherever an exact value is off
/// a bin edge. Pixels on an edge (grey pixels lie on V's) are marked in the first pass, which
/// vectorises, and go to yuv_bin itself in the second. Tested against yuv_bin on every colour.
inline __attribute__((always_inline)) void yuv_bin_row_impl(const std::uint8_t* c, std::ptrdiff_t step, int ir, int ib, std::uint8_t* out, int W) {
  constexpr std::uint8_t kOnEdge = 255;
  auto bin = [](float x, float lo, float mid, float hi) { return int(x >= lo) + int(x >= mid) + int(x >= hi); };
  auto on_edge = [](float x, float lo, float mid, float hi) { return int(x == lo) | int(x == mid) | int(x == hi); };
  auto one = [&](float r, float g, float b) {
    const float y = r * 299.f + g * 587.f + b * 114.f;
    const float cu = r * -14713.f - g * 28886.f + b * 43600.f;
    const float cv = r * 61500.f - g * 51499.f - b * 10001.f;
    const int edge = on_edge(y, 64000.f, 128000.f, 192000.f) | on_edge(cu, -6400000.f, 0.f, 6400000.f) | on_edge(cv, -6400000.f, 0.f, 6400000.f);
    const int bins = bin(y, 64000.f, 128000.f, 192000.f) * 16 + bin(cu, -6400000.f, 0.f, 6400000.f) * 4 + bin(cv, -6400000.f, 0.f, 6400000.f);
    return std::uint8_t(bins | (-edge & kOnEdge));  // bins < 64
  };
  // The packed layouts with the channels' offsets fixed, so that the loop vectorises.
  if (step == 3 && ir == 0) {
    for (int u = 0; u < W; ++u) out[u] = one(c[3 * u], c[3 * u + 1], c[3 * u + 2]);
  } else if (step == 3) {
    for (int u = 0; u < W; ++u) out[u] = one(c[3 * u + 2], c[3 * u + 1], c[3 * u]);
  } else {
    for (int u = 0; u < W; ++u) out[u] = one(c[step * u + ir], c[step * u + 1], c[step * u + ib]);
  }
  // Bins are below 64, so eight bytes without a high bit hold no pixel on an edge.
  for (int u = 0; u < W; ++u) {
    for (std::uint64_t w; u + 8 <= W; u += 8) {
      std::memcpy(&w, out + u, sizeof w);
      if (w & 0x8080808080808080ull) break;
    }
    if (u < W && out[u] == kOnEdge) {
      const std::uint8_t* const q = c + step * u;
      out[u] = std::uint8_t(yuv_bin(Rgb8{q[ir], q[1], q[ib]}));
    }
  }
}
#if defined(GESTALT_TARGET_CLONES)
/// yuv_bin_row_impl with AVX-512 or AVX2 where the CPU has them. The float values are exact in
/// any case; the doubles of yuv_bin, on the edges, are not contracted into fused multiply-adds, so
/// every clone gives the baseline's bins.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), optimize("fp-contract=off"))) inline void yuv_bin_row(
    const std::uint8_t* c, std::ptrdiff_t step, int ir, int ib, std::uint8_t* out, int W) {
  yuv_bin_row_impl(c, step, ir, ib, out, W);
}
#else
/// yuv_bin_row_impl, built for the compiler's target.
inline void yuv_bin_row(const std::uint8_t* c, std::ptrdiff_t step, int ir, int ib, std::uint8_t* out, int W) {
  yuv_bin_row_impl(c, step, ir, ib, out, W);
}
#endif
/// Bhattacharyya coefficient Σ sqrt(p_i q_i) of two normalised histograms, in [0, 1].
template <std::size_t N>
double bhattacharyya(const float* p, const float* q) {
  double s = 0;
  for (std::size_t i = 0; i < N; ++i) s += std::sqrt(double(p[i]) * double(q[i]));
  return std::min(1.0, s);
}
}  // namespace detail

/// Shared per-frame features, indexed by surface.
struct FrameFeatures {
  static constexpr int kGaborOrientations = 6;                            ///< Gabor filter orientations
  static constexpr int kGaborSizes = 5;                                   ///< Gabor filter sizes
  static constexpr int kGaborDim = 2 * kGaborOrientations * kGaborSizes;  ///< mean and std per filter
  static constexpr int kFourierCoefficients = 5;                          ///< Fourier coefficients histogrammed
  static constexpr int kFourierBins = 8;                                  ///< bins per coefficient histogram
  static_assert(kFourierCoefficients == detail::kFourierRingCoefficients && kFourierBins == detail::kFourierRingBins);

  unsigned computed = features::none;              ///< the features:: flags compute() filled
  std::vector<std::array<float, 64>> yuv;          ///< normalised YUV 4×4×4 histogram per surface
  Image<float> grey;                               ///< luma [0, 255]
  Image<std::uint8_t> edge_map;                    ///< Canny edges of grey
  std::vector<float> texture;                      ///< share of edge pixels per surface, [0, 1]
  std::vector<std::array<float, kGaborDim>> gabor;  ///< [size][orientation][mean, std] per surface
  std::vector<std::array<float, kFourierCoefficients * kFourierBins>> fourier;  ///< normalised histograms per surface
  /// Per edge of the frame's PatchGraph: mean and variance of the signed curvature angle over its
  /// 3D border pairs, which r_cu3 and r_cv3 both read (NaN where not computed); empty until the
  /// Segmenter fills it after compute(), which clears it.
  std::vector<std::array<double, 2>> border_curvature;
  CannyParams canny_params;                                                     ///< the edges behind texture
  int gabor_samples = 48;   ///< pixels per surface at which Gabor responses are taken
  int fourier_stride = 2;   ///< every n-th pixel of a surface feeds its Fourier histograms

  /// Computes the features the flags `needs` name for the surfaces s of frame f; on pool's threads
  /// when one is given, with the same values (surfaces and chunks of their pixels are the items;
  /// what a chunk counts is summed in chunk order).
  void compute(unsigned needs, const RgbdFrame& f, const SurfaceSet& s, ThreadPool* pool = nullptr) {
    compute_images(needs, f, pool, detail::fourier_codes_cheap());
    compute_surfaces(needs, f, s, pool);
  }

  /// The part of compute() that needs no surfaces: the grey image and its Canny edges, and every
  /// pixel's YUV bin, as far as the flags ask for them. The Segmenter runs it beside the
  /// clustering on more than one thread. fourier_codes: also every pixel's Fourier bins, which
  /// compute_surfaces then only counts (the same histograms); cheaper than the surfaces' samples
  /// one by one where detail::fourier_codes_cheap() (compute() asks for them then).
  void compute_images(unsigned needs, const RgbdFrame& f, ThreadPool* pool = nullptr, bool fourier_codes = false) {
    if (needs & (features::edges | features::gabor | features::fourier)) grey_image(f, grey, pool);
    if (needs & features::edges) canny(grey, edge_map, canny_params, canny_scratch_, pool);
    if (needs & features::gabor) gabor_half_image();
    if (needs & features::yuv_hist) map_yuv_bins(f, pool);
    fourier_codes_of_ = {-1, -1};
    if ((needs & features::fourier) && fourier_codes) map_fourier_codes(pool);
  }

  /// The rest of compute(), after compute_images(needs, f) for the same frame. Throws
  /// InvalidArgument when the images are missing or of another size.
  void compute_surfaces(unsigned needs, const RgbdFrame& f, const SurfaceSet& s, ThreadPool* pool = nullptr) {
    const auto fits = [&](const auto& im) { return im.width() == f.width() && im.height() == f.height(); };
    detail::require((!(needs & (features::edges | features::gabor | features::fourier)) || fits(grey)) &&
                        (!(needs & features::edges) || fits(edge_map)) && (!(needs & features::yuv_hist) || fits(yuv_bin_map_)) &&
                        (!(needs & features::gabor) || gabor_half_of_ == std::array<int, 2>{f.width(), f.height()}),
                    "FrameFeatures::compute_surfaces: compute_images(needs, frame) must come first");
    computed = needs & ~unsigned(features::border_curvature);
    border_curvature.clear();
    const std::size_t n = s.size();
    make_chunks(s);
    if (needs & features::yuv_hist) compute_yuv(s, pool);
    if (needs & features::edges) {
      chunk_counts_.resize(chunks_.size());
      parallel_for(pool, chunks_.size(), [&](std::size_t c) {
        const Chunk& ch = chunks_[c];
        const std::uint32_t* const px = s.map.pixels.data() + s.map.patches[ch.surface].first;
        std::uint32_t e = 0;
        for (std::uint32_t q = ch.q0; q < ch.q1; ++q) e += edge_map[px[q]];
        chunk_counts_[c][0] = e;
      });
      texture.assign(n, 0.f);
      std::vector<std::uint32_t> edge_pixels(n, 0);
      for (std::size_t c = 0; c < chunks_.size(); ++c) edge_pixels[chunks_[c].surface] += chunk_counts_[c][0];
      for (std::size_t k = 0; k < n; ++k) texture[k] = s.map.patches[k].count ? float(edge_pixels[k]) / float(s.map.patches[k].count) : 0.f;
    }
    if (needs & features::gabor) compute_gabor(s, pool);
    if (needs & features::fourier) compute_fourier(s, pool);
  }

private:
  /// Pixels [q0, q1) of a surface's pixel list: the unit of work of the per-pixel features.
  struct Chunk {
    std::uint32_t surface, q0, q1;
  };
  /// Pixels per chunk: enough work to outweigh handing it out, and a surface of a VGA frame is a
  /// few dozen chunks at most.
  static constexpr std::uint32_t kChunkPixels = 1u << 14;
  std::vector<Chunk> chunks_;
  std::vector<std::array<std::uint32_t, 64>> chunk_counts_;  ///< what each chunk counted
  Image<std::uint8_t> yuv_bin_map_;                          ///< detail::yuv_bin of every pixel

  /// yuv_bin_map_ of frame f.
  void map_yuv_bins(const RgbdFrame& f, ThreadPool* pool) {
    const int W = f.width();
    yuv_bin_map_.resize_no_fill(W, f.height());
    detail::for_row_bands(pool, f.height(), [&](int v0, int v1) {
      for (int v = v0; v < v1; ++v) {
        std::uint8_t* const out = yuv_bin_map_.data() + std::size_t(v) * std::size_t(W);
        const std::uint8_t* const c = f.color_ptr(0, v);
        if (!c) {
          std::fill(out, out + W, std::uint8_t(detail::yuv_bin(Rgb8{})));
          continue;
        }
        const int ir = f.color_is_bgr() ? 2 : 0;
        detail::yuv_bin_row(c, f.color_stride(), ir, 2 - ir, out, W);
      }
    });
  }

  /// fourier_codes_ of grey; the first and last rows have no ring.
  void map_fourier_codes(ThreadPool* pool) {
    const int W = grey.width(), H = grey.height();
    fourier_codes_.resize_no_fill(W, H);
    detail::for_row_bands(pool, H, [&](int v0, int v1) {
      for (int v = v0; v < v1; ++v) {
        std::uint16_t* const out = fourier_codes_.data() + std::size_t(v) * std::size_t(W);
        if (v == 0 || v + 1 >= H) {
          std::fill(out, out + W, detail::kNoFourierCode);
          continue;
        }
        const float* const mid = grey.data() + std::size_t(v) * std::size_t(W);
        detail::fourier_code_row(mid - W, mid, mid + W, W, out);
      }
    });
    fourier_codes_of_ = {W, H};
  }

  void make_chunks(const SurfaceSet& s) {
    chunks_.clear();
    for (std::size_t k = 0; k < s.size(); ++k)
      for (std::uint32_t q = 0; q < s.map.patches[k].count; q += kChunkPixels)
        chunks_.push_back({std::uint32_t(k), q, std::min(s.map.patches[k].count, q + kChunkPixels)});
  }

  void compute_yuv(const SurfaceSet& s, ThreadPool* pool) {
    chunk_counts_.resize(chunks_.size());
    parallel_for(pool, chunks_.size(), [&](std::size_t c) {
      // Integer counts in four interleaved histograms: consecutive pixels mostly share a bin,
      // and one counter would make each increment wait for the previous one.
      const Chunk& ch = chunks_[c];
      const std::uint32_t* const px = s.map.pixels.data() + s.map.patches[ch.surface].first;
      std::array<std::uint32_t, 256> count{};
      std::size_t j = 0;
      const std::uint8_t* const bin = yuv_bin_map_.data();
      for (std::uint32_t q = ch.q0; q < ch.q1; ++q, j = (j + 64) & 255) ++count[j + std::size_t(bin[px[q]])];
      for (std::size_t b = 0; b < 64; ++b) chunk_counts_[c][b] = count[b] + count[b + 64] + count[b + 128] + count[b + 192];
    });
    yuv.assign(s.size(), {});
    std::vector<std::array<std::uint32_t, 64>> total(s.size(), std::array<std::uint32_t, 64>{});
    for (std::size_t c = 0; c < chunks_.size(); ++c)
      for (std::size_t b = 0; b < 64; ++b) total[chunks_[c].surface][b] += chunk_counts_[c][b];
    for (std::size_t k = 0; k < s.size(); ++k) {
      const float cnt = float(s.map.patches[k].count);
      for (std::size_t b = 0; b < 64; ++b) yuv[k][b] = float(total[k][b]);
      if (cnt > 0)
        for (auto& x : yuv[k]) x /= cnt;
    }
  }

  // Gabor filters at the kernel sizes 17, 21, 25, 31, 37 px of the full image, applied to a
  // half-resolution grey image with half-size kernels (9, 11, 13, 15, 19): σ = size / 6,
  // wavelength λ = size / 3, aspect 0.5, zero mean, unit L1 norm. The six orientations of a size
  // are stored interleaved per tap (eight floats, the last two zero), so one sample's six
  // responses are one 8-float multiply-add per tap (detail/gabor_kernel.hpp).
  struct GaborBank {
    std::array<std::vector<detail::gabor_v8f>, 5> w;  ///< [size]: one vector per tap, taps row by row
    std::array<std::vector<float>, 5> w2;             ///< [size]: each tap's eight weights each twice (detail::gabor_responses_v4)
    std::array<int, 5> r;
    GaborBank() {
      const int sizes[5] = {9, 11, 13, 15, 19};
      for (int si = 0; si < 5; ++si) {
        const int rad = sizes[si] / 2, side = 2 * rad + 1;
        r[std::size_t(si)] = rad;
        const double sigma = sizes[si] / 6.0, lambda = sizes[si] / 3.0, gamma = 0.5;
        std::vector<float> ker(std::size_t(side * side));
        auto& W = w[std::size_t(si)];
        W.assign(std::size_t(side * side), detail::gabor_v8f{0, 0, 0, 0, 0, 0, 0, 0});
        for (int o = 0; o < 6; ++o) {
          const double th = o * 3.14159265358979 / 6;
          double mean = 0;
          for (int y = -rad; y <= rad; ++y)
            for (int x = -rad; x <= rad; ++x) {
              const double xp = x * std::cos(th) + y * std::sin(th), yp = -x * std::sin(th) + y * std::cos(th);
              const double g = std::exp(-(xp * xp + gamma * gamma * yp * yp) / (2 * sigma * sigma)) * std::cos(2 * 3.14159265358979 * xp / lambda);
              ker[std::size_t((y + rad) * side + (x + rad))] = float(g);
              mean += g;
            }
          mean /= double(ker.size());
          double l1 = 0;
          for (auto& v : ker) l1 += std::abs(v -= float(mean));
          for (std::size_t t = 0; t < ker.size(); ++t) W[t][o] = float(ker[t] / l1);
        }
        auto& W2 = w2[std::size_t(si)];
        W2.resize(16 * W.size());
        for (std::size_t t = 0; t < W.size(); ++t)
          for (int o = 0; o < 8; ++o) W2[16 * t + std::size_t(2 * o)] = W2[16 * t + std::size_t(2 * o + 1)] = W[t][o];
      }
    }
  };
  /// Border of the half-resolution image: the largest half-size kernel radius (9), plus one for
  /// the samples of an odd-sized frame's last column or row, which lie just past the half image.
  static constexpr int kGaborPad = 10;
  static_assert(kGaborPad >= detail::kGaborMaxRadius + 1, "every sample's window of the largest kernel lies in the padded image");
  std::vector<float> gabor_half_;  ///< half-resolution grey, border replicated by kGaborPad
  std::array<int, 2> gabor_half_of_{-1, -1};  ///< the grey image's size gabor_half_ was made from
  Image<std::uint16_t> fourier_codes_;        ///< every pixel's Fourier bins (detail::fourier_code_row)
  std::array<int, 2> fourier_codes_of_{-1, -1};  ///< the grey image's size fourier_codes_ was made from (−1: none this frame)
  CannyScratch canny_scratch_;     ///< the edge detector's intermediate images

  /// The half-resolution grey (2 × 2 means) of grey, with a border of kGaborPad replicated pixels
  /// so that no Gabor tap needs a bounds test: the taps of a sample near the image border read
  /// the nearest image value.
  void gabor_half_image() {
    const int W = grey.width(), H = grey.height();
    const int hw = std::max(1, W / 2), hh = std::max(1, H / 2);
    const int P = kGaborPad, stride = hw + 2 * P;
    gabor_half_.resize(std::size_t(stride) * std::size_t(hh + 2 * P));
    float* const half = gabor_half_.data();
    for (int v = 0; v < hh; ++v) {
      float* const out = half + std::size_t(v + P) * std::size_t(stride) + std::size_t(P);
      int u = 0;
      if (2 * v + 1 < H) {  // all four pixels in the image: the same sum in the same order
        const float *const r0 = &grey(0, 2 * v), *const r1 = &grey(0, 2 * v + 1);
        for (; 2 * u + 1 < W; ++u) {
          float acc = 0;
          acc += r0[2 * u];
          acc += r0[2 * u + 1];
          acc += r1[2 * u];
          acc += r1[2 * u + 1];
          out[u] = acc / 4.f;
        }
      }
      for (; u < hw; ++u) {
        float acc = 0;
        int cnt = 0;
        for (int dv = 0; dv < 2; ++dv)
          for (int du = 0; du < 2; ++du)
            if (2 * u + du < W && 2 * v + dv < H) {
              acc += grey(2 * u + du, 2 * v + dv);
              ++cnt;
            }
        out[u] = acc / float(std::max(cnt, 1));
      }
    }
    for (int v = 0; v < hh + 2 * P; ++v) {
      float* const row = half + std::size_t(v) * std::size_t(stride);
      if (v < P || v >= hh + P) std::copy_n(half + std::size_t(std::clamp(v, P, hh + P - 1)) * std::size_t(stride) + P, hw, row + P);
      for (int u = 0; u < P; ++u) {
        row[u] = row[P];
        row[hw + P + u] = row[hw + P - 1];
      }
    }
    gabor_half_of_ = {W, H};
  }

  /// Each surface's Gabor means and deviations, from gabor_half_image()'s image.
  void compute_gabor(const SurfaceSet& s, ThreadPool* pool) {
    static const GaborBank bank;
    const int W = grey.width();
    const int P = kGaborPad, stride = std::max(1, W / 2) + 2 * P;
    detail::GaborKernelInput in;
    in.half = gabor_half_.data();
    in.stride = std::size_t(stride);
    in.pad = P;
    for (std::size_t si = 0; si < 5; ++si) {
      in.w[si] = bank.w[si].data();
      in.w2[si] = bank.w2[si].data();
      in.r[si] = bank.r[si];
    }
    gabor.assign(s.size(), {});
    parallel_for(pool, s.size(), [&](std::size_t k) {
      const std::uint32_t cnt = s.map.patches[k].count;
      if (cnt == 0) return;
      const std::uint32_t step = std::max<std::uint32_t>(1, cnt / std::uint32_t(gabor_samples));
      std::array<double, kGaborDim / 2> sum{}, sq{};
      int m = 0;
      // Samples in batches of up to kGaborBatch; each sample's responses are summed in sample
      // order.
      int us[detail::kGaborBatch], vs[detail::kGaborBatch];
      float resp[detail::kGaborBatch][5][8];
      for (std::uint32_t q0 = 0; q0 < cnt; q0 += step * detail::kGaborBatch) {
        int got = 0;
        for (std::uint32_t q = q0; got < detail::kGaborBatch && q < cnt; q += step, ++got) {
          const std::uint32_t i = s.map.pixels[s.map.patches[k].first + q];
          us[got] = int(i % std::uint32_t(W)) / 2;
          vs[got] = int(i / std::uint32_t(W)) / 2;
        }
        detail::gabor_responses(in, us, vs, got, resp);
        for (int b = 0; b < got; ++b) {
          for (int si = 0; si < 5; ++si)
            for (int o = 0; o < 6; ++o) {
              const double r = std::abs(double(resp[b][si][o]));
              sum[std::size_t(si * 6 + o)] += r;
              sq[std::size_t(si * 6 + o)] += r * r;
            }
          ++m;
        }
      }
      for (std::size_t j = 0; j < sum.size(); ++j) {
        const double mean = sum[j] / m, var = std::max(0.0, sq[j] / m - mean * mean);
        gabor[k][2 * j] = float(mean);
        gabor[k][2 * j + 1] = float(std::sqrt(var));
      }
    });
  }

  // The Fourier descriptor's bins (detail::fourier_ring_bins) of every stride-th pixel of each
  // surface, histogrammed per surface: from the code image when compute_images made one for this
  // frame, else computed here for the samples alone.
  void compute_fourier(const SurfaceSet& s, ThreadPool* pool) {
    const int W = grey.width(), H = grey.height();
    const float* const G = grey.data();
    const std::uint32_t stride = std::uint32_t(std::max(1, fourier_stride));
    const bool coded = fourier_codes_of_ == std::array<int, 2>{W, H};
    const std::uint16_t* const codes = fourier_codes_.data();
    chunk_counts_.resize(chunks_.size());
    parallel_for(pool, chunks_.size(), [&](std::size_t c) {
      const Chunk& ch = chunks_[c];
      const std::uint32_t* const px = s.map.pixels.data() + s.map.patches[ch.surface].first;
      // Four interleaved sets of histograms (j is 0, 64, 128 or 192): neighbouring samples
      // mostly share their bins, and one counter would make each increment wait for the previous
      // one.
      std::array<std::uint32_t, 256> sets{};
      std::size_t j = 0;
      auto count = [&](const int b[detail::kFourierRingCoefficients]) {
        std::uint32_t* const cnt = sets.data() + j;
        j = (j + 64) & 255;
        for (int k = 0; k < kFourierCoefficients; ++k) ++cnt[std::size_t(k * kFourierBins + b[k])];
        ++cnt[kFourierCoefficients * kFourierBins];  // pixels used
      };
      // Every stride-th pixel of the surface: the first multiple of stride in the chunk onwards.
      const std::uint32_t q0 = (ch.q0 + stride - 1) / stride * stride;
      if (coded) {
        for (std::uint32_t q = q0; q < ch.q1; q += stride) {
          const std::uint16_t code = codes[px[q]];
          if (code == detail::kNoFourierCode) continue;
          const int b[detail::kFourierRingCoefficients] = {code & 7, (code >> 3) & 7, (code >> 6) & 7, (code >> 9) & 7, (code >> 12) & 7};
          count(b);
        }
      } else {
        for (std::uint32_t q = q0; q < ch.q1; q += stride) {
          const std::uint32_t i = px[q];
          const int u = int(i % std::uint32_t(W)), v = int(i / std::uint32_t(W));
          if (u < 1 || v < 1 || u + 1 >= W || v + 1 >= H) continue;
          const float *const up = G + (i - std::uint32_t(W)), *const mid = G + i, *const down = G + (i + std::uint32_t(W));
          int b[detail::kFourierRingCoefficients];
          detail::fourier_ring_bins(mid[1], down[1], down[0], down[-1], mid[-1], up[-1], up[0], up[1], b);
          count(b);
        }
      }
      for (std::size_t b = 0; b < 64; ++b) chunk_counts_[c][b] = sets[b] + sets[b + 64] + sets[b + 128] + sets[b + 192];
    });
    fourier.assign(s.size(), {});
    std::vector<std::array<std::uint32_t, 64>> total(s.size(), std::array<std::uint32_t, 64>{});
    for (std::size_t c = 0; c < chunks_.size(); ++c)
      for (std::size_t b = 0; b <= kFourierCoefficients * kFourierBins; ++b) total[chunks_[c].surface][b] += chunk_counts_[c][b];
    for (std::size_t k = 0; k < s.size(); ++k) {
      const std::uint32_t used = total[k][kFourierCoefficients * kFourierBins];
      if (used > 0)
        for (std::size_t b = 0; b < fourier[k].size(); ++b) fourier[k][b] = float(double(total[k][b]) / double(used));
    }
  }
};

/// Everything a relation may read for one frame.
struct RelationContext {
  const RgbdFrame& frame;         ///< the frame's points and colours
  const NormalMap& normals;       ///< its normals
  const SurfaceSet& surfaces;     ///< its surfaces with their models
  const PatchGraph& graph;        ///< the neighbouring pairs
  const FrameFeatures& features;  ///< the shared per-frame features
};

}  // namespace gestalt
