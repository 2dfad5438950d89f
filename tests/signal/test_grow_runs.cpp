// The region growing's eight-pixel test (signal/detail/grow_runs.hpp) against the serial test it
// replaces: the sums' order against Eigen's, the kernel against a pixel-by-pixel loop on random
// rows, and whole patch maps of frames whose points are packed (the eight-pixel form where it
// runs) against the same frames viewed with a 16-byte point stride (always the serial form).
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "gestalt/io/pcd.hpp"
#include "gestalt/signal/normals.hpp"
#include "gestalt/signal/normals_clustering.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// The frame's points again, four floats a pixel, and a view of them: the clusterer's serial
/// path (the eight-pixel form needs three floats a pixel).
struct StridedCopy {
  std::vector<float> xyz;
  RgbdFrame frame;
  explicit StridedCopy(const RgbdFrame& f) : xyz(4 * f.size()) {
    for (std::size_t i = 0; i < f.size(); ++i)
      for (int c = 0; c < 3; ++c) xyz[4 * i + std::size_t(c)] = f.point(i)[c];
    frame = RgbdFrame::view(f.width(), f.height(), xyz.data(), 16, 16 * std::ptrdiff_t(f.width()));
  }
};

void require_same_patches(const RgbdFrame& f) {
  DepthAdaptiveNormals ne;
  NormalMap nm;
  ne.compute(f, nm);
  NormalsClusterer cl;
  PatchMap packed, strided;
  cl.cluster(f, nm, packed);
  const StridedCopy copy(f);
  REQUIRE(copy.frame.point_stride() == 16);
  cl.cluster(copy.frame, nm, strided);
  REQUIRE(packed.size() == strided.size());
  REQUIRE(packed.size() > 1);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < f.size(); ++i) differ += packed.labels[i] != strided.labels[i];
  REQUIRE(differ == 0);
}
}  // namespace

TEST_CASE("grow runs: three-term sums in Eigen's order", "[signal][clusterer]") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> d(-3.0f, 3.0f);
  for (int k = 0; k < 100000; ++k) {
    const Eigen::Vector3f a(d(rng), d(rng), d(rng)), b(d(rng) * 1e3f, d(rng), d(rng) * 1e-3f);
    REQUIRE(same_bits(detail::grow_dot3(a.x(), a.y(), a.z(), b.x(), b.y(), b.z()), a.dot(b)));
    REQUIRE(same_bits(detail::grow_dot3(b.x(), b.y(), b.z(), b.x(), b.y(), b.z()), b.squaredNorm()));
  }
}

#if defined(GESTALT_TARGET_CLONES)
TEST_CASE("grow runs: eight pixels at a time take what the serial test takes", "[signal][clusterer]") {
  if (!detail::cpu_has_x86_64_v4()) {
    WARN("skipped: this CPU has no AVX-512, the eight-pixel form does not run");
    return;
  }
  constexpr int W = 203;
  constexpr std::int32_t kFree = -5, kLeft = -6;
  std::vector<float> cos_lut(1001);
  for (std::size_t k = 0; k < cos_lut.size(); ++k) cos_lut[k] = float(std::cos(std::min(0.3 + 0.4 * 0.01 * double(k), 3.14159265)));
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  std::size_t runs_stopped = 0, total_taken = 0, on_edge = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    // A noisy plane z ≈ 1 m tilted by the trial, normals scattered about its own; labels mostly
    // free, some released or taken by another region; a few far or flipped pixels.
    std::vector<float> pts(3 * W), nrm(3 * W);
    std::vector<std::int32_t> labels(W);
    const float tilt = 0.5f * u01(rng), noise = 0.02f * u01(rng), spread = 0.6f * u01(rng) * u01(rng);
    for (int x = 0; x < W; ++x) {
      const float px = 0.002f * float(x) - 0.2f, pz = 1.0f + 9.5f * float(trial % 7 == 0) + tilt * px + noise * (u01(rng) - 0.5f);
      pts[3 * std::size_t(x)] = px;
      pts[3 * std::size_t(x) + 1] = 0.05f * u01(rng);
      pts[3 * std::size_t(x) + 2] = u01(rng) < 0.01f ? pz + 0.5f : pz;
      Eigen::Vector3f n(-tilt + spread * (u01(rng) - 0.5f), spread * (u01(rng) - 0.5f), 1.0f);
      if (u01(rng) < 0.01f) n = -n;
      n.normalize();
      for (int c = 0; c < 3; ++c) nrm[3 * std::size_t(x) + std::size_t(c)] = n[c];
      const float r = u01(rng);
      labels[std::size_t(x)] = r < 0.96f ? kFree : r < 0.98f ? kLeft : 3;
    }
    std::vector<std::int32_t> labels2 = labels;
    // The region so far: the first pixels of the row, summed in order.
    const int start = int(u01(rng) * 40.0f);
    std::vector<std::uint32_t> queue(W + 8, 0), queue2(W + 8, 0);
    Eigen::Vector3f nsum(0, 0, 0), psum(0, 0, 0);
    std::size_t tail = 0;
    for (int x = 0; x <= start; ++x) {
      nsum += Eigen::Map<const Eigen::Vector3f>(&nrm[3 * std::size_t(x)]);
      psum += Eigen::Map<const Eigen::Vector3f>(&pts[3 * std::size_t(x)]);
      queue[tail] = queue2[tail] = std::uint32_t(x);
      labels[std::size_t(x)] = labels2[std::size_t(x)] = 7;
      ++tail;
    }
    float nsq = nsum.squaredNorm();
    const float dist_floor = 0.004f, dist_offset = -0.004f, dist_gain = 0.01f + 0.01f * u01(rng);
    // The serial test, as NormalsClusterer's accept(), on the state of one region.
    struct State {
      std::int32_t* labels;
      std::uint32_t* queue;
      Eigen::Vector3f n, p;
      float q;
      std::size_t t;
    };
    auto point = [&](std::uint32_t j) { return Eigen::Vector3f(Eigen::Map<const Eigen::Vector3f>(&pts[3 * std::size_t(j)])); };
    auto normal = [&](std::uint32_t j) { return Eigen::Vector3f(Eigen::Map<const Eigen::Vector3f>(&nrm[3 * std::size_t(j)])); };
    auto passes = [&](const State& S, const Eigen::Vector3f& pj, const Eigen::Vector3f& nj) {
      const float z = pj.z();
      const float dn = nj.dot(S.n), c = cos_lut[std::size_t(std::min(1000, std::max(0, int(z * 100.0f + 0.5f))))], r2 = c * c * S.q;
      if (!(c >= 0 ? (dn > 0 && dn * dn > r2) : (dn > 0 || dn * dn < r2))) return false;
      const float t = float(S.t);
      const float dist = t * pj.dot(S.n) - S.p.dot(S.n);
      const float lim = std::max(dist_floor, dist_offset + dist_gain * z) * t;
      return !(dist * dist >= lim * lim * S.q);
    };
    auto accept = [&](State& S, std::uint32_t j) {
      if (std::uint32_t(S.labels[j] - kLeft) > 1u) return false;
      if (!passes(S, point(j), normal(j))) return false;
      S.labels[j] = 7;
      S.queue[S.t++] = j;
      S.n += normal(j);
      S.q = S.n.squaredNorm();
      S.p += point(j);
      return true;
    };
    // Pixel j moved onto the serial test's edge for region S: its normal turned away from the
    // region's (angle), or its point moved along it (distance), by bisection to where the test's
    // float outcome flips, then one side taken at random. Any other rounding of the sums flips
    // some of these pixels.
    auto place_on_edge = [&](const State& S, std::uint32_t j) {
      const Eigen::Vector3d sh = S.n.cast<double>().normalized();
      const Eigen::Vector3d e = sh.cross(std::abs(sh.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).normalized();
      const bool angle = u01(rng) < 0.5f;
      const Eigen::Vector3f p0 = point(j);
      const double centre = -(p0.cast<double>() - S.p.cast<double>() / double(S.t)).dot(sh);
      auto make = [&](double lambda, Eigen::Vector3f& pj, Eigen::Vector3f& nj) {
        if (angle) {
          pj = (p0.cast<double>() + centre * sh).cast<float>();
          nj = (std::cos(lambda) * sh + std::sin(lambda) * e).cast<float>();
        } else {
          pj = (p0.cast<double>() + (centre + lambda) * sh).cast<float>();
          nj = sh.cast<float>();
        }
      };
      double lo = 0, hi = angle ? 1.5 : 0.3;
      Eigen::Vector3f pj, nj;
      make(lo, pj, nj);
      if (!passes(S, pj, nj)) return;
      make(hi, pj, nj);
      if (passes(S, pj, nj)) return;
      for (int it = 0; it < 80; ++it) {
        const double mid = 0.5 * (lo + hi);
        make(mid, pj, nj);
        (passes(S, pj, nj) ? lo : hi) = mid;
      }
      make(u01(rng) < 0.5f ? lo : hi, pj, nj);
      for (int c = 0; c < 3; ++c) pts[3 * std::size_t(j) + std::size_t(c)] = pj[c], nrm[3 * std::size_t(j) + std::size_t(c)] = nj[c];
      ++on_edge;
    };
    State serial{labels.data(), queue.data(), nsum, psum, nsq, tail};
    int b1 = start;
    const bool edges = trial % 2 == 1;
    while (b1 + 1 < W) {
      const std::uint32_t j = std::uint32_t(b1 + 1);
      if (edges && serial.labels[j] == kFree && u01(rng) < 0.3f) place_on_edge(serial, j);
      if (!accept(serial, j)) break;
      ++b1;
    }
    // The eight-pixel form, then the serial test for the pixels it leaves (as the clusterer).
    const detail::GrowInput in{labels2.data(), pts.data(), nrm.data(), cos_lut.data(), 1001, dist_floor, dist_offset, dist_gain, kLeft};
    detail::GrowRegion R{{nsum.x(), nsum.y(), nsum.z()}, {psum.x(), psum.y(), psum.z()}, nsq, 7, queue2.data(), tail};
    bool stopped = false;
    const std::size_t taken = detail::grow_right_v4(in, R, std::uint32_t(start), W, &stopped);
    runs_stopped += stopped;
    total_taken += taken;
    INFO("trial " << trial << " start " << start << " serial run to " << b1 << ", eight-pixel form took " << taken);
    REQUIRE(R.tail == tail + taken);
    State blocks{labels2.data(), queue2.data(), Eigen::Vector3f(R.n[0], R.n[1], R.n[2]), Eigen::Vector3f(R.p[0], R.p[1], R.p[2]), R.nsq, R.tail};
    int b2 = start + int(taken);
    if (stopped) {
      REQUIRE(b2 == b1);
    } else {
      REQUIRE(b2 + 9 > W);
      while (b2 + 1 < W && accept(blocks, std::uint32_t(b2 + 1))) ++b2;
    }
    REQUIRE(b2 == b1);
    REQUIRE(blocks.t == serial.t);
    REQUIRE(labels2 == labels);
    REQUIRE(queue2 == queue);
    for (int c = 0; c < 3; ++c) {
      REQUIRE(same_bits(blocks.n[c], serial.n[c]));
      REQUIRE(same_bits(blocks.p[c], serial.p[c]));
    }
    REQUIRE(same_bits(blocks.q, serial.q));
  }
  // Both ends of a run were exercised: runs refused inside and runs reaching the row's end.
  CHECK(runs_stopped > 1000);
  CHECK(runs_stopped < 3000);
  CHECK(total_taken > 30000);
  CHECK(on_edge > 1000);
}
#endif

TEST_CASE("grow runs: packed and strided points give the same patches", "[signal][clusterer]") {
  SynthParams p;
  p.min_objects = p.max_objects = 4;
  for (std::uint64_t seed : {3u, 12u, 40u}) {
    const LabeledFrame lf = render_synth_scene(make_synth_scene(seed, p), seed, p);
    INFO("synthetic scene " << seed);
    require_same_patches(lf.frame);
  }
  if (const auto path = test::data_file("mOSD/learn/learn7.pcd")) {
    INFO(*path);
    require_same_patches(read_pcd_frame(*path).frame);
  }
}
