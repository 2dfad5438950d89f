// Detect cuboids, cylinders, cones and spheres in one RGB-D frame by anytime 2D grouping, check
// them against depth and lift them onto the table plane (or what depth shows they stand on).
//   example_detect_shapes [FILE.pcd or ""] [BUDGET_MS]
// Without FILE the embedded synthetic scene is used; the budget defaults to 200 ms.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include <gestalt/grouping2d/grouper.hpp>
#include <gestalt/grouping2d/lift.hpp>
#include <gestalt/io/pcd.hpp>
#include <gestalt/io/png.hpp>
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
  const gestalt::Image<gestalt::Rgb8> color = gestalt::color_image(lf.frame);

  // The support plane from depth gives five things: upright rims, the region objects stand
  // on, rim cylinders' heights (rim_depth), the straight object outlines depth shows (grouped
  // with the colour edges' lines), and (below) the plane to lift onto.
  GroupingParams p;
  const auto plane = estimate_support_plane(lf.frame);
  if (plane) {
    p.upright = GroupingParams::Upright{lf.frame.intrinsics, plane->n};
    p.support_region = support_region(lf.frame, *plane);
    p.rim_depth = std::make_shared<const GroupingParams::RimDepth>(rim_depth(lf.frame, *plane));
  }
  AnytimeGrouper g = plane ? AnytimeGrouper(color, depth_lines(p.rim_depth->outline), p) : AnytimeGrouper(color, p);
  g.run_for(budget_ms);  // or poll g.results() at any moment and continue later
  // With depth, keep only shapes whose outline shows depth boundaries (print on a box does not).
  const GroupingResult r = plane ? g.results(DepthCheck(lf.frame, *plane)) : g.results();
  std::printf("%zu shapes after %zu steps (%s)\n", r.shapes.size(), r.steps, plane ? "support plane found" : "no support plane: not lifted");
  // Each shape is lifted onto the plane, or onto the surface depth shows under it (a box on a
  // box); cuboids with the height depth shows at their top.
  const auto lifted = plane ? lift_shapes(r.shapes, lf.frame, *plane) : std::vector<std::optional<LiftedShape>>(r.shapes.size());
  for (std::size_t k = 0; k < r.shapes.size(); ++k) {
    std::printf("%-8s significance %7.1f", to_string(r.shapes[k].cls), r.shapes[k].significance);
    if (const auto& L = lifted[k])
      std::printf("  centroid %.3f %.3f %.3f m  size %.3f x %.3f x %.3f m", L->centroid.x(), L->centroid.y(), L->centroid.z(), L->size.x(), L->size.y(),
                  L->size.z());
    if (lifted[k] && lifted[k]->support_height > 0) std::printf("  on a surface %.3f m above the table", lifted[k]->support_height);
    std::printf("\n");
  }
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
