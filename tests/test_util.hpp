#pragma once
// Shared helpers for gestalt's tests: where the datasets are, skipping cleanly without them, and
// running the CLI.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include <sys/wait.h>

#include <catch2/catch.hpp>

namespace gestalt::test {

/// ../shared/data (or $GESTALT_DATA) when it exists.
inline std::optional<std::string> data_dir() {
  const char* env = std::getenv("GESTALT_DATA");
  const std::string d = env ? env : GESTALT_TEST_DATA_DIR;
  if (std::filesystem::is_directory(d)) return d;
  return std::nullopt;
}

/// Full path of a dataset file, or nullopt (with a printed warning) when it is absent.
inline std::optional<std::string> data_file(const std::string& rel) {
  auto d = data_dir();
  if (!d || !std::filesystem::exists(*d + "/" + rel)) {
    WARN("skipped: dataset file " << rel << " not found (set GESTALT_DATA or provide ../shared/data)");
    return std::nullopt;
  }
  return *d + "/" + rel;
}

/// The whole file as text ("" when it cannot be read).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Exit code, stdout and stderr of one CLI run.
struct CliRun {
  int rc = -1;
  std::string out, err;
};

#ifdef GESTALT_CLI
/// Runs `gestalt ARGS` (args quoted by the caller), its output captured in files under dir.
inline CliRun run_cli(const std::string& args, const std::filesystem::path& dir) {
  const std::string cmd =
      std::string("\"") + GESTALT_CLI + "\" " + args + " >\"" + (dir / "stdout.txt").string() + "\" 2>\"" + (dir / "stderr.txt").string() + "\"";
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(dir / "stdout.txt");
  r.err = slurp(dir / "stderr.txt");
  return r;
}
#endif

}  // namespace gestalt::test
