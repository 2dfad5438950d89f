#pragma once
/// \file mosd.hpp
/// mOSD dataset conventions, in one place every level may use: the label scheme of its ground
/// truth, scene categories from file names, listing a folder of scenes.
#include <algorithm>
#include <cstdint>
#include <cctype>
#include <filesystem>
#include <string>
#include <vector>

#include "gestalt/core/error.hpp"

namespace gestalt {

/// A ground-truth label no metric counts, neither as truth nor as predicted area: the evaluation
/// gives it to points without a valid depth measurement (eval/ground_truth.hpp), which nobody
/// could segment from the cloud. Its object id is 0.
inline constexpr std::uint32_t kUnscoredLabel = 0xFFFFFFFFu;

/// mOSD ground truth merged per object: 0 none (and kUnscoredLabel), 1 table (labels 1–9), k+1
/// for object k (labels 10k+10 … 10k+19, so L/10 − 1 = k).
inline std::uint32_t gt_object_id(std::uint32_t label) {
  if (label == 0 || label == kUnscoredLabel) return 0;
  if (label < 10) return 1;
  return label / 10;
}

/// The category of an mOSD scene from its file name ("learn12.pcd", "test43.pcd"), following the
/// index ranges of the dataset (learn: boxes 0–16, stacked 17–24, occluded 25–32, cylindric 33–44;
/// test: boxes 0–15, stacked 16–23, occluded 24–30, cylindric 31–42, mixed 43–54, complex 55–64).
/// "unknown" for other names.
inline std::string mosd_category(const std::string& path) {
  const std::string name = std::filesystem::path(path).stem().string();
  auto index_after = [&](const std::string& prefix) -> int {
    if (name.rfind(prefix, 0) != 0 || name.size() == prefix.size()) return -1;
    for (std::size_t i = prefix.size(); i < name.size(); ++i)
      if (!std::isdigit(static_cast<unsigned char>(name[i]))) return -1;
    return std::stoi(name.substr(prefix.size()));
  };
  if (int k = index_after("learn"); k >= 0) {
    if (k <= 16) return "boxes";
    if (k <= 24) return "stacked";
    if (k <= 32) return "occluded";
    if (k <= 44) return "cylindric";
    return "unknown";
  }
  if (int k = index_after("test"); k >= 0) {
    if (k <= 15) return "boxes";
    if (k <= 23) return "stacked";
    if (k <= 30) return "occluded";
    if (k <= 42) return "cylindric";
    if (k <= 54) return "mixed";
    if (k <= 64) return "complex";
    return "unknown";
  }
  return "unknown";
}

/// The .pcd files of a folder (or the file itself), sorted by name with numbers in numeric order.
inline std::vector<std::string> list_pcd_files(const std::string& dir_or_file) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_regular_file(dir_or_file, ec)) return {dir_or_file};
  if (!fs::is_directory(dir_or_file, ec)) throw IoError(dir_or_file, "is neither a .pcd file nor a folder");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir_or_file, ec))
    if (e.is_regular_file() && e.path().extension() == ".pcd") files.push_back(e.path().string());
  auto key = [](const std::string& s) {
    const std::string stem = fs::path(s).stem().string();
    std::size_t i = stem.size();
    while (i > 0 && std::isdigit(static_cast<unsigned char>(stem[i - 1]))) --i;
    const long num = i < stem.size() ? std::stol(stem.substr(i)) : -1;
    return std::make_pair(stem.substr(0, i), num);
  };
  std::sort(files.begin(), files.end(), [&](const std::string& a, const std::string& b) { return key(a) < key(b); });
  return files;
}

}  // namespace gestalt
