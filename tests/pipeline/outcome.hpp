#pragma once
// What a segmentation gives, for comparing runs bit for bit (tests/pipeline/test_determinism.cpp,
// tests/threads/test_threads.cpp): the label image, then every object's centroid, box and pixel
// count and every surface's plane as raw floats.
#include <cstring>
#include <vector>

#include "gestalt/pipeline/segmenter.hpp"

namespace gestalt::test {

struct Outcome {
  LabelImage labels;
  std::vector<float> numbers;  // every object's centroid and box, every surface's plane
};

inline Outcome outcome_of(const ObjectHypotheses& r) {
  Outcome o{r.labels, {}};
  for (const auto& ob : r.objects) {
    for (int k = 0; k < 3; ++k) o.numbers.insert(o.numbers.end(), {ob.centroid[k], ob.box.center[k], ob.box.half_extents[k]});
    o.numbers.push_back(float(ob.pixels));
  }
  for (const auto& s : r.surfaces.surfaces) o.numbers.insert(o.numbers.end(), s.plane.data(), s.plane.data() + 4);
  return o;
}

inline bool bit_identical(const Outcome& a, const Outcome& b) {
  if (a.labels.size() != b.labels.size() || a.numbers.size() != b.numbers.size()) return false;
  for (std::size_t i = 0; i < a.labels.size(); ++i)
    if (a.labels[i] != b.labels[i]) return false;
  return a.numbers.empty() || std::memcmp(a.numbers.data(), b.numbers.data(), a.numbers.size() * sizeof(float)) == 0;
}

}  // namespace gestalt::test
