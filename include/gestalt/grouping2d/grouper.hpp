#pragma once
/// \file grouper.hpp
/// The anytime perceptual grouping of Zillich (seed chapter 3): lines and arcs grow search lines
/// one pixel at a time into a vote image; where two meet, a junction is created (collinearity,
/// L-, T-, arc and ellipse junctions); each new junction triggers the modules above it — closures,
/// rectangles, flaps, cuboids, convex arc groups, ellipses, extended ellipses, cylinders, cones,
/// spheres. The primitive whose search lines grow next is drawn at random with an exponential
/// distribution over the significance ranking, so significant primitives grow first and far,
/// and the grouping can be stopped at any moment with the best results so far.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <queue>
#include <random>
#include <set>
#include <tuple>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/core/intrinsics.hpp"
#include "gestalt/grouping2d/detail/geometry.hpp"
#include "gestalt/grouping2d/detail/upright.hpp"
#include "gestalt/grouping2d/edge_chains.hpp"
#include "gestalt/grouping2d/ellipse_fit.hpp"
#include "gestalt/grouping2d/segments.hpp"
#include "gestalt/signal/image_filters.hpp"

namespace gestalt::grouping2d {

/// A region of interest in pixels; attention centres on its middle.
struct Roi {
  double x = 0, y = 0, width = 0, height = 0;
  Vec2 centre() const { return {x + width / 2, y + height / 2}; }
};

/// Parameters of the anytime grouping. The one a user is meant to set is the time (or step)
/// budget given to run_for / run_steps; the rest are the geometric tolerances of the modules.
struct GroupingParams {
  CannyParams canny{20, 60, 1.0};  ///< thresholds chosen on mOSD learn (20/60 of 10/40 … 40/100)
  SegmentParams segments{};
  int min_chain_pixels = 10;
  double touch_distance = 2.5;         ///< line ends this close (pixels) are joined at once, without search
  int search_band = 2;                 ///< tangential search lines look this many pixels to either side (normal ones one less)
  int max_width = 1280;                ///< wider images are area-averaged down by an integer factor
  double pixels_per_ms = 10000;        ///< detect_shapes: downsample so edge detection fits the budget (0 = never)
  double rank_share = 0.1;             ///< mean of the exponential rank draw, as a share of the primitives
  std::uint64_t seed = 1;              ///< random draws are reproducible per seed
  double collinear_angle = 0.26;       ///< radians; max deviation from opposite directions
  double collinear_offset = 3;         ///< pixels of lateral offset allowed, plus 10 % of the gap
  double l_min_angle = 0.35;           ///< radians; lines closer to parallel make no L-junction
  double max_gap_share = 1.0;          ///< junction gaps beyond this share of the line length (+5 px) are not junctions
  double min_relative_significance = 0.3;  ///< shapes below this share of the best one's ranking score are not reported (chosen on mOSD learn with area_weight 1 and max_shape_containment 0.8; 0.5 with neither)
  /// Shapes rank by significance × agreeing^agreement_weight, where agreeing counts the
  /// hypotheses (itself included) of the same class with centroid within 15 % of √area and area
  /// within 30 %: a shape that many groupings arrive at outranks a lone one. Off by default (0):
  /// 0.25 (with min_relative_significance 0.4) raised detection and precision on mOSD learn but
  /// lost a third of the detections on the synthetic scenes, where texture piles up agreeing
  /// false hypotheses (docs/grouping2d.md).
  double agreement_weight = 0;
  /// ...with significance first weighed by size: (significance × (outline area / image area)^area_weight)^(1 / (1 + area_weight)).
  /// Significance grows with the length of a shape's lines; an object's outline encloses far
  /// more area than the print, labels and reflections on it, which close just as well. The root
  /// keeps the score a length, so that min_relative_significance and attention act on it as on
  /// significance. On mOSD learn at 200 ms, weight 1 (with min_relative_significance 0.45)
  /// raised precision from 66 to 85 % at about the same detection (docs/grouping2d.md).
  /// 0 ranks by significance alone.
  double area_weight = 1.0;
  double max_shape_overlap = 0.3;      ///< a shape overlapping a more significant one by more IoU is masked
  /// A shape lying more than this share of its area inside a more significant one is masked:
  /// it is a part of that object, or print on it (1 = off; IoU alone misses a small label on a
  /// large box).
  double max_shape_containment = 0.8;
  /// A shape sharing an element (line, ellipse) with a more significant one is masked, unless
  /// their outlines overlap by at most this share of the smaller outline's area: then the shared
  /// line is the common border of two neighbouring objects, on either side of it (1 = shared
  /// elements never mask by themselves; 0 = any shared element masks).
  double shared_border_overlap = 0.1;
  double min_sphere_share = 0.02;      ///< spheres need a semi-minor axis of at least this share of the width
  double parallel_angle = 0.26;        ///< radians; "parallel" for rectangles, cylinders, cuboid arms
  int max_closure_lines = 14;
  double min_closure_area = 80;        ///< pixels²
  double min_closure_coverage = 0.6;   ///< share of a closure's contour explained by lines (not gaps)
  double corner_tolerance = 0.2;       ///< share of the shorter side for shared edges
  bool silhouette_cuboids = true;      ///< a hexagonal closure with three pairs of parallel opposite sides is a cuboid
  bool two_face_cuboids = true;        ///< report a flap as a cuboid with two visible faces...
  double two_face_weight = 0.5;        ///< ...at this share of its significance (three-face cuboids win)
  double third_face_tolerance = 0.3;   ///< share of the longer free flap edge for the predicted far corner of a cuboid
  double arc_junction_angle = 0.8;     ///< radians; max tangent deviation at an arc junction
  double min_ellipse_support = 0.45;   ///< share of the circumference with edge pixels
  double min_ellipse_axis = 5;         ///< pixels (semi-minor)
  double min_rim_support = 0;          ///< cylinders: share of the far rim's visible half with edge pixels (0 = no check; on mOSD learn a check lost more cylinders than false ones)
  bool rim_cylinders = true;           ///< cylinders from an ellipse and the edge support of its moved rim and sides (no side lines needed)
  double min_rim_edge_support = 0.5;   ///< share of the moved near rim, and of each side, with edge pixels
  double min_rim_contrast = 0.2;       ///< ...and by how much more than the same curves moved 3 px aside
  /// With upright known: predict a rim cylinder's bottom rim and sides in perspective from the
  /// top rim's circle on planes of the support plane's normal, rather than as the top rim moved
  /// down the image (which misses tall cylinders, whose bottom rim is wider in the image).
  bool perspective_rim = true;
  /// How many of the two sides of a rim cylinder must pass that test (the moved near rim always
  /// must): 1, because a handle, a label's edge or a neighbouring object often hides one side (on
  /// mOSD learn at 1000 ms, 2 found 47.4 % of the cylindric objects and 1 found 65.8 %).
  int min_rim_sides = 1;
  double cut_corner_share = 0.25;      ///< closure sides shorter than this share of a mean side are cut corners
  double min_run_turn = 2.6;           ///< radians a convex chain run must turn to be fitted with an ellipse
  double vertex_line_angle = 0.45;     ///< radians; lines at ellipse vertices vs the minor axis
  double sphere_min_axis_ratio = 0.8;
  double sphere_min_support = 0.6;
  std::optional<Roi> attention;        ///< Gaussian attention, sigma = attention_sigma_share × width
  double attention_sigma_share = 0.25;
  /// The camera and the support plane's normal, when known (from the camera pose, or estimated
  /// from the depth image): the intrinsics of the input image and the plane's "up" in camera
  /// coordinates. Cylinders and cones stand upright on the plane, so their rim is a horizontal
  /// circle, imaged as an ellipse whose minor-to-major axis ratio is about |cos| of the angle
  /// between the view ray through its centre and the normal. A rim whose ratio is off by more
  /// than upright_tolerance of that value makes no cylinder or cone.
  struct Upright {
    Intrinsics K;
    Eigen::Vector3d up{0, -1, 0};
  };
  std::optional<Upright> upright;
  double upright_tolerance = 0.3;      ///< relative; chosen on mOSD learn (0.2 … 0.5 tried)
  /// Depth of the same view, when known (rim_depth in lift.hpp fills it from an RGB-D frame).
  /// With upright set, rim cylinders take their height from depth: the rim's height above the
  /// support plane is the median over its near half of the highest depth within 2 px, which
  /// fixes the rim circle's scale and so where the cylinder stands on the plane.
  /// - Where the colour edges show the sides and bottom rim (cylinder_from_rim), depth only
  ///   sets the height.
  /// - Where they do not (a white mug on a white table, a bowl whose sides curve in), the
  ///   cylinder is made from depth alone when the rim's height is at least min_height_m, varies
  ///   by at most max_spread_m (interquartile) along the rim, and min_rim_sides of its sides have
  ///   the depth outline within max_side_inset of the width inside them along at least
  ///   min_side_support of their length. Figures on mOSD: docs/grouping2d.md.
  struct RimDepth {
    Image<float> height;            ///< per input pixel: metres above the support plane, NaN where no depth
    double camera_height = 0;       ///< metres of the camera above the support plane (SupportPlane::d)
    Image<std::uint8_t> outline;    ///< the object outlines depth shows (depth_outline), input pixels
    double min_height_m = 0.02;
    double max_spread_m = 0.02;
    double min_side_support = 0.5;
    double max_side_inset = 0.25;   ///< share of the width a side's outline may lie inside the side (a bowl's sides curve in)
  };
  std::shared_ptr<const RimDepth> rim_depth;  ///< e.g. std::make_shared<const RimDepth>(rim_depth(frame, plane)); shared, not copied with the parameters
  /// Where the support surface is seen, in input-image pixels (their convex hull counts): from
  /// the plane's inliers in a depth image (support_region in lift.hpp) or a known workspace
  /// projected into the image. When set, shapes must stand on it: a shape whose bottom outline
  /// point (largest image row) lies more than support_margin pixels outside the region is not
  /// reported, e.g. furniture behind the table. Empty: no check.
  std::vector<Vec2> support_region;
  double support_margin = 8;           ///< pixels; covers the sampling of a region from depth
};

/// A junction between two primitives. For line junctions a/b are line indices and ea/eb their
/// ends (0 or 1); for arc junctions arc indices; for ellipse junctions a is the ellipse, ea the
/// vertex, b the line and eb its end at the vertex. turn is the turning sign (+1/−1) of going
/// along a out of end ea and into b at end eb (0 for collinearities).
struct Junction {
  enum class Kind { collinearity, l_junction, t_junction, arc_junction, ellipse_junction };
  Kind kind = Kind::l_junction;
  int a = -1, ea = 0, b = -1, eb = 0;
  Vec2 point{0, 0};
  double gap = 0;  ///< pixels between the primitive ends and the junction point
  int turn = 0;
  int side = 0;    ///< ellipse junctions: side of the major axis the line leaves to (+1/−1)
};

/// A convex closed contour of lines joined by L-junctions and collinearities.
struct Closure {
  std::vector<int> lines, entry, junctions;  ///< in order; entry = the end each line is entered at
  std::vector<Vec2> polygon;                 ///< corner points (convex)
  double significance = 0;
};

/// A closure with four L-junction corners and at least one pair of parallel opposite sides.
struct Rectangle {
  int closure = -1;
  std::array<Vec2, 4> corners;
  std::vector<int> lines;
  double significance = 0;
};

/// Two rectangles sharing an edge: side s0 of r0 is side s1 of r1.
struct Flap {
  int r0 = -1, r1 = -1, s0 = 0, s1 = 0;
  double significance = 0;
};

/// The classes of the shapes returned as results.
enum class ShapeClass { cuboid, cylinder, cone, sphere };

inline const char* to_string(ShapeClass c) {
  switch (c) {
    case ShapeClass::cuboid: return "cuboid";
    case ShapeClass::cylinder: return "cylinder";
    case ShapeClass::cone: return "cone";
    case ShapeClass::sphere: return "sphere";
  }
  return "?";
}

/// A detected basic shape. outline is its convex 2D outline (pixels); corners are
/// class-specific: cuboid — the outline hexagon; cylinder — ellipse vertices V0, V1 then the far
/// ends of their side lines; cone — V0, V1, apex; sphere — none. elements are the primitives it
/// uses (lines ≥ 0, ellipses as −1 − index) for masking.
struct Shape {
  ShapeClass cls = ShapeClass::cuboid;
  std::vector<Vec2> outline;
  std::vector<Vec2> corners;
  Ellipse ellipse;  ///< cylinder, cone and sphere
  int faces = 0;    ///< cuboid: visible faces found (3, or 2 for a flap whose third face is hidden)
  double significance = 0;  ///< in results(): the ranking score (weighed by size, with agreement and attention)
  /// Hypotheses of the same class at about the same place and size, itself included. Counted
  /// only when GroupingParams::agreement_weight > 0 (otherwise 1: the count costs steps).
  int agreeing = 1;
  std::vector<int> elements;
};

namespace detail {
/// Whether a weighing accept has a cheaper upper bound of its weight, bound(index, shape).
template <class A, class = void>
struct has_weight_bound : std::false_type {};
template <class A>
struct has_weight_bound<A, std::void_t<decltype(std::declval<std::remove_reference_t<A>&>().bound(std::size_t(0), std::declval<const Shape&>()))>>
    : std::true_type {};
/// Whether a weighing accept sets its own relative cut, min_relative_significance().
template <class A, class = void>
struct has_relative_cut : std::false_type {};
template <class A>
struct has_relative_cut<A, std::void_t<decltype(std::declval<std::remove_reference_t<A>&>().min_relative_significance())>> : std::true_type {};
}  // namespace detail

/// A snapshot of the grouping: shapes ranked by (size- and attention-weighted) significance,
/// masked so that no two share a primitive and none lies inside another; the closures and
/// rectangles ranked by significance and masked likewise; counts of everything.
struct GroupingResult {
  std::vector<Shape> shapes;
  std::vector<Closure> closures;
  std::vector<Rectangle> rectangles;
  std::size_t lines = 0, arcs = 0, ellipses = 0, junctions = 0, steps = 0;
  bool exhausted = false;  ///< every search line has grown to the image border
  double scale = 1;        ///< coordinates are in the input image; processing ran at 1/scale
  /// The poll reached its deadline before checking every shape that could be reported: the
  /// shapes are those it had settled by then (AnytimeGrouper::results with a deadline).
  bool poll_cut = false;
  /// Of the shapes, how many (the last ones) were carried over from an earlier poll because
  /// this one was cut (AnytimeGrouper::carry_over; detect_shapes_anytime does so).
  std::size_t carried = 0;
};

/// Incremental, anytime grouping of one grey image (values in [0, 255]).
class AnytimeGrouper {
public:
  /// A search line: a ray from a primitive's end (tangential) or vertex (normal), grown one pixel
  /// at a time. owner_kind: 0 line, 1 arc, 2 ellipse.
  struct SearchLine {
    int owner = -1;
    std::uint8_t owner_kind = 0, end = 0, normal = 0;
    Vec2 origin{0, 0}, dir{1, 0};
    int length = 0;
    Eigen::Vector2i last{-1, -1};
    bool done = false;
  };

  /// Edges, chains, lines and arcs of the image, ready to run. Throws InvalidArgument on bad
  /// parameters. An image without structure gives a grouper with nothing to do.
  using Clock = std::chrono::steady_clock;

  explicit AnytimeGrouper(const Image<float>& grey, const GroupingParams& p = {}, Clock::time_point deadline = Clock::time_point::max())
      : params(p), deadline_(deadline) {
    validate();
    require_rim_depth_size(grey.width(), grey.height());
    Image<float> small;
    const Image<float>* src = scaled(grey, small);
    W_ = src->width();
    H_ = src->height();
    if (past_deadline()) edges_.resize(W_, H_, 0);
    else canny(*src, edges_, p.canny);
    from_edges();
  }

  /// As above on a colour image: edges from the strongest channel gradient (canny_color), which
  /// keeps edges between colours of similar brightness.
  explicit AnytimeGrouper(const Image<Rgb8>& color, const GroupingParams& p = {}, Clock::time_point deadline = Clock::time_point::max())
      : AnytimeGrouper(color, std::vector<Line>{}, p, deadline) {}

  /// As above, with more lines of the same image (input-image pixels) added to those of the
  /// colour edges, e.g. the straight object outlines depth shows (depth_lines in lift.hpp). They
  /// take part in junctions, closures and everything above like the others; the edge pixels
  /// that support ellipses and rims stay the colour edges.
  AnytimeGrouper(const Image<Rgb8>& color, std::vector<Line> extra_lines, const GroupingParams& p = {},
                 Clock::time_point deadline = Clock::time_point::max())
      : params(p), deadline_(deadline) {
    validate();
    require_rim_depth_size(color.width(), color.height());
    require_near(extra_lines, color.width(), color.height(), "AnytimeGrouper: extra line end points must be finite and within four image sizes of the image");
    Image<Rgb8> small;
    const Image<Rgb8>* src = scaled(color, small);
    W_ = src->width();
    H_ = src->height();
    for (auto& l : extra_lines) {
      l.p[0] /= scale_, l.p[1] /= scale_;
      l.significance /= scale_;
      l.chain = -1;
    }
    extra_lines_ = std::move(extra_lines);
    if (past_deadline()) edges_.resize(W_, H_, 0);
    else canny_color(*src, edges_, p.canny);
    from_edges();
  }

  /// Groups given lines (e.g. patch contours projected into a width × height image): the same
  /// search lines, junctions and closures, without edge detection. End points must be finite
  /// and within four image sizes of the image (else Error).
  AnytimeGrouper(std::vector<Line> lines, int width, int height, const GroupingParams& p = {}) : params(p) {
    validate();
    gestalt::detail::require(width > 0 && height > 0, "AnytimeGrouper: image width and height must be > 0");
    W_ = width;
    H_ = height;
    require_near(lines, width, height, "AnytimeGrouper: line end points must be finite and within four image sizes of the image");
    lines_ = std::move(lines);
    init();
  }

  GroupingParams params;

  /// Grows up to n search-line steps; returns how many were done (fewer once exhausted).
  std::size_t run_steps(std::size_t n) {
    std::size_t k = 0;
    while (k < n && step()) ++k;
    return k;
  }

  /// Grows search lines for ms milliseconds of wall-clock time (or until exhausted).
  std::size_t run_for(double ms) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto limit = std::chrono::duration<double, std::milli>(std::max(0.0, ms));
    std::size_t k = 0;
    for (;;) {
      for (int i = 0; i < 64; ++i) {
        if (!step()) return k;
        ++k;
      }
      if (std::chrono::steady_clock::now() - t0 >= limit) return k;
    }
  }

  bool exhausted() const { return active_.empty(); }
  std::size_t steps() const { return steps_; }

  /// The best results so far, ranked and masked (see GroupingResult).
  GroupingResult results() const {
    return results([](std::size_t, const Shape&) { return true; });
  }

  /// The same, with a check of each shape before it is kept: accept(index, shape) gets the
  /// candidate's index in candidate_shapes() and the shape in input-image pixels, and a shape it
  /// rejects is not reported and masks nothing; min_relative_significance is then relative to
  /// the best accepted shape.
  /// - When accept returns bool, it is called in ranking order, only for shapes not already
  ///   masked.
  /// - When it returns a number, that is a weight in [0, 1] on the shape's ranking score, so it
  ///   can re-rank as well as reject (0). It is then called in the order of the unweighted
  ///   score, until that falls below min_relative_significance of the best weighted score (no
  ///   later shape could reach it), and not for shapes a shape already kept masks (they are
  ///   masked whatever their weight). The result is that of weighing every candidate first. A
  ///   weight outside [0, 1] (or NaN) throws Error.
  ///   - An accept with a member bound(index, shape), a cheaper upper bound of its weight, is
  ///     ranked by that first and called in full only for candidates that come to the top.
  ///   - An accept with a member min_relative_significance() sets the relative cut for the
  ///     shapes it weighs, in place of params.min_relative_significance: a check that tells
  ///     objects from their parts and print lets weaker shapes through. DepthCheck has both.
  /// DepthCheck (lift.hpp) returns a weight: the share of a shape's outline that shows a depth
  /// boundary.
  template <class Accept>
  GroupingResult results(Accept&& accept) const {
    return results(std::forward<Accept>(accept), Clock::time_point::max());
  }

  /// A poll that was cut (GroupingResult::poll_cut) reports only the shapes it settled, and
  /// can report fewer than an earlier poll did: on mOSD frames of many boxes side by side a cut
  /// poll could come back empty after one that had found them. carry_over appends to cut the
  /// shapes of the earlier result that none of its shapes (nor an earlier carried one) masks,
  /// by the rules results() masks by (a shared element, overlap, containment), after the settled
  /// ones and in their earlier order, and counts them in GroupingResult::carried. They were reported then and are the
  /// best known for what the cut poll did not settle; anytime, a later poll is never worse off
  /// than an earlier one for being cut. Nothing is carried into a poll that was not cut.
  void carry_over(GroupingResult& cut, const GroupingResult& earlier) const {
    if (!cut.poll_cut) return;
    const std::size_t settled = cut.shapes.size();
    for (const Shape& s : earlier.shapes) {
      const bool masked = std::any_of(cut.shapes.begin(), cut.shapes.end(), [&](const Shape& k) { return masks(k, s); });
      if (masked) continue;
      cut.shapes.push_back(s);
    }
    cut.carried = cut.shapes.size() - settled;
  }

  /// The same, calling accept only until deadline: then the shapes settled so far are reported
  /// (weighed in full, ranked and masked like the others), the rest are not, and
  /// GroupingResult::poll_cut is set. detect_shapes_anytime polls so, within each budget.
  template <class Accept>
  GroupingResult results(Accept&& accept, Clock::time_point deadline) const {
    GroupingResult r;
    r.scale = scale_;
    r.lines = lines_.size();
    r.arcs = arcs_.size();
    r.ellipses = ellipses_.size();
    r.junctions = junctions_.size();
    r.steps = steps_;
    r.exhausted = exhausted();
    // Shapes: those standing on the support region (if given), ranked by attention-weighted
    // significance, then masked.
    const std::vector<Vec2> region = params.support_region.empty() ? std::vector<Vec2>{} : detail::convex_hull(params.support_region);
    std::vector<std::pair<double, int>> order;
    std::vector<double> area(shapes_.size(), 0.0);  // outline areas (processing pixels)
    for (int i = 0; i < int(shapes_.size()); ++i) {
      const double score = ranking_score(std::size_t(i), region);
      if (score < 0) continue;
      area[std::size_t(i)] = std::abs(detail::polygon_area(shapes_[std::size_t(i)].outline));
      order.emplace_back(-score, i);
    }
    std::sort(order.begin(), order.end());
    // The shape in input-image pixels, as accept and the result see it.
    auto in_input = [&](const Shape& s, double score) {
      Shape out = s;
      out.significance = score;
      to_input(out.outline);
      to_input(out.corners);
      if (scale_ != 1) {
        out.ellipse.centre = to_input(out.ellipse.centre);
        out.ellipse.a *= scale_;
        out.ellipse.b *= scale_;
      }
      return out;
    };
    constexpr bool weighs = !std::is_same_v<std::decay_t<decltype(accept(std::size_t(0), std::declval<const Shape&>()))>, bool>;
    std::map<int, std::vector<int>> used;  // element -> kept shapes (indices into kept) using it
    std::vector<int> kept;                 // indices into shapes_
    double top = -1;  // the best accepted shape's score
    // Whether a kept (more significant) shape masks candidate i.
    auto masked_by_kept = [&](int i) {
      const Shape& s = shapes_[std::size_t(i)];
      // A shared element masks, unless the two shapes lie on either side of it (a common
      // border of neighbouring objects: their outlines overlap by at most
      // shared_border_overlap of the smaller one).
      if (std::any_of(s.elements.begin(), s.elements.end(), [&](int e) {
            const auto it = used.find(e);
            if (it == used.end()) return false;
            for (int k : it->second) {
              if (params.shared_border_overlap <= 0) return true;
              const int o = kept[std::size_t(k)];
              const double inter = detail::convex_intersection_area(shapes_[std::size_t(o)].outline, s.outline);
              if (inter > params.shared_border_overlap * std::min(area[std::size_t(o)], area[std::size_t(i)])) return true;
            }
            return false;
          }))
        return true;
      // One hypothesis per object: a shape overlapping a more significant one is masked too.
      if (std::any_of(kept.begin(), kept.end(), [&](int k) { return detail::convex_iou(shapes_[std::size_t(k)].outline, s.outline) > params.max_shape_overlap; }))
        return true;
      // ...and so is one lying inside a more significant one (a part of it, or print on it).
      return params.max_shape_containment < 1 && std::any_of(kept.begin(), kept.end(), [&](int k) {
               return detail::convex_intersection_area(shapes_[std::size_t(k)].outline, s.outline) > params.max_shape_containment * area[std::size_t(i)];
             });
    };
    auto keep = [&](int i, Shape&& out, double score) {
      if (top < 0) top = score;
      for (int e : shapes_[std::size_t(i)].elements) used[e].push_back(int(kept.size()));
      kept.push_back(i);
      r.shapes.push_back(std::move(out));
    };
    if constexpr (weighs) {
      // Best first by weighted score, weighing lazily: a weight is at most 1, so no candidate
      // weighs in above its own score. Candidates are weighed in score order and held by
      // weighted score; the best held one is final (kept or masked) once the next candidate's
      // score is below it. A candidate a kept shape already masks is masked whatever its weight
      // and is not weighed: of the many hypotheses of one object, only those scoring near its
      // best are. An accept with a cheaper upper bound of its weight (accept.bound(index, shape),
      // as DepthCheck has) is held by the bound first and weighed in full only when it comes to
      // the top. The result is that of weighing every candidate, then ranking and masking.
      constexpr bool bounded = detail::has_weight_bound<Accept>::value;
      double cut = params.min_relative_significance;
      if constexpr (detail::has_relative_cut<Accept>::value) {
        cut = double(accept.min_relative_significance());
        gestalt::detail::require(cut >= 0 && cut <= 1, "AnytimeGrouper::results: accept.min_relative_significance() must be in [0, 1]");
      }
      std::priority_queue<std::tuple<double, int, int, double>> held;  // (weighted score, −rank, index, bound; −1: weighed in full)
      double best = 0;                                                // the best weighted score in full so far
      bool done = false;
      auto weigh = [&](auto&& f, int i, double score) {
        const Shape in = in_input(shapes_[std::size_t(i)], score);
        const double w = double(f(std::size_t(i), static_cast<const Shape&>(in)));
        gestalt::detail::require(w >= 0 && w <= 1, "AnytimeGrouper::results: a weighing accept must return a weight in [0, 1]");
        return w;
      };
      auto late = [&] {  // past the deadline: weigh nothing more
        if (!r.poll_cut && deadline != Clock::time_point::max() && Clock::now() >= deadline) r.poll_cut = true;
        return r.poll_cut;
      };
      auto settle = [&](double bound) {  // finalise the held candidates scoring at least bound
        while (!done && !held.empty() && std::get<0>(held.top()) >= bound) {
          const auto [ws, neg_rank, i, bound_w] = held.top();
          const bool full = bound_w < 0;
          held.pop();
          if (top >= 0 && ws < cut * top) {
            done = true;  // all later ones score less
            break;
          }
          if (masked_by_kept(i)) continue;
          if (!full && late()) {  // not weighed in full in time: not reported, and nothing
            done = true;          // below it either (the order would not be the true one)
            break;
          }
          if (!full) {  // its bound came to the top: weigh it in full, and hold it again
            const double score = -order[std::size_t(-neg_rank)].first;
            const double w = weigh(accept, i, score);
            gestalt::detail::require(w <= bound_w * (1 + 1e-12), "AnytimeGrouper::results: accept.bound must not be below the weight");
            if (w > 0) held.emplace(score * w, neg_rank, i, -1.0), best = std::max(best, score * w);
            continue;
          }
          keep(i, in_input(shapes_[std::size_t(i)], ws), ws);
        }
      };
      int next = 0;  // the first candidate not yet taken up
      for (; next < int(order.size()) && !done; ++next) {
        const int k = next;
        const auto [neg, i] = order[std::size_t(k)];
        settle(-neg);
        if (done || -neg < cut * best) break;  // no later shape reaches the cut
        if (masked_by_kept(i)) continue;
        if (late()) break;
        if constexpr (bounded) {
          const double b = weigh([&](std::size_t j, const Shape& sh) { return accept.bound(j, sh); }, i, -neg);
          if (b > 0) held.emplace(-neg * b, -k, i, b);
        } else {
          const double w = weigh(accept, i, -neg);
          if (w > 0) held.emplace(-neg * w, -k, i, -1.0), best = std::max(best, -neg * w);
        }
      }
      // Past the deadline, only the held candidates scoring above every unweighed one are
      // final: those the next candidate's score bounds.
      const double rest = r.poll_cut && next < int(order.size()) ? -order[std::size_t(next)].first : -std::numeric_limits<double>::infinity();
      settle(rest);
    } else {
      for (const auto& [neg, i] : order) {
        if (top >= 0 && -neg < params.min_relative_significance * top) break;
        if (masked_by_kept(i)) continue;
        if (deadline != Clock::time_point::max() && Clock::now() >= deadline) {
          r.poll_cut = true;
          break;
        }
        Shape out = in_input(shapes_[std::size_t(i)], -neg);
        if (!accept(std::size_t(i), static_cast<const Shape&>(out))) continue;
        keep(i, std::move(out), -neg);
      }
    }
    auto masked = [&](auto& src, auto lines_of, auto& dst) {
      std::vector<std::pair<double, int>> ord;
      for (int i = 0; i < int(src.size()); ++i) ord.emplace_back(-src[std::size_t(i)].significance, i);
      std::sort(ord.begin(), ord.end());
      std::set<int> taken;
      for (const auto& [neg, i] : ord) {
        const auto& c = src[std::size_t(i)];
        const std::vector<int>& ls = lines_of(c);
        if (std::any_of(ls.begin(), ls.end(), [&](int l) { return taken.count(root(l)) > 0; })) continue;
        for (int l : ls) taken.insert(root(l));
        dst.push_back(c);
      }
    };
    masked(closures_, [](const Closure& c) -> const std::vector<int>& { return c.lines; }, r.closures);
    masked(rects_, [](const Rectangle& c) -> const std::vector<int>& { return c.lines; }, r.rectangles);
    for (auto& c : r.closures) to_input(c.polygon);
    for (auto& c : r.rectangles)
      for (auto& q : c.corners) q = to_input(q);
    return r;
  }

  // Everything found so far (processing-resolution pixels), for overlays and tests.
  const Image<std::uint8_t>& edges() const { return edges_; }
  const std::vector<EdgeChain>& chains() const { return chains_; }
  const std::vector<Line>& lines() const { return lines_; }
  const std::vector<Arc>& arcs() const { return arcs_; }
  const std::vector<Ellipse>& ellipses() const { return ellipses_; }
  const std::vector<Junction>& junctions() const { return junctions_; }
  const std::vector<Closure>& closures() const { return closures_; }
  const std::vector<Rectangle>& rectangles() const { return rects_; }
  const std::vector<Flap>& flaps() const { return flaps_; }
  /// Every shape hypothesis found so far, unranked and unmasked (processing resolution).
  const std::vector<Shape>& candidate_shapes() const { return shapes_; }
  /// The score results() ranks candidate i by before any check weighs it (its significance
  /// weighed by size, agreement and attention); −1 when it does not stand on the support region.
  double ranking_score(std::size_t i) const {
    gestalt::detail::require(i < shapes_.size(), "AnytimeGrouper::ranking_score: no such candidate");
    return ranking_score(i, params.support_region.empty() ? std::vector<Vec2>{} : detail::convex_hull(params.support_region));
  }
  const std::vector<SearchLine>& search_lines() const { return sls_; }
  double scale() const { return scale_; }
  int width() const { return W_; }
  int height() const { return H_; }

private:
  /// Whether kept shape k masks shape s by the rules of results(): a shared element (unless the
  /// two lie on either side of it, overlapping by at most shared_border_overlap of the smaller),
  /// an IoU above max_shape_overlap, or s lying inside k (max_shape_containment). Areas are
  /// compared as ratios, so input-image and processing coordinates give the same answer.
  bool masks(const Shape& k, const Shape& s) const {
    if (k.outline.size() < 3 || s.outline.size() < 3) return false;
    const double ak = std::abs(detail::polygon_area(k.outline)), as = std::abs(detail::polygon_area(s.outline));
    for (int e : s.elements)
      if (std::find(k.elements.begin(), k.elements.end(), e) != k.elements.end()) {
        if (params.shared_border_overlap <= 0) return true;
        if (detail::convex_intersection_area(k.outline, s.outline) > params.shared_border_overlap * std::min(ak, as)) return true;
        break;
      }
    if (detail::convex_iou(k.outline, s.outline) > params.max_shape_overlap) return true;
    return params.max_shape_containment < 1 && detail::convex_intersection_area(k.outline, s.outline) > params.max_shape_containment * as;
  }

  /// Given lines are drawn pixel by pixel, so one far outside the image would take for ever:
  /// their end points must be finite and within four image sizes (+16 px) of the image. Lines
  /// without a significance get their length.
  static void require_near(std::vector<Line>& lines, int width, int height, const char* what) {
    const double reach = 4.0 * double(std::max(width, height)) + 16;
    for (auto& l : lines) {
      gestalt::detail::require(l.p[0].allFinite() && l.p[1].allFinite() && l.p[0].cwiseAbs().maxCoeff() <= reach && l.p[1].cwiseAbs().maxCoeff() <= reach, what);
      if (l.significance <= 0) l.significance = l.length();
    }
  }

  struct Searchable {
    std::uint8_t kind;  // 0 line, 1 arc, 2 ellipse
    int index;
    double sig;
    std::vector<int> sls;
  };
  struct Vote {
    std::int32_t id;  // >= 0 search line; < 0 body of line (-1 - id)
    std::int32_t next;
  };

  void require_rim_depth_size(int width, int height) const {
    if (params.rim_depth)
      gestalt::detail::require(params.rim_depth->height.width() == width && params.rim_depth->height.height() == height,
                               "GroupingParams::rim_depth: height image must have the input image's size");
  }

  void validate() const {
    const auto& p = params;
    gestalt::detail::require(p.rank_share > 0 && std::isfinite(p.rank_share), "GroupingParams::rank_share must be > 0");
    gestalt::detail::require(p.max_width == 0 || p.max_width >= 16, "GroupingParams::max_width must be 0 (no limit) or >= 16");
    gestalt::detail::require(p.max_closure_lines >= 3, "GroupingParams::max_closure_lines must be >= 3");
    gestalt::detail::require(p.min_rim_sides >= 0 && p.min_rim_sides <= 2, "GroupingParams::min_rim_sides must be 0, 1 or 2");
    gestalt::detail::require(p.agreement_weight >= 0 && std::isfinite(p.agreement_weight), "GroupingParams::agreement_weight must be >= 0");
    gestalt::detail::require(p.area_weight >= 0 && std::isfinite(p.area_weight), "GroupingParams::area_weight must be >= 0");
    gestalt::detail::require(p.min_relative_significance >= 0 && p.min_relative_significance <= 1, "GroupingParams::min_relative_significance must be in [0, 1]");
    gestalt::detail::require(p.shared_border_overlap >= 0 && p.shared_border_overlap <= 1, "GroupingParams::shared_border_overlap must be in [0, 1]");
    gestalt::detail::require(p.max_shape_containment >= 0 && p.max_shape_containment <= 1, "GroupingParams::max_shape_containment must be in [0, 1]");
    gestalt::detail::require(p.attention_sigma_share > 0, "GroupingParams::attention_sigma_share must be > 0");
    if (p.attention)
      gestalt::detail::require(std::isfinite(p.attention->x) && std::isfinite(p.attention->y) && p.attention->width >= 0 && p.attention->height >= 0,
                      "GroupingParams::attention: ROI must be finite with width, height >= 0");
    if (p.rim_depth) {
      const auto& D = *p.rim_depth;
      gestalt::detail::require(std::isfinite(D.camera_height) && D.camera_height > 0, "GroupingParams::rim_depth: camera_height must be > 0 metres");
      gestalt::detail::require(D.height.width() == D.outline.width() && D.height.height() == D.outline.height(),
                               "GroupingParams::rim_depth: height and outline images must have the same size");
      gestalt::detail::require(std::isfinite(D.min_height_m) && D.min_height_m > 0 && std::isfinite(D.max_spread_m) && D.max_spread_m >= 0 &&
                                   D.min_side_support >= 0 && D.min_side_support <= 1 && D.max_side_inset >= 0 && D.max_side_inset <= 1,
                               "GroupingParams::rim_depth: need min_height_m > 0, max_spread_m >= 0, min_side_support and max_side_inset in [0, 1]");
    }
    if (p.upright) {
      p.upright->K.validate();
      gestalt::detail::require(p.upright->up.allFinite() && p.upright->up.norm() > 0, "GroupingParams::upright: up must be a non-zero finite vector");
      gestalt::detail::require(p.upright_tolerance > 0 && std::isfinite(p.upright_tolerance), "GroupingParams::upright_tolerance must be > 0");
    }
    if (!p.support_region.empty()) {
      for (const Vec2& q : p.support_region) gestalt::detail::require(q.allFinite(), "GroupingParams::support_region: points must be finite");
      const auto hull = detail::convex_hull(p.support_region);
      gestalt::detail::require(hull.size() >= 3 && std::abs(detail::polygon_area(hull)) > 0,
                               "GroupingParams::support_region: needs at least three points not on one line (or none)");
      gestalt::detail::require(p.support_margin >= 0 && std::isfinite(p.support_margin), "GroupingParams::support_margin must be >= 0");
    }
  }

  /// With GroupingParams::upright: whether ellipse e (processing coordinates) has the axis ratio
  /// of a horizontal circle on the support plane seen from the camera.
  bool upright_rim(const Ellipse& e) const {
    if (!params.upright) return true;
    if (!(e.a > 0)) return false;
    const Intrinsics& K = params.upright->K;
    const Vec2 c = to_input(e.centre);
    const Eigen::Vector3d ray = Eigen::Vector3d((c.x() - K.cx) / K.fx, (c.y() - K.cy) / K.fy, 1.0).normalized();
    const double expect = std::abs(ray.dot(params.upright->up.normalized()));
    return std::abs(e.b / e.a - expect) <= params.upright_tolerance * expect;
  }

  /// ranking_score(i) with the support region's hull given (empty: none).
  double ranking_score(std::size_t i, const std::vector<Vec2>& region) const {
    const Shape& s = shapes_[i];
    if (!region.empty() && !stands_on(region, s)) return -1;
    const double size = std::abs(detail::polygon_area(s.outline)) / (double(W_) * double(H_));
    const double sized = std::pow(s.significance * std::pow(size, params.area_weight), 1 / (1 + params.area_weight));
    return weighted(sized * std::pow(double(s.agreeing), params.agreement_weight), centroid(s.outline));
  }

  /// Whether shape s (processing coordinates) has its bottom outline point on the support
  /// region (input coordinates, convex) or within support_margin of it.
  bool stands_on(const std::vector<Vec2>& region, const Shape& s) const {
    if (s.outline.empty()) return false;
    Vec2 bottom = s.outline.front();
    for (const Vec2& q : s.outline)
      if (q.y() > bottom.y()) bottom = q;
    return detail::distance_outside(region, to_input(bottom)) <= params.support_margin;
  }

  bool past_deadline() const { return deadline_ != Clock::time_point::max() && Clock::now() >= deadline_; }

  /// The image to process: in itself, or area-averaged down into small by the integer factor
  /// that brings it within params.max_width (which becomes scale_).
  template <class Pixel>
  const Image<Pixel>* scaled(const Image<Pixel>& in, Image<Pixel>& small) {
    if (params.max_width <= 0 || in.width() <= params.max_width) return &in;
    const int f = (in.width() + params.max_width - 1) / params.max_width;
    downsample(in, f, small);
    scale_ = f;
    return &small;
  }

  /// Chains, lines and arcs, then the search structures; a phase that would start after the
  /// deadline is skipped, leaving a valid grouper with less (or nothing) to do.
  void from_edges() {
    if (!past_deadline()) chains_ = link_edge_chains(edges_, params.min_chain_pixels);
    if (!past_deadline()) {
      Segments S = segment_chains(chains_, params.segments);
      lines_ = std::move(S.lines);
      arcs_ = std::move(S.arcs);
    }
    lines_.insert(lines_.end(), extra_lines_.begin(), extra_lines_.end());
    extra_lines_.clear();
    init();
  }

  static void downsample(const Image<Rgb8>& in, int f, Image<Rgb8>& out) {
    const int w = in.width() / f, h = in.height() / f;
    out.resize(std::max(w, 1), std::max(h, 1));
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        int r = 0, g = 0, b = 0;
        for (int y = 0; y < f; ++y)
          for (int x = 0; x < f; ++x) {
            const Rgb8 c = in(u * f + x, v * f + y);
            r += c.r, g += c.g, b += c.b;
          }
        const int n = f * f;
        out(u, v) = Rgb8{std::uint8_t(r / n), std::uint8_t(g / n), std::uint8_t(b / n)};
      }
  }

  static void downsample(const Image<float>& in, int f, Image<float>& out) {
    const int w = in.width() / f, h = in.height() / f;
    out.resize(std::max(w, 1), std::max(h, 1), 0.f);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        float s = 0;
        for (int y = 0; y < f; ++y)
          for (int x = 0; x < f; ++x) s += in(u * f + x, v * f + y);
        out(u, v) = s / float(f * f);
      }
  }

  Vec2 to_input(const Vec2& q) const { return scale_ == 1 ? q : Vec2((q.array() + 0.5) * scale_ - 0.5); }
  void to_input(std::vector<Vec2>& v) const {
    for (auto& q : v) q = to_input(q);
  }
  static Vec2 centroid(const std::vector<Vec2>& p) {
    Vec2 c(0, 0);
    for (const auto& q : p) c += q;
    return p.empty() ? c : Vec2(c / double(p.size()));
  }
  /// Significance times the attention Gaussian (§3.6) at a processing-resolution point.
  double weighted(double sig, const Vec2& at) const {
    if (!params.attention) return sig;
    const Vec2 c = (params.attention->centre().array() + 0.5) / scale_ - 0.5;
    const double s = params.attention_sigma_share * W_;
    return sig * std::exp(-(at - c).squaredNorm() / (2 * s * s));
  }
  int root(int l) const { return parent_[std::size_t(l)] < 0 ? l : root(parent_[std::size_t(l)]); }

  void init() {
    head_.resize(W_, H_, -1);
    rng_.seed(params.seed);
    parent_.assign(lines_.size(), -1);
    line_junctions_.assign(lines_.size() * 2, {});
    end_rep_.resize(lines_.size() * 2);
    end_members_.assign(lines_.size() * 2, {});
    for (int n = 0; n < int(end_rep_.size()); ++n) end_rep_[std::size_t(n)] = n, end_members_[std::size_t(n)] = {n};
    for (int i = 0; i < int(lines_.size()); ++i) draw_body(i);
    for (int i = 0; i < int(lines_.size()); ++i) {
      const Line& l = lines_[std::size_t(i)];
      Searchable s{0, i, weighted(l.significance, 0.5 * (l.p[0] + l.p[1])), {}};
      for (int e = 0; e < 2; ++e) {
        const Vec2 out = l.outward(e), nrm(-out.y(), out.x());
        s.sls.push_back(add_sl(i, 0, e, 0, l.p[e], out));
        s.sls.push_back(add_sl(i, 0, e, 1, l.p[e], nrm));
        s.sls.push_back(add_sl(i, 0, e, 1, l.p[e], -nrm));
      }
      add_searchable(std::move(s));
    }
    // Lines whose ends touch (consecutive pieces of a chain, or chains broken at a branching
    // pixel) meet there already: their search lines start back to back and would never cross.
    {
      const double r = params.touch_distance;
      std::map<std::pair<int, int>, std::vector<int>> grid;  // cell -> 2 * line + end
      const double cell = std::max(1.0, 2 * r);
      auto key = [&](const Vec2& q) { return std::make_pair(int(std::floor(q.x() / cell)), int(std::floor(q.y() / cell))); };
      const int n = int(lines_.size());
      for (int i = 0; i < n; ++i)
        for (int e = 0; e < 2; ++e) grid[key(lines_[std::size_t(i)].p[e])].push_back(2 * i + e);
      for (int i = 0; i < n; ++i)
        for (int e = 0; e < 2; ++e) {
          const Vec2 q = lines_[std::size_t(i)].p[e];
          const auto k = key(q);
          for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy) {
              auto it = grid.find({k.first + dx, k.second + dy});
              if (it == grid.end()) continue;
              for (int o : it->second) {
                const int j = o / 2, f = o % 2;
                if (j <= i || (lines_[std::size_t(j)].p[f] - q).norm() > r) continue;
                if (!collinearity(i, e, j, f)) l_junction(i, e, j, f);
              }
            }
        }
    }
    arc_parent_.resize(arcs_.size());
    for (int i = 0; i < int(arcs_.size()); ++i) {
      arc_parent_[std::size_t(i)] = i;
      const Arc& a = arcs_[std::size_t(i)];
      Searchable s{1, i, weighted(a.significance, a.point(0.5)), {}};
      for (int e = 0; e < 2; ++e) s.sls.push_back(add_sl(i, 1, e, 0, a.end_point(e), a.outward(e)));
      add_searchable(std::move(s));
    }
    for (int i = 0; i < int(arcs_.size()); ++i)
      if (std::abs(arcs_[std::size_t(i)].sweep) >= 0.8 * M_PI) try_ellipse({i});
    for (int c = 0; c < int(chains_.size()); ++c) chain_convex_runs(c);
    // Consecutive arcs of one chain that curve the same way are joined already (an arc junction
    // without gap): group them at once rather than waiting for their search lines to meet.
    for (int i = 0; i + 1 < int(arcs_.size()); ++i) {
      const Arc& A = arcs_[std::size_t(i)];
      const Arc& B = arcs_[std::size_t(i + 1)];
      if (A.chain == B.chain && (A.sweep > 0) == (B.sweep > 0) && B.first - A.last <= 2 * params.segments.min_line_pixels)
        arc_junction(i, 1, i + 1, 0);
    }
  }

  int add_sl(int owner, int kind, int end, int normal, const Vec2& origin, const Vec2& dir) {
    SearchLine s;
    s.owner = owner;
    s.owner_kind = std::uint8_t(kind);
    s.end = std::uint8_t(end);
    s.normal = std::uint8_t(normal);
    s.origin = origin;
    s.dir = dir;
    s.last = Eigen::Vector2i(int(std::lround(origin.x())), int(std::lround(origin.y())));
    sls_.push_back(s);
    recent_hits_.emplace_back();
    recent_hits_.back().fill(-1);
    recent_next_.push_back(0);
    return int(sls_.size()) - 1;
  }

  void add_searchable(Searchable s) {
    const double sig = s.sig;
    searchables_.push_back(std::move(s));
    const int id = int(searchables_.size()) - 1;
    auto it = std::lower_bound(active_.begin(), active_.end(), sig,
                               [&](int a, double v) { return searchables_[std::size_t(a)].sig > v; });
    active_.insert(it, id);
  }

  void push_vote(int u, int v, std::int32_t id) {
    const std::size_t k = head_.index(u, v);
    votes_.push_back({id, head_[k]});
    head_[k] = std::int32_t(votes_.size()) - 1;
  }

  void draw_body(int li) {
    const Line& l = lines_[std::size_t(li)];
    const int n = int(std::ceil(l.length())) + 1;
    Eigen::Vector2i prev(-1, -1);
    for (int k = 0; k <= n; ++k) {
      const Vec2 q = l.p[0] + (l.p[1] - l.p[0]) * (double(k) / n);
      const Eigen::Vector2i px(int(std::lround(q.x())), int(std::lround(q.y())));
      if (px == prev || !head_.contains(px.x(), px.y())) continue;
      if (prev.x() >= 0 && px.x() != prev.x() && px.y() != prev.y() && head_.contains(px.x(), prev.y()))
        push_vote(px.x(), prev.y(), -1 - li);
      push_vote(px.x(), px.y(), -1 - li);
      prev = px;
    }
  }

  /// One step: draw a primitive by exponential rank, grow each of its search lines one pixel.
  bool step() {
    while (!active_.empty()) {
      const double mean = std::max(1.0, params.rank_share * double(active_.size()));
      std::exponential_distribution<double> ex(1.0 / mean);
      std::size_t r = std::size_t(ex(rng_));
      if (r >= active_.size()) r %= active_.size();
      const int id = active_[r];
      bool grew = false;
      // Index afresh each time: growing may add searchables (ellipses) and reallocate.
      for (std::size_t q = 0; q < searchables_[std::size_t(id)].sls.size(); ++q) grew |= grow(searchables_[std::size_t(id)].sls[q]);
      if (grew) {
        ++steps_;
        return true;
      }
      active_.erase(std::find(active_.begin(), active_.end(), id));
    }
    return false;
  }

  bool grow(int s) {
    SearchLine& L = sls_[std::size_t(s)];
    if (L.done) return false;
    const Vec2 q = L.origin + L.dir * double(L.length + 1);
    const Eigen::Vector2i px(int(std::lround(q.x())), int(std::lround(q.y())));
    if (!head_.contains(px.x(), px.y())) {
      L.done = true;
      return false;
    }
    ++L.length;
    if (px == L.last) return true;
    const Eigen::Vector2i prev = L.last;
    L.last = px;
    if (px.x() != prev.x() && px.y() != prev.y() && head_.contains(px.x(), prev.y())) visit(s, px.x(), prev.y());  // 4-connected: never slip through a diagonal
    visit(s, px.x(), px.y());
    return true;
  }

  /// Looks at what lies under the new pixel and across a band of search_band pixels to either
  /// side (search lines one pixel wide would slip past near-collinear ones), then votes.
  void visit(int s, int u, int v) {
    const SearchLine& L = sls_[std::size_t(s)];
    const int w = L.normal ? std::max(0, params.search_band - 1) : params.search_band;
    const bool horizontal = std::abs(L.dir.x()) >= std::abs(L.dir.y());
    const std::uint8_t kind = L.owner_kind;  // hit() may add search lines: no references into sls_ past here
    for (int k = -w; k <= w; ++k) {
      const int x = horizontal ? u : u + k, y = horizontal ? v + k : v;
      if (!head_.contains(x, y)) continue;
      for (std::int32_t q = head_(x, y); q >= 0; q = votes_[std::size_t(q)].next) {
        const std::int32_t other = votes_[std::size_t(q)].id;
        // A line meeting a line, or an arc an arc, depends on the two search lines alone, not
        // on where they meet, and a repeat changes nothing (the junction is known, or was
        // refused): one search line runs along another's votes for many pixels, so its last
        // few partners are skipped.
        if (other >= 0 && kind != 2 && sls_[std::size_t(other)].owner_kind == kind) {
          auto& recent = recent_hits_[std::size_t(s)];
          if (std::find(recent.begin(), recent.end(), other) != recent.end()) continue;
          recent[std::size_t(recent_next_[std::size_t(s)]++ % recent.size())] = other;
        }
        hit(s, other, Vec2(x, y));
      }
    }
    push_vote(u, v, s);
  }

  // ---- junction creation -------------------------------------------------------------------

  void hit(int s, std::int32_t other, const Vec2& at) {
    const SearchLine A = sls_[std::size_t(s)];
    if (other < 0) {
      const int m = -1 - other;
      if (A.owner_kind == 0 && !A.normal && m != A.owner) t_junction(A.owner, A.end, m, at);
      if (A.owner_kind == 2) ellipse_junction_body(A, m);
      return;
    }
    const SearchLine B = sls_[std::size_t(other)];
    if (A.owner_kind == B.owner_kind && A.owner == B.owner) return;
    if (A.owner_kind == 0 && B.owner_kind == 0) {
      if (!A.normal && !B.normal) {
        if (!collinearity(A.owner, A.end, B.owner, B.end)) l_junction(A.owner, A.end, B.owner, B.end);
      } else if (A.normal != B.normal) {
        l_junction(A.owner, A.end, B.owner, B.end);
      }
    } else if (A.owner_kind == 1 && B.owner_kind == 1) {
      arc_junction(A.owner, A.end, B.owner, B.end);
    } else if (A.owner_kind == 2 && B.owner_kind == 0 && !B.normal) {
      ellipse_junction(A, B.owner, B.end);
    } else if (B.owner_kind == 2 && A.owner_kind == 0 && !A.normal) {
      ellipse_junction(B, A.owner, A.end);
    }
  }

  bool known(Junction::Kind k, int a, int ea, int b, int eb) {
    if (std::make_pair(a, ea) > std::make_pair(b, eb) && k != Junction::Kind::ellipse_junction) {
      std::swap(a, b);
      std::swap(ea, eb);
    }
    return !junction_keys_.insert(std::make_tuple(int(k), a, ea, b, eb)).second;
  }

  int add_junction(const Junction& j) {
    junctions_.push_back(j);
    const int id = int(junctions_.size()) - 1;
    if (j.kind == Junction::Kind::l_junction) {
      if (const auto c = far_cell(j.point)) ljunction_grid_[*c].push_back(id);
      else ljunction_anywhere_.push_back(id);
    }
    if (j.kind == Junction::Kind::collinearity || j.kind == Junction::Kind::l_junction) {
      line_junctions_[std::size_t(end_rep_[std::size_t(2 * j.a + j.ea)])].push_back(id);
      line_junctions_[std::size_t(end_rep_[std::size_t(2 * j.b + j.eb)])].push_back(id);
    }
    return id;
  }

  bool collinearity(int l, int el, int m, int em) {
    const Line& A = lines_[std::size_t(l)];
    const Line& B = lines_[std::size_t(m)];
    const Vec2 oa = A.outward(el), ob = B.outward(em);
    if (oa.dot(ob) > -std::cos(params.collinear_angle)) return false;
    const Vec2 pa = A.p[el], pb = B.p[em];
    const double gap = (pb - pa).norm();
    const double lateral = std::abs(detail::cross2(oa, pb - pa));
    if (lateral > params.collinear_offset + 0.1 * gap) return false;
    if ((pb - pa).dot(oa) < -0.5 * params.collinear_offset) return false;  // overlapping, not continuing
    if (gap > params.max_gap_share * (A.length() + B.length()) + 5) return false;
    if (known(Junction::Kind::collinearity, l, el, m, em)) return true;
    Junction j;
    j.kind = Junction::Kind::collinearity;
    j.a = l, j.ea = el, j.b = m, j.eb = em;
    j.point = 0.5 * (pa + pb);
    j.gap = gap;
    const int id = add_junction(j);
    on_line_junction(id);
    return true;
  }

  bool l_junction(int l, int el, int m, int em) {
    const Line& A = lines_[std::size_t(l)];
    const Line& B = lines_[std::size_t(m)];
    const Vec2 oa = A.outward(el), ob = B.outward(em);
    const double s = std::abs(detail::cross2(oa, ob));
    if (s < std::sin(params.l_min_angle)) return false;
    Vec2 x;
    if (!detail::intersect_lines(A.p[el], oa, B.p[em], ob, x)) return false;
    const double ta = (x - A.p[el]).dot(oa), tb = (x - B.p[em]).dot(ob);
    // The corner must lie ahead of both ends (a little overlap allowed).
    if (ta < -std::max(3.0, 0.2 * A.length()) || tb < -std::max(3.0, 0.2 * B.length())) return false;
    // ...and not farther from an end than the line is long: beyond that the arms are unrelated.
    if (ta > params.max_gap_share * A.length() + 5 || tb > params.max_gap_share * B.length() + 5) return false;
    if (known(Junction::Kind::l_junction, l, el, m, em)) return true;
    Junction j;
    j.kind = Junction::Kind::l_junction;
    j.a = l, j.ea = el, j.b = m, j.eb = em;
    j.point = x;
    j.gap = std::abs(ta) + std::abs(tb);
    j.turn = detail::cross2(oa, -ob) > 0 ? 1 : -1;
    const int id = add_junction(j);
    on_line_junction(id);
    return true;
  }

  /// A tangential search line of l hit the body of m: a T-junction, replaced by two
  /// L-junctions with the halves of m and a collinearity between the halves.
  void t_junction(int l, int el, int m, const Vec2& at) {
    if (root(l) == root(m)) return;
    const Line B = lines_[std::size_t(m)];
    const Line& A = lines_[std::size_t(l)];
    if (std::abs(detail::cross2(A.direction(), B.direction())) < std::sin(params.l_min_angle)) return;
    Vec2 x;
    if (!detail::intersect_lines(A.p[el], A.outward(el), B.p[0], B.direction(), x)) return;
    const double t = (x - B.p[0]).dot(B.direction());
    const double len = B.length();
    if (t < 0.2 * len) {
      l_junction(l, el, m, 0);
      return;
    }
    if (t > 0.8 * len) {
      l_junction(l, el, m, 1);
      return;
    }
    if (known(Junction::Kind::t_junction, l, el, m, 0)) return;
    (void)at;
    Junction j;
    j.kind = Junction::Kind::t_junction;
    j.a = l, j.ea = el, j.b = m, j.eb = -1;
    j.point = x;
    j.gap = (x - A.p[el]).norm();
    add_junction(j);
    // Halves of m (not drawn; they take part in junctions and closures).
    Line h0 = B, h1 = B;
    h0.p[1] = x;
    h1.p[0] = x;
    h0.significance = h0.length();
    h1.significance = h1.length();
    const int i0 = add_virtual_line(h0, m), i1 = add_virtual_line(h1, m);
    l_junction(l, el, i0, 1);
    l_junction(l, el, i1, 0);
    if (!known(Junction::Kind::collinearity, i0, 1, i1, 0)) {
      Junction c;
      c.kind = Junction::Kind::collinearity;
      c.a = i0, c.ea = 1, c.b = i1, c.eb = 0;
      c.point = x;
      c.gap = 0;
      add_junction(c);
    }
  }

  /// A half of line `parent` (split at a T-junction). The end it shares with the parent is the
  /// same line end for junctions and closures: what meets the parent there meets the half too.
  int add_virtual_line(const Line& l, int parent) {
    const int h = int(lines_.size());
    for (int e = 0; e < 2; ++e) {
      const int n = 2 * h + e;
      const bool shared = l.p[e] == lines_[std::size_t(parent)].p[e];
      const int r = shared ? end_rep_[std::size_t(2 * parent + e)] : n;
      end_rep_.push_back(r);
      end_members_.emplace_back();
      if (shared) end_members_[std::size_t(r)].push_back(n);
      else end_members_[std::size_t(n)] = {n};
    }
    lines_.push_back(l);
    parent_.push_back(parent);
    line_junctions_.emplace_back();
    line_junctions_.emplace_back();
    return h;
  }

  void on_line_junction(int id) {
    const Junction j = junctions_[std::size_t(id)];
    if (j.kind == Junction::Kind::l_junction) {
      find_closure(id, j.turn);
      // The flaps whose predicted far corner may be within reach (the grid holds every flap
      // in the cells its far corners' tolerance squares cover), in the order of all flaps.
      std::vector<int> near = flap_anywhere_;
      if (const auto c = far_cell(j.point)) {
        const auto it = flap_grid_.find(*c);
        if (it != flap_grid_.end()) near.insert(near.end(), it->second.begin(), it->second.end());
      } else {
        for (int f = 0; f < int(flaps_.size()); ++f) near.push_back(f);
      }
      std::sort(near.begin(), near.end());
      near.erase(std::unique(near.begin(), near.end()), near.end());
      for (int f : near) cuboid_from_flap_and_l(f, id);
    } else {
      find_closure(id, 1);
      find_closure(id, -1);
    }
  }

  // ---- closures (Dijkstra on the line / junction graph, consistent turning) ------------------

  /// Signed turning angle of going out of line x at end ex and into line y at end ey.
  double turning_angle(int x, int ex, int y, int ey) const {
    const Vec2 o = lines_[std::size_t(x)].outward(ex), i = -lines_[std::size_t(y)].outward(ey);
    return std::atan2(detail::cross2(o, i), o.dot(i));
  }

  void find_closure(int jid, int sense) {
    const Junction J = junctions_[std::size_t(jid)];
    // Path: enter b at eb, ..., end by entering a at 1 - ea; junction J closes it. The search
    // carries the accumulated turning: a convex contour turns once around (2π) with one sign.
    const int start = 2 * J.b + J.eb, target = 2 * J.a + (1 - J.ea);
    const std::size_t N = 2 * lines_.size();
    std::vector<double> dist(N, std::numeric_limits<double>::infinity()), turned(N, 0.0);
    std::vector<std::pair<int, int>> prev(N, {-1, -1});  // node -> (previous node, junction)
    std::vector<int> depth(N, 0);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
    dist[std::size_t(start)] = 0;
    depth[std::size_t(start)] = 1;
    turned[std::size_t(start)] = turning_angle(J.a, J.ea, J.b, J.eb);
    pq.push({0, start});
    bool found = false;
    const double full = 2 * M_PI;
    while (!pq.empty()) {
      const auto [d, node] = pq.top();
      pq.pop();
      if (d > dist[std::size_t(node)]) continue;
      if (node == target) {
        found = std::abs(std::abs(turned[std::size_t(node)]) - full) < 0.6;
        break;
      }
      if (depth[std::size_t(node)] >= params.max_closure_lines) continue;
      const int line = node / 2, exit_end = 1 - node % 2;
      const int exit_rep = end_rep_[std::size_t(2 * line + exit_end)];
      for (int k : line_junctions_[std::size_t(exit_rep)]) {
        if (k == jid) continue;
        const Junction& K = junctions_[std::size_t(k)];
        int other;
        int turn;
        if (end_rep_[std::size_t(2 * K.a + K.ea)] == exit_rep) {
          other = 2 * K.b + K.eb;
          turn = K.turn;
        } else {
          other = 2 * K.a + K.ea;
          turn = -K.turn;
        }
        if (turn != 0 && turn != sense) continue;
        // Go on along the line the junction names, or along any half of it sharing that end.
        for (int next : end_members_[std::size_t(end_rep_[std::size_t(other)])]) {
          if (next / 2 == line) continue;
          if (next / 2 == J.b && next != start) continue;
          const double tr = turned[std::size_t(node)] + turning_angle(line, exit_end, next / 2, next % 2);
          if (tr * sense < -0.3 || std::abs(tr) > full + 0.4) continue;  // turned back, or more than once around
          const double nd = d + K.gap + 1;
          if (nd < dist[std::size_t(next)]) {
            dist[std::size_t(next)] = nd;
            prev[std::size_t(next)] = {node, k};
            depth[std::size_t(next)] = depth[std::size_t(node)] + 1;
            turned[std::size_t(next)] = tr;
            pq.push({nd, next});
          }
        }
      }
    }
    if (!found) return;
    Closure c;
    std::vector<int> nodes, juncs;
    for (int n = target;;) {
      nodes.push_back(n);
      if (n == start) break;
      const auto pr = prev[std::size_t(n)];
      juncs.push_back(pr.second);
      n = pr.first;
    }
    std::reverse(nodes.begin(), nodes.end());
    std::reverse(juncs.begin(), juncs.end());
    juncs.push_back(jid);
    std::set<int> roots;
    for (int n : nodes) {
      if (!roots.insert(root(n / 2)).second) return;  // a line used twice
      c.lines.push_back(n / 2);
      c.entry.push_back(n % 2);
    }
    c.junctions = juncs;
    // Polygon: L-junction corners; collinearities contribute no corner.
    double len = 0, gap = 0;
    for (int l : c.lines) len += lines_[std::size_t(l)].length();
    for (int k : c.junctions) {
      const Junction& K = junctions_[std::size_t(k)];
      gap += K.gap;
      if (K.kind == Junction::Kind::l_junction) c.polygon.push_back(K.point);
    }
    if (c.polygon.size() < 3) return;
    // Convex and turning once around.
    const auto& P = c.polygon;
    int sign = 0;
    double turning = 0;
    for (std::size_t i = 0, n = P.size(); i < n; ++i) {
      const Vec2 e0 = P[(i + 1) % n] - P[i], e1 = P[(i + 2) % n] - P[(i + 1) % n];
      const double cr = detail::cross2(e0, e1);
      const int sg = cr > 0 ? 1 : -1;
      if (sign == 0) sign = sg;
      if (sg != sign) return;
      turning += std::atan2(cr, e0.dot(e1));
    }
    if (std::abs(std::abs(turning) - 2 * M_PI) > 0.5) return;
    if (std::abs(detail::polygon_area(P)) < params.min_closure_area) return;
    if (len / (len + gap) < params.min_closure_coverage) return;
    std::vector<int> key(c.lines);
    std::sort(key.begin(), key.end());
    if (!closure_keys_.insert(key).second) return;
    c.significance = len * len / (len + gap);
    closures_.push_back(std::move(c));
    on_closure(int(closures_.size()) - 1);
  }

  // ---- rectangles, flaps, cuboids ----------------------------------------------------------

  static double angle_between(const Vec2& a, const Vec2& b) {  // of undirected lines, [0, π/2]
    const double c = std::abs(a.normalized().dot(b.normalized()));
    return std::acos(std::min(1.0, c));
  }

  /// Restores one cut corner of a convex polygon meant to have `sides` sides: the shortest side,
  /// if shorter than cut_corner_share of the mean side, gives way to the intersection of its
  /// neighbours (a worn or occluded corner). False when there is none to restore.
  bool restore_cut_corner(std::vector<Vec2>& P, int sides) const {
    const std::size_t n = P.size();
    double perim = 0, shortest = 1e300;
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double len = (P[(i + 1) % n] - P[i]).norm();
      perim += len;
      if (len < shortest) shortest = len, k = i;
    }
    if (shortest > params.cut_corner_share * perim / sides) return false;
    const Vec2 a0 = P[(k + n - 1) % n], a1 = P[k], b0 = P[(k + 1) % n], b1 = P[(k + 2) % n];
    Vec2 x;
    if (!detail::intersect_lines(a0, a1 - a0, b1, b0 - b1, x) || (x - a1).norm() > perim / sides) return false;
    P[k] = x;
    P.erase(P.begin() + long((k + 1) % n));
    return true;
  }

  void on_closure(int ci) {
    const Closure& c = closures_[std::size_t(ci)];
    if (params.silhouette_cuboids) {
      std::vector<Vec2> H = c.polygon;
      while (H.size() > 6 && H.size() <= 8 && restore_cut_corner(H, 6)) {
      }
      if (H.size() == 6) cuboid_from_silhouette(ci, H);
    }
    std::vector<Vec2> P = c.polygon;
    while (P.size() > 4 && P.size() <= 6 && restore_cut_corner(P, 4)) {
    }
    if (P.size() != 4) return;
    Rectangle r;
    r.closure = ci;
    for (int k = 0; k < 4; ++k) r.corners[std::size_t(k)] = P[std::size_t(k)];
    const auto& q = r.corners;
    const bool par0 = angle_between(q[1] - q[0], q[3] - q[2]) < params.parallel_angle;
    const bool par1 = angle_between(q[2] - q[1], q[0] - q[3]) < params.parallel_angle;
    if (!par0 && !par1) return;
    r.lines = c.lines;
    r.significance = c.significance;
    rects_.push_back(r);
    const int ri = int(rects_.size()) - 1;
    for (int o = 0; o < ri; ++o) try_flap(ri, o);
  }

  /// A box seen from above shows three faces whose outline is a hexagon with three pairs of
  /// parallel opposite sides (exactly so under parallel projection): such a closure is a cuboid
  /// even where its inner edges are too weak or cluttered to close the faces on their own. Its
  /// significance is the closure's (one contour), so three closed faces outrank it.
  void cuboid_from_silhouette(int ci, const std::vector<Vec2>& H) {
    for (int i = 0; i < 3; ++i)
      if (angle_between(H[std::size_t(i + 1)] - H[std::size_t(i)], H[std::size_t((i + 4) % 6)] - H[std::size_t(i + 3)]) >= params.parallel_angle)
        return;
    const Closure& c = closures_[std::size_t(ci)];
    std::vector<int> el;
    for (int l : c.lines) el.push_back(root(l));
    add_cuboid(H, el, c.significance, 3);
  }

  static Vec2 rcentre(const Rectangle& r) { return 0.25 * (r.corners[0] + r.corners[1] + r.corners[2] + r.corners[3]); }
  static std::vector<Vec2> rpoly(const Rectangle& r) { return {r.corners.begin(), r.corners.end()}; }

  /// Side of rectangle R (0..3, side k runs from corner k to k+1) nearest to point q.
  static int nearest_side(const Rectangle& R, const Vec2& q) {
    int best = 0;
    double bd = 1e300;
    for (int k = 0; k < 4; ++k) {
      const Vec2 a = R.corners[std::size_t(k)], b = R.corners[std::size_t((k + 1) % 4)];
      const Vec2 d = b - a;
      const double t = std::clamp((q - a).dot(d) / std::max(1e-9, d.squaredNorm()), 0.0, 1.0);
      const double dist = (a + t * d - q).norm();
      if (dist < bd) bd = dist, best = k;
    }
    return best;
  }

  /// Two rectangles on opposite sides of a shared edge: they share a line primitive, or a side
  /// of one matches a side of the other end to end.
  void try_flap(int a, int b) {
    const Rectangle& R = rects_[std::size_t(a)];
    const Rectangle& Q = rects_[std::size_t(b)];
    std::set<int> rl;
    for (int l : R.lines) rl.insert(root(l));
    int i = -1, j = -1;
    for (int l : Q.lines) {
      if (!rl.count(root(l))) continue;
      const Line& L = lines_[std::size_t(l)];
      const Vec2 mid = 0.5 * (L.p[0] + L.p[1]);
      i = nearest_side(R, mid);
      j = nearest_side(Q, mid);
      const Vec2 r0 = R.corners[std::size_t(i)], r1 = R.corners[std::size_t((i + 1) % 4)];
      const Vec2 q0 = Q.corners[std::size_t(j)], q1 = Q.corners[std::size_t((j + 1) % 4)];
      if (angle_between(r1 - r0, q1 - q0) < params.parallel_angle) break;
      i = j = -1;
    }
    if (i < 0) {
      for (int x = 0; x < 4 && i < 0; ++x)
        for (int y = 0; y < 4 && i < 0; ++y) {
          const Vec2 r0 = R.corners[std::size_t(x)], r1 = R.corners[std::size_t((x + 1) % 4)];
          const Vec2 q0 = Q.corners[std::size_t(y)], q1 = Q.corners[std::size_t((y + 1) % 4)];
          const double tol = std::max(4.0, params.corner_tolerance * std::min((r1 - r0).norm(), (q1 - q0).norm()));
          if (((r0 - q1).norm() < tol && (r1 - q0).norm() < tol) || ((r0 - q0).norm() < tol && (r1 - q1).norm() < tol)) i = x, j = y;
        }
    }
    if (i < 0) return;
    const Vec2 r0 = R.corners[std::size_t(i)], d = R.corners[std::size_t((i + 1) % 4)] - r0;
    const double sa = detail::cross2(d, rcentre(R) - r0), sb = detail::cross2(d, rcentre(Q) - r0);
    if (sa * sb >= 0) return;  // on the same side: overlapping, not a flap
    if (!flap_of_.emplace(std::minmax(a, b), int(flaps_.size())).second) return;
    rect_flaps_.resize(rects_.size());
    rect_flaps_[std::size_t(a)].push_back(int(flaps_.size()));
    rect_flaps_[std::size_t(b)].push_back(int(flaps_.size()));
    flaps_.push_back({a, b, i, j, R.significance + Q.significance});
    index_flap_far_corners(int(flaps_.size()) - 1);
    if (params.two_face_cuboids) {
      std::vector<Vec2> pts(R.corners.begin(), R.corners.end());
      pts.insert(pts.end(), Q.corners.begin(), Q.corners.end());
      std::vector<int> el;
      for (int l : R.lines) el.push_back(root(l));
      for (int l : Q.lines) el.push_back(root(l));
      add_cuboid(pts, el, params.two_face_weight * (R.significance + Q.significance), 2);
    }
    on_flap(int(flaps_.size()) - 1);
  }

  void on_flap(int f) {
    const Flap F = flaps_[std::size_t(f)];
    // Three faces pairwise sharing edges: earlier flaps G sharing a rectangle with F, and a
    // flap between their other rectangles.
    std::vector<int> sharing;
    for (int r : {F.r0, F.r1})
      for (int g : rect_flaps_[std::size_t(r)])
        if (g < f) sharing.push_back(g);
    std::sort(sharing.begin(), sharing.end());
    sharing.erase(std::unique(sharing.begin(), sharing.end()), sharing.end());
    for (int g : sharing) {
      const Flap& G = flaps_[std::size_t(g)];
      int common = -1;
      for (int x : {F.r0, F.r1})
        for (int y : {G.r0, G.r1})
          if (x == y) common = x;
      if (common < 0) continue;
      const int fa = F.r0 == common ? F.r1 : F.r0, ga = G.r0 == common ? G.r1 : G.r0;
      if (fa == ga) continue;
      const auto it = flap_of_.find(std::minmax(fa, ga));
      if (it == flap_of_.end() || it->second >= f) continue;
      std::vector<Vec2> pts;
      std::vector<int> el;
      double sig = 0;
      for (int r : {common, fa, ga}) {
        const Rectangle& R = rects_[std::size_t(r)];
        pts.insert(pts.end(), R.corners.begin(), R.corners.end());
        for (int l : R.lines) el.push_back(root(l));
        sig += R.significance;
      }
      add_cuboid(pts, el, sig);
    }
    // The L-junctions within reach of the flap's predicted far corners, in the order of all
    // junctions.
    std::vector<int> near = ljunction_anywhere_;
    for (int k = 0; k < 2; ++k) {
      const auto box = far_corner_cells(f, k);
      if (!box) {
        for (int j = 0; j < int(junctions_.size()); ++j)
          if (junctions_[std::size_t(j)].kind == Junction::Kind::l_junction) near.push_back(j);
        continue;
      }
      for (long x = (*box)[0]; x <= (*box)[2]; ++x)
        for (long y = (*box)[1]; y <= (*box)[3]; ++y) {
          const auto it = ljunction_grid_.find(cell_key(x, y));
          if (it != ljunction_grid_.end()) near.insert(near.end(), it->second.begin(), it->second.end());
        }
    }
    std::sort(near.begin(), near.end());
    near.erase(std::unique(near.begin(), near.end()), near.end());
    for (int j : near) cuboid_from_flap_and_l(f, j);
  }

  // ---- where flaps' third faces may close: a grid of L-junctions and of flaps' far corners ----
  static constexpr double kFarCell = 32;  // pixels
  static std::uint64_t cell_key(long x, long y) { return (std::uint64_t(std::uint32_t(x)) << 32) | std::uint64_t(std::uint32_t(y)); }
  /// The grid cell of an image point; nullopt far outside any image (or not finite).
  static std::optional<std::uint64_t> far_cell(const Vec2& q) {
    if (!(std::abs(q.x()) < 1e8 && std::abs(q.y()) < 1e8)) return std::nullopt;
    return cell_key(long(std::floor(q.x() / kFarCell)), long(std::floor(q.y() / kFarCell)));
  }
  /// Flap f's predicted far corner Fp for shared corner k (cuboid_from_flap_and_l) and its
  /// tolerance; the cells (x0, y0, x1, y1) its tolerance square covers, nullopt when that is
  /// not finite or too large to index (the flap is then tried with every L-junction).
  std::optional<std::array<long, 4>> far_corner_cells(int f, int k) const {
    const FarCorner& c = flap_far_[std::size_t(f)][std::size_t(k)];
    const Vec2 Fp = c.Fp;
    const double tol = c.tol;
    if (!(Fp.allFinite() && std::isfinite(tol) && std::abs(Fp.x()) + tol < 1e8 && std::abs(Fp.y()) + tol < 1e8 && tol < 4096)) return std::nullopt;
    return std::array<long, 4>{long(std::floor((Fp.x() - tol) / kFarCell)), long(std::floor((Fp.y() - tol) / kFarCell)),
                               long(std::floor((Fp.x() + tol) / kFarCell)), long(std::floor((Fp.y() + tol) / kFarCell))};
  }
  void index_flap_far_corners(int f) {
    flap_far_.push_back({flap_far_corner(flaps_[std::size_t(f)], 0), flap_far_corner(flaps_[std::size_t(f)], 1)});
    for (int k = 0; k < 2; ++k) {
      const auto box = far_corner_cells(f, k);
      if (!box) {
        flap_anywhere_.push_back(f);
        continue;
      }
      for (long x = (*box)[0]; x <= (*box)[2]; ++x)
        for (long y = (*box)[1]; y <= (*box)[3]; ++y) {
          std::vector<int>& cell = flap_grid_[cell_key(x, y)];
          if (cell.empty() || cell.back() != f) cell.push_back(f);
        }
    }
  }

  /// The far corner of the third face a flap predicts from its shared corner k (0 or 1): E the
  /// shared corner, A its other neighbour on the first rectangle, B on the second; Fp = A + B −
  /// E, within tol of which an L-junction closes the cuboid.
  struct FarCorner {
    Vec2 E, A, B, Fp;
    double tol = 0;
  };
  FarCorner flap_far_corner(const Flap& F, int k) const {
    const Rectangle& R = rects_[std::size_t(F.r0)];
    const Rectangle& Q = rects_[std::size_t(F.r1)];
    FarCorner c;
    const int ri = (F.s0 + k) % 4;
    c.E = R.corners[std::size_t(ri)];
    c.A = R.corners[std::size_t(k == 0 ? (ri + 3) % 4 : (ri + 1) % 4)];
    int qi = 0;
    double best = 1e300;
    for (int q = 0; q < 4; ++q)
      if ((Q.corners[std::size_t(q)] - c.E).norm() < best) {
        best = (Q.corners[std::size_t(q)] - c.E).norm();
        qi = q;
      }
    const Vec2 qn = Q.corners[std::size_t((qi + 1) % 4)], qp = Q.corners[std::size_t((qi + 3) % 4)];
    const Vec2 other_shared = R.corners[std::size_t(k == 0 ? (ri + 1) % 4 : (ri + 3) % 4)];
    c.B = (qn - other_shared).norm() < (qp - other_shared).norm() ? qp : qn;
    c.Fp = c.A + c.B - c.E;
    c.tol = std::max(8.0, params.third_face_tolerance * std::max((c.A - c.E).norm(), (c.B - c.E).norm()));
    return c;
  }

  /// A flap plus an L-junction at the predicted far corner of the third face, its arms parallel
  /// to the flap edges that leave the shared corner.
  void cuboid_from_flap_and_l(int f, int jid) {
    const Flap& F = flaps_[std::size_t(f)];
    const Junction& J = junctions_[std::size_t(jid)];
    const Rectangle& R = rects_[std::size_t(F.r0)];
    const Rectangle& Q = rects_[std::size_t(F.r1)];
    for (int k = 0; k < 2; ++k) {
      // Shared corner E (corner s0 + k of R); A its other neighbour on R; B on Q.
      const FarCorner& c = flap_far_[std::size_t(f)][std::size_t(k)];
      const Vec2 E = c.E, A = c.A, B = c.B, Fp = c.Fp;
      if ((J.point - Fp).norm() > c.tol) continue;
      const Vec2 da = lines_[std::size_t(J.a)].direction(), db = lines_[std::size_t(J.b)].direction();
      const bool fits = (angle_between(da, B - E) < params.parallel_angle && angle_between(db, A - E) < params.parallel_angle) ||
                        (angle_between(da, A - E) < params.parallel_angle && angle_between(db, B - E) < params.parallel_angle);
      if (!fits) continue;
      const Vec2 face_c = 0.25 * (E + A + B + Fp);
      if (detail::point_in_polygon(rpoly(R), face_c) || detail::point_in_polygon(rpoly(Q), face_c)) continue;
      std::vector<Vec2> pts(R.corners.begin(), R.corners.end());
      pts.insert(pts.end(), Q.corners.begin(), Q.corners.end());
      pts.push_back(Fp);
      std::vector<int> el;
      for (int l : R.lines) el.push_back(root(l));
      for (int l : Q.lines) el.push_back(root(l));
      el.push_back(root(J.a));
      el.push_back(root(J.b));
      add_cuboid(pts, el, F.significance + lines_[std::size_t(J.a)].length() + lines_[std::size_t(J.b)].length());
    }
  }

  void add_cuboid(const std::vector<Vec2>& pts, std::vector<int> el, double sig, int faces = 3) {
    std::sort(el.begin(), el.end());
    el.erase(std::unique(el.begin(), el.end()), el.end());
    if (!shape_keys_.insert(std::make_pair(int(ShapeClass::cuboid), el)).second) return;
    Shape s;
    s.cls = ShapeClass::cuboid;
    s.outline = detail::convex_hull(pts);
    if (s.outline.size() < 4) return;
    s.corners = s.outline;
    s.faces = faces;
    s.elements = std::move(el);
    s.significance = sig;
    add_shape(std::move(s));
  }

  /// Adds a shape hypothesis and, when agreement is weighted, counts agreement
  /// (Shape::agreeing) between it and those already found, through a grid over
  /// (class, area bin, centroid cell).
  void add_shape(Shape s) {
    const int id = int(shapes_.size());
    const double A = std::abs(detail::polygon_area(s.outline));
    const Vec2 c = centroid(s.outline);
    s.agreeing = 1;
    if (params.agreement_weight > 0 && A > 0 && c.allFinite()) {
      constexpr double kBase = 1.3;  // area bins: [1.3^k, 1.3^(k+1))
      auto bin = [&](double a) { return int(std::floor(std::log(a) / std::log(kBase))); };
      auto cell_of = [&](int j) { return 0.15 * std::sqrt(std::pow(kBase, j + 1)); };
      auto key = [&](int j, long cx, long cy) {
        return (std::uint64_t(int(s.cls)) << 61) | (std::uint64_t(j + 64) & 0x7f) << 54 | (std::uint64_t(cx + (1L << 26)) & 0x7ffffff) << 27 |
               (std::uint64_t(cy + (1L << 26)) & 0x7ffffff);
      };
      const int k = bin(A);
      // At most kMaxScan earlier shapes are compared: a bound on the cost per shape where
      // hypotheses pile up by the ten thousand (mOSD frames reach about 16000 in all).
      constexpr int kMaxScan = 1 << 16;
      int scanned = 0;
      for (int j = k - 2; j <= k + 2 && scanned < kMaxScan; ++j) {
        const double cell = cell_of(j), R = 0.15 * std::sqrt(std::max(A, std::pow(kBase, j + 1)));
        const long cx = long(std::floor(c.x() / cell)), cy = long(std::floor(c.y() / cell)), r = long(std::ceil(R / cell));
        for (long x = cx - r; x <= cx + r; ++x)
          for (long y = cy - r; y <= cy + r; ++y) {
            const auto it = agree_grid_.find(key(j, x, y));
            if (it == agree_grid_.end()) continue;
            for (int o : it->second) {
              if (++scanned > kMaxScan) break;
              const double B = shape_area_[std::size_t(o)], d2 = (c - shape_centre_[std::size_t(o)]).squaredNorm(), dA = std::abs(A - B);
              if (dA <= 0.3 * A && d2 <= 0.0225 * A) ++s.agreeing;  // centroid within 0.15 √A
              if (dA <= 0.3 * B && d2 <= 0.0225 * B) ++shapes_[std::size_t(o)].agreeing;
            }
          }
      }
      const double cell = cell_of(k);
      agree_grid_[key(k, long(std::floor(c.x() / cell)), long(std::floor(c.y() / cell)))].push_back(id);
    }
    shape_area_.push_back(A);
    shape_centre_.push_back(c);
    shapes_.push_back(std::move(s));
  }

  // ---- arcs, ellipses, cylinders, cones, spheres -------------------------------------------

  int arc_root(int a) {
    while (arc_parent_[std::size_t(a)] != a) a = arc_parent_[std::size_t(a)] = arc_parent_[std::size_t(arc_parent_[std::size_t(a)])];
    return a;
  }

  void arc_junction(int a, int ea, int b, int eb) {
    const Arc& A = arcs_[std::size_t(a)];
    const Arc& B = arcs_[std::size_t(b)];
    // Same convexity: rotation sense leaving A at ea equals that of entering B at eb.
    const double sa = (ea == 1 ? 1 : -1) * (A.sweep >= 0 ? 1 : -1);
    const double sb = (eb == 0 ? 1 : -1) * (B.sweep >= 0 ? 1 : -1);
    if (sa != sb) return;
    if (A.outward(ea).dot(B.outward(eb)) > -std::cos(params.arc_junction_angle)) return;
    if (known(Junction::Kind::arc_junction, a, ea, b, eb)) return;
    Junction j;
    j.kind = Junction::Kind::arc_junction;
    j.a = a, j.ea = ea, j.b = b, j.eb = eb;
    j.point = 0.5 * (A.end_point(ea) + B.end_point(eb));
    j.gap = (A.end_point(ea) - B.end_point(eb)).norm();
    add_junction(j);
    const int ra = arc_root(a), rb = arc_root(b);
    if (ra != rb) arc_parent_[std::size_t(ra)] = rb;
    const int r = arc_root(a);
    std::vector<int> group;
    for (int i = 0; i < int(arcs_.size()); ++i)
      if (arc_root(i) == r) group.push_back(i);
    if (group.size() <= 12) try_ellipse(group);
  }

  void try_ellipse(const std::vector<int>& group) {
    if (!ellipse_keys_.insert(group).second) return;
    std::vector<Vec2> pts;
    for (int i : group) {
      const Arc& A = arcs_[std::size_t(i)];
      const auto& P = chains_[std::size_t(A.chain)].points;
      for (int k = A.first; k <= A.last; ++k) pts.push_back(P[std::size_t(k)].cast<double>());
    }
    try_ellipse_points(pts, group);
  }

  /// Convex runs of a chain: maximal pieces whose tangent turns one way without corners,
  /// turning at least min_run_turn in all. Such a run is a convex arc group by itself (its arcs
  /// meet without gaps), whether Rosin & West described it by arcs or by short lines.
  void chain_convex_runs(int ci) {
    const EdgeChain& C = chains_[std::size_t(ci)];
    if (!C.closed) {
      convex_runs(C.points, ci, false);
      return;
    }
    // A loop: start at a break (corner or straight stretch) so no run is cut by the seam.
    const int brk = convex_runs(C.points, ci, true);
    std::vector<Eigen::Vector2i> R(C.points.size());
    for (std::size_t k = 0; k < R.size(); ++k) R[k] = C.points[(k + std::size_t(brk)) % R.size()];
    convex_runs(R, ci, false);
  }

  /// Splits P into convex runs and fits ellipses to those turning enough; with find_break, only
  /// returns the pixel index of the first break (0 when there is none).
  int convex_runs(const std::vector<Eigen::Vector2i>& P, int ci, bool find_break) {
    const int step = 3, half = 4, n = int(P.size());
    if (n < 8 * step) return 0;
    // Tangents of the chain smoothed over ±half pixels: pixel staircases would flip the sign of
    // the turning from sample to sample.
    std::vector<Vec2> sm(std::size_t(n), Vec2(0, 0));
    for (int i = 0; i < n; ++i) {
      int c = 0;
      for (int k = std::max(0, i - half); k <= std::min(n - 1, i + half); ++k, ++c) sm[std::size_t(i)] += P[std::size_t(k)].cast<double>();
      sm[std::size_t(i)] /= c;
    }
    std::vector<double> ang;
    for (int i = 0; i + step < n; i += step) {
      const Vec2 d = sm[std::size_t(std::min(n - 1, i + step + half))] - sm[std::size_t(std::max(0, i - half))];
      ang.push_back(std::atan2(d.y(), d.x()));
    }
    auto wrap = [](double a) { return std::remainder(a, 2 * M_PI); };
    std::size_t start = 0;
    int sign = 0;
    double total = 0;
    auto flush = [&](std::size_t end) {  // run covers samples [start, end]
      if (std::abs(total) >= params.min_run_turn && end > start + 4) {
        std::vector<Vec2> pts;
        const int a = int(start) * step, b = std::min(n - 1, int(end) * step + step);
        for (int k = a; k <= b; ++k) pts.push_back(P[std::size_t(k)].cast<double>());
        try_ellipse_points(pts, {-1 - ci, P[std::size_t(a)].x(), P[std::size_t(a)].y(), P[std::size_t(b)].x(), P[std::size_t(b)].y()});
      }
    };
    int straight = 0;
    for (std::size_t i = 1; i < ang.size(); ++i) {
      const double t = wrap(ang[i] - ang[i - 1]);
      const int sg = t > 0.012 ? 1 : t < -0.012 ? -1 : 0;
      straight = sg == 0 ? straight + 1 : 0;
      // A corner, an inflection or a straight stretch (a line, e.g. a cylinder side) ends the run.
      const bool corner = std::abs(t) > 0.7, line = straight >= 5;
      if (find_break && (corner || line)) return int(i) * step;
      if (corner || line || (sg != 0 && sign != 0 && sg != sign)) {
        if (start < i) flush(line ? i - 5 : i - 1);
        start = i;
        sign = 0;
        total = 0;
        if (corner || line) continue;
      }
      if (sign == 0) sign = sg;
      total += t;
    }
    if (!find_break) flush(ang.size() - 1);
    return 0;
  }

  void try_ellipse_points(const std::vector<Vec2>& pts, const std::vector<int>& key) {
    if (key.empty() || key[0] < 0) {
      if (!ellipse_keys_.insert(key).second) return;
    }
    std::vector<int> group = key[0] >= 0 ? key : std::vector<int>{};
    Ellipse e;
    if (!fit_ellipse(pts, e)) return;
    if (e.b < params.min_ellipse_axis || e.a > 0.5 * std::hypot(W_, H_) || e.a > 8 * e.b) return;
    double mean = 0;
    for (const auto& q : pts) mean += e.distance(q);
    if (mean / double(pts.size()) > 1.5) return;
    // Support: share of the circumference with an edge pixel within one pixel.
    const int n = std::max(16, int(e.circumference()));
    int hits = 0;
    for (int k = 0; k < n; ++k) hits += edge_near(e.point(2 * M_PI * k / n));
    e.support = double(hits) / n;
    if (e.support < params.min_ellipse_support) return;
    for (const Ellipse& o : ellipses_)  // the same ellipse found again (another run or arc group)
      if ((o.centre - e.centre).norm() < 2 + 0.05 * e.a && std::abs(o.a - e.a) < 0.1 * e.a && std::abs(o.b - e.b) < 0.1 * e.a) return;
    e.significance = e.support * e.circumference();
    e.arcs = group;
    ellipses_.push_back(e);
    const int ei = int(ellipses_.size()) - 1;
    ellipse_junctions_.emplace_back();
    Searchable s{2, ei, weighted(e.significance, e.centre), {}};
    for (int v = 0; v < 2; ++v)
      for (int sd : {1, -1}) s.sls.push_back(add_sl(ei, 2, v, sd > 0 ? 1 : 2, e.vertex(v), double(sd) * e.minor_axis()));
    add_searchable(std::move(s));
    // Lines already ending at a vertex: their junction needs no search (a side line running
    // beside the vertex's search line would never cross it).
    for (int v = 0; v < 2; ++v) {
      SearchLine at;
      at.owner = ei;
      at.owner_kind = 2;
      at.end = std::uint8_t(v);
      const Vec2 V = e.vertex(v);
      for (int l = 0; l < int(lines_.size()); ++l)
        for (int end = 0; end < 2; ++end)
          if ((lines_[std::size_t(l)].p[end] - V).norm() < 0.25 * e.a + 4) ellipse_junction(at, l, end);
    }
    if (params.rim_cylinders) cylinder_from_rim(ei);
    if (e.b >= params.sphere_min_axis_ratio * e.a && e.support >= params.sphere_min_support && e.b >= params.min_sphere_share * W_) {
      Shape sp;
      sp.cls = ShapeClass::sphere;
      sp.ellipse = e;
      for (int k = 0; k < 32; ++k) sp.outline.push_back(e.point(2 * M_PI * k / 32));
      sp.elements = {-1 - ei};
      sp.significance = e.significance;
      add_shape(std::move(sp));
    }
  }

  /// An edge pixel within one pixel (3 × 3) of q.
  bool edge_near(const Vec2& q) const {
    const int u = int(std::lround(q.x())), v = int(std::lround(q.y()));
    for (int dv = -1; dv <= 1; ++dv)
      for (int du = -1; du <= 1; ++du)
        if (edges_.contains(u + du, v + dv) && edges_(u + du, v + dv)) return true;
    return false;
  }

  /// An upright cylinder seen from above: the ellipse is its top rim; the bottom rim is the same
  /// ellipse moved down the image along the minor axis by the projected height h, of which the
  /// near half is visible, and the sides run from the vertices straight down by h. Edge pixels
  /// are searched for both: the largest h at which the moved near half and both sides have edge
  /// pixels along at least min_rim_edge_support of their length, and min_rim_contrast more than
  /// the same curves moved 3 px aside (texture has edges everywhere; a real rim or side stands
  /// out), makes a cylinder; of the sides, min_rim_sides must pass. This needs no side lines to have been grouped (on printed cans and
  /// tins they break into many pieces) and finds the bottom rim where its arcs never met the
  /// ellipse.
  void cylinder_from_rim(int ei) {
    if (edges_.empty()) return;
    const Ellipse e = ellipses_[std::size_t(ei)];
    if (!upright_rim(e)) return;
    Vec2 down = e.minor_axis();
    if (down.y() < 0) down = -down;
    if (down.y() < 0.8 || e.b > 0.9 * e.a) return;  // a tilted or round ellipse is no top rim
    if (params.upright && params.perspective_rim && cylinder_from_rim_perspective(ei)) return;
    if (params.upright && params.rim_depth && cylinder_from_rim_depth(ei)) return;
    const int n = std::max(16, int(0.5 * e.circumference()));
    std::vector<Vec2> near;  // the lower half of the rim
    for (int k = 0; k < 2 * n; ++k) {
      const Vec2 q = e.point(2 * M_PI * k / (2 * n));
      if ((q - e.centre).dot(down) > 0) near.push_back(q);
    }
    const int h_min = std::max(4, int(std::ceil(0.5 * e.b))), h_max = int(std::min(4 * e.a, double(H_)));
    if (near.empty() || h_max <= h_min) return;
    auto rim_support = [&](double h) {
      int hits = 0;
      for (const Vec2& q : near) hits += edge_near(q + h * down);
      return double(hits) / double(near.size());
    };
    // Edge counts along the two sides and along the same lines 3 px to either side (along the
    // major axis), as prefix sums over the distance below the vertex: side[v][o][h].
    const Vec2 across = e.major_axis();
    std::array<std::array<std::vector<int>, 3>, 2> side;
    for (int v = 0; v < 2; ++v)
      for (int o = 0; o < 3; ++o) {
        auto& c = side[std::size_t(v)][std::size_t(o)];
        c.assign(std::size_t(h_max) + 1, 0);
        const Vec2 top = e.vertex(v) + double(3 * (o - 1)) * across;
        for (int h = 1; h <= h_max; ++h) c[std::size_t(h)] = c[std::size_t(h - 1)] + edge_near(top + double(h) * down);
      }
    auto share = [&](int v, int o, int h) { return double(side[std::size_t(v)][std::size_t(o)][std::size_t(h)]) / h; };
    int best_h = -1;
    double best_rim = 0;
    for (int h = h_max; h >= h_min; --h) {
      const int sides = int(rim_salient(share(0, 1, h), share(0, 0, h), share(0, 2, h))) + int(rim_salient(share(1, 1, h), share(1, 0, h), share(1, 2, h)));
      if (sides < params.min_rim_sides) continue;
      const double rim = rim_support(h);
      if (!rim_salient(rim, rim_support(h - 3), rim_support(h + 3))) continue;
      best_h = h;
      best_rim = rim;
      break;
    }
    if (best_h < 0) return;
    const Vec2 shift = double(best_h) * down;
    std::vector<Vec2> bottom;
    for (int t = 0; t < 32; ++t) bottom.push_back(e.point(2 * M_PI * t / 32) + shift);
    const Vec2 V0 = e.vertex(0), V1 = e.vertex(1);
    add_rim_cylinder(ei, bottom, {V0, V1, V0 + shift, V1 + shift},
                     best_rim * 0.5 * e.circumference() + double(side[0][1][std::size_t(best_h)] + side[1][1][std::size_t(best_h)]));
  }

  /// Whether a rim or side curve with edge share `on` stands out: at least min_rim_edge_support,
  /// and min_rim_contrast more than the mean of the same curve moved aside (off0, off1).
  bool rim_salient(double on, double off0, double off1) const {
    return on >= params.min_rim_edge_support && on - 0.5 * (off0 + off1) >= params.min_rim_contrast;
  }

  /// Adds the cylinder of top rim ellipse ei found by cylinder_from_rim(_perspective): its outline
  /// the convex hull of the top rim and the bottom rim points, its corners the top vertices and
  /// the sides' bottom ends, its significance the ellipse's plus `support` (the rim's and sides'
  /// edge pixels). One per ellipse, keyed apart from the ellipse's cylinders with side lines (a
  /// marker no primitive index takes); returns false when the ellipse already has one.
  bool add_rim_cylinder(int ei, const std::vector<Vec2>& bottom, std::vector<Vec2> corners, double support) {
    const Ellipse& e = ellipses_[std::size_t(ei)];
    if (!shape_keys_.insert(std::make_pair(int(ShapeClass::cylinder), std::vector<int>{-1 - ei, std::numeric_limits<int>::max()})).second)
      return false;
    Shape s;
    s.cls = ShapeClass::cylinder;
    s.ellipse = e;
    s.elements = {-1 - ei};
    std::vector<Vec2> pts = bottom;
    for (int t = 0; t < 32; ++t) pts.push_back(e.point(2 * M_PI * t / 32));
    s.outline = detail::convex_hull(pts);
    s.corners = std::move(corners);
    s.significance = e.significance + support;
    add_shape(std::move(s));
    return true;
  }

  /// The 3D circle of ellipse ei as an upright top rim (circle_from_ellipse on a plane
  /// up·X = −1): centre C, radius r, w horizontal from the camera's foot towards it and lat
  /// horizontal across the view; nullopt where it cannot be set up.
  struct RimCircle {
    Eigen::Vector3d C, w, lat, up;
    double r = 0;
  };
  std::optional<RimCircle> rim_circle(int ei) const {
    const Ellipse& e = ellipses_[std::size_t(ei)];
    RimCircle R;
    R.up = params.upright->up.normalized();
    const auto circle = detail::circle_from_ellipse(params.upright->K, to_input(e.centre), e.a * scale_, e.b * scale_, e.angle, R.up);
    if (!circle) return std::nullopt;
    R.C = circle->centre;
    R.r = circle->radius;
    R.w = R.C - R.up * R.up.dot(R.C);
    if (R.w.norm() < 1e-9) return std::nullopt;
    R.w.normalize();
    R.lat = R.up.cross(R.w).normalized();
    return R;
  }

  /// cylinder_from_rim where the support plane's normal is known (GroupingParams::upright): the
  /// bottom rim and the sides are predicted in perspective instead of as the top rim moved down
  /// the image. The top rim is the circle of centre C and radius r on a plane n·X = −1 (any scale
  /// gives the same image); a cylinder of height k (in units of that plane's distance) has its
  /// bottom rim at C − k·n, whose near half is seen, and its sides through C ± r·lat and
  /// C − k·n ± r·lat, lat horizontal and across the view. The tallest k whose near bottom half
  /// and min_rim_sides sides pass the tests of cylinder_from_rim makes the cylinder, with the
  /// sides' bottom ends as corners (so that lifting gets the rim's true ground points). Returns
  /// whether it made a cylinder; where not (no height passes, or the model cannot be set up) the
  /// image-space test runs: on mOSD learn the perspective model alone lost a quarter of the
  /// cylindric objects, whose estimated plane normal or shape (pots, mugs) it fits less well.
  bool cylinder_from_rim_perspective(int ei) {
    const Ellipse& e = ellipses_[std::size_t(ei)];
    const Intrinsics& K = params.upright->K;
    const double sc = scale_;
    const auto rc = rim_circle(ei);
    if (!rc) return false;
    const Eigen::Vector3d C = rc->C, w = rc->w, lat = rc->lat, up = rc->up;
    const double r = rc->r;
    const double inv = 1 / sc;
    // Processing-image pixel of camera point X; false behind the camera.
    auto proj = [&](const Eigen::Vector3d& X, Vec2& q) {
      if (!(X.z() > 1e-9)) return false;
      q = (K.project(X).array() + 0.5) * inv - 0.5;
      return q.allFinite();
    };
    Vec2 c0;
    if (!proj(C, c0)) return false;
    const int n = std::max(16, int(0.5 * e.circumference()));
    std::vector<Eigen::Vector3d> near_offsets, all_offsets;  // bottom rim points relative to its centre
    for (int k = 0; k < 2 * n; ++k) {
      const double t = 2 * M_PI * k / (2 * n);
      const Eigen::Vector3d o = r * (std::cos(t) * w + std::sin(t) * lat);
      all_offsets.push_back(o);
      if (o.dot(w) < 0) near_offsets.push_back(o);
    }
    // Heights k, largest first, about one pixel apart at the bottom centre, between the pixel
    // bounds of cylinder_from_rim.
    const double h_min = std::max(4.0, std::ceil(0.5 * e.b)), h_max = std::min(4 * e.a, double(H_));
    std::vector<double> ks;
    {
      double k = 0;
      Vec2 q;
      for (int guard = 0; guard < 100000; ++guard) {
        const double eps = 1e-4;
        Vec2 q1;
        if (!proj(C - k * up, q) || !proj(C - (k + eps) * up, q1)) break;
        const double px = (q - c0).norm();
        if (px > h_max) break;
        if (px >= h_min) ks.push_back(k);
        const double rate = (q1 - q).norm() / eps;
        if (!(rate > 1e-9)) break;
        k += 1 / rate;
      }
    }
    if (ks.empty()) return false;
    std::reverse(ks.begin(), ks.end());
    // Sides: image lines from the top tangent points towards the vertical vanishing point, as
    // prefix sums of edge hits along them and 3 px to either side.
    std::array<Vec2, 2> top, dir;
    for (int v = 0; v < 2; ++v) {
      Vec2 q0, q1;
      const Eigen::Vector3d T = C + (v == 0 ? 1.0 : -1.0) * r * lat;
      if (!proj(T, q0) || !proj(T - ks.front() * up, q1) || (q1 - q0).norm() < 1) return false;
      top[std::size_t(v)] = q0;
      dir[std::size_t(v)] = (q1 - q0).normalized();
    }
    const int L = int(std::ceil(h_max * 1.5)) + 2;
    std::array<std::array<std::vector<int>, 3>, 2> side;
    for (int v = 0; v < 2; ++v) {
      const Vec2 across(-dir[std::size_t(v)].y(), dir[std::size_t(v)].x());
      for (int o = 0; o < 3; ++o) {
        auto& c = side[std::size_t(v)][std::size_t(o)];
        c.assign(std::size_t(L) + 1, 0);
        const Vec2 t0 = top[std::size_t(v)] + double(3 * (o - 1)) * across;
        for (int h = 1; h <= L; ++h) c[std::size_t(h)] = c[std::size_t(h - 1)] + edge_near(t0 + double(h) * dir[std::size_t(v)]);
      }
    }
    auto side_len = [&](int v, double k) {
      Vec2 q;
      const Eigen::Vector3d T = C + (v == 0 ? 1.0 : -1.0) * r * lat;
      if (!proj(T - k * up, q)) return -1;
      return std::min(L, int(std::lround((q - top[std::size_t(v)]).norm())));
    };
    auto share = [&](int v, int o, int h) { return h > 0 ? double(side[std::size_t(v)][std::size_t(o)][std::size_t(h)]) / h : 0.0; };
    // The near bottom half at height k, moved by `off` pixels down the image.
    auto rim_support = [&](double k, double off) {
      const Eigen::Vector3d B = C - k * up;
      Vec2 b0, b1;
      if (!proj(B, b0) || !proj(B - 0.01 * up, b1)) return 0.0;
      const Vec2 down_img = (b1 - b0).normalized();
      int hits = 0, total = 0;
      for (const auto& o : near_offsets) {
        Vec2 q;
        if (!proj(B + o, q)) continue;
        ++total;
        hits += edge_near(q + off * down_img);
      }
      return total ? double(hits) / double(total) : 0.0;
    };
    double best_k = -1, best_rim = 0;
    std::array<int, 2> best_len{0, 0};
    for (double k : ks) {
      const int l0 = side_len(0, k), l1 = side_len(1, k);
      if (l0 <= 0 || l1 <= 0) continue;
      const int sides = int(rim_salient(share(0, 1, l0), share(0, 0, l0), share(0, 2, l0))) + int(rim_salient(share(1, 1, l1), share(1, 0, l1), share(1, 2, l1)));
      if (sides < params.min_rim_sides) continue;
      const double rim = rim_support(k, 0);
      if (!rim_salient(rim, rim_support(k, -3), rim_support(k, 3))) continue;
      best_k = k;
      best_rim = rim;
      best_len = {l0, l1};
      break;
    }
    if (best_k < 0) return false;
    if (params.rim_depth)  // the colour edges found the cylinder; depth, where it tells, its height
      if (const auto kd = rim_depth_height(C, r, w, lat, n)) best_k = *kd;
    // Corners: the vertices, then the bottom ends of the sides below them (projected before the
    // cylinder is keyed, so a failed projection leaves the ellipse to the image-space test).
    const Vec2 V0 = e.vertex(0), V1 = e.vertex(1);
    std::array<Vec2, 2> foot;
    for (int v = 0; v < 2; ++v)
      if (!proj(C + (v == 0 ? 1.0 : -1.0) * r * lat - best_k * up, foot[std::size_t(v)])) return false;
    std::vector<Vec2> bottom;
    const Eigen::Vector3d B = C - best_k * up;
    for (const auto& o : all_offsets) {
      Vec2 q;
      if (proj(B + o, q)) bottom.push_back(q);
    }
    const bool swap = (top[0] - V0).norm() + (top[1] - V1).norm() > (top[0] - V1).norm() + (top[1] - V0).norm();
    add_rim_cylinder(ei, bottom, {V0, V1, swap ? foot[1] : foot[0], swap ? foot[0] : foot[1]},
                     best_rim * 0.5 * e.circumference() + double(side[0][1][std::size_t(best_len[0])] + side[1][1][std::size_t(best_len[1])]));
    return true;
  }

  /// The height, in units of the rim plane's distance, of the upright cylinder whose top rim is
  /// the circle (C, r) of circle_from_ellipse (w horizontal towards it, lat across the view),
  /// measured in GroupingParams::rim_depth: over the rim's near half (n of 2n points), the
  /// highest depth within 2 px of each point (the lip stands above the inside and the outside of
  /// a mug or bowl), its median the rim's height above the plane. nullopt where fewer than half
  /// the points have depth, the height is below min_height_m or varies by more than max_spread_m.
  std::optional<double> rim_depth_height(const Eigen::Vector3d& C, double r, const Eigen::Vector3d& w, const Eigen::Vector3d& lat, int n) const {
    const auto& D = *params.rim_depth;
    const Intrinsics& K = params.upright->K;
    std::vector<double> hs;
    int near = 0;
    for (int i = 0; i < 2 * n; ++i) {
      const double t = 2 * M_PI * i / (2 * n);
      const Eigen::Vector3d X = C + r * (std::cos(t) * w + std::sin(t) * lat);
      if ((X - C).dot(w) >= 0) continue;
      ++near;
      if (!(X.z() > 1e-9)) continue;
      const Vec2 q = K.project(X);
      if (!q.allFinite() || std::abs(q.x()) > 1e6 || std::abs(q.y()) > 1e6) continue;
      const int u = int(std::lround(q.x())), v = int(std::lround(q.y()));
      double best = -std::numeric_limits<double>::infinity();
      for (int dv = -2; dv <= 2; ++dv)
        for (int du = -2; du <= 2; ++du)
          if (D.height.contains(u + du, v + dv) && std::isfinite(D.height(u + du, v + dv))) best = std::max(best, double(D.height(u + du, v + dv)));
      if (std::isfinite(best)) hs.push_back(best);
    }
    if (hs.size() < 8 || 2 * int(hs.size()) < near) return std::nullopt;
    std::sort(hs.begin(), hs.end());
    const double h = hs[hs.size() / 2], spread = hs[3 * hs.size() / 4] - hs[hs.size() / 4];
    if (!(h >= D.min_height_m) || spread > D.max_spread_m || h >= D.camera_height) return std::nullopt;
    return h / (D.camera_height - h);  // the true rim lies camera_height − h below the camera
  }

  /// cylinder_from_rim with the rim's height from depth (GroupingParams::rim_depth): the top rim
  /// is the circle of cylinder_from_rim_perspective, scaled so that its height above the support
  /// plane is the one depth shows along its near half; the cylinder stands on the plane. Its
  /// sides and near bottom half are checked against the depth outline, not the colour edges.
  /// Returns whether it made a cylinder.
  bool cylinder_from_rim_depth(int ei) {
    const auto& D = *params.rim_depth;
    const Ellipse& e = ellipses_[std::size_t(ei)];
    const Intrinsics& K = params.upright->K;
    const double sc = scale_;
    const auto rc = rim_circle(ei);
    if (!rc) return false;
    const Eigen::Vector3d C = rc->C, w = rc->w, lat = rc->lat, up = rc->up;
    const double r = rc->r;
    // Input-image pixel of camera point X; false behind the camera or off the depth image.
    auto proj = [&](const Eigen::Vector3d& X, Vec2& q) {
      if (!(X.z() > 1e-9)) return false;
      q = K.project(X);
      return q.allFinite() && std::abs(q.x()) < 1e6 && std::abs(q.y()) < 1e6;
    };
    auto outline_near = [&](const Vec2& q) {
      const int u = int(std::lround(q.x())), v = int(std::lround(q.y()));
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du)
          if (D.outline.contains(u + du, v + dv) && D.outline(u + du, v + dv)) return true;
      return false;
    };
    const int n = std::max(16, int(0.5 * e.circumference()));
    const auto kd = rim_depth_height(C, r, w, lat, n);
    if (!kd) return false;
    const double k = *kd;
    std::vector<Eigen::Vector3d> near_offsets, all_offsets;
    for (int i = 0; i < 2 * n; ++i) {
      const double t = 2 * M_PI * i / (2 * n);
      const Eigen::Vector3d o = r * (std::cos(t) * w + std::sin(t) * lat);
      all_offsets.push_back(o);
      if (o.dot(w) < 0) near_offsets.push_back(o);
    }
    // Sides from the top tangent points to the plane, and the near bottom half, on the outline.
    std::array<Vec2, 2> top, foot;
    const double iw = W_ * sc, ih = H_ * sc;  // input image size
    auto near_image = [&](const Vec2& q) { return q.x() >= -iw && q.x() <= 2 * iw && q.y() >= -ih && q.y() <= 2 * ih; };
    for (int v = 0; v < 2; ++v) {
      const Eigen::Vector3d T = C + (v == 0 ? 1.0 : -1.0) * r * lat;
      if (!proj(T, top[std::size_t(v)]) || !proj(T - k * up, foot[std::size_t(v)])) return false;
      if (!near_image(top[std::size_t(v)]) || !near_image(foot[std::size_t(v)])) return false;  // bounds the walks below
    }
    int side_hits = 0, sides = 0;
    for (int v = 0; v < 2; ++v) {
      const Vec2 a0 = top[std::size_t(v)], a1 = foot[std::size_t(v)], b0 = top[std::size_t(1 - v)], b1 = foot[std::size_t(1 - v)];
      const double len = (a1 - a0).norm();
      if (len < 2) return false;
      const int m = int(std::ceil(len));
      int hits = 0;
      for (int i = 1; i <= m; ++i) {
        const double f = double(i) / m;
        const Vec2 P = a0 + (a1 - a0) * f, Q = b0 + (b1 - b0) * f;  // this side and the other at the same height
        const Vec2 in = (Q - P).normalized();
        const int reach = int(D.max_side_inset * (Q - P).norm());
        for (int j = 0; j <= reach; j += 2)
          if (outline_near(P + double(j) * in)) {
            ++hits;
            break;
          }
      }
      side_hits += hits;
      sides += double(hits) >= D.min_side_support * m;
    }
    if (sides < params.min_rim_sides) return false;
    const Eigen::Vector3d B = C - k * up;
    int rim_hits = 0;
    for (const auto& o : near_offsets) {
      Vec2 q;
      if (proj(B + o, q)) rim_hits += outline_near(q);
    }
    const double inv = 1 / sc;
    auto to_proc = [&](const Vec2& q) { return Vec2((q.array() + 0.5) * inv - 0.5); };
    std::vector<Vec2> bottom;
    for (const auto& o : all_offsets) {
      Vec2 q;
      if (proj(B + o, q)) bottom.push_back(to_proc(q));
    }
    const Vec2 V0 = e.vertex(0), V1 = e.vertex(1);
    const Vec2 t0 = to_proc(top[0]), t1 = to_proc(top[1]);
    const bool swap = (t0 - V0).norm() + (t1 - V1).norm() > (t0 - V1).norm() + (t1 - V0).norm();
    return add_rim_cylinder(ei, bottom, {V0, V1, to_proc(swap ? foot[1] : foot[0]), to_proc(swap ? foot[0] : foot[1])}, double(rim_hits + side_hits) * inv);
  }

  void ellipse_junction_body(const SearchLine& A, int m) {
    const Line& L = lines_[std::size_t(m)];
    const Ellipse& e = ellipses_[std::size_t(A.owner)];
    const Vec2 V = e.vertex(A.end);
    const int end = (L.p[0] - V).norm() <= (L.p[1] - V).norm() ? 0 : 1;
    ellipse_junction(A, m, end);
  }

  void ellipse_junction(const SearchLine& A, int l, int el) {
    const Ellipse& e = ellipses_[std::size_t(A.owner)];
    const Line& L = lines_[std::size_t(l)];
    const Vec2 V = e.vertex(A.end);
    if (angle_between(L.direction(), e.minor_axis()) > params.vertex_line_angle) return;
    const Vec2 away = -L.outward(el);  // from the vertex end into the line
    const int side = away.dot(e.minor_axis()) > 0 ? 1 : -1;
    const double lateral = std::abs(detail::cross2(L.direction(), V - L.p[el]));
    if (lateral > 3 + 0.15 * e.a) return;
    if ((L.p[el] - V).norm() > 0.5 * e.a + 0.5 * L.length() + 5) return;
    if (known(Junction::Kind::ellipse_junction, A.owner, A.end, l, el)) return;
    Junction j;
    j.kind = Junction::Kind::ellipse_junction;
    j.a = A.owner, j.ea = A.end, j.b = l, j.eb = el;
    j.point = V;
    j.gap = (L.p[el] - V).norm();
    j.side = side;
    const int id = add_junction(j);
    ellipse_junctions_[std::size_t(A.owner)].push_back(id);
    extended_ellipse(A.owner, id);
  }

  /// Extended ellipse: lines leaving both vertices to the same side. Parallel lines of similar
  /// length make a cylinder; lines converging to an apex make a cone.
  void extended_ellipse(int ei, int jid) {
    const Junction J = junctions_[std::size_t(jid)];
    const Ellipse e = ellipses_[std::size_t(ei)];
    if (!upright_rim(e)) return;
    for (int k : ellipse_junctions_[std::size_t(ei)]) {
      const Junction& K = junctions_[std::size_t(k)];
      if (K.ea == J.ea || K.side != J.side) continue;
      const Junction& J0 = J.ea == 0 ? J : K;
      const Junction& J1 = J.ea == 0 ? K : J;
      const Line& L0 = lines_[std::size_t(J0.b)];
      const Line& L1 = lines_[std::size_t(J1.b)];
      const Vec2 V0 = e.vertex(0), V1 = e.vertex(1);
      const Vec2 F0 = L0.p[1 - J0.eb], F1 = L1.p[1 - J1.eb];
      const Vec2 s0 = F0 - V0, s1 = F1 - V1;
      if (s0.norm() < 0.3 * e.b || s1.norm() < 0.3 * e.b) continue;
      std::vector<int> el{-1 - ei, root(J0.b), root(J1.b)};
      std::sort(el.begin(), el.end());
      std::vector<Vec2> pts;
      for (int t = 0; t < 32; ++t) pts.push_back(e.point(2 * M_PI * t / 32));
      Shape s;
      s.ellipse = e;
      s.elements = el;
      const double ratio = std::min(s0.norm(), s1.norm()) / std::max(s0.norm(), s1.norm());
      if (angle_between(s0, s1) < params.parallel_angle && s0.dot(s1) > 0 && ratio > 0.6) {
        s.cls = ShapeClass::cylinder;
        const Vec2 shift = 0.5 * (s0 + s1);
        // The far end must show the other rim: edge support along the far half of the ellipse
        // moved by the sides.
        int hits = 0, tried = 0;
        const int m = std::max(16, int(e.circumference()));
        for (int t = 0; t < m; ++t) {
          const Vec2 q0 = e.point(2 * M_PI * t / m);
          if ((q0 - e.centre).dot(shift) <= 0) continue;
          const Vec2 q = q0 + shift;
          const int u = int(std::lround(q.x())), v = int(std::lround(q.y()));
          bool any = false;
          for (int dv = -2; dv <= 2 && !any; ++dv)
            for (int du = -2; du <= 2 && !any; ++du) any = edges_.contains(u + du, v + dv) && edges_(u + du, v + dv);
          hits += any;
          ++tried;
        }
        if (!edges_.empty() && (tried == 0 || double(hits) / tried < params.min_rim_support)) continue;
        const std::size_t n = pts.size();
        for (std::size_t t = 0; t < n; ++t) pts.push_back(pts[t] + shift);
        s.corners = {V0, V1, F0, F1};
      } else {
        Vec2 apex;
        if (!detail::intersect_lines(V0, s0, V1, s1, apex)) continue;
        const double t0 = (apex - V0).dot(s0.normalized()), t1 = (apex - V1).dot(s1.normalized());
        if (t0 <= 0 || t1 <= 0) continue;
        if ((apex - F0).norm() > 0.35 * t0 + 5 || (apex - F1).norm() > 0.35 * t1 + 5) continue;
        s.cls = ShapeClass::cone;
        pts.push_back(apex);
        s.corners = {V0, V1, apex};
      }
      if (!shape_keys_.insert(std::make_pair(int(s.cls), el)).second) continue;
      s.outline = detail::convex_hull(pts);
      s.significance = e.significance + L0.length() + L1.length();
      add_shape(std::move(s));
    }
  }

  Clock::time_point deadline_ = Clock::time_point::max();
  int W_ = 0, H_ = 0;
  double scale_ = 1;
  Image<std::uint8_t> edges_;
  std::vector<EdgeChain> chains_;
  std::vector<Line> lines_;
  std::vector<Line> extra_lines_;  // given lines, added to those of the edges in from_edges()
  std::vector<int> parent_;  // virtual (T-split) lines point at the line they split
  std::vector<Arc> arcs_;
  std::vector<int> arc_parent_;
  std::vector<Ellipse> ellipses_;
  std::vector<Searchable> searchables_;
  std::vector<int> active_;  // searchables with growing search lines, by weighted significance
  std::vector<SearchLine> sls_;
  std::vector<std::array<std::int32_t, 8>> recent_hits_;  // per search line: the last partners of idempotent hits (visit)
  std::vector<std::uint8_t> recent_next_;                 // ...and where the next one goes
  Image<std::int32_t> head_;
  std::vector<Vote> votes_;
  std::vector<Junction> junctions_;
  std::vector<std::vector<int>> line_junctions_;  // by 2 * line + end (of the end's group representative)
  std::vector<int> end_rep_;                      // by 2 * line + end: the group of ends at one point (a line and its T-split halves)
  std::vector<std::vector<int>> end_members_;     // by representative: the line ends of its group
  std::vector<std::vector<int>> ellipse_junctions_;
  std::set<std::tuple<int, int, int, int, int>> junction_keys_;
  std::vector<Closure> closures_;
  std::set<std::vector<int>> closure_keys_, ellipse_keys_;
  std::vector<Rectangle> rects_;
  std::vector<Flap> flaps_;
  std::map<std::pair<int, int>, int> flap_of_;   // (smaller, larger) rectangle -> flap
  // L-junctions by grid cell (kFarCell) of their point, and flaps by the cells their predicted
  // far corners' tolerance squares cover; those that cannot be indexed are tried everywhere.
  std::unordered_map<std::uint64_t, std::vector<int>> ljunction_grid_, flap_grid_;
  std::vector<int> ljunction_anywhere_, flap_anywhere_;
  std::vector<std::array<FarCorner, 2>> flap_far_;  // per flap: flap_far_corner(f, 0 and 1)
  std::vector<std::vector<int>> rect_flaps_;     // by rectangle: its flaps
  std::vector<Shape> shapes_;
  std::set<std::pair<int, std::vector<int>>> shape_keys_;
  std::vector<double> shape_area_;                               // by shape
  std::vector<Vec2> shape_centre_;                               // by shape (mean of the outline points)
  std::unordered_map<std::uint64_t, std::vector<int>> agree_grid_;  // shapes by (class, area bin, centroid cell)
  std::mt19937_64 rng_;
  std::size_t steps_ = 0;
};

/// Runs the whole grouping on a grey (Image<float>) or colour (Image<Rgb8>) image within
/// budget_ms of wall-clock time (edge detection included) and returns the best results at the
/// deadline.
template <class Pixel>
GroupingResult detect_shapes(const Image<Pixel>& image, double budget_ms, const GroupingParams& p = {}) {
  gestalt::detail::require(std::isfinite(budget_ms) && budget_ms >= 0, "detect_shapes: budget_ms must be finite and >= 0");
  const auto t0 = std::chrono::steady_clock::now();
  GroupingParams q = p;
  // Keep the edge detection inside the budget: at most pixels_per_ms × budget pixels.
  const double max_pixels = std::max(64.0 * 48.0, p.pixels_per_ms * budget_ms);
  const double px = double(image.width()) * double(image.height());
  if (p.pixels_per_ms > 0 && px > max_pixels) {
    const int f = int(std::ceil(std::sqrt(px / max_pixels)));
    const int w = std::max(16, image.width() / f);
    q.max_width = q.max_width > 0 ? std::min(q.max_width, w) : w;
  }
  const auto deadline = t0 + std::chrono::duration_cast<AnytimeGrouper::Clock::duration>(std::chrono::duration<double, std::milli>(budget_ms));
  AnytimeGrouper g(image, q, deadline);
  const double used = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  g.run_for(budget_ms - used);
  return g.results();
}

}  // namespace gestalt::grouping2d

namespace gestalt::grouping2d {

namespace detail {
/// The polling loop of detect_shapes_anytime: make(g) builds the grouper (its time counts).
template <class Accept, class Make>
std::vector<GroupingResult> detect_anytime(const std::vector<double>& budgets, std::optional<AnytimeGrouper>* keep, Accept&& accept, Make&& make) {
  for (std::size_t k = 0; k < budgets.size(); ++k)
    gestalt::detail::require(std::isfinite(budgets[k]) && budgets[k] >= 0 && (k == 0 || budgets[k] >= budgets[k - 1]),
                             "detect_shapes_anytime: budgets must be finite, >= 0 and ascending");
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  std::optional<AnytimeGrouper> local;
  std::optional<AnytimeGrouper>& g = keep ? *keep : local;
  make(g);
  double work = std::chrono::duration<double, std::milli>(clock::now() - t0).count();
  const double prepared = work;
  std::vector<GroupingResult> out;
  double last_poll = 0;  // how long the previous poll took (twice that when it was cut)
  for (double b : budgets) {
    if (b < prepared) {  // stopped before the edge detection was done: nothing yet
      out.emplace_back();
      continue;
    }
    // The poll is part of the budget: the grouping stops early by the time the previous poll
    // took (twice that if it was cut), or a tenth of the budget (at most half the time left),
    // and the poll stops calling accept at the budget (at least a tenth of it after it starts).
    const double left = b - work, reserve = std::min(0.5 * left, std::max(0.1 * b, last_poll));
    if (left - reserve > 0) g->run_for(left - reserve);
    const auto t = clock::now();
    const auto deadline = std::max(t0 + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double, std::milli>(b)),
                                   t + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double, std::milli>(0.1 * b)));
    out.push_back(g->results(accept, deadline));
    last_poll = std::chrono::duration<double, std::milli>(clock::now() - t).count() * (out.back().poll_cut ? 2 : 1);
    if (out.size() > 1) g->carry_over(out.back(), out[out.size() - 2]);  // a cut poll keeps what the last one found
    work = std::chrono::duration<double, std::milli>(clock::now() - t0).count();
  }
  return out;
}
}  // namespace detail

/// Runs one grouping of a grey (Image<float>, [0, 255]) or colour (Image<Rgb8>) image and polls it at each of the (ascending) budgets, in milliseconds of the
/// grouping's own work (edge detection and the polls included): result k is what a caller
/// stopping at budgets[k] would get, its poll included (the time of earlier polls counts against later budgets).
/// accept checks each shape before it is kept (AnytimeGrouper::results); the grouping leaves
/// the poll the time the previous poll took, or a tenth of the budget, and the poll stops
/// checking at the budget (GroupingResult::poll_cut). The grouper is returned for overlays.
template <class Pixel, class Accept>
std::vector<GroupingResult> detect_shapes_anytime(const Image<Pixel>& image, const std::vector<double>& budgets, const GroupingParams& p,
                                                  std::optional<AnytimeGrouper>* keep, Accept&& accept) {
  return detail::detect_anytime(budgets, keep, std::forward<Accept>(accept), [&](std::optional<AnytimeGrouper>& g) { g.emplace(image, p); });
}

/// The same without a check: every shape is considered.
template <class Pixel>
std::vector<GroupingResult> detect_shapes_anytime(const Image<Pixel>& image, const std::vector<double>& budgets, const GroupingParams& p,
                                                  std::optional<AnytimeGrouper>* keep = nullptr) {
  return detect_shapes_anytime(image, budgets, p, keep, [](std::size_t, const Shape&) { return true; });
}

}  // namespace gestalt::grouping2d
