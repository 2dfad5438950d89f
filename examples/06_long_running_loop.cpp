// A perception node's main loop: one Segmenter and one Workspace for the life of the process,
// every frame segmented into the Workspace's buffers. After the first frames nothing is
// allocated per frame, so memory stays flat over days (docs/robustness.md measures 10 000
// frames); the loop prints the median time and the resident memory as it goes.
//
//   example_06_long_running_loop [FRAMES] [DIR_OF_PCD]
// FRAMES (default 300) cycles over the .pcd scenes of DIR (default: eight synthetic scenes).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <gestalt/core/mosd.hpp>
#include <gestalt/io/pcd.hpp>
#include <gestalt/pipeline/model_folder.hpp>
#include <gestalt/pipeline/segmenter.hpp>
#include <gestalt/synth/scene.hpp>

namespace {
/// Resident set size in MB (Linux /proc; 0 elsewhere).
double rss_mb() {
  std::ifstream f("/proc/self/statm");
  double pages = 0, resident = 0;
  if (!(f >> pages >> resident)) return 0;
  return resident * 4096.0 / 1e6;
}
}  // namespace

int main(int argc, char** argv) try {
  const long frames = argc > 1 ? std::strtol(argv[1], nullptr, 10) : 300;
  if (frames <= 0) throw gestalt::InvalidArgument("FRAMES must be > 0");
  std::vector<gestalt::RgbdFrame> input;  // a sensor would deliver these; here they repeat
  if (argc > 2)
    for (const auto& file : gestalt::list_pcd_files(argv[2])) input.push_back(gestalt::read_pcd_frame(file).frame);
  if (input.empty())
    for (std::uint64_t s = 1; s <= 8; ++s) input.push_back(gestalt::synth_frame(s).frame);

  gestalt::Segmenter<> seg;
  gestalt::load_model_folder(seg, GESTALT_SOURCE_DIR "/models/structural");
  gestalt::Segmenter<>::Workspace ws;  // one per thread, reused for every frame
  std::vector<double> ms;
  std::size_t objects = 0;
  double rss_first = 0;
  for (long k = 0; k < frames; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const gestalt::ObjectHypotheses& r = seg.segment(input[std::size_t(k) % input.size()], ws);  // valid until the next segment(…, ws)
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    objects += r.objects.size();
    if (k + 1 == std::min<long>(frames, 10)) rss_first = rss_mb();
    if ((k + 1) % 100 == 0 || k + 1 == frames) {
      std::vector<double> v = ms;
      std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
      std::printf("frame %6ld: median %.1f ms over the last %zu, RSS %.1f MB\n", k + 1, v[v.size() / 2], v.size(), rss_mb());
      ms.clear();
    }
  }
  std::printf("%ld frames, %zu objects; RSS after frame 10 %.1f MB, at the end %.1f MB\n", frames, objects, rss_first, rss_mb());
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
