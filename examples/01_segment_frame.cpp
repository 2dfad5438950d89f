// Segment one RGB-D frame with the committed model and print the object hypotheses.
//   example_01_segment_frame [FILE.pcd] [MODEL_DIR]
// Without FILE the embedded synthetic scene is used.
#include <cstdio>
#include <string>

#include <gestalt/io/pcd.hpp>
#include <gestalt/pipeline/model_folder.hpp>
#include <gestalt/pipeline/segmenter.hpp>
#include <gestalt/synth/scene.hpp>

int main(int argc, char** argv) try {
  // NormalsClusterer, PlaneSurfaceModel, StructuralRelations, SvmClassifier, GreedyContractionPartitioner, AssemblyLevel<>
  gestalt::Segmenter<> seg;
  // The model folder: both classifiers, their relation names and the partition settings they were trained with.
  gestalt::load_model_folder(seg, argc > 2 ? argv[2] : GESTALT_SOURCE_DIR "/models/structural");
  const gestalt::LabeledFrame lf = argc > 1 ? gestalt::read_pcd_frame(argv[1]) : gestalt::synth_frame(1);

  gestalt::Segmenter<>::Workspace ws;  // keep one per thread and reuse it for every frame
  const gestalt::ObjectHypotheses& r = seg.segment(lf.frame, ws);
  std::printf("%zu objects (support plane %s) in %.1f ms\n", r.objects.size(), r.has_support ? "found" : "none", ws.timings.total);
  for (std::size_t k = 0; k < r.objects.size(); ++k) {
    const auto& o = r.objects[k];
    std::printf("object %zu: %zu px, centroid %.3f %.3f %.3f m, box half extents %.3f %.3f %.3f m\n", k + 1, o.pixels, o.centroid.x(), o.centroid.y(),
                o.centroid.z(), o.box.half_extents.x(), o.box.half_extents.y(), o.box.half_extents.z());
  }
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
