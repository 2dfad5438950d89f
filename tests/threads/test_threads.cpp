// Thread safety of what a node shares between threads: one const Segmenter and one const
// RgbdShapeDetector serve several threads on different frames, each thread with its own
// Workspace, and every thread gets what a sequential run gets, bit for bit; Params::threads spreads
// one segment() call over a ThreadPool with the same result. tools/test.sh also
// builds this file alone under ThreadSanitizer (gestalt_thread_tests), where a data race fails
// the run.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

#include "gestalt/core/thread_pool.hpp"
#include "gestalt/grouping2d/rgbd_shape_detector.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/synth/scene.hpp"
#include "pipeline/outcome.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
// Runs body(t) on `threads` threads at once and waits for them.
template <class F>
void on_threads(int threads, F&& body) {
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back([&body, t] { body(t); });
  for (auto& th : pool) th.join();
}
}  // namespace

TEST_CASE("threads: one Segmenter on several threads gives each frame its sequential result", "[threads][pipeline]") {
  Segmenter<> seg;
  load_model_folder(seg, GESTALT_SOURCE_DIR "/models/structural");
  std::vector<RgbdFrame> frames;
  for (std::uint64_t s = 7; s < 11; ++s) frames.push_back(synth_frame(s).frame);
  std::vector<test::Outcome> expected;
  Segmenter<>::Workspace ws;
  for (const auto& f : frames) expected.push_back(test::outcome_of(seg.segment(f, ws)));
  for (int normals_threads : {1, 2}) {
    INFO("normals threads " << normals_threads);
    Segmenter<> shared = seg;
    shared.normals.params.threads = normals_threads;  // threads inside each segment() as well
    const Segmenter<>& s = shared;
    // Each of two threads segments every frame, in a different order, reusing its Workspace.
    std::vector<std::vector<test::Outcome>> got(2, std::vector<test::Outcome>(frames.size()));
    on_threads(2, [&](int t) {
      Segmenter<>::Workspace mine;
      for (std::size_t k = 0; k < frames.size(); ++k) {
        const std::size_t i = t == 0 ? k : frames.size() - 1 - k;
        got[std::size_t(t)][i] = test::outcome_of(s.segment(frames[i], mine));
      }
    });
    for (int t = 0; t < 2; ++t)
      for (std::size_t i = 0; i < frames.size(); ++i) {
        INFO("thread " << t << ", frame " << i);
        CHECK(test::bit_identical(got[std::size_t(t)][i], expected[i]));
      }
  }
}

TEST_CASE("threads: one RgbdShapeDetector on several threads gives each frame its sequential shapes", "[threads][grouping2d]") {
  const grouping2d::RgbdShapeDetector det;
  std::vector<RgbdFrame> frames;
  for (std::uint64_t s = 3; s < 5; ++s) frames.push_back(synth_frame(s).frame);
  const auto budget = grouping2d::Budget::step_count(400);  // a fixed number of steps: reproducible
  auto outlines = [&](const RgbdFrame& f) {
    std::vector<double> v;
    const grouping2d::ShapeDetection d = det.detect(f, budget);
    for (const auto& sh : d.shapes()) {
      v.push_back(double(int(sh.cls)));
      for (const auto& q : sh.outline) v.insert(v.end(), {q.x(), q.y()});
    }
    return v;
  };
  std::vector<std::vector<double>> expected;
  for (const auto& f : frames) expected.push_back(outlines(f));
  std::vector<std::vector<double>> got(frames.size());
  on_threads(int(frames.size()), [&](int t) { got[std::size_t(t)] = outlines(frames[std::size_t(t)]); });
  for (std::size_t i = 0; i < frames.size(); ++i) {
    INFO("frame " << i);
    CHECK(!expected[i].empty());
    CHECK(got[i] == expected[i]);
  }
}

TEST_CASE("threads: Params::threads = 2 gives the one-thread result, structural and assembly relation vectors included, bit for bit",
          "[threads][pipeline]") {
  Segmenter<> one;
  load_model_folder(one, GESTALT_SOURCE_DIR "/models/structural");
  Segmenter<> two = one;
  two.params.threads = 2;
  Segmenter<>::Workspace ws1, ws2;
  std::size_t assembly_pairs = 0;
  for (std::uint64_t s = 7; s < 10; ++s) {
    INFO("synthetic frame " << s);
    const RgbdFrame f = synth_frame(s).frame;
    const test::Outcome a = test::outcome_of(one.segment(f, ws1));
    const test::Outcome b = test::outcome_of(two.segment(f, ws2));
    CHECK(ws2.pool.size() == 2);
    CHECK(test::bit_identical(a, b));
    REQUIRE(ws1.edge_features.size() == ws2.edge_features.size());
    bool same = true;
    for (std::size_t k = 0; k < ws1.graph.edges.size(); ++k)
      if (ws1.graph.edges[k].neighbors_3d) same = same && ws1.edge_features[k] == ws2.edge_features[k];
    CHECK(same);
    CHECK(ws1.features.yuv == ws2.features.yuv);
    CHECK(ws1.features.fourier == ws2.features.fourier);
    CHECK(ws1.features.gabor == ws2.features.gabor);
    CHECK(ws1.features.edge_map.size() == ws2.features.edge_map.size());
    CHECK(std::equal(ws1.features.edge_map.data(), ws1.features.edge_map.data() + ws1.features.edge_map.size(), ws2.features.edge_map.data()));
    CHECK(std::memcmp(ws1.normal_map.normals.data(), ws2.normal_map.normals.data(),
                      ws1.normal_map.normals.size() * sizeof(ws1.normal_map.normals[0])) == 0);
    // The assembly level: its contours, candidate pairs with their nearest points, contour
    // lines and pair relation vectors.
    const auto &A1 = ws1.assembly, &A2 = ws2.assembly;
    CHECK(A1.contours.first == A2.contours.first);
    REQUIRE(A1.contours.points.size() == A2.contours.points.size());
    bool same_points = true;
    for (std::size_t k = 0; k < A1.contours.points.size(); ++k)
      same_points =
          same_points && A1.contours.points[k].pixel == A2.contours.points[k].pixel && A1.contours.points[k].out == A2.contours.points[k].out;
    CHECK(same_points);
    REQUIRE(A1.candidates.pairs.size() == A2.candidates.pairs.size());
    assembly_pairs += A1.candidates.pairs.size();
    for (std::size_t k = 0; k < A1.candidates.pairs.size(); ++k) {
      const auto &e1 = A1.candidates.pairs[k], &e2 = A2.candidates.pairs[k];
      CHECK((e1.a == e2.a && e1.b == e2.b && e1.first == e2.first && e1.count == e2.count && e1.min_distance == e2.min_distance));
    }
    REQUIRE(A1.candidates.near.size() == A2.candidates.near.size());
    bool same_near = true;
    for (std::size_t k = 0; k < A1.candidates.near.size(); ++k)
      same_near = same_near && A1.candidates.near[k].p == A2.candidates.near[k].p && A1.candidates.near[k].q == A2.candidates.near[k].q &&
                  A1.candidates.near[k].distance == A2.candidates.near[k].distance;
    CHECK(same_near);
    CHECK(A1.grouping.owner == A2.grouping.owner);
    CHECK(A1.grouping.closures.size() == A2.grouping.closures.size());
    CHECK(A1.pair_features == A2.pair_features);
    CHECK(A1.probability == A2.probability);
  }
  CHECK(assembly_pairs > 0);  // the assembly checks above compared something
  two.params.threads = -1;
  CHECK_THROWS_AS(two.segment(synth_frame(7).frame, ws2), InvalidArgument);
}

TEST_CASE("threads: a ThreadPool runs every item once and rethrows an item's exception", "[threads]") {
  ThreadPool pool(3);
  CHECK(pool.size() == 3);
  for (int round = 0; round < 20; ++round) {
    std::vector<int> hits(1000, 0);
    pool.parallel_for(hits.size(), [&](std::size_t i) { hits[i] += 1; });
    CHECK(std::count(hits.begin(), hits.end(), 1) == 1000);
  }
  CHECK_THROWS_WITH(pool.parallel_for(100,
                                      [](std::size_t i) {
                                        if (i == 42) throw InvalidArgument("item 42");
                                      }),
                    "item 42");
  std::vector<int> after(10, 0);  // the pool still works after an item threw
  pool.parallel_for(after.size(), [&](std::size_t i) { after[i] = int(i); });
  CHECK(after[9] == 9);
  for (std::size_t n : {2u, 3u, 7u, 1000u}) {  // parallel_for_rows: runs of any length, every item once
    std::vector<int> rows(n, 0);
    pool.parallel_for_rows(n, [&](std::size_t i) { rows[i] += 1; });
    CHECK(std::count(rows.begin(), rows.end(), 1) == int(n));
  }
  CHECK_THROWS_WITH(pool.parallel_for_rows(9,
                                           [](std::size_t i) {
                                             if (i == 4) throw InvalidArgument("row 4");
                                           }),
                    "row 4");
  pool.resize(1);
  CHECK(pool.size() == 1);
  CHECK_THROWS_AS(pool.resize(-2), InvalidArgument);
  CHECK_THROWS_AS(pool.resize(1000), InvalidArgument);
}

TEST_CASE("threads: parallel_for_rows hands a blocked thread's remaining items to the others", "[threads]") {
  // Whoever runs item 0 (normally the caller, as the front of its run) waits for every other
  // item. A pool that kept each thread to its own run would never finish that thread's other
  // items (the caller's 1..3): the other threads must take them.
  ThreadPool pool(3);
  constexpr std::size_t n = 12;
  std::atomic<int> done{0};
  bool others_finished = false;
  pool.parallel_for_rows(n, [&](std::size_t i) {
    if (i == 0) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (done.load() < int(n) - 1 && std::chrono::steady_clock::now() < until) std::this_thread::yield();
      others_finished = done.load() == int(n) - 1;
    } else {
      done.fetch_add(1);
    }
  });
  CHECK(others_finished);
}
