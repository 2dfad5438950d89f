#pragma once
// Frames shared by the benchmarks: real mOSD / pcl-samples VGA frames when ../shared/data is
// present, else synthetic scenes from gestalt's own generator.
#include <cstdio>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "gestalt/io/pcd.hpp"
#include "gestalt/synth/scene.hpp"

namespace gestalt::bench {

struct NamedFrame {
  std::string name;
  LabeledFrame frame;
};

inline std::vector<NamedFrame> load_frames() {
  std::vector<NamedFrame> out;
  const char* env = std::getenv("GESTALT_DATA");
  const std::string dir = env ? env : GESTALT_BENCH_DATA_DIR;
  const std::pair<const char*, const char*> files[] = {{"mOSD_test60", "mOSD/test/test60.pcd"},
                                                       {"mOSD_learn1", "mOSD/learn/learn1.pcd"},
                                                       {"pcl_milk", "pcl-samples/milk_cartoon_all_small_clorox.pcd"}};
  for (const auto& [name, rel] : files) {
    const std::string path = dir + "/" + rel;
    if (std::filesystem::exists(path)) out.push_back({name, read_pcd_frame(path)});
  }
  if (out.empty()) {
    std::fprintf(stderr, "bench: %s not found, using synthetic frames\n", dir.c_str());
    for (std::uint64_t seed : {1u, 2u}) out.push_back({"synth" + std::to_string(seed), synth_frame(seed)});
  }
  return out;
}

}  // namespace gestalt::bench
