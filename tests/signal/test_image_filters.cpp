#include <deque>
#include <random>

#include "gestalt/signal/image_filters.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {

// Canny written the plain way: Sobel and sector per pixel through sobel_at and gradient_sector,
// thresholds compared in double, hysteresis breadth first from every strong pixel. The library's
// rows are vectorised; their edges must be these.
Image<std::uint8_t> reference_canny(const Image<float>& src, const CannyParams& p) {
  const int W = src.width(), H = src.height();
  Image<float> mag(W, H, 0.f);
  Image<std::uint8_t> sec(W, H, 0), cls(W, H, 0), out(W, H, 0);
  for (int v = 1; v < H - 1; ++v)
    for (int u = 1; u < W - 1; ++u) {
      float gx, gy;
      detail::sobel_at(src, u, v, gx, gy);
      mag(u, v) = std::sqrt(gx * gx + gy * gy);
      sec(u, v) = detail::gradient_sector(gx, gy);
    }
  std::deque<std::pair<int, int>> queue;
  for (int v = 1; v < H - 1; ++v)
    for (int u = 1; u < W - 1; ++u) {
      const float m = mag(u, v);
      if (!(double(m) > p.low)) continue;
      const int du[4] = {1, 1, 0, 1}, dv[4] = {0, -1, 1, 1};  // along sectors 0, 1, 2, 3
      const int k = sec(u, v);
      const float a = mag(u - du[k], v - dv[k]), b = mag(u + du[k], v + dv[k]);
      if (!(m > a && m >= b)) continue;
      cls(u, v) = double(m) > p.high ? 2 : 1;
      if (cls(u, v) == 2) queue.emplace_back(u, v), out(u, v) = 1;
    }
  while (!queue.empty()) {
    const auto [u, v] = queue.front();
    queue.pop_front();
    for (int dv = -1; dv <= 1; ++dv)
      for (int du = -1; du <= 1; ++du)
        if (cls(u + du, v + dv) && !out(u + du, v + dv)) out(u + du, v + dv) = 1, queue.emplace_back(u + du, v + dv);
  }
  return out;
}

// Smooth blobs plus noise, quantised to quarter steps so that many gradients fall exactly on
// the sectors' edges and magnitudes exactly on thresholds.
Image<float> test_image(int W, int H, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> noise(-8.f, 8.f);
  Image<float> g(W, H, 0.f);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const float x = 120.f + 90.f * std::sin(0.21f * float(u)) * std::cos(0.17f * float(v)) + (u > W / 2 ? 40.f : 0.f) + noise(rng);
      g(u, v) = std::round(x * 4.f) / 4.f;
    }
  return g;
}

// Flat blocks in three grey levels: the magnitudes either side of a step tie, so that a
// suppression that took "at least" for "more than" (or the other way round) loses or doubles
// every step's edge.
Image<float> block_image(int W, int H) {
  Image<float> g(W, H, 0.f);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) g(u, v) = 60.f * float((u / 5 + v / 7) % 3);
  return g;
}

}  // namespace

TEST_CASE("canny: the vectorised rows (AVX-512, SSE2) give the plain per-pixel edges", "[signal][canny]") {
  for (const int W : {3, 4, 5, 9, 17, 18, 19, 37, 50, 64})  // AVX-512: 16 pixels from 1 while 16 fit before W − 1
    for (const bool blocks : {false, true}) {
      const Image<float> g = blocks ? block_image(W, 29) : test_image(W, 29, std::uint32_t(W));
      for (const double low : {0.0, 20.0, 33.3, 50.0})
        for (const double blur : {0.0, 1.0}) {
          CannyParams p;
          p.low = low;
          p.high = low * 2.1 + 10.0;
          p.blur_sigma = blur;
          Image<float> src = g, tmp;
          if (blur > 0) gaussian_blur(g, src, blur, tmp);
          Image<std::uint8_t> ours;
          canny(g, ours, p);
          const Image<std::uint8_t> want = reference_canny(src, p);
          std::size_t edges = 0, differ = 0;
          for (std::size_t i = 0; i < want.size(); ++i) edges += want[i], differ += ours[i] != want[i];
          INFO("W " << W << " blocks " << blocks << " low " << low << " blur " << blur << " edges " << edges);
          CHECK(differ == 0);
          if (W >= 37) CHECK(edges > 20);
        }
    }
}

TEST_CASE("canny: a threshold between two floats is compared as the double it is", "[signal][canny]") {
  // A vertical step of height h gives magnitude 4h on the two columns beside it (exactly, for
  // small whole h); a threshold just below that magnitude in double keeps it, just above drops it.
  Image<float> g(16, 8, 0.f);
  for (int v = 0; v < 8; ++v)
    for (int u = 8; u < 16; ++u) g(u, v) = 25.f;  // magnitude 100 at u = 7 and 8
  CannyParams p;
  p.blur_sigma = 0;
  Image<std::uint8_t> e;
  p.low = p.high = std::nextafter(100.0, 0.0);
  canny(g, e, p);
  CHECK(e(7, 3) + e(8, 3) == 1);  // a maximum along the gradient (m > a, m >= b): one of the two
  p.low = p.high = std::nextafter(100.0, 200.0);
  canny(g, e, p);
  CHECK(e(7, 3) + e(8, 3) == 0);
}

TEST_CASE("grey_image: every colour layout gives the luma of each pixel", "[signal][grey]") {
  const int W = 37, H = 5;
  std::mt19937 rng(3);
  std::vector<std::uint8_t> rgb(std::size_t(3 * W * H));
  for (auto& c : rgb) c = std::uint8_t(rng() & 255);
  const std::vector<float> xyz(std::size_t(3 * W * H), 1.f);
  for (const int step : {3, 4})
    for (const int pad : {0, 12})
      for (const bool bgr : {false, true}) {
        const int row = step * W + pad;
        std::vector<std::uint8_t> buf(std::size_t(row * H), 9);
        for (int i = 0; i < W * H; ++i) {
          std::uint8_t* const d = &buf[std::size_t((i / W) * row + (i % W) * step)];
          const std::uint8_t* const s = &rgb[std::size_t(3 * i)];
          d[0] = bgr ? s[2] : s[0], d[1] = s[1], d[2] = bgr ? s[0] : s[2];
        }
        const RgbdFrame f = RgbdFrame::view(W, H, xyz.data(), 12, 12 * W, buf.data(), step, row, bgr ? ColorOrder::bgr : ColorOrder::rgb);
        Image<float> g;
        grey_image(f, g);
        std::size_t differ = 0;
        for (int i = 0; i < W * H; ++i) {
          const std::uint8_t* const s = &rgb[std::size_t(3 * i)];
          differ += g[std::size_t(i)] != 0.299f * s[0] + 0.587f * s[1] + 0.114f * s[2];
        }
        INFO("step " << step << " pad " << pad << " bgr " << bgr);
        CHECK(differ == 0);
      }
}

TEST_CASE("gaussian_blur: the vectorised passes give the clamped convolution", "[signal][blur]") {
  // Widths around the blocks of eight and (with AVX-512) sixteen pixels.
  for (const int W : {1, 2, 7, 8, 9, 16, 23, 31, 48, 64})
    for (const double sigma : {0.5, 1.0, 2.5}) {
      const Image<float> g = test_image(W, 11, std::uint32_t(W + 100));
      Image<float> out, tmp;
      gaussian_blur(g, out, sigma, tmp);
      const int r = int(std::ceil(3 * sigma)), H = g.height();
      std::vector<float> k(std::size_t(2 * r + 1));
      double sum = 0;
      for (int i = -r; i <= r; ++i) sum += k[std::size_t(i + r)] = float(std::exp(-0.5 * i * i / (sigma * sigma)));
      for (auto& x : k) x = float(x / sum);
      Image<float> h(W, H, 0.f);
      for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u) {
          float s = 0;
          for (int i = -r; i <= r; ++i) s += k[std::size_t(i + r)] * g(std::clamp(u + i, 0, W - 1), v);
          h(u, v) = s;
        }
      std::size_t differ = 0;
      for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u) {
          float s = 0;
          for (int i = -r; i <= r; ++i) s += k[std::size_t(i + r)] * h(u, std::clamp(v + i, 0, H - 1));
          differ += out(u, v) != s;
        }
      INFO("W " << W << " sigma " << sigma);
      CHECK(differ == 0);
    }
}
