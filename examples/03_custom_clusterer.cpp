// A custom Clusterer — the first policy stage — plugged into the Segmenter (docs/extending.md).
//
// BlockPlaneClusterer cuts the image into square blocks, takes each block whose normals agree as
// a small plane, and joins neighbouring blocks whose planes agree (union–find). Neighbouring
// blocks whose normals do not agree (edges, clutter, curved parts) are joined with each other
// where they are close in 3D, into patches flagged unknown. It is coarser than the default NormalsClusterer but shows the whole contract: a nested
// Params, a const cluster() that labels every valid pixel, and finalize_patch_map() to fill in
// the patch statistics and the adjacency the later stages read.
//
//   example_03_custom_clusterer [FILE.pcd] [MODEL_DIR]
// Without FILE the embedded synthetic scene is used. With a labelled file it also scores both.
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <vector>

#include <gestalt/eval/ground_truth.hpp>
#include <gestalt/eval/objects.hpp>
#include <gestalt/io/pcd.hpp>
#include <gestalt/pipeline/model_folder.hpp>
#include <gestalt/pipeline/segmenter.hpp>
#include <gestalt/synth/scene.hpp>

struct BlockPlaneClusterer {
  struct Params {
    int block = 8;               ///< block side in pixels
    double max_angle = 0.25;     ///< normals within a block, and of joined blocks, differ by less (radians)
    double dist_factor = 0.01;   ///< joined blocks' centroids lie within dist_factor·z of each other's plane (metres)
    double close_factor = 0.05;  ///< non-planar blocks join when their centroids are closer than close_factor·z
  };
  Params params;

  void cluster(const gestalt::RgbdFrame& f, const gestalt::NormalMap& nm, gestalt::PatchMap& pm) const {
    // Bad parameters are refused by name, as every stage of the library does.
    gestalt::detail::require(params.block >= 2, "BlockPlaneClusterer::Params::block must be >= 2");
    gestalt::detail::require(params.max_angle > 0 && params.dist_factor > 0 && params.close_factor > 0,
                             "BlockPlaneClusterer::Params: max_angle, dist_factor and close_factor must be > 0");
    const int W = f.width(), H = f.height(), B = params.block;
    const int bw = (W + B - 1) / B, bh = (H + B - 1) / B;
    const float cos_max = float(std::cos(params.max_angle));
    // 1. Per block: mean point and mean normal; planar when most pixels have a normal and they agree.
    std::vector<Eigen::Vector3f> centroid(std::size_t(bw * bh), Eigen::Vector3f::Zero()), normal(centroid);
    std::vector<int> count(centroid.size(), 0), with_normal(centroid.size(), 0);
    std::vector<char> planar(centroid.size(), 0);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u), b = std::size_t((v / B) * bw + u / B);
        if (!f.valid(i)) continue;
        centroid[b] += f.point(i);
        ++count[b];
        if (!nm.valid[i]) continue;
        normal[b] += nm.normals[i];
        ++with_normal[b];
      }
    for (std::size_t b = 0; b < centroid.size(); ++b) {
      if (count[b] == 0) continue;
      centroid[b] /= float(count[b]);
      const float agreement = with_normal[b] ? normal[b].norm() / float(with_normal[b]) : 0.0f;  // 1 when all normals are equal
      normal[b].normalize();
      planar[b] = with_normal[b] >= B * B / 2 && agreement > cos_max;
    }
    // 2. Union–find over 4-neighbouring planar blocks whose planes agree.
    std::vector<int> parent(centroid.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int x) {
      while (parent[std::size_t(x)] != x) x = parent[std::size_t(x)] = parent[std::size_t(parent[std::size_t(x)])];
      return x;
    };
    auto agree = [&](std::size_t a, std::size_t b) {
      if (count[a] == 0 || count[b] == 0 || planar[a] != planar[b]) return false;
      const float z = std::min(centroid[a].z(), centroid[b].z());
      if (!planar[a]) return (centroid[a] - centroid[b]).norm() < float(params.close_factor) * z;
      if (normal[a].dot(normal[b]) < cos_max) return false;
      const float tol = float(params.dist_factor) * z;
      return std::abs(normal[a].dot(centroid[b] - centroid[a])) < tol && std::abs(normal[b].dot(centroid[a] - centroid[b])) < tol;
    };
    auto join_neighbours = [&] {
      for (int y = 0; y < bh; ++y)
        for (int x = 0; x < bw; ++x) {
          const std::size_t b = std::size_t(y * bw + x);
          if (x + 1 < bw && agree(b, b + 1)) parent[std::size_t(find(int(b)))] = find(int(b + 1));
          if (y + 1 < bh && agree(b, b + std::size_t(bw))) parent[std::size_t(find(int(b)))] = find(int(b + std::size_t(bw)));
        }
    };
    join_neighbours();
    // A planar block that joined no other is too small a plane to trust: it joins the non-planar
    // blocks around it instead (a second pass, now that it counts as non-planar).
    std::vector<int> blocks(centroid.size(), 0);
    for (std::size_t b = 0; b < centroid.size(); ++b) ++blocks[std::size_t(find(int(b)))];
    for (std::size_t b = 0; b < centroid.size(); ++b)
      if (planar[b] && blocks[std::size_t(find(int(b)))] == 1) planar[b] = 0;
    join_neighbours();
    // What is still a single block (mixed depths at a silhouette, a few stray points) joins the
    // neighbouring block nearest to it in 3D.
    std::fill(blocks.begin(), blocks.end(), 0);
    for (std::size_t b = 0; b < centroid.size(); ++b) ++blocks[std::size_t(find(int(b)))];
    for (int y = 0; y < bh; ++y)
      for (int x = 0; x < bw; ++x) {
        const std::size_t b = std::size_t(y * bw + x);
        if (count[b] == 0 || blocks[std::size_t(find(int(b)))] != 1) continue;
        int nearest = -1;
        float best = std::numeric_limits<float>::infinity();
        for (auto [dx, dy] : {std::pair{-1, 0}, std::pair{1, 0}, std::pair{0, -1}, std::pair{0, 1}}) {
          if (x + dx < 0 || x + dx >= bw || y + dy < 0 || y + dy >= bh) continue;
          const std::size_t n = std::size_t((y + dy) * bw + x + dx);
          if (count[n] > 0 && (centroid[n] - centroid[b]).norm() < best) best = (centroid[n] - centroid[b]).norm(), nearest = int(n);
        }
        if (nearest >= 0) parent[std::size_t(find(int(b)))] = find(nearest);
      }
    // 3. Dense patch ids, one per group of blocks with points.
    std::vector<int> id(centroid.size(), -1);
    std::vector<std::uint8_t> unknown;
    pm.labels.resize(W, H, -1);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
        if (!f.valid(i)) continue;
        const std::size_t b = std::size_t((v / B) * bw + u / B), root = std::size_t(find(int(b)));
        if (id[root] < 0) {
          id[root] = int(unknown.size());
          unknown.push_back(planar[root] ? 0 : 1);
        }
        pm.labels[i] = id[root];
      }
    // 4. Patch pixels, sizes, moments and the 2D/3D adjacency, from the labels.
    gestalt::finalize_patch_map(f, nm, pm, unknown.size(), unknown);
  }
};

using Custom = gestalt::Segmenter<BlockPlaneClusterer>;  // every other stage as in Segmenter<>

template <class Seg>
void run(const char* name, Seg& seg, const gestalt::LabeledFrame& lf) {
  typename Seg::Workspace ws;
  const auto& r = seg.segment(lf.frame, ws);
  std::printf("%-22s %3zu surfaces, %2zu objects, %6.1f ms", name, ws.result.surfaces.size(), r.objects.size(), ws.timings.total);
  if (!lf.labels.empty()) {
    const auto s = gestalt::score_objects(r.labels, gestalt::scored_labels(lf));
    std::printf("   P %.1f %%  R %.1f %%  overlap F %.3f", 100 * s.precision(), 100 * s.recall(), s.overlap_f);
  }
  std::printf("\n");
}

int main(int argc, char** argv) try {
  const gestalt::LabeledFrame lf = argc > 1 ? gestalt::read_pcd_frame(argv[1]) : gestalt::synth_frame(1);
  const char* model = argc > 2 ? argv[2] : GESTALT_SOURCE_DIR "/models/structural";
  gestalt::Segmenter<> standard;
  gestalt::load_model_folder(standard, model);
  Custom custom;
  gestalt::load_model_folder(custom, model);  // the classifiers see the same relations, whatever made the patches
  custom.clusterer.params.block = 6;          // each stage's Params is a public member
  run("NormalsClusterer", standard, lf);
  run("BlockPlaneClusterer", custom, lf);
  return 0;
} catch (const gestalt::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
