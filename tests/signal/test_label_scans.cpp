// The clusterer's and finalize_patch_map's vectorised scans against plain per-pixel forms: the
// label scans (signal/detail/label_rows.hpp) on random piecewise-constant label images whose
// widths cross the kernels' segment and vector boundaries, a run's moments
// (signal/detail/run_moments.hpp) and the seeds' curvature bins.
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <tuple>
#include <vector>

#include "gestalt/signal/normals_clustering.hpp"
#include "gestalt/signal/patch_stats.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
/// Labels in runs of random length from {-1, 0, ..., patches − 1} (and, with markers, the
/// clusterer's markers −4 and −6), so that most pixels equal their neighbours as in a real map.
Image<std::int32_t> random_labels(int W, int H, int patches, std::uint32_t seed, bool markers = false) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> len(1, 40), lab(markers ? -3 : -1, patches - 1);
  Image<std::int32_t> L(W, H, -1);
  std::int32_t cur = 0;
  int left = 0;
  for (std::size_t i = 0; i < L.size(); ++i) {
    if (left-- == 0) {
      cur = lab(rng);
      if (cur == -2) cur = -4;
      if (cur == -3) cur = -6;
      left = len(rng);
    }
    // Rows mostly repeat the row above, as patches do.
    const std::size_t w = std::size_t(W);
    L[i] = i >= w && rng() % 4 != 0 ? L[i - w] : cur;
  }
  return L;
}

const std::vector<std::tuple<int, int>> kSizes = {{1, 1},  {1, 7},  {2, 3},   {7, 5},   {8, 4},   {9, 6},    {15, 3},  {16, 3},
                                                  {17, 3}, {63, 4}, {511, 3}, {512, 3}, {513, 4}, {1030, 3}, {640, 12}};
}  // namespace

TEST_CASE("label scans: border pairs equal the plain neighbour scan", "[signal][patch_stats]") {
  for (const auto& [W, H] : kSizes)
    for (std::uint32_t seed = 1; seed <= 4; ++seed) {
      const Image<std::int32_t> L = random_labels(W, H, 6, seed * 977u + std::uint32_t(W));
      std::vector<std::tuple<std::size_t, std::size_t, int, int>> got, want;
      for_each_border_pair(L, [&](std::size_t i, std::size_t j, int a, int b) { got.emplace_back(i, j, a, b); });
      for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u) {
          const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
          const int a = L[i];
          if (a < 0) continue;
          if (u + 1 < W && L[i + 1] >= 0 && L[i + 1] != a) want.emplace_back(i, i + 1, a, L[i + 1]);
          if (v + 1 < H && L[i + std::size_t(W)] >= 0 && L[i + std::size_t(W)] != a)
            want.emplace_back(i, i + std::size_t(W), a, L[i + std::size_t(W)]);
        }
      INFO("W " << W << " H " << H << " seed " << seed);
      REQUIRE(got == want);
    }
}

TEST_CASE("label scans: the row kernels equal plain loops", "[signal][patch_stats]") {
  std::uint8_t marks[detail::kLabelSegment];
  for (const auto& [W, H] : kSizes) {
    const Image<std::int32_t> L = random_labels(W, H, 4, 31u + std::uint32_t(W), true);
    for (int v = 0; v < H; ++v) {
      const std::int32_t* cur = L.data() + std::size_t(v) * std::size_t(W);
      const std::int32_t* below = v + 1 < H ? cur + W : nullptr;
      for (int u0 = 0; u0 < W; u0 += detail::kLabelSegment) {
        const int n = std::min(detail::kLabelSegment, W - u0);
        for (const std::int32_t* b : {below, static_cast<const std::int32_t*>(nullptr)}) {
          detail::label_changes(cur, b, W, u0, n, marks);
          std::vector<int> got, want;
          detail::for_each_mark(marks, n, [&](int k) { got.push_back(k); });
          for (int k = 0; k < n; ++k) {
            const int u = u0 + k;
            if ((u + 1 < W && cur[u + 1] != cur[u]) || (b && b[u] != cur[u])) want.push_back(k);
          }
          INFO("W " << W << " row " << v << " segment " << u0 << (b ? " with" : " without") << " the row below");
          REQUIRE(got == want);
        }
        // Contour pixels: a label >= 0 with a 4-neighbour of another label or outside the image.
        const std::int32_t* above = v > 0 ? cur - W : nullptr;
        detail::contour_marks(cur, above, below, W, u0, n, marks);
        for (int k = 0; k < n; ++k) {
          const int u = u0 + k, a = cur[u];
          const bool edge = u == 0 || u + 1 == W || !above || !below;
          const bool want = a >= 0 && (edge || cur[u - 1] != a || cur[u + 1] != a || above[u] != a || below[u] != a);
          INFO("W " << W << " row " << v << " pixel " << u);
          REQUIRE(marks[k] == (want ? 1 : 0));
        }
      }
      if (v > 0 && v + 1 < H && W >= 3) {
        std::vector<std::uint8_t> thin(std::size_t(W), 7);
        detail::thin_marks(cur, cur - W, cur + W, W, thin.data());
        CHECK(thin[0] == 7);
        CHECK(thin[std::size_t(W - 1)] == 7);
        for (int u = 1; u + 1 < W; ++u) {
          const int a = cur[u];
          const bool want = (cur[u - 1] != a && cur[u + 1] != a) || (cur[u - W] != a && cur[u + W] != a);
          REQUIRE(thin[std::size_t(u)] == (want ? 1 : 0));
        }
      }
    }
    // Every start, every threshold.
    for (const std::int32_t t : {-5, -1, 0, 2}) {
      const std::size_t n = L.size();
      for (std::size_t s = 0; s <= n; s += std::max<std::size_t>(1, n / 97)) {
        std::size_t want = s;
        while (want < n && L[want] >= t) ++want;
        REQUIRE(detail::first_label_below(L.data(), s, n, t) == want);
      }
    }
  }
}

TEST_CASE("label scans: finalize_patch_map's runs give each patch's pixels, count and box", "[signal][patch_stats]") {
  for (const auto& [W, H] : kSizes) {
    const int patches = 5;
    RgbdFrame f = RgbdFrame::allocate(W, H);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) f.set_point(u, v, {0.001f * float(u), 0.001f * float(v), 1.0f + 0.0001f * float(u + v)});
    f.update_validity();
    PatchMap pm;
    pm.labels = random_labels(W, H, patches, 7u + std::uint32_t(H));
    finalize_patch_map(f, NormalMap{}, pm, std::size_t(patches), {}, kNeighbor3dFactor);
    REQUIRE(pm.patches.size() == std::size_t(patches));
    for (int k = 0; k < patches; ++k) {
      std::vector<std::uint32_t> want;
      int u0 = W, u1 = -1, v0 = H, v1 = -1;
      for (std::size_t i = 0; i < pm.labels.size(); ++i)
        if (pm.labels[i] == k) {
          want.push_back(std::uint32_t(i));
          const int u = int(i % std::size_t(W)), v = int(i / std::size_t(W));
          u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
        }
      const Patch& P = pm.patches[std::size_t(k)];
      INFO("W " << W << " H " << H << " patch " << k);
      REQUIRE(P.count == want.size());
      REQUIRE(std::vector<std::uint32_t>(pm.begin(std::size_t(k)), pm.end(std::size_t(k))) == want);
      if (want.empty()) continue;
      CHECK(P.u_min == u0);
      CHECK(P.u_max == u1);
      CHECK(P.v_min == v0);
      CHECK(P.v_max == v1);
    }
  }
}

TEST_CASE("run moments: the dispatched kernel equals the pairs of doubles bit for bit", "[signal][patch_stats]") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> coord(-3.f, 3.f);
  for (const int stride_floats : {3, 4, 8})
    for (const int len : {1, 2, 3, 7, 64, 641}) {
      std::vector<float> pts(std::size_t(len * stride_floats), -99.f);
      const auto count = static_cast<std::size_t>(len);
      std::vector<Eigen::Vector3f> normals(count);
      std::vector<std::uint8_t> valid(count);
      for (int x = 0; x < len; ++x) {
        for (int c = 0; c < 3; ++c) pts[std::size_t(x * stride_floats + c)] = x % 5 == 0 ? -0.0f : coord(rng);
        valid[std::size_t(x)] = std::uint8_t(rng() % 3 != 0);
        normals[std::size_t(x)] = valid[std::size_t(x)] ? Eigen::Vector3f(coord(rng), coord(rng), -0.0f)
                                                        : Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
      }
      // A reference off the float grid: the products are then inexact, so a fused multiply-add
      // would show.
      const double r[3] = {0.1, 0.25 + 1e-9, -1.5 / 7};
      for (const bool with_normals : {true, false}) {
        detail::RunMoments a{}, b{};
        const auto* p = reinterpret_cast<const unsigned char*>(pts.data());
        const std::ptrdiff_t step = std::ptrdiff_t(stride_floats * sizeof(float));
        detail::run_moments(p, step, normals.data(), with_normals ? valid.data() : nullptr, len, r, a);
        detail::run_moments_pairs(p, step, normals.data(), with_normals ? valid.data() : nullptr, len, r, b);
        INFO("stride " << stride_floats << " len " << len << (with_normals ? " with" : " without") << " normals");
        CHECK(std::memcmp(a.d, b.d, sizeof a.d) == 0);
        CHECK(std::memcmp(a.m, b.m, sizeof a.m) == 0);
        CHECK(std::memcmp(a.n, b.n, sizeof a.n) == 0);
        // And against plain scalar sums in the same order.
        double d[3] = {0, 0, 0}, m[6] = {0, 0, 0, 0, 0, 0};
        float n[3] = {0, 0, 0};
        for (int x = 0; x < len; ++x) {
          const float* q = pts.data() + x * stride_floats;
          const double dx = double(q[0]) - r[0], dy = double(q[1]) - r[1], dz = double(q[2]) - r[2];
          d[0] += dx, d[1] += dy, d[2] += dz;
          m[0] += dx * dx, m[1] += dx * dy, m[2] += dx * dz, m[3] += dy * dy, m[4] += dy * dz, m[5] += dz * dz;
          if (with_normals && valid[std::size_t(x)])
            for (int c = 0; c < 3; ++c) n[c] += normals[std::size_t(x)][c];
        }
        CHECK(std::memcmp(a.d, d, sizeof d) == 0);
        CHECK(std::memcmp(a.m, m, sizeof m) == 0);
        CHECK(std::memcmp(a.n, n, sizeof n) == 0);
      }
    }
}

TEST_CASE("seed bins: the vectorised first pass equals the per-pixel rule", "[signal][clusterer]") {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> curvature(0.f, 1.f / 3.f);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Edges of the bins and of the range, then random values.
  std::vector<float> c = {0.f,
                          -0.f,
                          -1e-7f,
                          -2.f,
                          nan,
                          1.f / 3.f,
                          0.5f,
                          4095.f / 12288.f,
                          std::nextafter(4095.f / 12288.f, 0.f),
                          1.f / 12288.f,
                          std::nextafter(1.f / 12288.f, 0.f)};
  for (int k = 0; k < 1000; ++k) c.push_back(curvature(rng));
  const std::size_t n = c.size();
  std::vector<std::uint8_t> nvalid(n), fvalid(n);
  for (std::size_t i = 0; i < n; ++i) {
    nvalid[i] = std::uint8_t(i % 7 != 3);
    fvalid[i] = std::uint8_t(nvalid[i] || i % 2 == 0);
  }
  std::vector<std::uint16_t> bins(n);
  std::vector<std::int32_t> labels(n);
  detail::seed_bins_kernel(nvalid.data(), fvalid.data(), c.data(), n, bins.data(), labels.data(), -5, -4);
  for (std::size_t i = 0; i < n; ++i) {
    INFO("curvature " << c[i]);
    const float x = c[i] * 12288.f;
    const int want = !nvalid[i] ? 4096 : !(x > 0.f) ? 0 : x >= 4095.f ? 4095 : int(x);
    REQUIRE(int(bins[i]) == want);
    REQUIRE(labels[i] == (nvalid[i] ? -5 : fvalid[i] ? -4 : -1));
  }
}
