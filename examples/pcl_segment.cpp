// Segment a PCL cloud: pcl::io loads an organized (or unorganized) cloud, gestalt views it without
// copying, segments it and hands back the same points as pcl::PointXYZRGBL with an object label
// each (0: the support plane and everything not in an object), saved as a PCD file.
//   example_pcl_segment IN.pcd OUT.pcd [MODEL_DIR]
// Built when PCL is found (Debian: libpcl-dev); gestalt itself never needs PCL.
#include <cstdio>
#include <set>
#include <string>

#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <gestalt/pcl/cloud.hpp>
#include <gestalt/pipeline/model_folder.hpp>
#include <gestalt/pipeline/segmenter.hpp>

int main(int argc, char** argv) try {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s IN.pcd OUT.pcd [MODEL_DIR]\n", argv[0]);
    return 2;
  }
  pcl::PointCloud<pcl::PointXYZRGBA> cloud;
  if (pcl::io::loadPCDFile(argv[1], cloud) != 0) {
    std::fprintf(stderr, "error: PCL cannot read %s\n", argv[1]);
    return 1;
  }
  gestalt::Segmenter<> seg;
  gestalt::load_model_folder(seg, argc > 3 ? argv[3] : GESTALT_SOURCE_DIR "/models/structural");
  gestalt::Segmenter<>::Workspace ws;  // one per thread, reused for every frame

  // Organized clouds are viewed in place (cloud must outlive the frame); unorganized ones are
  // projected with PclFrameOptions::intrinsics (Kinect's unless set).
  const gestalt::RgbdFrame frame = gestalt::frame_from_pcl(cloud);
  const gestalt::ObjectHypotheses& r = seg.segment(frame, ws);
  const pcl::PointCloud<pcl::PointXYZRGBL> labelled = gestalt::to_labeled_pcl(cloud, frame, r.labels);
  if (pcl::io::savePCDFileBinaryCompressed(argv[2], labelled) != 0) {
    std::fprintf(stderr, "error: PCL cannot write %s\n", argv[2]);
    return 1;
  }
  std::set<std::uint32_t> labels;
  for (const auto& p : labelled.points)
    if (p.label != 0) labels.insert(p.label);
  std::printf("%s: %ux%u cloud, fx %.1f, %zu objects in %.1f ms; %zu labels in %s\n", argv[1], cloud.width, cloud.height, frame.intrinsics.fx,
              r.objects.size(), ws.timings.total, labels.size(), argv[2]);
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
