// A custom Partitioner — the global decision over the graph of surfaces weighted by
// w = 1 − P(same) — plugged into the Segmenter in place of the greedy contraction
// (docs/extending.md).
//
// HysteresisPartitioner joins every edge with P(same) >= high, then lets a component of fewer
// than small_pixels pixels join its most likely neighbour if that edge has P(same) >= low: a
// confident core, and small fragments attached on weaker evidence (as hysteresis thresholding of
// edges does). The contract: nested Params and
//   void partition(nodes, edges, node_pixels, component) const.
//
//   example_08_custom_partitioner [DIR_OF_PCD] [MODEL_DIR]
// Segments the labelled scenes of DIR (default: eight synthetic scenes) with the committed model
// under both partitioners and scores them.
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

#include <gestalt/eval/ground_truth.hpp>
#include <gestalt/eval/objects.hpp>
#include <gestalt/core/mosd.hpp>
#include <gestalt/io/pcd.hpp>
#include <gestalt/pipeline/model_folder.hpp>
#include <gestalt/pipeline/segmenter.hpp>
#include <gestalt/synth/scene.hpp>

struct HysteresisPartitioner {
  struct Params {
    double high = 0.7;           ///< edges at least this likely always join
    double low = 0.4;            ///< small components join their most likely neighbour at least this likely
    double small_pixels = 1500;  ///< what counts as small
  };
  Params params;

  void partition(std::size_t nodes, const std::vector<gestalt::WeightedEdge>& edges, const std::vector<double>& node_pixels,
                 std::vector<int>& component) const {
    gestalt::detail::require(params.low > 0 && params.low <= params.high && params.high < 1,
                             "HysteresisPartitioner::Params: need 0 < low <= high < 1");
    gestalt::detail::require(node_pixels.size() == nodes, "HysteresisPartitioner::partition: node_pixels must have one entry per node");
    std::vector<int> parent(nodes);
    std::iota(parent.begin(), parent.end(), 0);
    std::vector<double> pixels = node_pixels;
    auto find = [&](int x) {
      while (parent[std::size_t(x)] != x) x = parent[std::size_t(x)] = parent[std::size_t(parent[std::size_t(x)])];
      return x;
    };
    auto unite = [&](int a, int b) {
      a = find(a), b = find(b);
      if (a == b) return;
      parent[std::size_t(b)] = a;
      pixels[std::size_t(a)] += pixels[std::size_t(b)];
    };
    for (const auto& e : edges) {
      gestalt::detail::require(e.a >= 0 && e.b >= 0 && std::size_t(e.a) < nodes && std::size_t(e.b) < nodes,
                               "HysteresisPartitioner: edge node out of range");
      if (1 - e.w >= params.high) unite(e.a, e.b);
    }
    // Small components, their best edge to another component: repeat until none joins, so that a
    // fragment can join a neighbour that itself just joined.
    for (bool changed = true; changed;) {
      changed = false;
      std::vector<double> best_p(nodes, params.low);
      std::vector<int> best_to(nodes, -1);
      for (const auto& e : edges) {
        const int a = find(e.a), b = find(e.b);
        if (a == b) continue;
        const double p = 1 - e.w;
        for (auto [from, to] : {std::pair{a, b}, std::pair{b, a}})
          if (pixels[std::size_t(from)] < params.small_pixels && p >= best_p[std::size_t(from)])
            best_p[std::size_t(from)] = p, best_to[std::size_t(from)] = to;
      }
      for (std::size_t c = 0; c < nodes; ++c)
        if (best_to[c] >= 0 && find(int(c)) == int(c) && find(best_to[c]) != int(c)) unite(best_to[c], int(c)), changed = true;
    }
    // Dense component ids 0 … k−1 in node order.
    std::vector<int> id(nodes, -1);
    component.assign(nodes, 0);
    int next = 0;
    for (std::size_t n = 0; n < nodes; ++n) {
      const int r = find(int(n));
      if (id[std::size_t(r)] < 0) id[std::size_t(r)] = next++;
      component[n] = id[std::size_t(r)];
    }
  }
};

using Custom = gestalt::Segmenter<gestalt::NormalsClusterer, gestalt::PlaneSurfaceModel, gestalt::StructuralRelations, gestalt::SvmClassifier,
                                  HysteresisPartitioner>;

int main(int argc, char** argv) try {
  std::vector<gestalt::LabeledFrame> frames;
  if (argc > 1)
    for (const auto& file : gestalt::list_pcd_files(argv[1])) frames.push_back(gestalt::read_pcd_frame(file));
  else
    for (std::uint64_t s = 1; s <= 8; ++s) frames.push_back(gestalt::synth_frame(s));
  const char* model = argc > 2 ? argv[2] : GESTALT_SOURCE_DIR "/models/structural";
  gestalt::Segmenter<> standard;
  gestalt::load_model_folder(standard, model);
  Custom custom;
  gestalt::load_model_folder(custom, model);  // the partition_* settings of the manifest are the greedy one's: ignored here
  gestalt::Segmenter<>::Workspace ws_a;
  Custom::Workspace ws_b;
  gestalt::ObjectScores a, b;
  for (const auto& lf : frames) {
    const gestalt::LabelImage truth = gestalt::scored_labels(lf);
    a += gestalt::score_objects(standard.segment(lf.frame, ws_a).labels, truth);
    b += gestalt::score_objects(custom.segment(lf.frame, ws_b).labels, truth);
  }
  std::printf("%-22s %8s %8s %10s %9s   (%zu scenes)\n", "partitioner", "P %", "R %", "overlap F", "spurious", frames.size());
  std::printf("%-22s %8.2f %8.2f %10.3f %9.0f\n", "greedy contraction", 100 * a.precision(), 100 * a.recall(), a.mean(a.overlap_f), a.spurious);
  std::printf("%-22s %8.2f %8.2f %10.3f %9.0f\n", "hysteresis", 100 * b.precision(), 100 * b.recall(), b.mean(b.overlap_f), b.spurious);
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
