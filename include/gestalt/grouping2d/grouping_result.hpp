#pragma once
/// \file grouping_result.hpp
/// What the anytime grouping finds: junctions, closures, rectangles, flaps, the shapes
/// (cuboids, cylinders, cones, spheres) and a poll's GroupingResult.
#include <array>
#include <cstddef>
#include <type_traits>
#include <utility>
#include <vector>

#include "gestalt/grouping2d/ellipse_fit.hpp"
#include "gestalt/grouping2d/segments.hpp"

namespace gestalt::grouping2d {

/// A junction between two primitives. For line junctions a/b are line indices and ea/eb their
/// ends (0 or 1); for arc junctions arc indices; for ellipse junctions a is the ellipse, ea the
/// vertex, b the line and eb its end at the vertex. turn is the turning sign (+1/−1) of going
/// along a out of end ea and into b at end eb (0 for collinearities).
struct Junction {
  /// What joins the two primitives.
  enum class Kind {
    collinearity,     ///< two lines continuing each other
    l_junction,       ///< two lines meeting at a corner
    t_junction,       ///< a line ending on another one's interior
    arc_junction,     ///< two arcs continuing each other
    ellipse_junction  ///< a line leaving an ellipse at a vertex
  };
  Kind kind = Kind::l_junction;  ///< what joins a and b
  int a = -1;                    ///< the first primitive (see the struct comment)
  int ea = 0;                    ///< a's end (ellipse junctions: the vertex)
  int b = -1;                    ///< the second primitive
  int eb = 0;                    ///< b's end at the junction
  Vec2 point{0, 0};              ///< where the junction is, in image pixels
  double gap = 0;                ///< pixels between the primitive ends and the junction point
  int turn = 0;                  ///< turning sign, +1/−1 (0 for collinearities)
  int side = 0;  ///< ellipse junctions: side of the major axis the line leaves to (+1/−1)
};

/// A convex closed contour of lines joined by L-junctions and collinearities.
struct Closure {
  std::vector<int> lines;      ///< its lines, in order around the contour
  std::vector<int> entry;      ///< per line, the end (0 or 1) it is entered at
  std::vector<int> junctions;  ///< the junctions between consecutive lines, in order
  std::vector<Vec2> polygon;   ///< corner points (convex)
  double significance = 0;     ///< how unlikely the closure is by accident (higher: more significant)
};

/// A closure with four L-junction corners and at least one pair of parallel opposite sides.
struct Rectangle {
  int closure = -1;             ///< the closure it was found as (index into GroupingResult::closures' source list)
  std::array<Vec2, 4> corners;  ///< its corners in order around it, image pixels
  std::vector<int> lines;       ///< the lines of its sides
  double significance = 0;      ///< how unlikely the rectangle is by accident (higher: more significant)
};

/// Two rectangles sharing an edge: side s0 of r0 is side s1 of r1.
struct Flap {
  int r0 = -1;              ///< the first rectangle
  int r1 = -1;              ///< the second rectangle
  int s0 = 0;               ///< the shared side's index (0–3) in r0
  int s1 = 0;               ///< the shared side's index (0–3) in r1
  double significance = 0;  ///< the two rectangles' significance combined
};

/// The classes of the shapes returned as results.
enum class ShapeClass { cuboid, cylinder, cone, sphere };

/// The class's name as written in JSON and reports: "cuboid", "cylinder", "cone", "sphere".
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
  ShapeClass cls = ShapeClass::cuboid;  ///< its class
  std::vector<Vec2> outline;            ///< convex 2D outline, image pixels
  std::vector<Vec2> corners;            ///< class-specific corners (see the struct comment)
  Ellipse ellipse;          ///< cylinder, cone and sphere
  int faces = 0;            ///< cuboid: visible faces found (3, or 2 for a flap whose third face is hidden)
  double significance = 0;  ///< in results(): the ranking score (weighed by size, with agreement and attention)
  /// Hypotheses of the same class at about the same place and size, itself included. Counted
  /// only when GroupingParams::agreement_weight > 0 (otherwise 1: the count costs steps).
  int agreeing = 1;
  std::vector<int> elements;  ///< primitives it uses: lines as their index, ellipses as −1 − index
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
  std::vector<Shape> shapes;          ///< shapes found, most significant first, masked
  std::vector<Closure> closures;      ///< closures found, most significant first, masked
  std::vector<Rectangle> rectangles;  ///< rectangles found, most significant first, masked
  std::size_t lines = 0;              ///< lines fitted to the edge chains
  std::size_t arcs = 0;               ///< arcs fitted to the edge chains
  std::size_t ellipses = 0;           ///< ellipses formed from arc groups
  std::size_t junctions = 0;          ///< junctions found so far
  std::size_t steps = 0;              ///< search-line growth steps run so far
  bool exhausted = false;  ///< every search line has grown to the image border
  double scale = 1;        ///< coordinates are in the input image; processing ran at 1/scale
  /// The poll reached its deadline before checking every shape that could be reported: the
  /// shapes are those it had settled by then (AnytimeGrouper::results with a deadline).
  bool poll_cut = false;
  /// Of the shapes, how many (the last ones) were carried over from an earlier poll because
  /// this one was cut (AnytimeGrouper::carry_over; detect_shapes_anytime does so).
  std::size_t carried = 0;
};

}  // namespace gestalt::grouping2d
