// The support rule's figures over a folder of .pcd frames (pipeline/support.hpp): per frame, the
// support plane's RMS against the sensor noise at its depth, how many supports were found, and
// the largest surface parallel to the support plane and off it (what support_min_area must stay
// above so that no object top becomes a support).
//   support_survey DIR [MODEL_DIR]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "gestalt/io/pcd.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"

int main(int argc, char** argv) try {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DIR [MODEL_DIR]\n", argv[0]);
    return 2;
  }
  gestalt::Segmenter<> seg;
  gestalt::load_model_folder(seg, argc > 2 ? argv[2] : GESTALT_SOURCE_DIR "/models/structural");
  gestalt::Segmenter<>::Workspace ws;
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(argv[1]))
    if (e.path().extension() == ".pcd") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  double worst_ratio = 0, worst_area = 0;
  std::string worst_ratio_at, worst_area_at;
  std::size_t found = 0, extra = 0;
  for (const auto& file : files) {
    const gestalt::RgbdFrame f = gestalt::read_pcd_frame(file).frame;
    const gestalt::ObjectHypotheses& r = seg.segment(f, ws);
    const std::string name = std::filesystem::path(file).stem().string();
    if (!r.has_support) {
      std::printf("%-12s no support plane\n", name.c_str());
      continue;
    }
    ++found;
    extra += r.support_planes.size() - 1;
    const auto& S = r.surfaces;
    const Eigen::Vector4f pl = r.support_plane;
    // The support plane's surface: the largest one on it.
    std::size_t sup = 0;
    double area = 0;
    for (std::size_t k = 0; k < S.size(); ++k) {
      const auto& P = S.map.patches[k];
      const bool parallel = std::abs(S.surfaces[k].plane.head<3>().dot(pl.head<3>())) >= std::cos(seg.params.support_max_angle);
      const double dist = std::abs(pl.head<3>().dot(P.centroid) + pl.w());
      if (parallel && dist <= seg.params.support_max_distance && P.count > S.map.patches[sup].count) sup = k;
      if (parallel && dist > seg.params.support_max_distance) area = std::max(area, gestalt::surface_area(f, S, k));
    }
    const auto& T = S.map.patches[sup];
    const double ratio = T.plane_rms / gestalt::kinect_depth_sigma(T.centroid.z());
    if (ratio > worst_ratio) worst_ratio = ratio, worst_ratio_at = name;
    if (area > worst_area) worst_area = area, worst_area_at = name;
    std::printf("%-12s support at %.2f m: RMS %.2f mm = %.2f sigma; %zu supports; largest parallel surface off it %.4f m2\n", name.c_str(),
                double(T.centroid.z()), 1000.0 * T.plane_rms, ratio, r.support_planes.size(), area);
  }
  std::printf(
      "%zu frames: support plane in %zu, further supports %zu; largest RMS %.2f sigma (%s); largest parallel surface off the support "
      "plane %.4f m2 (%s), support_min_area %.2f m2\n",
      files.size(), found, extra, worst_ratio, worst_ratio_at.c_str(), worst_area, worst_area_at.c_str(), seg.params.support_min_area);
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
