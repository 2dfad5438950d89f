#pragma once
/// \file object_boxes.hpp
/// Each object's centroid and PCA-oriented bounding box (ObjectHypothesis::centroid, box), the
/// last step of Segmenter::segment. The objects' points are cut into chunks of at most
/// ObjectBoxes::kChunk pixels, the same chunks on any number of threads: each chunk's sums are
/// taken on its own (on a pool's threads when one is given) and joined per object in chunk order,
/// so the boxes are the same bit for bit on one thread and on several, and a large object does
/// not keep one thread busy while the other waits.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/frame.hpp"
#include "gestalt/core/objects.hpp"
#include "gestalt/core/pca.hpp"
#include "gestalt/core/surface_set.hpp"
#include "gestalt/core/thread_pool.hpp"
#include "gestalt/pipeline/detail/box_kernels.hpp"

namespace gestalt {

/// Centroids and oriented boxes of a frame's objects, with its buffers reused across frames.
struct ObjectBoxes {
  /// Pixels per chunk: enough to outweigh handing a chunk to a thread, few enough that the
  /// objects of a frame make several.
  static constexpr std::size_t kChunk = 4096;

  /// Sets pixels, centroid and box of every object of R (its surfaces given) from the points of
  /// f. The second moments are taken about a reference point per object (its first pixel's
  /// point), so one pass gives mean and scatter; a second pass gives the extents along the
  /// scatter's eigenvectors (the box axes, right-handed).
  void compute(const RgbdFrame& f, const SurfaceSet& S, ObjectHypotheses& R, ThreadPool* pool = nullptr) {
    const std::size_t nobj = R.objects.size();
    chunks_.clear();
    ref_.assign(nobj, Eigen::Vector3d::Zero());
    for (std::size_t o = 0; o < nobj; ++o) {
      bool first = true;
      for (int k : R.objects[o].surfaces) {
        const std::uint32_t* b = S.map.begin(std::size_t(k));
        const std::uint32_t* e = S.map.end(std::size_t(k));
        if (first && b != e) {
          ref_[o] = f.point(std::size_t(*b)).cast<double>();
          first = false;
        }
        for (; b < e; b += std::min<std::ptrdiff_t>(e - b, std::ptrdiff_t(kChunk))) {
          Chunk c;
          c.object = o;
          c.begin = b;
          c.end = b + std::min<std::ptrdiff_t>(e - b, std::ptrdiff_t(kChunk));
          chunks_.push_back(c);
        }
      }
    }
    // Pass 1: per chunk the count, Σd and the six sums of d dᵀ, d = p − reference.
    parallel_for(pool, chunks_.size(), [&](std::size_t c) { moments(f, chunks_[c]); });
    axes_.resize(nobj);
    mean_.resize(nobj);
    for (std::size_t o = 0, c = 0; o < nobj; ++o) {
      double s[10] = {};
      for (; c < chunks_.size() && chunks_[c].object == o; ++c)
        for (int i = 0; i < 10; ++i) s[i] += chunks_[c].sums[i];
      ObjectHypothesis& obj = R.objects[o];
      obj.pixels = std::size_t(s[0]);
      detail::PointScatter ps;
      ps.n = obj.pixels;
      if (ps.n > 0) {
        const Eigen::Vector3d m(s[1] / s[0], s[2] / s[0], s[3] / s[0]);  // mean − reference
        ps.mean = ref_[o] + m;
        // Σ (p − mean)(p − mean)ᵀ = Σ d dᵀ − n m mᵀ
        ps.scatter << s[4] - s[0] * m.x() * m.x(), s[5] - s[0] * m.x() * m.y(), s[6] - s[0] * m.x() * m.z(),  //
            s[5] - s[0] * m.x() * m.y(), s[7] - s[0] * m.y() * m.y(), s[8] - s[0] * m.y() * m.z(),            //
            s[6] - s[0] * m.x() * m.z(), s[8] - s[0] * m.y() * m.z(), s[9] - s[0] * m.z() * m.z();
      }
      const auto es = ps.solve();
      Eigen::Matrix3d axes = es.eigenvectors();
      if (axes.determinant() < 0) axes.col(0) = -axes.col(0);
      axes_[o] = axes;
      mean_[o] = ps.mean;
    }
    // Pass 2: per chunk the extents along the axes; min and max join in any order.
    parallel_for(pool, chunks_.size(), [&](std::size_t c) { extents(f, chunks_[c]); });
    for (std::size_t o = 0, c = 0; o < nobj; ++o) {
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = Eigen::Vector3d::Constant(-1e30);
      for (; c < chunks_.size() && chunks_[c].object == o; ++c) {
        lo = lo.cwiseMin(chunks_[c].lo);
        hi = hi.cwiseMax(chunks_[c].hi);
      }
      ObjectHypothesis& obj = R.objects[o];
      const Eigen::Vector3d& c0 = mean_[o];
      obj.centroid = c0.cast<float>();
      obj.box.axes = axes_[o].cast<float>();
      obj.box.center = (c0 + axes_[o] * ((lo + hi) / 2)).cast<float>();
      obj.box.half_extents = ((hi - lo) / 2).cast<float>();
    }
  }

private:
  struct Chunk {
    std::size_t object = 0;
    const std::uint32_t* begin = nullptr;
    const std::uint32_t* end = nullptr;
    double sums[10] = {};  // count, Σd (3), Σ d dᵀ (xx, xy, xz, yy, yz, zz)
    Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  };

  /// The points of chunk c as x, y, z arrays of n = c.end − c.begin floats, rounded up to a
  /// multiple of eight with its object's reference point (a point of the object, so it moves no
  /// extent, and d = 0 exactly: it adds nothing to the sums).
  std::size_t gather(const RgbdFrame& f, const Chunk& c, float* x, float* y, float* z) const {
    const std::size_t n = std::size_t(c.end - c.begin);
    const std::ptrdiff_t step = f.point_stride();
    const bool contiguous =
        f.height() < 2 || reinterpret_cast<const char*>(f.point_ptr(0, 1)) == reinterpret_cast<const char*>(f.point_ptr(0, 0)) + step * f.width();
    const char* base = reinterpret_cast<const char*>(f.point_ptr(0, 0));
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t px = c.begin[i];
      const float* p = contiguous ? reinterpret_cast<const float*>(base + std::ptrdiff_t(px) * step) : f.point(std::size_t(px)).data();
      x[i] = p[0], y[i] = p[1], z[i] = p[2];
    }
    const std::size_t padded = (n + 7) / 8 * 8;
    const Eigen::Vector3f r = ref_[c.object].cast<float>();  // exact: a float point
    for (std::size_t i = n; i < padded; ++i) x[i] = r.x(), y[i] = r.y(), z[i] = r.z();
    return padded;
  }

  void moments(const RgbdFrame& f, Chunk& c) const {
    alignas(64) float x[kChunk], y[kChunk], z[kChunk];
    const std::size_t padded = gather(f, c, x, y, z);
    detail::box_moments(x, y, z, padded, ref_[c.object].data(), c.sums + 1);
    c.sums[0] = double(c.end - c.begin);
  }

  void extents(const RgbdFrame& f, Chunk& c) const {
    alignas(64) float x[kChunk], y[kChunk], z[kChunk];
    const std::size_t padded = gather(f, c, x, y, z);
    const Eigen::Matrix3d& A = axes_[c.object];
    const double at[9] = {A(0, 0), A(1, 0), A(2, 0), A(0, 1), A(1, 1), A(2, 1), A(0, 2), A(1, 2), A(2, 2)};  // rows of Aᵀ
    double lo[3], hi[3];
    detail::box_extents(x, y, z, padded, mean_[c.object].data(), at, lo, hi);
    c.lo = Eigen::Vector3d(lo[0], lo[1], lo[2]);
    c.hi = Eigen::Vector3d(hi[0], hi[1], hi[2]);
  }

  std::vector<Chunk> chunks_;
  std::vector<Eigen::Vector3d> ref_, mean_;
  std::vector<Eigen::Matrix3d> axes_;
};

}  // namespace gestalt
