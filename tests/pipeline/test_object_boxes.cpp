// The objects' centroids and boxes (pipeline/object_boxes.hpp): against the plain two-pass
// scatter and a pass over every point, the same bit for bit on one thread and on two, and on a
// frame whose rows have gaps.
#include <cstring>
#include <vector>

#include "gestalt/core/pca.hpp"
#include "gestalt/pipeline/object_boxes.hpp"
#include "gestalt/signal/normals.hpp"
#include "gestalt/signal/normals_clustering.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
bool same(const ObjectHypothesis& a, const ObjectHypothesis& b) {
  return a.pixels == b.pixels && std::memcmp(a.centroid.data(), b.centroid.data(), sizeof(float) * 3) == 0 &&
         std::memcmp(a.box.axes.data(), b.box.axes.data(), sizeof(float) * 9) == 0 &&
         std::memcmp(a.box.center.data(), b.box.center.data(), sizeof(float) * 3) == 0 &&
         std::memcmp(a.box.half_extents.data(), b.box.half_extents.data(), sizeof(float) * 3) == 0;
}

/// A synthetic frame cut into patches, and objects over them: all patches in one object (more
/// than ObjectBoxes::kChunk pixels), every second patch in another, each of the first few alone.
struct Scene {
  LabeledFrame lf;
  ObjectHypotheses R;
  explicit Scene(std::uint64_t seed) : lf(synth_frame(seed)) {
    DepthAdaptiveNormals ne;
    NormalMap nm;
    ne.compute(lf.frame, nm);
    NormalsClusterer().cluster(lf.frame, nm, R.surfaces.map);
    const int n = int(R.surfaces.map.size());
    ObjectHypothesis all, every_second;
    for (int k = 0; k < n; ++k) {
      all.surfaces.push_back(k);
      if (k % 2) every_second.surfaces.push_back(k);
    }
    R.objects = {all, every_second};
    for (int k = 0; k < std::min(n, 5); ++k) {
      ObjectHypothesis one;
      one.surfaces = {k};
      R.objects.push_back(one);
    }
  }
};
}  // namespace

TEST_CASE("object boxes: centroid and box of every object's points", "[pipeline]") {
  Scene s(3);
  const SurfaceSet& S = s.R.surfaces;
  REQUIRE(S.map.size() > 5);
  ObjectBoxes boxes;
  boxes.compute(s.lf.frame, S, s.R);
  REQUIRE(s.R.objects[0].pixels > ObjectBoxes::kChunk);
  for (const ObjectHypothesis& o : s.R.objects) {
    const auto for_each_point = [&](auto&& fn) {
      for (int k : o.surfaces)
        for (auto it = S.map.begin(std::size_t(k)); it != S.map.end(std::size_t(k)); ++it)
          fn(Eigen::Vector3d(s.lf.frame.point(std::size_t(*it)).cast<double>()));
    };
    const detail::PointScatter ps = detail::point_scatter(for_each_point);
    CHECK(o.pixels == ps.n);
    CHECK((o.centroid.cast<double>() - ps.mean).norm() < 1e-6);
    // The axes are the scatter's eigenvectors (up to sign), right-handed.
    const Eigen::Matrix3d axes = o.box.axes.cast<double>();
    CHECK(std::abs(axes.determinant() - 1) < 1e-5);
    const Eigen::Matrix3d d = axes.transpose() * ps.scatter * axes;
    CHECK(std::abs(d(0, 1)) + std::abs(d(0, 2)) + std::abs(d(1, 2)) < 1e-6 * d.diagonal().cwiseAbs().maxCoeff());
    // Every point inside, and each face touched by some point.
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = Eigen::Vector3d::Constant(-1e30);
    for_each_point([&](const Eigen::Vector3d& p) {
      const Eigen::Vector3d q = axes.transpose() * (p - o.box.center.cast<double>());
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    });
    CHECK((hi - o.box.half_extents.cast<double>()).cwiseAbs().maxCoeff() < 1e-5);
    CHECK((lo + o.box.half_extents.cast<double>()).cwiseAbs().maxCoeff() < 1e-5);
  }
}

TEST_CASE("object boxes: the same bits on two threads and on rows with gaps", "[pipeline]") {
  Scene s(5);
  ObjectHypotheses one = s.R, two = s.R, gaps = s.R;
  ObjectBoxes boxes;
  boxes.compute(s.lf.frame, s.R.surfaces, one);
  ThreadPool pool(2);
  boxes.compute(s.lf.frame, s.R.surfaces, two, &pool);
  // The points again, four floats a pixel and rows padded by a pixel.
  const RgbdFrame& f = s.lf.frame;
  const int W = f.width(), H = f.height();
  std::vector<float> xyz(4 * std::size_t(W + 1) * std::size_t(H), 0.f);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      for (int c = 0; c < 3; ++c) xyz[4 * (std::size_t(v) * std::size_t(W + 1) + std::size_t(u)) + std::size_t(c)] = f.point(u, v)[c];
  const RgbdFrame view = RgbdFrame::view(W, H, xyz.data(), 16, 16 * std::ptrdiff_t(W + 1));
  boxes.compute(view, s.R.surfaces, gaps);
  for (std::size_t o = 0; o < one.objects.size(); ++o) {
    CHECK(same(one.objects[o], two.objects[o]));
    CHECK(same(one.objects[o], gaps.objects[o]));
  }
}

TEST_CASE("object boxes: an object without pixels gets an empty box at the origin", "[pipeline]") {
  Scene s(3);
  s.R.objects.assign(1, ObjectHypothesis());
  ObjectBoxes().compute(s.lf.frame, s.R.surfaces, s.R);
  CHECK(s.R.objects[0].pixels == 0);
  CHECK(s.R.objects[0].centroid.isZero());
  CHECK(s.R.objects[0].box.half_extents.allFinite());
}
