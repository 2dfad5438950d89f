// Detect cuboids, cylinders, cones and spheres in one RGB-D frame by anytime 2D grouping, check
// them against depth and lift them onto the table plane (or what depth shows they stand on).
// The grouping can be stopped at any time: one run is polled at a quarter, half and all of the
// budget. Then attention on one region (e.g. where a tracker or a user points) spends the same
// budget there first.
//   example_05_anytime_shapes [FILE.pcd or ""] [BUDGET_MS]
// Without FILE the embedded synthetic scene is used; the budget defaults to 200 ms.
#include <cstdio>
#include <algorithm>
#include <cstdlib>

#include <gestalt/grouping2d/rgbd_shape_detector.hpp>
#include <gestalt/io/pcd.hpp>
#include <gestalt/synth/scene.hpp>

int main(int argc, char** argv) try {
  using namespace gestalt::grouping2d;
  const bool file = argc > 1 && argv[1][0] != 0;  // "" for the synthetic scene with a budget
  const gestalt::LabeledFrame lf = file ? gestalt::read_pcd_frame(argv[1]) : gestalt::synth_frame(1);
  char* end = nullptr;
  const double budget_ms = argc > 2 ? std::strtod(argv[2], &end) : 200.0;
  if (argc > 2 && (end == argv[2] || *end != 0 || !(budget_ms >= 0))) {
    std::fprintf(stderr, "error: BUDGET_MS must be a number >= 0, got '%s'\n", argv[2]);
    return 2;
  }
  // The whole RGB-D pipeline: the support plane from depth (upright rims, the region objects
  // stand on, rim heights, the depth outline's lines), the anytime grouping within the budget,
  // the depth check, and lifting. Every step's options are in det.params.
  RgbdShapeDetector det;
  const ShapeDetection d = det.detect(lf.frame, Budget::polls({budget_ms / 4, budget_ms / 2, budget_ms}));
  for (std::size_t b = 0; b < d.polls.size(); ++b)
    std::printf("poll at %.0f ms: %zu shapes after %zu steps\n",
                budget_ms * (b == 0   ? 0.25
                             : b == 1 ? 0.5
                                      : 1.0),
                d.polls[b].grouping.shapes.size(), d.polls[b].grouping.steps);
  std::printf("%zu shapes after %zu steps (%s)\n", d.shapes().size(), d.last().grouping.steps,
              d.plane ? "support plane found" : "no support plane: not lifted");
  for (std::size_t k = 0; k < d.shapes().size(); ++k) {
    const Shape& s = d.shapes()[k];
    std::printf("%-8s significance %7.1f", to_string(s.cls), s.significance);
    if (const auto& L = d.lifted()[k]) {
      std::printf("  centroid %.3f %.3f %.3f m  size %.3f x %.3f x %.3f m", L->centroid.x(), L->centroid.y(), L->centroid.z(), L->size.x(),
                  L->size.y(), L->size.z());
      if (L->support_height > 0) std::printf("  on a surface %.3f m above the table", L->support_height);
    }
    std::printf("\n");
  }
  // Attention: a region of interest, here the first shape's bounding box grown by half.
  if (!d.shapes().empty()) {
    double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
    for (const auto& q : d.shapes()[0].outline)
      u0 = std::min(u0, q.x()), v0 = std::min(v0, q.y()), u1 = std::max(u1, q.x()), v1 = std::max(v1, q.y());
    const double w = u1 - u0, h = v1 - v0;
    det.params.grouping.attention = Roi{u0 - w / 4, v0 - h / 4, 1.5 * w, 1.5 * h};
    const ShapeDetection a = det.detect(lf.frame, Budget::milliseconds(budget_ms / 4));
    std::printf("with attention on %.0f,%.0f %.0fx%.0f px, a quarter of the budget: %zu shapes, the first a %s\n", u0 - w / 4, v0 - h / 4, 1.5 * w,
                1.5 * h, a.shapes().size(), a.shapes().empty() ? "-" : to_string(a.shapes()[0].cls));
  }
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
