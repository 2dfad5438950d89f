#pragma once
// The default segmenter of the CLI and its model folder:
//   MODEL_DIR/structural.model   libsvm model of P(same object) from the structural relations
//   MODEL_DIR/structural.scale   svm-scale ranges of the relation features
//   MODEL_DIR/manifest.txt       relation names in feature order (checked when loading)
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "args.hpp"
#include "gestalt/learn/svm_io.hpp"
#include "gestalt/pipeline/segmenter.hpp"

namespace gestalt::cli {

using DefaultSegmenter = Segmenter<>;

inline std::string manifest_text() {
  std::string s = "gestalt-model 1\nrelations";
  for (const auto& n : StructuralRelations::names()) s += " " + n;
  return s + "\n";
}

inline void save_model(const DefaultSegmenter& seg, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir, "cannot create model folder: " + ec.message());
  seg.classifier.save(dir + "/structural");
  detail::write_text_file(dir + "/manifest.txt", manifest_text());
}

inline void load_model(DefaultSegmenter& seg, const std::string& dir) {
  const std::string manifest = dir + "/manifest.txt";
  const std::string text = detail::read_text_file(manifest);
  if (text != manifest_text())
    throw IoError(manifest, "model was trained for other relations than this build's StructuralRelations (expected: " +
                                manifest_text().substr(manifest_text().find("relations")) + ")");
  seg.classifier.load(dir + "/structural");
  if (seg.classifier.dim() != StructuralRelations::size)
    throw IoError(dir + "/structural.model", "has " + std::to_string(seg.classifier.dim()) + " features, the relation set has " +
                                                 std::to_string(StructuralRelations::size));
}

inline const char* size_measure_name(const FelzenszwalbPartitioner& p) {
  return p.params.size == FelzenszwalbPartitioner::SizeMeasure::pixels ? "pixels" : "patches";
}

/// --partition-k K and --size-measure patches|pixels, where given, override the segmenter's partition.
inline void apply_partition_options(const Args& a, DefaultSegmenter& seg) {
  if (a.has("partition-k")) seg.partitioner.params.k = a.get_double("partition-k");
  if (!a.has("size-measure")) return;
  const std::string m = a.get("size-measure");
  if (m == "pixels") seg.partitioner.params.size = FelzenszwalbPartitioner::SizeMeasure::pixels;
  else if (m == "patches") seg.partitioner.params.size = FelzenszwalbPartitioner::SizeMeasure::patches;
  else throw UsageError("--size-measure must be patches or pixels");
}

/// The model committed with the sources (trained on mOSD learn by `gestalt train`).
inline std::string default_model_dir() {
#ifdef GESTALT_DEFAULT_MODEL_DIR
  return GESTALT_DEFAULT_MODEL_DIR;
#else
  return "models/structural";
#endif
}

}  // namespace gestalt::cli
