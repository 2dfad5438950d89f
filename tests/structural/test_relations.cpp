#include <array>
#include <cstring>
#include <random>
#include <vector>

#include "gestalt/primitive/plane_model.hpp"
#include "gestalt/signal/normals.hpp"
#include "gestalt/signal/normals_clustering.hpp"
#include "gestalt/structural/patch_graph.hpp"
#include "gestalt/structural/relation_set.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
struct Fixture {
  LabeledFrame lf;
  SynthScene scene;
  NormalMap nm;
  PatchMap pm;
  SurfaceSet ss;
  PatchGraph graph;
  FrameFeatures feats;
  explicit Fixture(const SynthScene& s, std::uint64_t seed) : scene(s) {
    SynthParams p;
    lf = render_synth_scene(s, seed, p);
    DepthAdaptiveNormals ne;
    NormalsClusterer cl;
    ne.compute(lf.frame, nm);
    cl.cluster(lf.frame, nm, pm);
    PlaneSurfaceModel().fit(lf.frame, nm, pm, ss);
    graph.build(lf.frame, ss);
    feats.compute(StructuralRelations::needs, lf.frame, ss);
  }
  RelationContext ctx() const { return {lf.frame, nm, ss, graph, feats}; }
  std::uint32_t owner(int k) const {
    std::array<std::size_t, 64> c{};
    for (auto it = ss.map.begin(std::size_t(k)); it != ss.map.end(std::size_t(k)); ++it) ++c[std::min<std::size_t>(63, lf.labels[*it] / 10)];
    std::uint32_t best = 0;
    for (std::uint32_t q = 1; q < 64; ++q)
      if (c[q] > c[best]) best = q;
    return best;
  }
};

SynthScene one_box(double yaw) {
  SynthParams p;
  p.min_objects = p.max_objects = 1;
  p.textured_share = 0;
  SynthScene s = make_synth_scene(21, p);
  s.objects[0].kind = SynthObject::Kind::box;
  s.objects[0].size = {0.08, 0.07, 0.07};
  s.objects[0].center = {0, 0.03, 0.07};
  s.objects[0].yaw = yaw;
  s.objects[0].color = {200, 40, 40};
  return s;
}
}  // namespace

TEST_CASE("patch graph: border pairs are 4-neighbours on the two surfaces", "[structural][graph]") {
  Fixture fx(one_box(0.6), 21);
  REQUIRE(!fx.graph.edges.empty());
  const int W = fx.lf.frame.width();
  for (const auto& e : fx.graph.edges) {
    CHECK(e.count == e.border_2d);
    CHECK(e.neighbors_3d == (e.border_3d > 0));
    for (auto it = fx.graph.begin(e); it != fx.graph.end(e); ++it) {
      REQUIRE(fx.ss.map.labels[it->first] == e.a);
      REQUIRE(fx.ss.map.labels[it->second] == e.b);
      const long d = long(it->first) - long(it->second);
      REQUIRE((d == 1 || d == -1 || d == W || d == -W));
    }
  }
}

TEST_CASE("structural relations: documented ranges and known values", "[structural][relations]") {
  Fixture fx(one_box(0.6), 21);
  const auto ctx = fx.ctx();
  StructuralRelations rs;
  bool saw_convex = false, saw_concave = false;
  for (const auto& e : fx.graph.edges) {
    if (!e.neighbors_3d) continue;
    StructuralRelations::Vector v;
    rs.evaluate(ctx, e, v);
    for (double x : v) REQUIRE(std::isfinite(x));
    CHECK(v[0] >= 0);  CHECK(v[0] <= 1);   // r_co
    CHECK(v[1] > 0);   CHECK(v[1] <= 1);   // r_rs
    CHECK(v[2] >= 0);  CHECK(v[2] <= 1);   // r_tr
    CHECK(v[3] >= 0);                      // r_ga
    CHECK(v[4] >= 0);  CHECK(v[4] <= 1 + 1e-9);  // r_fo
    CHECK(v[5] >= 0);  CHECK(v[5] <= 1);   // r_co3
    CHECK(std::abs(v[6]) <= 3.1416);       // r_cu3
    CHECK(v[7] >= 0);                      // r_cv3
    CHECK(v[8] >= 0);  CHECK(v[9] >= 0);   // r_di2, r_vd2
    CHECK(v[10] >= 0); CHECK(v[10] <= 1);  // r_3d2
    const double a = fx.ss.map.patches[std::size_t(e.a)].count, b = fx.ss.map.patches[std::size_t(e.b)].count;
    CHECK(v[1] == Approx(std::min(a, b) / std::max(a, b)));
    CHECK(v[10] == Approx(double(e.border_3d) / double(e.border_2d)));
    const std::uint32_t oa = fx.owner(e.a), ob = fx.owner(e.b);
    const bool big = a > 500 && b > 500;
    if (big && v[10] > 0.5 && oa == 2 && ob == 2) {
      // Two faces of the red box: convex fold, identical colour.
      CHECK(v[6] > 0.5);
      saw_convex = true;
    }
    if (big && v[10] > 0.5 && ((oa == 2 && ob == 0) || (oa == 0 && ob == 2))) {
      // A box face standing on the table: concave fold, different colour.
      CHECK(v[6] < -0.3);
      CHECK(v[0] < 0.5);
      saw_concave = true;
    }
  }
  CHECK(saw_convex);
  CHECK(saw_concave);
}

namespace {
/// A user relation: difference of mean depth of the two surfaces (metres).
struct MeanDepthDifference {
  static constexpr const char* name = "r_user_depth";
  static constexpr unsigned needs = features::none;
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const {
    return std::abs(double(c.surfaces.map.patches[std::size_t(e.a)].centroid.z()) - c.surfaces.map.patches[std::size_t(e.b)].centroid.z());
  }
};
}  // namespace

TEST_CASE("relation set: a user relation composes with the built-in ones", "[structural][relations]") {
  using Set = RelationSet<relations::RelativeSize, MeanDepthDifference, relations::ColorSimilarity>;
  static_assert(Set::size == 3);
  static_assert(Set::needs == features::yuv_hist);
  CHECK(Set::names()[1] == "r_user_depth");
  Fixture fx(one_box(0.3), 22);
  Set set;
  for (const auto& e : fx.graph.edges) {
    Set::Vector v;
    set.evaluate(fx.ctx(), e, v);
    CHECK(v[1] == Approx(std::abs(fx.ss.map.patches[std::size_t(e.a)].centroid.z() - fx.ss.map.patches[std::size_t(e.b)].centroid.z())));
  }
}

namespace {
// The Gabor descriptor of §4.7.1 computed the plain way: 2 × 2 means of the grey image, each
// kernel (sizes 9 … 19 on the half image, six orientations, zero mean, unit L1 norm) applied at
// the sampled pixels with coordinates clamped to the image, sums in double.
std::vector<std::array<double, FrameFeatures::kGaborDim>> reference_gabor(const FrameFeatures& ff, const SurfaceSet& s) {
  const Image<float>& grey = ff.grey;
  const int W = grey.width(), H = grey.height(), hw = std::max(1, W / 2), hh = std::max(1, H / 2);
  Image<float> half(hw, hh, 0.f);
  for (int v = 0; v < hh; ++v)
    for (int u = 0; u < hw; ++u) {  // mean of the block's pixels inside the image
      float acc = 0;
      int cnt = 0;
      for (int y = 2 * v; y < std::min(2 * v + 2, H); ++y)
        for (int x = 2 * u; x < std::min(2 * u + 2, W); ++x, ++cnt) acc += grey(x, y);
      half(u, v) = acc / float(std::max(cnt, 1));
    }
  std::vector<std::array<double, FrameFeatures::kGaborDim>> out(s.size());
  const int sizes[5] = {9, 11, 13, 15, 19};
  for (std::size_t k = 0; k < s.size(); ++k) {
    const std::uint32_t cnt = s.map.patches[k].count, step = std::max<std::uint32_t>(1, cnt / std::uint32_t(ff.gabor_samples));
    std::array<double, 30> sum{}, sq{};
    int m = 0;
    for (std::uint32_t q = 0; q < cnt; q += step, ++m) {
      const std::uint32_t i = s.map.pixels[s.map.patches[k].first + q];
      const int u = int(i % std::uint32_t(W)) / 2, v = int(i / std::uint32_t(W)) / 2;
      for (int si = 0; si < 5; ++si)
        for (int o = 0; o < 6; ++o) {
          const int rad = sizes[si] / 2;
          const double sigma = sizes[si] / 6.0, lambda = sizes[si] / 3.0, th = o * 3.14159265358979 / 6;
          std::vector<double> ker;
          double mean = 0, l1 = 0;
          for (int y = -rad; y <= rad; ++y)
            for (int x = -rad; x <= rad; ++x) {
              const double xp = x * std::cos(th) + y * std::sin(th), yp = -x * std::sin(th) + y * std::cos(th);
              ker.push_back(std::exp(-(xp * xp + 0.25 * yp * yp) / (2 * sigma * sigma)) * std::cos(2 * 3.14159265358979 * xp / lambda));
              mean += ker.back();
            }
          mean /= double(ker.size());
          for (double& g : ker) l1 += std::abs(g -= mean);
          double acc = 0;
          std::size_t t = 0;
          for (int y = -rad; y <= rad; ++y)
            for (int x = -rad; x <= rad; ++x) acc += ker[t++] / l1 * half(std::clamp(u + x, 0, hw - 1), std::clamp(v + y, 0, hh - 1));
          sum[std::size_t(si * 6 + o)] += std::abs(acc);
          sq[std::size_t(si * 6 + o)] += acc * acc;
        }
    }
    for (std::size_t j = 0; j < 30; ++j) {
      const double mean = sum[j] / m;
      out[k][2 * j] = mean;
      out[k][2 * j + 1] = std::sqrt(std::max(0.0, sq[j] / m - mean * mean));
    }
  }
  return out;
}
}  // namespace

TEST_CASE("Gabor descriptors equal the plain convolution, at the image border and on odd sizes", "[structural][relations]") {
  // A fronto-parallel wall filling the frame, striped and checkered in two halves, so patches
  // reach every image border and the samples' kernels run off the image.
  for (const auto& [W, H] : {std::pair{101, 77}, std::pair{64, 48}, std::pair{33, 20}}) {
    RgbdFrame f = RgbdFrame::allocate(W, H);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        f.set_point(u, v, Eigen::Vector3f(float(u - W / 2) / 525.f, float(v - H / 2) / 525.f, 1.0f));
        const int g = u < W / 2 ? ((u / 3) % 2 ? 220 : 30) : (((u / 4 + v / 4) % 2) ? 180 : 60);
        f.set_color(u, v, Rgb8{std::uint8_t(g), std::uint8_t(g), std::uint8_t(g)});
      }
    f.update_validity();
    NormalMap nm;
    PatchMap pm;
    SurfaceSet ss;
    DepthAdaptiveNormals().compute(f, nm);
    NormalsClusterer cl;
    cl.params.min_patch_size = 20;
    cl.cluster(f, nm, pm);
    PlaneSurfaceModel().fit(f, nm, pm, ss);
    REQUIRE(ss.size() >= 1);
    FrameFeatures ff;
    ff.gabor_samples = 200;
    ff.compute(features::gabor, f, ss);
    const auto ref = reference_gabor(ff, ss);
    REQUIRE(ff.gabor.size() == ref.size());
    double largest = 0;
    for (std::size_t k = 0; k < ref.size(); ++k)
      for (std::size_t j = 0; j < ref[k].size(); ++j) {
        CHECK(double(ff.gabor[k][j]) == Approx(ref[k][j]).epsilon(1e-4).margin(1e-3));
        largest = std::max(largest, ref[k][j]);
      }
    CHECK(largest > 10);  // the stripes respond strongly: the comparison is not between zeros
  }
}

TEST_CASE("The AVX-512 Gabor kernel gives the responses of the other clones bit for bit, for 1 to 16 samples", "[structural][relations]") {
#if defined(GESTALT_TARGET_CLONES)
  if (!detail::cpu_has_x86_64_v4()) {
    WARN("no AVX-512 on this CPU: gabor_responses_v4 is not used here");
    return;
  }
  // Random weights (zero in lanes 6 and 7, as the bank's) and a random padded image.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> weight(-0.05f, 0.05f), grey(0.0f, 255.0f);
  const int radii[5] = {4, 5, 6, 7, 9}, pad = 10, hw = 40, hh = 30, stride = hw + 2 * pad;
  std::vector<float> half(std::size_t(stride * (hh + 2 * pad)));
  for (float& x : half) x = grey(rng);
  std::array<std::vector<detail::gabor_v8f>, 5> w;
  std::array<std::vector<float>, 5> w2;
  detail::GaborKernelInput in;
  in.half = half.data();
  in.stride = std::size_t(stride);
  in.pad = pad;
  for (int si = 0; si < 5; ++si) {
    const int side = 2 * radii[si] + 1;
    for (int t = 0; t < side * side; ++t) {
      detail::gabor_v8f v{};
      for (int o = 0; o < 6; ++o) v[o] = weight(rng);
      w[std::size_t(si)].push_back(v);
      for (int o = 0; o < 8; ++o) w2[std::size_t(si)].insert(w2[std::size_t(si)].end(), {v[o], v[o]});
    }
    in.w[si] = w[std::size_t(si)].data();
    in.w2[si] = w2[std::size_t(si)].data();
    in.r[si] = radii[si];
  }
  // Samples everywhere, the image's corners included (their windows reach into the padding).
  std::uniform_int_distribution<int> pu(0, hw - 1), pv(0, hh - 1);
  long differ = 0;
  for (int n = 1; n <= detail::kGaborBatch; ++n)
    for (int rep = 0; rep < 4; ++rep) {
      int u[detail::kGaborBatch], v[detail::kGaborBatch];
      for (int s = 0; s < n; ++s) {
        u[s] = rep == 0 && s == 0 ? 0 : rep == 0 && s == 1 ? hw - 1 : pu(rng);
        v[s] = rep == 0 && s == 0 ? 0 : rep == 0 && s == 1 ? hh - 1 : pv(rng);
      }
      float a[detail::kGaborBatch][5][8], b[detail::kGaborBatch][5][8];
      detail::gabor_responses_v3(in, u, v, n, a);
      detail::gabor_responses_v4(in, u, v, n, b);
      for (int s = 0; s < n; ++s)
        for (int si = 0; si < 5; ++si)
          for (int o = 0; o < 8; ++o) differ += std::memcmp(&a[s][si][o], &b[s][si][o], sizeof(float)) != 0;
    }
  CHECK(differ == 0);
#else
  WARN("no target clones in this build: gabor_responses_v4 is not compiled");
#endif
}

TEST_CASE("Fourier descriptors equal the plain eight-point DFT, over chunks of large surfaces", "[structural][relations]") {
  // A textured wall of 300 x 200 pixels: its surfaces are larger than a chunk of the per-pixel
  // features (2^14 pixels), and a stride of 3 does not divide a chunk's length.
  const int W = 300, H = 200;
  RgbdFrame f = RgbdFrame::allocate(W, H);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      f.set_point(u, v, Eigen::Vector3f(float(u - W / 2) / 525.f, float(v - H / 2) / 525.f, 1.0f));
      const int g = (u * 37 + v * 91 + (u * v) % 53) % 256;
      f.set_color(u, v, Rgb8{std::uint8_t(g), std::uint8_t((g * 7) % 256), std::uint8_t(255 - g)});
    }
  f.update_validity();
  NormalMap nm;
  PatchMap pm;
  SurfaceSet ss;
  DepthAdaptiveNormals().compute(f, nm);
  NormalsClusterer().cluster(f, nm, pm);
  PlaneSurfaceModel().fit(f, nm, pm, ss);
  std::uint32_t largest = 0;
  for (const auto& p : ss.map.patches) largest = std::max(largest, p.count);
  REQUIRE(largest > (1u << 14));
  for (int stride : {1, 3}) {
    FrameFeatures ff;
    ff.fourier_stride = stride;
    ff.compute(features::fourier, f, ss);
    for (std::size_t k = 0; k < ss.size(); ++k) {
      std::array<double, 40> h{};
      double used = 0;
      for (std::uint32_t q = 0; q < ss.map.patches[k].count; q += std::uint32_t(stride)) {
        const std::uint32_t i = ss.map.pixels[ss.map.patches[k].first + q];
        const int u = int(i % std::uint32_t(W)), v = int(i / std::uint32_t(W));
        if (u < 1 || v < 1 || u + 1 >= W || v + 1 >= H) continue;
        const int du[8] = {1, 1, 0, -1, -1, -1, 0, 1}, dv[8] = {0, 1, 1, 1, 0, -1, -1, -1};
        for (int c = 0; c < 5; ++c) {
          double re = 0, im = 0;
          for (int t = 0; t < 8; ++t) {
            re += ff.grey(u + du[t], v + dv[t]) * std::cos(2 * 3.14159265358979 * c * t / 8);
            im -= ff.grey(u + du[t], v + dv[t]) * std::sin(2 * 3.14159265358979 * c * t / 8);
          }
          const double range = c == 0 ? 2040.0 : 255.0;
          h[std::size_t(c * 8 + std::clamp(int(std::sqrt(re * re + im * im) / range * 8), 0, 7))] += 1;
        }
        used += 1;
      }
      INFO("stride " << stride << ", surface " << k << " of " << ss.map.patches[k].count << " pixels");
      for (std::size_t b = 0; b < 40; ++b) CHECK(double(ff.fourier[k][b]) == Approx(used > 0 ? h[b] / used : 0.0).margin(1e-6));
    }
  }
}

TEST_CASE("The vectorised YUV bins equal yuv_bin on every colour, in RGB, BGR and BGRA layouts", "[structural][relations]") {
  // Rows of 257 pixels (one left for the scalar tail), `step` bytes each with red at byte ir and
  // blue at ib, holding every blue value for each `every`-th red-green pair.
  std::array<std::uint8_t, 257 * 4> row{};
  std::array<std::uint8_t, 257> out{};
  auto wrong_in = [&](int step, int ir, int ib, int every) {
    long wrong = 0;
    for (int a = 0; a < 256; a += every)
      for (int g = 0; g < 256; g += every) {
        for (int t = 0; t < 257; ++t) {
          std::uint8_t* const p = &row[std::size_t(step * t)];
          p[ir] = std::uint8_t(a);
          p[1] = std::uint8_t(g);
          p[ib] = std::uint8_t(t % 256);
          if (step == 4) p[3] = 255;
        }
        detail::yuv_bin_row(row.data(), step, ir, ib, out.data(), 257);
        for (int t = 0; t < 257; ++t) wrong += out[std::size_t(t)] != detail::yuv_bin(Rgb8{std::uint8_t(a), std::uint8_t(g), std::uint8_t(t % 256)});
      }
    return wrong;
  };
  CHECK(wrong_in(3, 0, 2, 1) == 0);  // RGB: all 2^24 colours
  CHECK(wrong_in(3, 2, 0, 3) == 0);  // BGR
  CHECK(wrong_in(4, 2, 0, 7) == 0);  // BGRA (a view of four bytes per pixel)
}

TEST_CASE("features: the Fourier code row equals the per-pixel bins", "[structural][relations]") {
  std::mt19937 rng(3);
  // Grey values on the 8-bit grid (as from colour) and off it, with long flat stretches.
  std::uniform_int_distribution<int> level(0, 255);
  for (int W = 1; W <= 70; W += (W < 20 ? 1 : 7)) {
    std::vector<float> rows(std::size_t(3 * W));
    for (std::size_t i = 0; i < rows.size(); ++i) rows[i] = i % 5 == 0 ? float(level(rng)) : i % 5 == 1 ? 255.f : float(level(rng)) * 0.299f;
    const float *up = rows.data(), *mid = up + W, *down = mid + W;
    std::vector<std::uint16_t> got(std::size_t(W), 1), want(std::size_t(W), 2);
    detail::fourier_code_row(up, mid, down, W, got.data());
    detail::fourier_code_row_impl(up, mid, down, W, want.data());
    INFO("W " << W);
    REQUIRE(got == want);
    for (int u = 1; u + 1 < W; ++u) {
      int b[detail::kFourierRingCoefficients];
      detail::fourier_ring_bins(mid[u + 1], down[u + 1], down[u], down[u - 1], mid[u - 1], up[u - 1], up[u], up[u + 1], b);
      for (int c = 0; c < detail::kFourierRingCoefficients; ++c) REQUIRE(((got[std::size_t(u)] >> (3 * c)) & 7) == b[c]);
    }
  }
}

TEST_CASE("features: compute_images then compute_surfaces equals compute, and refuses to run without the images", "[structural][relations]") {
  Fixture fx(one_box(0.4), 5);
  FrameFeatures split;
  CHECK_THROWS_AS(split.compute_surfaces(StructuralRelations::needs, fx.lf.frame, fx.ss), InvalidArgument);
  split.compute_images(StructuralRelations::needs, fx.lf.frame);
  split.compute_surfaces(StructuralRelations::needs, fx.lf.frame, fx.ss);
  REQUIRE(fx.ss.size() > 1);
  CHECK(split.yuv == fx.feats.yuv);
  CHECK(split.texture == fx.feats.texture);
  CHECK(split.gabor == fx.feats.gabor);
  CHECK(split.fourier == fx.feats.fourier);
  CHECK(split.edge_map.storage() == fx.feats.edge_map.storage());
  // Every pixel's Fourier bins, counted per surface, give the samples' histograms; a later frame
  // without them does not count the earlier frame's.
  FrameFeatures coded;
  coded.compute_images(StructuralRelations::needs, fx.lf.frame, nullptr, /*fourier_codes=*/true);
  coded.compute_surfaces(StructuralRelations::needs, fx.lf.frame, fx.ss);
  CHECK(coded.fourier == fx.feats.fourier);
  Fixture other(one_box(1.1), 9);
  coded.compute_images(StructuralRelations::needs, other.lf.frame);
  coded.compute_surfaces(StructuralRelations::needs, other.lf.frame, other.ss);
  CHECK(coded.fourier == other.feats.fourier);
  REQUIRE(other.feats.fourier != fx.feats.fourier);
}

TEST_CASE("border curvature: r_cu3 and r_cv3 read the shared statistics where they hold their edge", "[structural][relations]") {
  Fixture fx(one_box(0.5), 4);
  fx.feats.border_curvature.clear();
  const RelationContext c = fx.ctx();
  std::vector<std::array<double, 2>> direct;
  std::size_t edges_3d = 0;
  for (const auto& e : fx.graph.edges) {
    direct.push_back({relations::BorderCurvatureMean{}(c, e), relations::BorderCurvatureVariance{}(c, e)});
    edges_3d += e.neighbors_3d;
  }
  REQUIRE(edges_3d > 0);
  relations::detail::fill_border_curvature(c, fx.feats.border_curvature);
  REQUIRE(fx.feats.border_curvature.size() == fx.graph.edges.size());
  bool some_nonzero = false;
  for (std::size_t k = 0; k < fx.graph.edges.size(); ++k) {
    const auto& e = fx.graph.edges[k];
    if (!e.neighbors_3d) {
      CHECK(std::isnan(fx.feats.border_curvature[k][0]));
      continue;
    }
    // The shared values are the direct ones bit for bit, and the relations return them.
    CHECK(fx.feats.border_curvature[k] == direct[k]);
    CHECK(relations::BorderCurvatureMean{}(c, e) == direct[k][0]);
    CHECK(relations::BorderCurvatureVariance{}(c, e) == direct[k][1]);
    some_nonzero |= direct[k][0] != 0;
  }
  CHECK(some_nonzero);
  // A planted value is what the relations read for that edge: they do use the shared statistics...
  std::size_t k3 = 0;
  while (!fx.graph.edges[k3].neighbors_3d) ++k3;
  fx.feats.border_curvature[k3] = {0.25, 0.5};
  CHECK(relations::BorderCurvatureMean{}(c, fx.graph.edges[k3]) == 0.25);
  CHECK(relations::BorderCurvatureVariance{}(c, fx.graph.edges[k3]) == 0.5);
  // ...but not for a copy of the edge outside the graph, nor when they are of another graph
  // (another size) or not computed (NaN): then the relations compute their own.
  const PatchGraph::Edge copy = fx.graph.edges[k3];
  CHECK(relations::BorderCurvatureMean{}(c, copy) == direct[k3][0]);
  fx.feats.border_curvature.push_back({0.0, 0.0});
  CHECK(relations::BorderCurvatureMean{}(c, fx.graph.edges[k3]) == direct[k3][0]);
  fx.feats.border_curvature.pop_back();
  fx.feats.border_curvature[k3][0] = std::numeric_limits<double>::quiet_NaN();
  CHECK(relations::BorderCurvatureMean{}(c, fx.graph.edges[k3]) == direct[k3][0]);
  // compute() starts a new frame: the shared statistics are gone.
  fx.feats.compute(StructuralRelations::needs, fx.lf.frame, fx.ss);
  CHECK(fx.feats.border_curvature.empty());
  CHECK((fx.feats.computed & features::border_curvature) == 0);
}
