// Frame to objects: the whole gestalt segmenter per frame — with the assembly level
// (BM_gestalt_segment) and without it (BM_gestalt_structural), on one thread and on two
// (Segmenter::Params::threads) — beside PCL's supervoxel + LCCP segmentation on the same frames
// in the same binary. BM_machine_compute is the machine's own two-thread speed-up in the same run:
// the same fixed arithmetic on one thread and split over two, the ceiling the segmenter's two-
// thread speed-up is read against (on a shared host a second core can give much less than 2×).
#include <array>

#include <benchmark/benchmark.h>

#include "bench_frames.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"

#ifdef GESTALT_BENCH_WITH_PCL
#include "pcl_lccp.hpp"
#endif

using namespace gestalt;

namespace {
struct Config {
  bool assembly;
  int threads;
};

void bm_segment(benchmark::State& st, const LabeledFrame* lf, Config cfg) {
  static const Segmenter<> loaded = [] {
    Segmenter<> s;
    load_model_folder(s, std::string(GESTALT_SOURCE_DIR) + "/models/structural");
    return s;
  }();
  Segmenter<> seg = loaded;
  seg.assembly.params.enabled = cfg.assembly;
  seg.params.threads = cfg.threads;
  Segmenter<>::Workspace ws;
  seg.segment(lf->frame, ws);
  StageTimings sum;
  AssemblyTimings as;
  for (auto _ : st) {
    const auto& r = seg.segment(lf->frame, ws);
    benchmark::DoNotOptimize(r.objects.data());
    sum.normals += ws.timings.normals;
    sum.clustering += ws.timings.clustering;
    sum.surfaces += ws.timings.surfaces;
    sum.relations += ws.timings.relations;
    sum.classification += ws.timings.classification;
    sum.partition += ws.timings.partition;
    sum.assembly += ws.timings.assembly;
    as.candidates += ws.assembly.timings.candidates;
    as.grouping += ws.assembly.timings.grouping;
    as.relations += ws.assembly.timings.relations;
    as.classification += ws.assembly.timings.classification;
  }
  const double n = double(st.iterations());
  st.counters["normals_ms"] = sum.normals / n;
  st.counters["cluster_ms"] = sum.clustering / n;
  st.counters["surfaces_ms"] = sum.surfaces / n;
  st.counters["relations_ms"] = sum.relations / n;
  st.counters["svm_ms"] = sum.classification / n;
  st.counters["partition_ms"] = sum.partition / n;
  st.counters["assembly_ms"] = sum.assembly / n;
  st.counters["as_candidates_ms"] = as.candidates / n;
  st.counters["as_grouping_ms"] = as.grouping / n;
  st.counters["as_relations_ms"] = as.relations / n;
  st.counters["as_svm_ms"] = as.classification / n;
  st.counters["objects"] = double(ws.result.objects.size());
}

/// One item of BM_machine_compute: independent float multiply-adds in sixteen chains, which the
/// compiler vectorises. Not inlined, so that both pool sizes run the same code.
[[gnu::noinline]] float machine_item(std::size_t item) {
  std::array<float, 16> a;
  for (std::size_t k = 0; k < a.size(); ++k) a[k] = 1.0f + float(k + item) * 1e-3f;
  benchmark::DoNotOptimize(a.data());  // not known at compile time: the loop runs every time
  for (int i = 0; i < 1 << 20; ++i)
    for (float& x : a) x = x * 0.9999999f + 1e-7f;
  float s = 0;
  for (float x : a) s += x;
  return s;
}

/// Two items of machine_item on a pool of `threads`.
void bm_machine(benchmark::State& st, int threads) {
  ThreadPool pool(threads);
  std::array<float, 2> out{};
  for (auto _ : st) {
    pool.parallel_for(2, [&](std::size_t item) { out[item] = machine_item(item); });
    benchmark::DoNotOptimize(out.data());
  }
}

#ifdef GESTALT_BENCH_WITH_PCL
void bm_lccp(benchmark::State& st, const LabeledFrame* lf) {
  bench::LccpPeer peer;
  for (auto _ : st) {
    const LabelImage l = peer.segment(lf->frame);
    benchmark::DoNotOptimize(l.data());
  }
}
#endif
}  // namespace

int main(int argc, char** argv) {
  static const auto frames = bench::load_frames();
  for (const auto& f : frames) {
    for (const auto& [name, cfg] : {std::pair<const char*, Config>{"BM_gestalt_segment/", {true, 1}},
                                    {"BM_gestalt_segment_2threads/", {true, 2}},
                                    {"BM_gestalt_structural/", {false, 1}},
                                    {"BM_gestalt_structural_2threads/", {false, 2}}})
      benchmark::RegisterBenchmark((name + f.name).c_str(), bm_segment, &f.frame, cfg)->Unit(benchmark::kMillisecond);
#ifdef GESTALT_BENCH_WITH_PCL
    benchmark::RegisterBenchmark(("BM_pcl_lccp/" + f.name).c_str(), bm_lccp, &f.frame)->Unit(benchmark::kMillisecond);
#endif
  }
  benchmark::RegisterBenchmark("BM_machine_compute/1thread", bm_machine, 1)->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("BM_machine_compute/2threads", bm_machine, 2)->Unit(benchmark::kMillisecond);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
