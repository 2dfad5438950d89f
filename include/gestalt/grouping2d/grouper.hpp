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
#include <unordered_set>
#include <utility>
#include <vector>

#include "gestalt/core/disjoint_sets.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/core/intrinsics.hpp"
#include "gestalt/core/random.hpp"
#include "gestalt/core/rounding.hpp"
#include "gestalt/grouping2d/detail/geometry.hpp"
#include "gestalt/grouping2d/detail/upright.hpp"
#include "gestalt/grouping2d/grouping_params.hpp"
#include "gestalt/grouping2d/grouping_result.hpp"
#include "gestalt/grouping2d/edge_chains.hpp"
#include "gestalt/grouping2d/ellipse_fit.hpp"
#include "gestalt/grouping2d/segments.hpp"
#include "gestalt/signal/image_filters.hpp"

namespace gestalt::grouping2d {

/// Incremental, anytime grouping of one grey image (values in [0, 255]).
class AnytimeGrouper {
public:
  /// A search line: a ray from a primitive's end (tangential) or vertex (normal), grown one pixel
  /// at a time. owner_kind: 0 line, 1 arc, 2 ellipse.
  struct SearchLine {
    int owner = -1;                ///< the primitive it grows from
    std::uint8_t owner_kind = 0;   ///< 0 line, 1 arc, 2 ellipse
    std::uint8_t end = 0;          ///< the owner's end (or vertex) it starts at
    std::uint8_t normal = 0;       ///< 1: grown along the normal at a vertex; 0: tangential
    Vec2 origin{0, 0};             ///< where it starts, pixels
    Vec2 dir{1, 0};                ///< its direction (unit)
    int length = 0;                ///< pixels grown so far
    Eigen::Vector2i last{-1, -1};  ///< the last pixel it reached
    bool done = false;             ///< reached the image border
  };

  /// The clock of deadlines.
  using Clock = std::chrono::steady_clock;

  /// Edges, chains, lines and arcs of the image, ready to run. Throws InvalidArgument on bad
  /// parameters. An image without structure gives a grouper with nothing to do. A deadline
  /// bounds this preprocessing too.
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
  /// colour edges, e.g. the straight object outlines depth shows (depth_lines in depth_outline.hpp). They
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

  GroupingParams params;  ///< the grouping's parameters, checked by the constructors

  /// Grows up to n search-line steps; returns how many were done (fewer once exhausted).
  std::size_t run_steps(std::size_t n) {
    std::size_t k = 0;
    while (k < n && step()) ++k;
    return k;
  }

  /// Grows search lines for ms milliseconds of wall-clock time (or until exhausted).
  std::size_t run_for(double ms);

  bool exhausted() const { return active_.empty(); }  ///< every search line has reached the image border
  std::size_t steps() const { return steps_; }        ///< search-line steps grown so far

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
  /// DepthCheck (depth_check.hpp) returns a weight: the share of a shape's outline that shows a depth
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
  void carry_over(GroupingResult& cut, const GroupingResult& earlier) const;

  /// The same, calling accept only until deadline: then the shapes settled so far are reported
  /// (weighed in full, ranked and masked like the others), the rest are not, and
  /// GroupingResult::poll_cut is set. detect_shapes_anytime polls so, within each budget.
  template <class Accept>
  GroupingResult results(Accept&& accept, Clock::time_point deadline) const;

  // Everything found so far (processing-resolution pixels), for overlays and tests.
  const Image<std::uint8_t>& edges() const { return edges_; }            ///< the Canny edges (255 on an edge)
  const std::vector<EdgeChain>& chains() const { return chains_; }       ///< the linked edge chains
  const std::vector<Line>& lines() const { return lines_; }              ///< the lines, then the halves T-junctions split off
  const std::vector<Arc>& arcs() const { return arcs_; }                 ///< the arcs
  const std::vector<Ellipse>& ellipses() const { return ellipses_; }     ///< the ellipses formed so far
  const std::vector<Junction>& junctions() const { return junctions_; }  ///< the junctions found so far
  const std::vector<Closure>& closures() const { return closures_; }     ///< every closure found so far (unmasked)
  const std::vector<Rectangle>& rectangles() const { return rects_; }    ///< every rectangle found so far (unmasked)
  const std::vector<Flap>& flaps() const { return flaps_; }              ///< every flap found so far
  /// Every shape hypothesis found so far, unranked and unmasked (processing resolution).
  const std::vector<Shape>& candidate_shapes() const { return shapes_; }
  /// The score results() ranks candidate i by before any check weighs it (its significance
  /// weighed by size, agreement and attention); −1 when it does not stand on the support region.
  double ranking_score(std::size_t i) const {
    gestalt::detail::require(i < shapes_.size(), "AnytimeGrouper::ranking_score: no such candidate");
    return ranking_score(i, params.support_region.empty() ? std::vector<Vec2>{} : detail::convex_hull(params.support_region));
  }
  const std::vector<SearchLine>& search_lines() const { return sls_; }  ///< every search line, grown or not
  /// The line that line l was split from (T-junctions split lines into virtual halves, appended
  /// to lines()); l itself for a line of the input or the edges.
  int line_origin(int l) const {
    gestalt::detail::require(l >= 0 && std::size_t(l) < lines_.size(), "AnytimeGrouper::line_origin: no such line");
    return root(l);
  }
  double scale() const { return scale_; }  ///< input pixels per processing pixel (1: full resolution)
  int width() const { return W_; }         ///< processing-resolution width
  int height() const { return H_; }        ///< processing-resolution height

private:
  /// Whether kept shape k masks shape s by the rules of results(): a shared element (unless the
  /// two lie on either side of it, overlapping by at most shared_border_overlap of the smaller),
  /// an IoU above max_shape_overlap, or s lying inside k (max_shape_containment). Areas are
  /// compared as ratios, so input-image and processing coordinates give the same answer.
  bool masks(const Shape& k, const Shape& s) const;
  // results(), step by step (impl/selection.hpp).
  struct Selection;
  GroupingResult poll_counts() const;
  Selection rank_candidates(GroupingResult& r) const;
  Shape in_input(const Shape& s, double score) const;
  template <class Accept>
  void select_weighed(Selection& sel, Accept&& accept, Clock::time_point deadline) const;
  template <class Accept>
  void select_checked(Selection& sel, Accept&& accept, Clock::time_point deadline) const;
  void mask_closures_and_rectangles(GroupingResult& r) const;

  /// Given lines are drawn pixel by pixel, so one far outside the image would take for ever:
  /// their end points must be finite and within four image sizes (+16 px) of the image. Lines
  /// without a significance get their length.
  static void require_near(std::vector<Line>& lines, int width, int height, const char* what);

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

  void validate() const;

  /// With GroupingParams::upright: whether ellipse e (processing coordinates) has the axis ratio
  /// of a horizontal circle on the support plane seen from the camera.
  bool upright_rim(const Ellipse& e) const;

  /// ranking_score(i) with the support region's hull given (empty: none).
  double ranking_score(std::size_t i, const std::vector<Vec2>& region) const;

  /// Whether shape s (processing coordinates) has its bottom outline point on the support
  /// region (input coordinates, convex) or within support_margin of it.
  bool stands_on(const std::vector<Vec2>& region, const Shape& s) const;

  bool past_deadline() const { return deadline_ != Clock::time_point::max() && Clock::now() >= deadline_; }

  /// The image to process: in itself, or area-averaged down into small by the integer factor
  /// that brings it within params.max_width (which becomes scale_).
  template <class Pixel>
  const Image<Pixel>* scaled(const Image<Pixel>& in, Image<Pixel>& small);

  /// Chains, lines and arcs, then the search structures; a phase that would start after the
  /// deadline is skipped, leaving a valid grouper with less (or nothing) to do.
  void from_edges();

  static void downsample(const Image<Rgb8>& in, int f, Image<Rgb8>& out);

  static void downsample(const Image<float>& in, int f, Image<float>& out);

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
  double weighted(double sig, const Vec2& at) const;
  int root(int l) const { return parent_[std::size_t(l)] < 0 ? l : root(parent_[std::size_t(l)]); }

  void init();

  int add_sl(int owner, int kind, int end, int normal, const Vec2& origin, const Vec2& dir);

  void add_searchable(Searchable s);

  void push_vote(int u, int v, std::int32_t id) {
    const std::size_t k = head_.index(u, v);
    votes_.push_back({id, head_[k]});
    head_[k] = std::int32_t(votes_.size()) - 1;
  }

  void draw_body(int li);

  /// One step: draw a primitive by exponential rank, grow each of its search lines one pixel.
  bool step();

  bool grow(int s);

  /// Looks at what lies under the new pixel and across a band of search_band pixels to either
  /// side (search lines one pixel wide would slip past near-collinear ones), then votes.
  void visit(int s, int u, int v);

  // ---- junction creation -------------------------------------------------------------------

  void hit(int s, std::int32_t other, const Vec2& at);

  bool known(Junction::Kind k, int a, int ea, int b, int eb);

  int add_junction(const Junction& j);

  bool collinearity(int l, int el, int m, int em);

  bool l_junction(int l, int el, int m, int em);

  /// A tangential search line of l hit the body of m: a T-junction, replaced by two
  /// L-junctions with the halves of m and a collinearity between the halves.
  void t_junction(int l, int el, int m, const Vec2& at);

  /// A half of line `parent` (split at a T-junction). The end it shares with the parent is the
  /// same line end for junctions and closures: what meets the parent there meets the half too.
  int add_virtual_line(const Line& l, int parent);

  void on_line_junction(int id);

  // ---- closures (Dijkstra on the line / junction graph, consistent turning) ------------------

  /// Signed turning angle of going out of line x at end ex and into line y at end ey.
  double turning_angle(int x, int ex, int y, int ey) const {
    const Vec2 o = outward_[std::size_t(2 * x + ex)], i = -outward_[std::size_t(2 * y + ey)];
    return std::atan2(detail::cross2(o, i), o.dot(i));
  }

  void find_closure(int jid, int sense);
  /// find_closure's per-node state (by 2 · line + end), kept across its calls: valid where a
  /// node's stamp is the current search's.
  struct ClosureSearch {
    std::vector<double> dist, turned;
    std::vector<std::pair<int, int>> prev;  // node -> (previous node, junction)
    std::vector<int> depth;
    std::vector<std::uint32_t> stamp;
    std::uint32_t search = 0;
    std::vector<std::pair<double, int>> queue;
  } closure_search_;

  // ---- rectangles, flaps, cuboids ----------------------------------------------------------

  static double angle_between(const Vec2& a, const Vec2& b) {  // of undirected lines, [0, π/2]
    const double c = std::abs(a.normalized().dot(b.normalized()));
    return std::acos(std::min(1.0, c));
  }

  /// Restores one cut corner of a convex polygon meant to have `sides` sides: the shortest side,
  /// if shorter than cut_corner_share of the mean side, gives way to the intersection of its
  /// neighbours (a worn or occluded corner). False when there is none to restore.
  bool restore_cut_corner(std::vector<Vec2>& P, int sides) const;

  void on_closure(int ci);

  /// A box seen from above shows three faces whose outline is a hexagon with three pairs of
  /// parallel opposite sides (exactly so under parallel projection): such a closure is a cuboid
  /// even where its inner edges are too weak or cluttered to close the faces on their own. Its
  /// significance is the closure's (one contour), so three closed faces outrank it.
  void cuboid_from_silhouette(int ci, const std::vector<Vec2>& H);

  static Vec2 rcentre(const Rectangle& r) { return 0.25 * (r.corners[0] + r.corners[1] + r.corners[2] + r.corners[3]); }
  static std::vector<Vec2> rpoly(const Rectangle& r) { return {r.corners.begin(), r.corners.end()}; }

  /// Side of rectangle R (0..3, side k runs from corner k to k+1) nearest to point q.
  static int nearest_side(const Rectangle& R, const Vec2& q);

  /// Two rectangles on opposite sides of a shared edge: they share a line primitive, or a side
  /// of one matches a side of the other end to end.
  void try_flap(int a, int b);

  void on_flap(int f);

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
  std::optional<std::array<long, 4>> far_corner_cells(int f, int k) const;
  void index_flap_far_corners(int f);

  /// The far corner of the third face a flap predicts from its shared corner k (0 or 1): E the
  /// shared corner, A its other neighbour on the first rectangle, B on the second; Fp = A + B −
  /// E, within tol of which an L-junction closes the cuboid.
  struct FarCorner {
    Vec2 E, A, B, Fp;
    double tol = 0;
  };
  FarCorner flap_far_corner(const Flap& F, int k) const;

  /// A flap plus an L-junction at the predicted far corner of the third face, its arms parallel
  /// to the flap edges that leave the shared corner.
  void cuboid_from_flap_and_l(int f, int jid);

  void add_cuboid(const std::vector<Vec2>& pts, std::vector<int> el, double sig, int faces = 3);

  /// Adds a shape hypothesis and, when agreement is weighted, counts agreement
  /// (Shape::agreeing) between it and those already found, through a grid over
  /// (class, area bin, centroid cell).
  void add_shape(Shape s);

  // ---- arcs, ellipses, cylinders, cones, spheres -------------------------------------------

  int arc_root(int a) { return arc_sets_.find(a); }

  void arc_junction(int a, int ea, int b, int eb);

  void try_ellipse(const std::vector<int>& group);

  /// Convex runs of a chain: maximal pieces whose tangent turns one way without corners,
  /// turning at least min_run_turn in all. Such a run is a convex arc group by itself (its arcs
  /// meet without gaps), whether Rosin & West described it by arcs or by short lines.
  void chain_convex_runs(int ci);

  /// Splits P into convex runs and fits ellipses to those turning enough; with find_break, only
  /// returns the pixel index of the first break (0 when there is none).
  int convex_runs(const std::vector<Eigen::Vector2i>& P, int ci, bool find_break);

  void try_ellipse_points(const std::vector<Vec2>& pts, const std::vector<int>& key);

  /// An edge pixel within one pixel (3 × 3) of q.
  bool edge_near(const Vec2& q) const;

  /// An upright cylinder seen from above: the ellipse is its top rim; the bottom rim is the same
  /// ellipse moved down the image along the minor axis by the projected height h, of which the
  /// near half is visible, and the sides run from the vertices straight down by h. Edge pixels
  /// are searched for both: the largest h at which the moved near half and both sides have edge
  /// pixels along at least min_rim_edge_support of their length, and min_rim_contrast more than
  /// the same curves moved 3 px aside (texture has edges everywhere; a real rim or side stands
  /// out), makes a cylinder; of the sides, min_rim_sides must pass. This needs no side lines to have been grouped (on printed cans and
  /// tins they break into many pieces) and finds the bottom rim where its arcs never met the
  /// ellipse.
  void cylinder_from_rim(int ei);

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
  bool add_rim_cylinder(int ei, const std::vector<Vec2>& bottom, std::vector<Vec2> corners, double support);

  /// The 3D circle of ellipse ei as an upright top rim (circle_from_ellipse on a plane
  /// up·X = −1): centre C, radius r, w horizontal from the camera's foot towards it and lat
  /// horizontal across the view; nullopt where it cannot be set up.
  struct RimCircle {
    Eigen::Vector3d C, w, lat, up;
    double r = 0;
  };
  std::optional<RimCircle> rim_circle(int ei) const;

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
  bool cylinder_from_rim_perspective(int ei);

  /// The height, in units of the rim plane's distance, of the upright cylinder whose top rim is
  /// the circle (C, r) of circle_from_ellipse (w horizontal towards it, lat across the view),
  /// measured in GroupingParams::rim_depth: over the rim's near half (n of 2n points), the
  /// highest depth within 2 px of each point (the lip stands above the inside and the outside of
  /// a mug or bowl), its median the rim's height above the plane. nullopt where fewer than half
  /// the points have depth, the height is below min_height_m or varies by more than max_spread_m.
  std::optional<double> rim_depth_height(const Eigen::Vector3d& C, double r, const Eigen::Vector3d& w, const Eigen::Vector3d& lat, int n) const;

  /// cylinder_from_rim with the rim's height from depth (GroupingParams::rim_depth): the top rim
  /// is the circle of cylinder_from_rim_perspective, scaled so that its height above the support
  /// plane is the one depth shows along its near half; the cylinder stands on the plane. Its
  /// sides and near bottom half are checked against the depth outline, not the colour edges.
  /// Returns whether it made a cylinder.
  bool cylinder_from_rim_depth(int ei);

  void ellipse_junction_body(const SearchLine& A, int m);

  void ellipse_junction(const SearchLine& A, int l, int el);

  /// Extended ellipse: lines leaving both vertices to the same side. Parallel lines of similar
  /// length make a cylinder; lines converging to an apex make a cone.
  void extended_ellipse(int ei, int jid);

  Clock::time_point deadline_ = Clock::time_point::max();
  int W_ = 0, H_ = 0;
  double scale_ = 1;
  Image<std::uint8_t> edges_;
  std::vector<EdgeChain> chains_;
  std::vector<Line> lines_;
  std::vector<Line> extra_lines_;  // given lines, added to those of the edges in from_edges()
  std::vector<int> parent_;  // virtual (T-split) lines point at the line they split
  std::vector<Vec2> outward_;  // by 2 * line + end: lines_[line].outward(end), for the closures' search
  std::vector<Arc> arcs_;
  gestalt::detail::DisjointSets arc_sets_{0, {}};  ///< convex arc groups (arcs joined by arc junctions)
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
  /// Hash of a junction's key (kind, a, ea, b, eb) for junction_keys_.
  struct JunctionKeyHash {
    std::size_t operator()(const std::tuple<int, int, int, int, int>& k) const {
      std::uint64_t h = 0;
      for (const int x : {std::get<0>(k), std::get<1>(k), std::get<2>(k), std::get<3>(k), std::get<4>(k)})
        h = (h ^ std::uint64_t(std::uint32_t(x))) * 0x100000001b3ull;
      return std::size_t(h ^ (h >> 29));
    }
  };
  std::unordered_set<std::tuple<int, int, int, int, int>, JunctionKeyHash> junction_keys_;  // every junction tried (known())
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

}  // namespace gestalt::grouping2d

// The modules of AnytimeGrouper, one file each.
#include "gestalt/grouping2d/impl/search_lines.hpp"
#include "gestalt/grouping2d/impl/junctions.hpp"
#include "gestalt/grouping2d/impl/closures.hpp"
#include "gestalt/grouping2d/impl/cuboids.hpp"
#include "gestalt/grouping2d/impl/ellipses.hpp"
#include "gestalt/grouping2d/impl/cylinders.hpp"
#include "gestalt/grouping2d/impl/selection.hpp"

namespace gestalt::grouping2d {

}  // namespace gestalt::grouping2d
