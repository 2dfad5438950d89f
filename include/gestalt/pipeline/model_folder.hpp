#pragma once
/// \file model_folder.hpp
/// A trained model as one folder, loaded into (and saved from) a Segmenter in one call, so that a
/// user gets the whole configuration the trainer chose, not the classifier alone:
///
///   DIR/structural.model   libsvm-format model of P(same object) from the structural relations
///   DIR/structural.scale   svm-scale ranges of the relation features
///   DIR/manifest.txt       "gestalt-model 1", the relation names in feature order (checked when
///                          loading), then `key value` lines: depth_step_same (Segmenter::Params)
///                          and, for a greedy-contraction partition, partition_prior,
///                          partition_min_pixels, partition_border_exponent. Keys a folder lacks
///                          keep the segmenter's defaults.
///   DIR/assembly.model     the assembly level's P(same) (assembly/level.hpp), when trained;
///   DIR/assembly.scale     the manifest then names its relations (`assembly_relations ...`) and
///                          holds assembly_neutral_p, assembly_min_pixels, assembly_max_distance,
///                          assembly_grouping_steps and assembly_join. A folder without them turns the level off
///                          (assembly.params.enabled = false): it was trained without it.
///
///   gestalt::Segmenter<> seg;
///   gestalt::load_model_folder(seg, "/usr/share/gestalt/models/structural");
///
/// Every line of a manifest is checked: a wrong relation set, an unknown key or a value out of
/// range throws IoError naming the file and the line.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <type_traits>

#include "gestalt/core/error.hpp"
#include "gestalt/core/text.hpp"
#include "gestalt/partition/partition.hpp"

namespace gestalt {

namespace detail {
template <class Relations>
std::string manifest_head() {
  std::string s = "gestalt-model 1\nrelations";
  for (const auto& n : Relations::names()) s += " " + n;
  return s + "\n";
}
template <class Relations>
std::string assembly_relations_line() {
  std::string s = "assembly_relations";
  for (const auto& n : Relations::names()) s += " " + n;
  return s;
}
}  // namespace detail

/// Writes seg's classifier, the names of its relations and its partition parameters into dir
/// (created). The classifier needs save(prefix).
template <class Seg>
void save_model_folder(const Seg& seg, const std::string& dir) {
  using Relations = std::decay_t<decltype(seg.relations)>;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir, "cannot create model folder: " + ec.message());
  seg.classifier.save(dir + "/structural");
  std::string text = detail::manifest_head<Relations>();
  char line[256];
  std::snprintf(line, sizeof line, "depth_step_same %.4g\n", seg.params.depth_step_same);
  text += line;
  if (const GreedyContractionPartitioner* g = detail::greedy_of(seg.partitioner)) {
    std::snprintf(line, sizeof line, "partition_prior %.15g\npartition_min_pixels %.15g\npartition_border_exponent %.15g\n", g->params.prior,
                  g->params.min_pixels, g->params.border_exponent);
    text += line;
  }
  if constexpr (std::decay_t<decltype(seg.assembly)>::compiled) {
    const auto& A = seg.assembly;
    if (A.classifier.dim() > 0) {
      A.classifier.save(dir + "/assembly");
      text += detail::assembly_relations_line<std::decay_t<decltype(A.relations)>>() + "\n";
      std::snprintf(line, sizeof line,
                    "assembly_neutral_p %.15g\nassembly_min_pixels %zu\nassembly_max_distance %.15g\nassembly_grouping_steps %zu\n",
                    A.params.neutral_p, A.params.candidates.min_pixels, A.params.candidates.max_distance, A.params.grouping.steps);
      text += line;
      text += std::string("assembly_join ") + to_string(A.params.join) + "\n";
    }
  }
  detail::write_text_file(dir + "/manifest.txt", text);
}

/// Loads a model folder written by save_model_folder (or `gestalt train`) into seg: its
/// classifier (load(prefix), dim()), depth_step_same and greedy-contraction parameters.
template <class Seg>
void load_model_folder(Seg& seg, const std::string& dir) {
  using Relations = std::decay_t<decltype(seg.relations)>;
  const std::string manifest = dir + "/manifest.txt";
  const std::string text = detail::read_text_file(manifest, std::size_t(1) << 20);
  const std::string head = detail::manifest_head<Relations>();
  if (text.compare(0, head.size(), head) != 0)
    throw IoError(manifest, "model was trained for other relations than this build's (expected: " + head.substr(head.find("relations")) + ")");
  auto params = seg.params;
  auto partitioner = seg.partitioner;
  auto assembly = seg.assembly;
  using Assembly = std::decay_t<decltype(seg.assembly)>;
  bool has_assembly = false;
  std::istringstream rest(text.substr(head.size()));
  std::string line;
  while (std::getline(rest, line)) {
    const auto t = detail::split_ws(line);
    if (t.empty()) continue;
    if (t[0].rfind("assembly_", 0) == 0) {
      if (t[0] == "assembly_relations") {
        has_assembly = true;
        if constexpr (Assembly::compiled) {
          const std::string want = detail::assembly_relations_line<std::decay_t<decltype(seg.assembly.relations)>>();
          if (detail::split_ws(want) != t)
            throw IoError(manifest, "assembly model was trained for other relations than this build's (expected: " + want + ")");
        }
        continue;
      }
      if (t[0] == "assembly_join") {
        if constexpr (Assembly::compiled)
          if (t.size() != 2 || !parse_assembly_join(t[1], assembly.params.join))
            throw IoError(manifest, "line '" + line + "': assembly_join must be sum, mean or max");
        continue;
      }
      double value = 0;
      if (t.size() != 2 || !detail::parse_f64(t[1], value) || !std::isfinite(value))
        throw IoError(manifest, "line '" + line + "': expected `key value` with a finite number");
      auto bad = [&](const char* range) { return IoError(manifest, "line '" + line + "': " + t[0] + " must be " + range); };
      if constexpr (Assembly::compiled) {
        auto& P = assembly.params;
        if (t[0] == "assembly_neutral_p") {
          if (!(value > 0 && value < 1)) throw bad("in (0, 1)");
          P.neutral_p = value;
        } else if (t[0] == "assembly_min_pixels") {
          if (!(value >= 0 && value <= 1e9)) throw bad("in [0, 1e9]");
          P.candidates.min_pixels = std::size_t(value);
        } else if (t[0] == "assembly_max_distance") {
          if (!(value > 0)) throw bad("> 0");
          P.candidates.max_distance = value;
        } else if (t[0] == "assembly_grouping_steps") {
          if (!(value >= 0 && value <= 1e9)) throw bad("in [0, 1e9]");
          P.grouping.steps = std::size_t(value);
        } else {
          throw IoError(manifest, "line '" + line + "': unknown key '" + t[0] + "'");
        }
      }
      continue;
    }
    if (t[0] != "depth_step_same" && t[0].rfind("partition_", 0) != 0) throw IoError(manifest, "line '" + line + "': unknown key '" + t[0] + "'");
    double value = 0;
    if (t.size() != 2 || !detail::parse_f64(t[1], value) || !std::isfinite(value))
      throw IoError(manifest, "line '" + line + "': expected `key value` with a finite number");
    GreedyContractionPartitioner* g = detail::greedy_of(partitioner);
    auto bad = [&](const char* range) { return IoError(manifest, "line '" + line + "': " + t[0] + " must be " + range); };
    if (t[0] == "depth_step_same") {
      if (!(value >= 0 && value < 1)) throw bad("in [0, 1)");
      params.depth_step_same = value;
    } else if (t[0] == "partition_prior" && g) {
      if (!(value > 0 && value < 1)) throw bad("in (0, 1)");
      g->params.prior = value;
    } else if (t[0] == "partition_min_pixels" && g) {
      if (!(value >= 0)) throw bad(">= 0");
      g->params.min_pixels = value;
    } else if (t[0] == "partition_border_exponent" && g) {
      if (!(value >= 0 && value <= 2)) throw bad("in [0, 2]");
      g->params.border_exponent = value;
    } else if (g) {
      throw IoError(manifest, "line '" + line + "': unknown key '" + t[0] + "'");
    }  // else: parameters of a partitioner this segmenter does not have
  }
  auto classifier = seg.classifier;
  classifier.load(dir + "/structural");
  if (classifier.dim() != Relations::size)
    throw IoError(dir + "/structural.model",
                  "has " + std::to_string(classifier.dim()) + " features, the relation set has " + std::to_string(Relations::size));
  if constexpr (Assembly::compiled) {
    assembly.params.enabled = has_assembly;
    if (has_assembly) {
      assembly.classifier.load(dir + "/assembly");
      using AR = std::decay_t<decltype(seg.assembly.relations)>;
      if (assembly.classifier.dim() != AR::size)
        throw IoError(dir + "/assembly.model",
                      "has " + std::to_string(assembly.classifier.dim()) + " features, the assembly relation set has " + std::to_string(AR::size));
    }
  }
  // Only a folder that loaded whole changes the segmenter.
  seg.assembly = std::move(assembly);
  seg.classifier = std::move(classifier);
  seg.params = params;
  seg.partitioner = partitioner;
}

}  // namespace gestalt
