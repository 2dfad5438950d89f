// A long run in one process: one Segmenter and one Workspace segment N synthetic frames (a pool
// of distinct scenes, cycled), and the resident set size is recorded as it goes; then the heap
// memory a Workspace holds after segmenting frames of 640 x 480 and of 1280 x 720. Writes JSON.
//   soak [--frames N] [--pool K] [--json FILE]
// The target (issue #38): RSS at the last frame within 1 % of RSS at frame 100.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/synth/scene.hpp"

namespace {
/// Resident set size in bytes (Linux /proc/self/statm), 0 where unavailable.
double rss_bytes() {
  std::ifstream in("/proc/self/statm");
  double pages_total = 0, pages_resident = 0;
  if (!(in >> pages_total >> pages_resident)) return 0;
  return pages_resident * 4096.0;
}

/// Bytes the allocator has handed out and not had back (glibc), 0 elsewhere.
double heap_in_use() {
#if defined(__GLIBC__)
  const struct mallinfo2 m = mallinfo2();
  return double(m.uordblks) + double(m.hblkhd);
#else
  return 0;
#endif
}

/// Heap bytes a fresh Workspace holds after segmenting `reps` scenes of size w x h.
double workspace_bytes(const gestalt::Segmenter<>& seg, int w, int h, int reps) {
  gestalt::SynthParams p;
  p.width = w;
  p.height = h;
  const double s = double(w) / 640.0;  // the same field of view as the Kinect's
  p.intrinsics = gestalt::Intrinsics{525.0 * s, 525.0 * s, (w - 1) / 2.0, (h - 1) / 2.0};
  std::vector<gestalt::LabeledFrame> frames;
  for (int k = 0; k < reps; ++k) frames.push_back(gestalt::synth_frame(std::uint64_t(2001 + k), p));
  const double before = heap_in_use();
  double peak = 0;
  {
    gestalt::Segmenter<>::Workspace ws;
    for (const auto& lf : frames) {
      seg.segment(lf.frame, ws);
      peak = std::max(peak, heap_in_use() - before);
    }
  }
  return peak;
}
}  // namespace

int main(int argc, char** argv) try {
  long frames = 10000, pool = 50;
  std::string json;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc)
      frames = std::atol(argv[++i]);
    else if (a == "--pool" && i + 1 < argc)
      pool = std::atol(argv[++i]);
    else if (a == "--json" && i + 1 < argc)
      json = argv[++i];
    else {
      std::fprintf(stderr, "usage: %s [--frames N] [--pool K] [--json FILE]\n", argv[0]);
      return 2;
    }
  }
  if (frames < 200 || pool < 1) {
    std::fprintf(stderr, "soak: --frames must be >= 200 and --pool >= 1\n");
    return 2;
  }
  gestalt::Segmenter<> seg;
  gestalt::load_model_folder(seg, GESTALT_SOURCE_DIR "/models/structural");
  // The pool: reporting seeds (docs/protocol.md), half of them with cups, bowls and poles so that
  // every kind of object and the assembly level come round.
  std::vector<gestalt::LabeledFrame> scenes;
  const double heap_before_pool = heap_in_use();
  for (long k = 0; k < pool; ++k) {
    gestalt::SynthParams p;
    if (k % 2 == 1) p.cup_share = 0.2, p.bowl_share = 0.2, p.occluder_share = 0.5;
    scenes.push_back(gestalt::synth_frame(std::uint64_t(1001 + k), p));
  }
  const double pool_bytes = heap_in_use() - heap_before_pool;  // part of the RSS throughout
  gestalt::Segmenter<>::Workspace ws;
  std::vector<std::pair<long, double>> rss;
  std::size_t objects = 0;
  for (long i = 1; i <= frames; ++i) {
    objects += seg.segment(scenes[std::size_t((i - 1) % pool)].frame, ws).objects.size();
    if (i == 100 || i % 1000 == 0 || i == frames) rss.emplace_back(i, rss_bytes());
  }
  double at100 = 0, last = rss.back().second;
  for (const auto& r : rss)
    if (r.first == 100) at100 = r.second;
  const double growth = at100 > 0 ? 100.0 * (last - at100) / at100 : 0;
  const double vga = workspace_bytes(seg, 640, 480, 5), hd = workspace_bytes(seg, 1280, 720, 5);
  const double growth_without_pool = at100 > pool_bytes ? 100.0 * (last - at100) / (at100 - pool_bytes) : 0;
  std::printf(
      "%ld frames (%ld scenes cycled, %zu objects): RSS %.1f MB at frame 100, %.1f MB at frame %ld, growth %+.3f %% (%+.3f %% of the RSS "
      "without the %.1f MB of scenes)\n",
      frames, pool, objects, at100 / 1e6, last / 1e6, frames, growth, growth_without_pool, pool_bytes / 1e6);
  std::printf("Workspace heap after 5 frames: %.1f MB at 640 x 480, %.1f MB at 1280 x 720\n", vga / 1e6, hd / 1e6);
  if (!json.empty()) {
    std::ofstream out(json);
    out << "{\n \"frames\": " << frames << ",\n \"pool\": " << pool << ",\n \"rss_at_100_bytes\": " << at100 << ",\n \"rss_at_end_bytes\": " << last
        << ",\n \"growth_percent\": " << growth << ",\n \"pool_bytes\": " << pool_bytes
        << ",\n \"growth_percent_without_pool\": " << growth_without_pool << ",\n \"workspace_bytes_vga\": " << vga
        << ",\n \"workspace_bytes_1280x720\": " << hd << ",\n \"rss\": [";
    for (std::size_t k = 0; k < rss.size(); ++k) out << (k ? ", " : "") << "[" << rss[k].first << ", " << rss[k].second << "]";
    out << "]\n}\n";
  }
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
