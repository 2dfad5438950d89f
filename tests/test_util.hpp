#pragma once
// Shared helpers for gestalt's tests: where the datasets are, and skipping cleanly without them.
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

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

}  // namespace gestalt::test
