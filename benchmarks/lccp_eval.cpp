// Dataset runner: PCL supervoxel + LCCP on every labelled scene of a folder, scored with gestalt's
// object metrics (the same evaluator as `gestalt eval`), JSON out.
//   lccp_eval DIR OUT.json
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "gestalt/core/mosd.hpp"
#include "gestalt/eval/ground_truth.hpp"
#include "gestalt/eval/objects.hpp"
#include "gestalt/io/pcd.hpp"
#include "pcl_lccp.hpp"

int main(int argc, char** argv) try {
  if (argc != 3) {
    std::fprintf(stderr, "usage: lccp_eval DIR OUT.json\n");
    return 2;
  }
  gestalt::bench::LccpPeer peer;
  gestalt::ObjectScores total;
  std::vector<double> ms;
  for (const auto& file : gestalt::list_pcd_files(argv[1])) {
    const auto lf = gestalt::read_pcd_frame(file);
    const auto t0 = std::chrono::steady_clock::now();
    const auto labels = peer.segment(lf.frame);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    // LCCP labels every point, the table included; like gestalt's support plane, the segment
    // covering most ground-truth table pixels is not an object hypothesis.
    std::vector<std::size_t> on_table(1, 0);
    for (std::size_t i = 0; i < labels.size(); ++i) {
      if (labels[i] >= on_table.size()) on_table.resize(labels[i] + 1, 0);
      if (gestalt::gt_object_id(lf.labels[i]) == 1) ++on_table[labels[i]];
    }
    std::size_t table = 0;
    for (std::size_t k = 1; k < on_table.size(); ++k)
      if (on_table[k] > on_table[table]) table = k;
    gestalt::LabelImage pred = labels;
    for (auto& l : pred.storage())
      if (l == table) l = 0;
    total += gestalt::score_objects(pred, gestalt::scored_labels(lf));
  }
  std::sort(ms.begin(), ms.end());
  const double med = ms.empty() ? 0 : ms[ms.size() / 2];
  FILE* f = std::fopen(argv[2], "w");
  if (!f) throw gestalt::IoError(argv[2], "cannot open for writing");
  std::fprintf(f,
               "{\"method\":\"pcl_supervoxel_lccp\",\"frames\":%zu,\"precision\":%.6f,\"recall\":%.6f,\"precision_with_spurious\":%.6f,"
               "\"spurious\":%.0f,\"overlap_f\":%.6f,\"boundary_f\":%.6f,\"objects_f75\":%.6f,\"ms_median\":{\"total\":%.3f}}\n",
               total.frames, total.precision(), total.recall(), total.precision_with_spurious(), total.spurious, total.mean(total.overlap_f),
               total.mean(total.boundary_f), total.share_f75(), med);
  std::fclose(f);
  std::printf("LCCP on %zu frames: P %.2f %% R %.2f %% overlap F %.3f boundary F %.3f, median %.1f ms\n", total.frames, 100 * total.precision(),
              100 * total.recall(), total.mean(total.overlap_f), total.mean(total.boundary_f), med);
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "lccp_eval: %s\n", e.what());
  return 1;
}
