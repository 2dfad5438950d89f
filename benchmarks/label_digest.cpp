// What a speed-up must leave unchanged, per frame: the object labels, the structural relation
// vectors (every 3D-neighbour edge) and the assembly level's pair vectors of the committed model's
// segmenter, for every .pcd of the folders given. Writes JSON: per frame a hash of the label image and the relation values
// themselves, so that two builds (or two thread counts) can be compared exactly, or to within a
// stated tolerance (tools/compare_digests.py).
//   label_digest [--threads N] [--no-assembly] --json OUT FOLDER...
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "gestalt/io/pcd.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"

namespace {
std::uint64_t fnv1a(const void* data, std::size_t n, std::uint64_t h = 1469598103934665603ull) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace gestalt;
  std::string out;
  int threads = 1;
  bool assembly = true;
  std::vector<std::string> folders;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json" && i + 1 < argc)
      out = argv[++i];
    else if (a == "--threads" && i + 1 < argc)
      threads = std::atoi(argv[++i]);
    else if (a == "--no-assembly")
      assembly = false;
    else
      folders.push_back(a);
  }
  if (out.empty() || folders.empty()) {
    std::fprintf(stderr, "usage: label_digest [--threads N] [--no-assembly] --json OUT FOLDER...\n");
    return 2;
  }
  Segmenter<> seg;
  load_model_folder(seg, std::string(GESTALT_SOURCE_DIR) + "/models/structural");
  seg.assembly.params.enabled = seg.assembly.params.enabled && assembly;
  seg.params.threads = threads;
  Segmenter<>::Workspace ws;
  std::vector<std::string> files;
  for (const auto& d : folders)
    for (const auto& e : std::filesystem::directory_iterator(d))
      if (e.path().extension() == ".pcd") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  std::ofstream js(out);
  js << "{\"threads\": " << threads << ", \"assembly\": " << (seg.assembly.active() ? "true" : "false") << ", \"frames\": {";
  char buf[64];
  for (std::size_t f = 0; f < files.size(); ++f) {
    const RgbdFrame frame = read_pcd_frame(files[f]).frame;
    const auto& r = seg.segment(frame, ws);
    const std::uint64_t h = fnv1a(r.labels.data(), r.labels.size() * sizeof(r.labels[0]));
    js << (f ? ", " : "") << "\"" << std::filesystem::path(files[f]).filename().string() << "\": {\"labels\": \"" << std::hex << h << std::dec
       << "\", \"objects\": " << r.objects.size() << ", \"relations\": [";
    bool first = true;
    for (std::size_t k = 0; k < ws.graph.edges.size(); ++k) {
      if (!ws.graph.edges[k].neighbors_3d) continue;
      js << (first ? "" : ", ") << "[" << ws.graph.edges[k].a << ", " << ws.graph.edges[k].b;
      for (double x : ws.edge_features[k]) {
        std::snprintf(buf, sizeof buf, ", %.17g", x);
        js << buf;
      }
      js << "]";
      first = false;
    }
    // The assembly level's candidate pairs and their relation vectors (empty when it is off).
    js << "], \"assembly\": [";
    if constexpr (decltype(seg.assembly)::compiled) {
      const auto& A = ws.assembly;
      for (std::size_t k = 0; k < A.candidates.pairs.size() && k < A.pair_features.size(); ++k) {
        js << (k ? ", " : "") << "[" << A.candidates.pairs[k].a << ", " << A.candidates.pairs[k].b;
        for (double x : A.pair_features[k]) {
          std::snprintf(buf, sizeof buf, ", %.17g", x);
          js << buf;
        }
        js << "]";
      }
    }
    js << "]}";
  }
  js << "}}\n";
  std::printf("%zu frames -> %s\n", files.size(), out.c_str());
  return 0;
}
