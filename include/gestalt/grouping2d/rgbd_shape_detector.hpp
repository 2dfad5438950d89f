#pragma once
/// \file rgbd_shape_detector.hpp
/// The facade of the 2D shape pipeline, as Segmenter is of the 3D one: support plane → upright
/// rims → support region → rim depth → depth lines → anytime grouping → depth check → lifting.
/// The example, `gestalt shapes` and `gestalt eval --stage shapes` all run it, so what is
/// measured is what users run.
///
///   gestalt::grouping2d::RgbdShapeDetector det;            // defaults of every step
///   det.params.depth_check.min_contrast = 0.5;             // each step's options are members
///   auto d = det.detect(frame, Budget::milliseconds(200)); // or Budget::steps(n), Budget::polls({...})
///   for (std::size_t k = 0; k < d.shapes().size(); ++k)     // d.lifted()[k]: pose and size, if lifted
///
/// detect() is const and keeps no state between calls: one detector may serve several threads.
#include <chrono>
#include <cstddef>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/core/intrinsics.hpp"
#include "gestalt/grouping2d/depth_check.hpp"
#include "gestalt/grouping2d/depth_lift.hpp"
#include "gestalt/grouping2d/depth_outline.hpp"
#include "gestalt/grouping2d/detect_shapes.hpp"
#include "gestalt/grouping2d/grouper.hpp"
#include "gestalt/grouping2d/lift.hpp"
#include "gestalt/grouping2d/support_plane.hpp"

namespace gestalt::grouping2d {

/// How long the anytime grouping runs and when it is polled: wall-clock budgets (milliseconds of
/// the grouping's own work, edge detection and polls included; one result per budget) or a fixed
/// number of steps (one result, reproducible across machines and runs).
struct Budget {
  std::vector<double> ms;  ///< ascending budgets (milliseconds), when steps is unset
  std::optional<std::size_t> steps;  ///< a fixed number of search-line steps instead of time

  static Budget milliseconds(double ms) { return Budget{{ms}, std::nullopt}; }                 ///< one poll after ms
  static Budget polls(std::vector<double> ms) { return Budget{std::move(ms), std::nullopt}; }  ///< a poll after each of ms (ascending)
  static Budget step_count(std::size_t n) { return Budget{{}, n}; }                            ///< one poll after n steps
};

/// One poll of a detection: the grouping's result (shapes in input-image pixels) and each shape
/// lifted into 3D (nullopt where it could not be lifted, or nothing to lift onto).
struct ShapePoll {
  double budget_ms = 0;  ///< the budget of this poll (0 with a step budget)
  GroupingResult grouping;                         ///< the grouping's result at this poll
  std::vector<std::optional<LiftedShape>> lifted;  ///< per shape of grouping.shapes: its 3D lift
};

/// What RgbdShapeDetector::detect found: the support plane it used, one poll per budget, and the
/// grouper itself (for overlays: draw_grouping; and for candidate_shapes before selection).
struct ShapeDetection {
  std::optional<SupportPlane> plane;  ///< the support plane used (given or estimated), if any
  ///@{
  bool upright = false, support_region = false, depth_check = false, depth_lines = false, rim_depth = false;  ///< which steps ran
  ///@}
  std::vector<ShapePoll> polls;           ///< one per budget, ascending
  std::optional<AnytimeGrouper> grouper;  ///< the grouper as the last poll left it
  double ms = 0;  ///< wall-clock milliseconds of the whole detect() call (plane and lifting included)

  /// The last poll (the largest budget): what a caller stopping at the end gets.
  const ShapePoll& last() const {
    gestalt::detail::require(!polls.empty(), "ShapeDetection: no poll");
    return polls.back();
  }
  const std::vector<Shape>& shapes() const { return last().grouping.shapes; }              ///< the last poll's shapes
  const std::vector<std::optional<LiftedShape>>& lifted() const { return last().lifted; }  ///< the last poll's lifts
};

/// The RGB-D shape pipeline with one Params aggregating the options of every step. Steps that
/// need depth (support region, rim depth, depth lines, depth check, depth-based lifting) run
/// only with a frame; those that need the support plane (upright rims, lifting) only when one
/// is given or estimated.
class RgbdShapeDetector {
public:
  /// The options of every step.
  struct Params {
    GroupingParams grouping;            ///< the anytime grouping (seed, attention, tolerances)
    DepthCheckOptions depth_check;      ///< DepthCheck: outlines must show depth boundaries
    DepthLineOptions depth_lines;       ///< depth_outline, depth_lines, rim_depth
    LiftOptions lift;                   ///< lift_shape
    DepthSupportOptions depth_support;  ///< lift_shapes with a frame: what depth shows under and inside a shape
    double plane_inlier_m = 0.01;       ///< estimate_support_plane and support_region: inlier distance (metres)
    double plane_min_share = 0.1;       ///< estimate_support_plane: share of valid points the plane must hold
    bool upright = true;                ///< cylinder and cone rims must fit the support plane (GroupingParams::upright)
    bool support_region = true;         ///< with depth, shapes must stand where the plane is seen (GroupingParams::support_region)
    bool use_depth_check = true;        ///< with depth, shapes whose outline shows no depth boundary are dropped
    /// With depth, the straight object outlines depth shows are grouped with the colour edges'
    /// lines, and (with upright and depth_lines.rim_depth) rim cylinders take their height from
    /// depth. Off: the colour edges alone.
    bool use_depth_lines = true;
    bool lift_shapes = true;  ///< lift the shapes of every poll (with a plane)
    /// With depth, lift onto the surface depth shows under a shape and place cuboids by their
    /// faces' depth (lift_shapes with a frame); off, or with lift.stacking: onto the plane alone.
    bool depth_lift = true;
  };
  /// Its parameters, checked at each call that uses them.
  Params params;

  RgbdShapeDetector() = default;
  explicit RgbdShapeDetector(const Params& p) : params(p) {}  ///< a detector with parameters p

  /// An RGB-D frame; the support plane is estimated from its depth (estimate_support_plane).
  ShapeDetection detect(const RgbdFrame& frame, const Budget& budget) const {
    validate(budget);  // before the plane search, which reads plane_inlier_m and plane_min_share
    std::optional<SupportPlane> plane = estimate_support_plane(frame, params.plane_inlier_m, params.plane_min_share);
    return run(color_image(frame), &frame, plane, frame.intrinsics, budget);
  }
  /// An RGB-D frame with a known support plane (e.g. from the robot's pose).
  ShapeDetection detect(const RgbdFrame& frame, const SupportPlane& plane, const Budget& budget) const {
    return run(color_image(frame), &frame, checked(plane), frame.intrinsics, budget);
  }
  /// A colour image alone: grouped without any depth step, lifted onto plane when one is given
  /// (camera intrinsics K of the image).
  ShapeDetection detect(const Image<Rgb8>& color, const Budget& budget, const std::optional<SupportPlane>& plane = std::nullopt,
                        const Intrinsics& K = Intrinsics::kinect()) const {
    return run(color, nullptr, plane ? std::optional<SupportPlane>(checked(*plane)) : std::nullopt, K, budget);
  }

private:
  static SupportPlane checked(const SupportPlane& P) {
    gestalt::detail::require(P.n.allFinite() && std::abs(P.n.norm() - 1) < 1e-6 && std::isfinite(P.d),
                             "RgbdShapeDetector: plane normal must be a finite unit vector and d finite");
    return P;
  }

  void validate(const Budget& b) const {
    gestalt::detail::require(params.plane_inlier_m > 0 && std::isfinite(params.plane_inlier_m),
                             "RgbdShapeDetector::Params::plane_inlier_m must be finite and > 0 metres");
    gestalt::detail::require_in(params.plane_min_share, 0, 1, "RgbdShapeDetector::Params::plane_min_share");
    if (b.steps) return;
    gestalt::detail::require(!b.ms.empty(), "RgbdShapeDetector: Budget::ms is empty: a budget needs milliseconds or a step count");
    for (std::size_t k = 0; k < b.ms.size(); ++k)
      gestalt::detail::require(std::isfinite(b.ms[k]) && b.ms[k] >= 0 && (k == 0 || b.ms[k] >= b.ms[k - 1]),
                               "RgbdShapeDetector: Budget::ms must be finite, >= 0 milliseconds and ascending");
    // An early poll may be at 0 ms (what there is before any work); the whole budget may not.
    gestalt::detail::require(b.ms.back() > 0, "RgbdShapeDetector: Budget::ms: the largest budget must be > 0 milliseconds");
  }

  /// Builds the grouper: with depth lines, from the colour edges and the depth outline's lines
  /// (the depth outline of rim depth where that is measured, to compute it once).
  static void make_grouper(std::optional<AnytimeGrouper>& g, const Image<Rgb8>& color, const RgbdFrame* f, const std::optional<SupportPlane>& P,
                           const GroupingParams& gp, bool depth_lines, bool rim, const DepthLineOptions& o) {
    if (!depth_lines) {
      g.emplace(color, gp);
      return;
    }
    if (!rim) {
      g.emplace(color, grouping2d::depth_lines(*f, *P, o), gp);
      return;
    }
    GroupingParams q = gp;
    q.rim_depth = std::make_shared<const GroupingParams::RimDepth>(rim_depth(*f, *P, o));
    std::vector<Line> lines = grouping2d::depth_lines(q.rim_depth->outline, o);
    g.emplace(color, std::move(lines), q);
  }

  ShapeDetection run(const Image<Rgb8>& color, const RgbdFrame* f, std::optional<SupportPlane> plane, const Intrinsics& K,
                     const Budget& budget) const {
    validate(budget);
    const auto t0 = std::chrono::steady_clock::now();
    ShapeDetection d;
    d.plane = plane;
    GroupingParams gp = params.grouping;
    d.upright = plane && params.upright;
    if (d.upright) gp.upright = GroupingParams::Upright{K, plane->n};
    d.support_region = plane && f && params.support_region;
    if (d.support_region) gp.support_region = support_region(*f, *plane, params.plane_inlier_m);
    d.depth_lines = plane && f && params.use_depth_lines;
    // Rim depth already given in the grouping parameters is used as it is.
    d.rim_depth = d.depth_lines && d.upright && (params.depth_lines.rim_depth || gp.rim_depth);
    const bool measure_rim = d.rim_depth && !gp.rim_depth;
    d.depth_check = plane && f && params.use_depth_check;
    const auto make = [&](std::optional<AnytimeGrouper>& g) { make_grouper(g, color, f, plane, gp, d.depth_lines, measure_rim, params.depth_lines); };
    std::vector<GroupingResult> results;
    if (budget.steps) {
      make(d.grouper);
      d.grouper->run_steps(*budget.steps);
      if (d.depth_check)
        results.push_back(d.grouper->results(DepthCheck(*f, *plane, params.depth_check)));
      else
        results.push_back(d.grouper->results());
    } else if (d.depth_check) {
      results = detail::detect_anytime(budget.ms, &d.grouper, DepthCheck(*f, *plane, params.depth_check), make);
    } else {
      results = detail::detect_anytime(
          budget.ms, &d.grouper, [](std::size_t, const Shape&) { return true; }, make);
    }
    d.polls.resize(results.size());
    const bool depth_lift = f && params.depth_lift && !params.lift.stacking;
    for (std::size_t k = 0; k < results.size(); ++k) {
      ShapePoll& p = d.polls[k];
      p.budget_ms = budget.steps ? 0.0 : budget.ms[k];
      p.grouping = std::move(results[k]);
      if (plane && params.lift_shapes)
        p.lifted = depth_lift ? lift_shapes(p.grouping.shapes, *f, *plane, params.lift, params.depth_support)
                              : lift_shapes(p.grouping.shapes, K, *plane, params.lift);
      else
        p.lifted.assign(p.grouping.shapes.size(), std::nullopt);
    }
    d.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return d;
  }
};

}  // namespace gestalt::grouping2d
