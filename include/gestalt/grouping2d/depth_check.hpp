#pragma once
/// \file depth_check.hpp
/// DepthCheck: 2D shapes checked against the depth of the same view; an accept for
/// AnytimeGrouper::results that keeps shapes whose outline shows depth boundaries and weighs
/// their ranking by it.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Dense>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/grouping2d/detail/outline_samples.hpp"
#include "gestalt/grouping2d/grouper.hpp"
#include "gestalt/grouping2d/support_plane.hpp"

namespace gestalt::grouping2d {

/// Options of DepthCheck.
struct DepthCheckOptions {
  ///@{
  /// Outline samples are taken every step_px pixels along the outline, and depth is read
  /// offset_px inside and outside it.
  double step_px = 3, offset_px = 4;
  ///@}
  ///@{
  /// A sample shows an object boundary when the point outside is at least depth_jump_m farther
  /// from the camera than the point inside, or at least height_jump_m lower above the plane.
  double depth_jump_m = 0.03, height_jump_m = 0.01;
  ///@}
  /// A shape is accepted when at least this share of its (valid) outline samples shows a
  /// boundary: an object's outline mostly is one, print and parts of objects mostly are not
  /// (chosen on mOSD learn: `docs/tuning.md#depthcheckoptionsmin_contrast`).
  double min_contrast = 0.5;
  /// ...or when fewer than this share of its outline samples have valid depth on both sides:
  /// where depth is missing (black or shiny surfaces, out of range) it cannot speak against a
  /// shape.
  double min_valid_share = 0.25;
  ///@{
  /// Cuboids also need one connected surface inside their outline: a box is a convex solid,
  /// whose visible faces meet at convex edges, so the depth seen inside its outline has no step.
  /// A cuboid spanning a box and another behind it, or the background, has one. Depth is sampled
  /// on a grid of interior_step_px pixels inside the outline, at least interior_margin_px from
  /// it. Two neighbouring samples along a grid row, column or diagonal (skipping at most
  /// interior_max_gap samples without depth between them) are connected when their 3D distance
  /// is below max(connect_m, connect_spacing × their spacing on the image at their depth). A
  /// cuboid is rejected when the largest connected piece holds less than min_connected_share of
  /// the samples with depth (0 switches the test off); it passes when fewer than
  /// min_interior_samples are taken or fewer than min_valid_share of them have depth. The table
  /// is one surface too, so two boxes standing apart on it are connected through it (letting the
  /// table join no piece lost a box on mOSD learn). Cylinders, cones and spheres are not tested:
  /// pots, mugs and bowls are open and show their inside, or the background through a handle.
  /// The values were chosen on mOSD learn (`docs/tuning.md#depthcheckoptionsmin_connected_share`).
  double interior_step_px = 4, interior_margin_px = 6, connect_m = 0.02, connect_spacing = 3;
  int interior_max_gap = 2;          ///< neighbouring samples may have this many samples without depth between them
  int min_interior_samples = 10;     ///< a cuboid with fewer interior samples taken passes untested
  double min_connected_share = 0.8;  ///< the largest depth-connected piece must hold this share of the valid interior samples
  ///@}
  /// An accepted shape ranks by its score × contrast^contrast_weight (contrast: the share of its
  /// valid outline samples that show a boundary; 1 where too little depth tells). A cuboid
  /// spanning two boxes closes as strongly in colour as either box and encloses more, so it
  /// outranks and masks both; but its outline runs across their faces, where depth shows no
  /// step. 0 leaves the ranking untouched (chosen on mOSD learn:
  /// `docs/tuning.md#depthcheckoptionscontrast_weight`).
  double contrast_weight = 1;
  /// Shapes the check weighs are reported down to this share of the best one's weighted score
  /// (it replaces GroupingParams::min_relative_significance, 0.3, which holds for colour alone).
  /// Objects beside a larger or stronger one score below 0.3 of it; the parts of objects and
  /// print that a lower cut lets in mostly fail the contrast test (chosen on mOSD learn:
  /// `docs/tuning.md#depthcheckoptionsmin_relative_significance`).
  double min_relative_significance = 0.05;
};

/// Checks 2D shapes against the depth of the same view (an RGB-D frame whose colour image was
/// grouped): an object's outline is where depth steps down behind it (to the background) or
/// to the plane it stands on. Print, labels and reflections on a box close into rectangles and
/// cuboids as well as the box does, but their outline runs across one surface, and a cuboid
/// spanning two boxes runs across their faces for much of its length. The check needs no
/// lifting, so a badly lifted true shape (an occluded ground edge, a box on a box) is not lost;
/// where depth is missing along most of an outline it cannot tell, and the shape passes.
/// Pass it to AnytimeGrouper::results (or RgbdShapeDetector): rejected shapes are not
/// reported and mask nothing, and accepted ones rank by their score weighed by how much of
/// their outline shows a boundary (DepthCheckOptions::contrast_weight). It caches its weight per
/// candidate index, so one check serves every poll of one grouper; the frame must outlive it.
class DepthCheck {
public:
  /// A check of shapes against frame (which must outlive it) and its support plane. Throws
  /// InvalidArgument naming a bad option.
  DepthCheck(const RgbdFrame& frame, const SupportPlane& plane, const DepthCheckOptions& opt = {}) : frame_(&frame), plane_(plane), opt_(opt) {
    gestalt::detail::require(opt.step_px > 0 && std::isfinite(opt.step_px) && opt.offset_px > 0 && std::isfinite(opt.offset_px),
                             "DepthCheck: step_px and offset_px must be > 0");
    gestalt::detail::require(opt.depth_jump_m > 0 && std::isfinite(opt.depth_jump_m) && opt.height_jump_m > 0 && std::isfinite(opt.height_jump_m),
                             "DepthCheck: depth_jump_m and height_jump_m must be > 0");
    gestalt::detail::require(opt.min_contrast >= 0 && opt.min_contrast <= 1, "DepthCheck: min_contrast must be in [0, 1]");
    gestalt::detail::require(opt.min_valid_share >= 0 && opt.min_valid_share <= 1, "DepthCheck: min_valid_share must be in [0, 1]");
    gestalt::detail::require(plane.n.allFinite() && std::abs(plane.n.norm() - 1) < 1e-6 && std::isfinite(plane.d),
                             "DepthCheck: plane normal must be a finite unit vector and d finite");
    gestalt::detail::require(opt.interior_step_px >= 1 && std::isfinite(opt.interior_step_px) && opt.interior_margin_px >= 0 &&
                                 std::isfinite(opt.interior_margin_px) && opt.connect_m > 0 && std::isfinite(opt.connect_m) &&
                                 opt.connect_spacing >= 0 && std::isfinite(opt.connect_spacing) && opt.interior_max_gap >= 0 &&
                                 opt.min_interior_samples >= 0,
                             "DepthCheck: interior_step_px must be >= 1, interior_margin_px, connect_spacing, interior_max_gap and "
                             "min_interior_samples >= 0, connect_m > 0 (all finite)");
    gestalt::detail::require(opt.min_connected_share >= 0 && opt.min_connected_share <= 1, "DepthCheck: min_connected_share must be in [0, 1]");
    gestalt::detail::require(opt.contrast_weight >= 0 && std::isfinite(opt.contrast_weight), "DepthCheck: contrast_weight must be finite and >= 0");
    gestalt::detail::require(opt.min_relative_significance >= 0 && opt.min_relative_significance <= 1,
                             "DepthCheck: min_relative_significance must be in [0, 1]");
  }

  /// Outline samples of a shape: how many were taken, how many had valid depth on both sides,
  /// and how many of those show an object boundary.
  struct Samples {
    std::size_t taken = 0;     ///< samples taken along the outline
    std::size_t valid = 0;     ///< with valid depth on both sides
    std::size_t boundary = 0;  ///< of the valid ones, those showing a boundary
  };

  /// The outline samples of s (input-image pixels).
  Samples samples(const Shape& s) const {
    Samples r;
    detail::for_each_outline_sample(s.outline, opt_.step_px, opt_.offset_px, [&](const Vec2& q, const Vec2& out) {
      ++r.taken;
      Eigen::Vector3d Xi, Xo;
      if (!point(q - opt_.offset_px * out, Xi) || !point(q + opt_.offset_px * out, Xo)) return;
      ++r.valid;
      r.boundary += (Xo.norm() - Xi.norm() >= opt_.depth_jump_m) || (plane_.distance(Xi) - plane_.distance(Xo) >= opt_.height_jump_m);
    });
    return r;
  }

  /// The share of the outline samples of s that show an object boundary, among those with
  /// valid depth on both sides; 0 when there are none.
  double contrast(const Shape& s) const {
    const Samples r = samples(s);
    return r.valid ? double(r.boundary) / double(r.valid) : 0.0;
  }

  /// Interior samples of a shape: how many grid samples were taken inside its outline, how many
  /// had valid depth, and how many of those lie in the largest piece connected in depth.
  struct Interior {
    std::size_t taken = 0;      ///< grid samples inside the outline
    std::size_t valid = 0;      ///< with valid depth
    std::size_t connected = 0;  ///< of the valid ones, those in the largest depth-connected piece
  };

  /// The interior samples of s (input-image pixels), whatever its class; none for a degenerate
  /// or non-finite outline.
  // (~125 lines on purpose: the convex and the even–odd paths share the grid walk and the
  // connectivity pass over the same samples.)
  Interior interior(const Shape& s) const {
    Interior r;
    const std::vector<Vec2>& O = s.outline;
    if (O.size() < 3 || !std::all_of(O.begin(), O.end(), [](const Vec2& q) { return q.allFinite(); })) return r;
    double x0 = O.front().x(), x1 = x0, y0 = O.front().y(), y1 = y0;
    for (const Vec2& q : O) x0 = std::min(x0, q.x()), x1 = std::max(x1, q.x()), y0 = std::min(y0, q.y()), y1 = std::max(y1, q.y());
    const double g = opt_.interior_step_px;
    // Grid cells k·g within the outline's box and the image (so at most (W / g) × (H / g) cells;
    // clamped as doubles first, so no outline, however far out, overflows the conversion).
    const double gw = std::floor((frame_->width() - 1) / g), gh = std::floor((frame_->height() - 1) / g);
    const long c0 = long(std::clamp(std::ceil(x0 / g), 0.0, gw + 1)), c1 = long(std::clamp(std::floor(x1 / g), -1.0, gw));
    const long r0 = long(std::clamp(std::ceil(y0 / g), 0.0, gh + 1)), r1 = long(std::clamp(std::floor(y1 / g), -1.0, gh));
    if (c1 < c0 || r1 < r0) return r;
    const std::size_t GW = std::size_t(c1 - c0 + 1), GH = std::size_t(r1 - r0 + 1);
    // Scratch reused across calls (a poll checks thousands of cuboids).
    std::vector<int>& cell = scratch_.cell;  // index of the sample with depth, −1 outside or without
    std::vector<Eigen::Vector3d>& X = scratch_.X;
    cell.assign(GW * GH, -1);
    X.clear();
    // The margin test without roots: no side nearer than the margin.
    struct Side {
      Vec2 a, d;
      double dd;
    };
    std::vector<Side> sides;
    for (std::size_t k = 0, n = O.size(); k < n; ++k) sides.push_back({O[k], O[(k + 1) % n] - O[k], (O[(k + 1) % n] - O[k]).squaredNorm()});
    const double m2 = opt_.interior_margin_px * opt_.interior_margin_px;
    auto clear_of_sides = [&](const Vec2& q) {
      for (const Side& e : sides) {
        const double t = e.dd > 0 ? std::clamp((q - e.a).dot(e.d) / e.dd, 0.0, 1.0) : 0.0;
        if ((e.a + t * e.d - q).squaredNorm() < m2) return false;
      }
      return true;
    };
    // A convex outline (a cuboid's): a point is at least the margin inside when it is so from
    // every side's line, which cuts each grid row to one span, found without testing cells.
    double turn = 0;
    bool convex = true;
    for (std::size_t k = 0, n = O.size(); k < n && convex; ++k) {
      const double c = detail::cross2(O[(k + 1) % n] - O[k], O[(k + 2) % n] - O[(k + 1) % n]);
      if (c != 0 && turn != 0 && (c > 0) != (turn > 0)) convex = false;
      if (c != 0) turn = c;
    }
    convex = convex && turn != 0;
    auto take = [&](std::size_t j, long i, double y) {  // the sample at cell (i, j), inside by the margin
      ++r.taken;
      Eigen::Vector3d P;
      if (!point(Vec2(double(c0 + i) * g, y), P)) return;
      ++r.valid;
      cell[j * GW + std::size_t(i)] = int(X.size());
      X.push_back(P);
    };
    std::vector<double> xs;  // where a grid row crosses the outline (even-odd spans inside)
    for (std::size_t j = 0; j < GH; ++j) {
      const double y = double(r0 + long(j)) * g;
      if (convex) {
        // Inward unit normal of side a→b: n = ±(−d.y, d.x) / |d| with the turn's sign; inside
        // by m when n·(q − a) ≥ m, linear in q.x on the row.
        double lo = double(c0), hi = double(c1);
        for (std::size_t k = 0, n = O.size(); k < n && lo <= hi; ++k) {
          const Vec2 d = O[(k + 1) % n] - O[k];
          const double len = std::hypot(d.x(), d.y());  // (no overflow)
          if (len == 0) continue;
          const double sgn = turn > 0 ? 1.0 : -1.0;
          const double nx = -sgn * d.y() / len, ny = sgn * d.x() / len;  // unit: no overflow on absurd outlines
          // nx·(x − a.x) + ny·(y − a.y) ≥ m  over x = i·g
          const double rhs = opt_.interior_margin_px - ny * (y - O[k].y());
          if (nx > 0)
            lo = std::max(lo, std::ceil((O[k].x() + rhs / nx) / g));
          else if (nx < 0)
            hi = std::min(hi, std::floor((O[k].x() + rhs / nx) / g));
          else if (rhs > 0)
            hi = lo - 1;  // a horizontal side the row is too near or beyond
        }
        if (!(lo <= hi)) continue;
        for (long i = long(lo) - c0; i <= long(hi) - c0; ++i) take(j, i, y);
        continue;
      }
      xs.clear();
      for (std::size_t k = 0, n = O.size(), l = n - 1; k < n; l = k++)
        if ((O[k].y() > y) != (O[l].y() > y)) xs.push_back(O[k].x() + (y - O[k].y()) * (O[l].x() - O[k].x()) / (O[l].y() - O[k].y()));
      std::sort(xs.begin(), xs.end());
      for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
        // cells strictly inside the span (x0, x1), as the even-odd test counts them
        const double lo = std::max(std::floor(xs[k] / g) + 1, double(c0)), hi = std::min(std::ceil(xs[k + 1] / g) - 1, double(c1));
        if (!(lo <= hi)) continue;  // (NaN from an absurd outline too)
        for (long i = long(lo) - c0; i <= long(hi) - c0; ++i)
          if (clear_of_sides(Vec2(double(c0 + i) * g, y))) take(j, i, y);
      }
    }
    if (X.empty()) return r;
    // Union–find over the samples with depth (by size, path halving).
    std::vector<int>& parent = scratch_.parent;
    std::vector<std::size_t>& size = scratch_.size;
    parent.resize(X.size());
    size.assign(X.size(), 1);
    for (std::size_t a = 0; a < X.size(); ++a) parent[a] = int(a);
    auto find = [&](int a) {
      while (parent[std::size_t(a)] != a) a = parent[std::size_t(a)] = parent[std::size_t(parent[std::size_t(a)])];
      return a;
    };
    const double fx = frame_->intrinsics.fx;
    static const int dir[4][2] = {{1, 0}, {0, 1}, {1, 1}, {-1, 1}};
    static const double dir_len[4] = {1, 1, std::sqrt(2.0), std::sqrt(2.0)};
    for (std::size_t j = 0; j < GH; ++j)
      for (std::size_t i = 0; i < GW; ++i) {
        const int a = cell[j * GW + i];
        if (a < 0) continue;
        for (int di = 0; di < 4; ++di) {
          const int* d = dir[di];
          for (int k = 1; k <= opt_.interior_max_gap + 1; ++k) {  // the next sample with depth this way
            const long ni = long(i) + k * d[0], nj = long(j) + k * d[1];
            if (ni < 0 || ni >= long(GW) || nj >= long(GH)) break;
            const int b = cell[std::size_t(nj) * GW + std::size_t(ni)];
            if (b < 0) continue;
            const double spacing = k * g * dir_len[di] * std::min(X[a].z(), X[b].z()) / fx;
            if ((X[a] - X[b]).norm() < std::max(opt_.connect_m, opt_.connect_spacing * spacing)) {
              int ra = find(a), rb = find(b);
              if (ra != rb) {
                if (size[std::size_t(ra)] < size[std::size_t(rb)]) std::swap(ra, rb);
                parent[std::size_t(rb)] = ra;
                size[std::size_t(ra)] += size[std::size_t(rb)];
              }
            }
            break;
          }
        }
      }
    for (std::size_t a = 0; a < X.size(); ++a) r.connected = std::max(r.connected, size[std::size_t(find(int(a)))]);
    return r;
  }

  /// The share of the interior samples of s with depth that lie in its largest connected
  /// piece; 1 when there are none.
  double connected_share(const Shape& s) const {
    const Interior r = interior(s);
    return r.valid ? double(r.connected) / double(r.valid) : 1.0;
  }

  /// Whether s passes: its contrast reaches min_contrast, or too few of its samples have
  /// valid depth to tell (min_valid_share); and, for a cuboid, its inside is one connected
  /// surface (min_connected_share). A degenerate outline (fewer than three points) does not pass.
  bool accepts(const Shape& s) const { return passes(s, samples(s)); }

  /// The ranking weight of s in [0, 1]: 0 when it does not pass (accepts), else
  /// contrast^contrast_weight, or 1 when too few of its outline samples have valid depth to tell.
  double weight(const Shape& s) const { return weigh(s, samples(s), true); }

  /// The weight s would have without the cuboid's interior test (min_connected_share): an
  /// upper bound of weight(s) from its outline samples alone, far cheaper.
  double weight_bound(const Shape& s) const { return weigh(s, samples(s), false); }

  /// weight(s) for candidate `index` (its shape s in input-image pixels), cached per index:
  /// what AnytimeGrouper::results calls.
  double operator()(std::size_t index, const Shape& s) {
    if (index >= verdict_.size()) verdict_.resize(index + 1, -1.0);
    if (verdict_[index] < 0) {
      const bool bounded = index < bound_.size() && bound_[index] >= 0;
      if (bounded && bound_[index] == 0)
        verdict_[index] = 0.0;  // no bound, no weight
      else
        verdict_[index] = bounded ? weigh(s, bound_samples_[index], true) : weight(s);  // the bound's outline samples are the weight's
    }
    return verdict_[index];
  }

  /// weight_bound(s) for candidate `index`, cached per index: AnytimeGrouper::results ranks by
  /// it first and weighs in full (operator()) only the candidates that come to the top.
  double bound(std::size_t index, const Shape& s) {
    if (index >= bound_.size()) bound_.resize(index + 1, -1.0), bound_samples_.resize(index + 1);
    if (bound_[index] < 0) {
      if (index < verdict_.size() && verdict_[index] >= 0) {
        bound_[index] = verdict_[index];  // weighed in full already: operator() needs no samples
      } else {
        bound_samples_[index] = samples(s);
        bound_[index] = weigh(s, bound_samples_[index], false);
      }
    }
    return bound_[index];
  }

  const DepthCheckOptions& options() const { return opt_; }  ///< the options it was made with
  /// The relative cut for the shapes it weighs (DepthCheckOptions::min_relative_significance).
  double min_relative_significance() const { return opt_.min_relative_significance; }

private:
  double weigh(const Shape& s, const Samples& r, bool inside) const {
    if (!passes(s, r, inside)) return 0;
    if (opt_.contrast_weight <= 0 || r.valid == 0 || double(r.valid) < opt_.min_valid_share * double(r.taken)) return 1;
    return std::pow(double(r.boundary) / double(r.valid), opt_.contrast_weight);
  }

  bool passes(const Shape& s, const Samples& r, bool inside = true) const {
    if (r.taken == 0) return false;
    const bool tells = double(r.valid) >= opt_.min_valid_share * double(r.taken);  // else too little depth to tell
    if (tells && !(r.valid > 0 && double(r.boundary) >= opt_.min_contrast * double(r.valid))) return false;
    if (!inside || s.cls != ShapeClass::cuboid || opt_.min_connected_share <= 0) return true;
    const Interior in = interior(s);
    if (in.taken < std::size_t(opt_.min_interior_samples) || double(in.valid) < opt_.min_valid_share * double(in.taken)) return true;
    return double(in.connected) >= opt_.min_connected_share * double(in.valid);
  }

  bool point(const Vec2& q, Eigen::Vector3d& X) const {
    const double x = std::floor(q.x() + 0.5), y = std::floor(q.y() + 0.5);
    if (!(x >= 0 && y >= 0 && x < frame_->width() && y < frame_->height())) return false;
    const int u = int(x), v = int(y);
    if (!frame_->valid(u, v)) return false;
    X = frame_->point(u, v).cast<double>();
    return true;
  }

  const RgbdFrame* frame_;
  SupportPlane plane_;
  DepthCheckOptions opt_;
  struct Scratch {
    std::vector<int> cell, parent;
    std::vector<std::size_t> size;
    std::vector<Eigen::Vector3d> X;
  };
  mutable Scratch scratch_;             // interior()'s buffers: a DepthCheck is not for concurrent use
  std::vector<double> verdict_;         // by candidate index; −1 not yet weighed
  std::vector<double> bound_;           // likewise for weight_bound
  std::vector<Samples> bound_samples_;  // the outline samples bound() took (where it took them)
};

}  // namespace gestalt::grouping2d
