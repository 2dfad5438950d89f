// gestalt — command-line front end: git-style subcommands over the library.
#include <cstdio>
#include <cstring>
#include <string>

#include "args.hpp"
#include "commands.hpp"
#include "../keep_freed_memory.hpp"
#include "gestalt/core/error.hpp"

namespace {
struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};
const Command kCommands[] = {
    {"calibrate", gestalt::cli::cmd_calibrate, "measure a depth sensor's noise on a flat surface and suggest thresholds for it"},
    {"eval", gestalt::cli::cmd_eval, "evaluate a stage on labelled mOSD scenes (table + JSON)"},
    {"info", gestalt::cli::cmd_info, "describe a PCD file (fields, encoding, labels, intrinsics)"},
    {"segment", gestalt::cli::cmd_segment, "segment a frame into object hypotheses (PNG + JSON)"},
    {"shapes", gestalt::cli::cmd_shapes, "detect cuboids, cylinders, cones, spheres in an image (anytime 2D grouping)"},
    {"synth", gestalt::cli::cmd_synth, "render a synthetic table-top RGB-D scene with ground truth"},
    {"train", gestalt::cli::cmd_train, "train the structural grouping SVM on labelled mOSD scenes"},
};

void usage(std::FILE* out) {
  std::fprintf(out, "usage: gestalt <command> [options]\n\ncommands:\n");
  for (const auto& c : kCommands) std::fprintf(out, "  %-10s %s\n", c.name, c.summary);
  std::fprintf(out, "\n'gestalt <command> --help' describes one command.\n");
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  gestalt::tools::keep_freed_memory();  // frame after frame, buffers come back from the heap
  const std::string cmd = argv[1];
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    usage(stdout);
    return 0;
  }
  for (const auto& c : kCommands) {
    if (cmd != c.name) continue;
    try {
      return c.run(argc - 2, argv + 2);
    } catch (const gestalt::cli::UsageError& e) {
      std::fprintf(stderr, "gestalt %s: %s\n", c.name, e.what());
      return 2;
    } catch (const gestalt::Error& e) {
      std::fprintf(stderr, "gestalt %s: %s\n", c.name, e.what());
      return 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "gestalt %s: internal error: %s\n", c.name, e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "gestalt: unknown command '%s' (see gestalt --help)\n", cmd.c_str());
  return 2;
}
