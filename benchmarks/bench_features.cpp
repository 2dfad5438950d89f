// The structural level's relation stage taken apart, feature by feature, on the benchmark
// frames: the patch graph, each per-frame feature (features:: flags, computed alone) and each
// relation over the frame's 3D-neighbour edges. Each piece runs on the surfaces the committed
// model's segmenter produces, so the shares add up to the segmenter's `relations` stage.
// docs/benchmarks.md shows them beside the one-pass floor (BM_floor_pass: one read of the
// frame's colours and one write of a float image).
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "bench_frames.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"

using namespace gestalt;

namespace {

const Segmenter<>& segmenter() {
  static const Segmenter<> seg = [] {
    Segmenter<> s;
    load_model_folder(s, std::string(GESTALT_SOURCE_DIR) + "/models/structural");
    return s;
  }();
  return seg;
}

/// The frame's segmenter state up to the relations, computed once per frame.
struct Prepared {
  const LabeledFrame* lf = nullptr;
  Segmenter<>::Workspace ws;
};
Prepared& prepared(const LabeledFrame* lf) {
  static std::vector<std::unique_ptr<Prepared>> all;
  for (auto& p : all)
    if (p->lf == lf) return *p;
  all.push_back(std::make_unique<Prepared>());
  all.back()->lf = lf;
  segmenter().compute_relations(lf->frame, all.back()->ws);
  return *all.back();
}

void bm_graph(benchmark::State& st, const LabeledFrame* lf) {
  Prepared& p = prepared(lf);
  PatchGraph g;
  for (auto _ : st) {
    g.build(lf->frame, p.ws.result.surfaces);
    benchmark::DoNotOptimize(g.edges.data());
  }
  st.counters["edges"] = double(g.edges.size());
  st.counters["border_pairs"] = double(g.border_pairs.size());
}

void bm_feature(benchmark::State& st, const LabeledFrame* lf, unsigned flag) {
  Prepared& p = prepared(lf);
  FrameFeatures F;
  F.compute(flag, lf->frame, p.ws.result.surfaces);
  for (auto _ : st) {
    F.compute(flag, lf->frame, p.ws.result.surfaces);
    benchmark::DoNotOptimize(F.yuv.data());
  }
  st.counters["surfaces"] = double(p.ws.result.surfaces.size());
}

template <class R>
void bm_relation(benchmark::State& st, const LabeledFrame* lf) {
  Prepared& p = prepared(lf);
  const R r{};
  // Without the per-edge statistics the Segmenter shares between relations: each relation's
  // own cost (BM_border_curvature is the shared part).
  FrameFeatures F = p.ws.features;
  F.border_curvature.clear();
  const RelationContext ctx{lf->frame, p.ws.normal_map, p.ws.result.surfaces, p.ws.graph, F};
  for (auto _ : st) {
    double s = 0;
    for (const auto& e : p.ws.graph.edges)
      if (e.neighbors_3d) s += r(ctx, e);
    benchmark::DoNotOptimize(s);
  }
}

/// The border curvature statistics of every 3D-neighbour edge, which r_cu3 and r_cv3 share.
void bm_border_curvature(benchmark::State& st, const LabeledFrame* lf) {
  Prepared& p = prepared(lf);
  FrameFeatures F = p.ws.features;
  const RelationContext ctx{lf->frame, p.ws.normal_map, p.ws.result.surfaces, p.ws.graph, F};
  for (auto _ : st) {
    relations::detail::fill_border_curvature(ctx, F.border_curvature);
    benchmark::DoNotOptimize(F.border_curvature.data());
  }
}

/// The memory floor of one per-pixel pass: read every colour, write a float per pixel.
void bm_floor(benchmark::State& st, const LabeledFrame* lf) {
  Image<float> out(lf->frame.width(), lf->frame.height(), 0.f);
  for (auto _ : st) {
    for (std::size_t i = 0; i < out.size(); ++i) {
      const Rgb8 c = lf->frame.color(i);
      out[i] = float(c.r + c.g + c.b);
    }
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
}

template <class R>
void add_relation(const std::string& frame, const LabeledFrame* lf) {
  benchmark::RegisterBenchmark(("BM_relation_" + std::string(R::name) + "/" + frame).c_str(), bm_relation<R>, lf)->Unit(benchmark::kMillisecond);
}
template <class... R>
void add_relations(const std::string& frame, const LabeledFrame* lf, RelationSet<R...>*) {
  (add_relation<R>(frame, lf), ...);
}

}  // namespace

int main(int argc, char** argv) {
  static const auto frames = bench::load_frames();
  for (const auto& f : frames) {
    const LabeledFrame* lf = &f.frame;
    benchmark::RegisterBenchmark(("BM_floor_pass/" + f.name).c_str(), bm_floor, lf)->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_patch_graph/" + f.name).c_str(), bm_graph, lf)->Unit(benchmark::kMillisecond);
    const std::pair<const char*, unsigned> feats[] = {
        {"yuv_hist", features::yuv_hist}, {"edges", features::edges}, {"gabor", features::gabor}, {"fourier", features::fourier}};
    for (const auto& [name, flag] : feats)
      benchmark::RegisterBenchmark(("BM_feature_" + std::string(name) + "/" + f.name).c_str(), bm_feature, lf, flag)->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_border_curvature/" + f.name).c_str(), bm_border_curvature, lf)->Unit(benchmark::kMillisecond);
    add_relations(f.name, lf, static_cast<StructuralRelations*>(nullptr));
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
