#pragma once
/// \file grouping_params.hpp
/// The parameters of the anytime grouping (AnytimeGrouper): the geometric tolerances of its
/// modules, attention, and what is known of the scene (upright rims, rim depth, support region).
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/image.hpp"
#include "gestalt/core/intrinsics.hpp"
#include "gestalt/grouping2d/segments.hpp"
#include "gestalt/signal/image_filters.hpp"

namespace gestalt::grouping2d {

/// A region of interest in pixels; attention centres on its middle.
struct Roi {
  double x = 0;       ///< left edge, pixels
  double y = 0;       ///< top edge, pixels
  double width = 0;   ///< pixels
  double height = 0;  ///< pixels
  /// Its middle, where attention centres.
  Vec2 centre() const { return {x + width / 2, y + height / 2}; }
};

/// Parameters of the anytime grouping. The one a user is meant to set is the time (or step)
/// budget given to run_for / run_steps; the rest are the geometric tolerances of the modules.
struct GroupingParams {
  CannyParams canny{20, 60, 1.0};  ///< thresholds chosen on mOSD learn (20/60 of 10/40 … 40/100)
  SegmentParams segments{};        ///< how edge chains are split into lines and arcs
  int min_chain_pixels = 10;       ///< edge chains shorter than this (pixels) are dropped
  double touch_distance = 2.5;    ///< line ends this close (pixels) are joined at once, without search
  int search_band = 2;            ///< tangential search lines look this many pixels to either side (normal ones one less)
  int max_width = 1280;           ///< wider images are area-averaged down by an integer factor
  double pixels_per_ms = 10000;   ///< detect_shapes: downsample so edge detection fits the budget (0 = never)
  double rank_share = 0.1;        ///< mean of the exponential rank draw, as a share of the primitives
  std::uint64_t seed = 1;         ///< random draws are reproducible per seed
  double collinear_angle = 0.26;  ///< radians; max deviation from opposite directions
  double collinear_offset = 3;    ///< pixels of lateral offset allowed, plus 10 % of the gap
  double l_min_angle = 0.35;      ///< radians; lines closer to parallel make no L-junction
  double max_gap_share = 1.0;     ///< junction gaps beyond this share of the line length (+5 px) are not junctions
  /// Shapes below this share of the best one's ranking score are not reported (chosen on mOSD
  /// learn: `docs/tuning.md#groupingparamsmin_relative_significance`).
  double min_relative_significance = 0.3;
  /// Shapes rank by significance × agreeing^agreement_weight, where agreeing counts the
  /// hypotheses (itself included) of the same class with centroid within 15 % of √area and area
  /// within 30 %: a shape that many groupings arrive at outranks a lone one. 0: off (chosen on
  /// mOSD learn and the synthetic scenes: `docs/tuning.md#groupingparamsagreement_weight`).
  double agreement_weight = 0;
  /// ...with significance first weighed by size: (significance × (outline area / image area)^area_weight)^(1 / (1 + area_weight)).
  /// Significance grows with the length of a shape's lines; an object's outline encloses far
  /// more area than the print, labels and reflections on it, which close just as well. The root
  /// keeps the score a length, so that min_relative_significance and attention act on it as on
  /// significance. 0 ranks by significance alone (chosen on mOSD learn:
  /// `docs/tuning.md#groupingparamsarea_weight`).
  double area_weight = 1.0;
  double max_shape_overlap = 0.3;  ///< a shape overlapping a more significant one by more IoU is masked
  /// A shape lying more than this share of its area inside a more significant one is masked:
  /// it is a part of that object, or print on it (1 = off; IoU alone misses a small label on a
  /// large box).
  double max_shape_containment = 0.8;
  /// A shape sharing an element (line, ellipse) with a more significant one is masked, unless
  /// their outlines overlap by at most this share of the smaller outline's area: then the shared
  /// line is the common border of two neighbouring objects, on either side of it (1 = shared
  /// elements never mask by themselves; 0 = any shared element masks).
  double shared_border_overlap = 0.1;
  double min_sphere_share = 0.02;  ///< spheres need a semi-minor axis of at least this share of the width
  double parallel_angle = 0.26;    ///< radians; "parallel" for rectangles, cylinders, cuboid arms
  int max_closure_lines = 14;      ///< closures of more lines are not searched
  double min_closure_area = 80;       ///< pixels²
  double min_closure_coverage = 0.6;  ///< share of a closure's contour explained by lines (not gaps)
  double corner_tolerance = 0.2;      ///< share of the shorter side for shared edges
  /// Stop the hierarchy at closures: no rectangles, flaps or cuboids from them. They feed nothing
  /// back, so the lines, junctions and closures are those of a full run; the assembly level's
  /// contour grouping, which reads only those, sets it.
  bool closures_only = false;
  bool silhouette_cuboids = true;     ///< a hexagonal closure with three pairs of parallel opposite sides is a cuboid
  bool two_face_cuboids = true;       ///< report a flap as a cuboid with two visible faces...
  double two_face_weight = 0.5;       ///< ...at this share of its significance (three-face cuboids win)
  double third_face_tolerance = 0.3;  ///< share of the longer free flap edge for the predicted far corner of a cuboid
  double arc_junction_angle = 0.8;    ///< radians; max tangent deviation at an arc junction
  double min_ellipse_support = 0.45;  ///< share of the circumference with edge pixels
  double min_ellipse_axis = 5;        ///< pixels (semi-minor)
  double min_rim_support =
      0;  ///< cylinders: share of the far rim's visible half with edge pixels (0 = no check; `docs/tuning.md#groupingparamsmin_rim_support`)
  bool rim_cylinders = true;          ///< cylinders from an ellipse and the edge support of its moved rim and sides (no side lines needed)
  double min_rim_edge_support = 0.5;  ///< share of the moved near rim, and of each side, with edge pixels
  double min_rim_contrast = 0.2;      ///< ...and by how much more than the same curves moved 3 px aside
  /// With upright known: predict a rim cylinder's bottom rim and sides in perspective from the
  /// top rim's circle on planes of the support plane's normal, rather than as the top rim moved
  /// down the image (which misses tall cylinders, whose bottom rim is wider in the image).
  bool perspective_rim = true;
  /// How many of the two sides of a rim cylinder must pass that test (the moved near rim always
  /// must): a handle, a label's edge or a neighbouring object often hides one side (chosen on
  /// mOSD learn: `docs/tuning.md#groupingparamsmin_rim_sides`).
  int min_rim_sides = 1;
  double cut_corner_share = 0.25;   ///< closure sides shorter than this share of a mean side are cut corners
  double min_run_turn = 2.6;        ///< radians a convex chain run must turn to be fitted with an ellipse
  double vertex_line_angle = 0.45;  ///< radians; lines at ellipse vertices vs the minor axis
  double sphere_min_axis_ratio = 0.8;  ///< spheres need an ellipse this close to a circle (minor / major axis)
  double sphere_min_support = 0.6;     ///< share of a sphere's ellipse that edge arcs must cover
  std::optional<Roi> attention;  ///< Gaussian attention, sigma = attention_sigma_share × width
  double attention_sigma_share = 0.25;  ///< attention's Gaussian sigma as a share of the image width
  /// The camera and the support plane's normal, when known (from the camera pose, or estimated
  /// from the depth image): the intrinsics of the input image and the plane's "up" in camera
  /// coordinates. Cylinders and cones stand upright on the plane, so their rim is a horizontal
  /// circle, imaged as an ellipse whose minor-to-major axis ratio is about |cos| of the angle
  /// between the view ray through its centre and the normal. A rim whose ratio is off by more
  /// than upright_tolerance of that value makes no cylinder or cone.
  struct Upright {
    Intrinsics K;                  ///< the input image's intrinsics
    Eigen::Vector3d up{0, -1, 0};  ///< the support plane's normal in camera coordinates (unit)
  };
  std::optional<Upright> upright;  ///< the camera and the plane's normal, when known
  double upright_tolerance = 0.3;  ///< relative; chosen on mOSD learn (`docs/tuning.md#groupingparamsupright_tolerance`)
  /// Depth of the same view, when known (rim_depth in depth_outline.hpp fills it from an RGB-D frame).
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
    Image<float> height;          ///< per input pixel: metres above the support plane, NaN where no depth
    double camera_height = 0;     ///< metres of the camera above the support plane (SupportPlane::d)
    Image<std::uint8_t> outline;  ///< the object outlines depth shows (depth_outline), input pixels
    double min_height_m = 0.02;   ///< a depth-only cylinder's rim is at least this high above the plane (metres)
    double max_spread_m = 0.02;   ///< ...and varies by at most this along the rim (interquartile, metres)
    double min_side_support = 0.5;  ///< share of a side's length the depth outline must follow
    double max_side_inset = 0.25;  ///< share of the width a side's outline may lie inside the side (a bowl's sides curve in)
  };
  std::shared_ptr<const RimDepth>
      rim_depth;  ///< e.g. std::make_shared<const RimDepth>(rim_depth(frame, plane)); shared, not copied with the parameters
  /// Where the support surface is seen, in input-image pixels (their convex hull counts): from
  /// the plane's inliers in a depth image (support_region in support_plane.hpp) or a known workspace
  /// projected into the image. When set, shapes must stand on it: a shape whose bottom outline
  /// point (largest image row) lies more than support_margin pixels outside the region is not
  /// reported, e.g. furniture behind the table. Empty: no check.
  std::vector<Vec2> support_region;
  double support_margin = 8;  ///< pixels; covers the sampling of a region from depth
};

}  // namespace gestalt::grouping2d
