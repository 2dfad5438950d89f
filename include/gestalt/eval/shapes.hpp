#pragma once
/// \file shapes.hpp
/// Scoring of 2D shape detection against per-pixel object ground truth (mOSD scheme: object k
/// owns labels 10k+10 … 10k+19, merged per object as L/10). Shapes and objects are matched one to
/// one (a shape detects at most one object, an object is detected by at most one shape) among
/// the pairs whose IoU of the shape's filled 2D outline with the object's mask is ≥ 0.5; a
/// detected object is a matched one and a correct shape a matched one, so a second shape on an
/// object counts against precision. Class-aware scoring also asks for the expected class where
/// one is known. And the 3D error of lifted shapes against the object's points. Pixels labelled
/// kUnscoredLabel (no valid depth; eval/ground_truth.hpp) belong to no object and to no shape's
/// area.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/core/mosd.hpp"
#include "gestalt/eval/objects.hpp"
#include "gestalt/grouping2d/detail/geometry.hpp"
#include "gestalt/grouping2d/grouper.hpp"
#include "gestalt/grouping2d/lift.hpp"
#include "gestalt/grouping2d/support_plane.hpp"

namespace gestalt {

/// A ground-truth object: its merged id (L/10), mask bounding box and pixel count.
struct GtObject {
  std::uint32_t id = 0;                            ///< merged ground-truth id (label / 10)
  int u0 = 0;                                      ///< bounding box: first column
  int v0 = 0;                                      ///< bounding box: first row
  int u1 = -1;                                     ///< bounding box: last column (inclusive)
  int v1 = -1;                                     ///< bounding box: last row (inclusive)
  std::size_t pixels = 0;                          ///< mask pixels
  std::optional<grouping2d::ShapeClass> expected;  ///< the class a correct shape must have, if known
};

/// Objects of an mOSD label image (labels >= 20), with at least min_pixels pixels.
inline std::vector<GtObject> gt_objects(const LabelImage& labels, std::size_t min_pixels = 50) {
  std::map<std::uint32_t, GtObject> m;
  for (int v = 0; v < labels.height(); ++v)
    for (int u = 0; u < labels.width(); ++u) {
      const std::uint32_t L = labels(u, v);
      if (L < 20 || L == kUnscoredLabel) continue;
      auto& o = m[L / 10];
      if (o.pixels == 0) {
        o.id = L / 10;
        o.u0 = o.u1 = u;
        o.v0 = o.v1 = v;
      }
      o.u0 = std::min(o.u0, u), o.u1 = std::max(o.u1, u), o.v0 = std::min(o.v0, v), o.v1 = std::max(o.v1, v);
      ++o.pixels;
    }
  std::vector<GtObject> out;
  for (auto& [id, o] : m)
    if (o.pixels >= min_pixels) out.push_back(o);
  return out;
}

/// IoU of every shape (rows) with every object (columns).
inline std::vector<std::vector<double>> shape_object_iou(const std::vector<grouping2d::Shape>& shapes, const std::vector<GtObject>& objects,
                                                         const LabelImage& labels) {
  std::vector<std::vector<double>> iou(shapes.size(), std::vector<double>(objects.size(), 0.0));
  Image<std::uint8_t> mask;
  for (std::size_t s = 0; s < shapes.size(); ++s) {
    grouping2d::detail::rasterize_polygon(shapes[s].outline, labels.width(), labels.height(), mask);
    std::size_t area = 0;
    std::map<std::uint32_t, std::size_t> inter;
    for (int v = 0; v < labels.height(); ++v)
      for (int u = 0; u < labels.width(); ++u) {
        const std::uint32_t L = labels(u, v);
        if (!mask(u, v) || L == kUnscoredLabel) continue;
        ++area;
        if (L >= 20) ++inter[L / 10];
      }
    for (std::size_t o = 0; o < objects.size(); ++o) {
      const std::size_t i = inter.count(objects[o].id) ? inter[objects[o].id] : 0;
      const double uni = double(area + objects[o].pixels - i);
      iou[s][o] = uni > 0 ? double(i) / uni : 0.0;
    }
  }
  return iou;
}

/// Whether shape sh matches object ob: its expected class (any class where none is expected)
/// and IoU >= min_iou, pixels counted as in shape_object_iou (the outline's scanline fill).
/// Cheap bounds reject most shapes before any pixel is filled, so it scales to the thousands of
/// candidates of a frame.
inline bool shape_matches(const grouping2d::Shape& sh, const GtObject& ob, const LabelImage& labels, double min_iou = 0.5) {
  if (ob.expected && *ob.expected != sh.cls) return false;
  const auto& p = sh.outline;
  if (p.size() < 3) return false;
  const double P = double(ob.pixels);
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const auto& q : p) x0 = std::min(x0, q.x()), y0 = std::min(y0, q.y()), x1 = std::max(x1, q.x()), y1 = std::max(y1, q.y());
  // Bounds first: the intersection is at most the pixels of the boxes' overlap (IoU <= I / P),
  // and the IoU at most the ratio of the areas; the filled pixels differ from the polygon's
  // area by less than its perimeter (+ 4).
  double A = std::abs(grouping2d::detail::polygon_area(p)), perimeter = 4;
  for (std::size_t i = 0, n = p.size(), j = n - 1; i < n; j = i++) perimeter += (p[i] - p[j]).norm();
  const double bw = std::min(x1, double(ob.u1)) - std::max(x0, double(ob.u0)) + 1;
  const double bh = std::min(y1, double(ob.v1)) - std::max(y0, double(ob.v0)) + 1;
  if (bw <= 0 || bh <= 0 || bw * bh < min_iou * P) return false;
  if (A + perimeter < min_iou * P || P < min_iou * (A - perimeter)) return false;
  std::size_t area = 0, inter = 0;
  grouping2d::detail::for_each_pixel_in_polygon(p, labels.width(), labels.height(), [&](int u, int v) {
    const std::uint32_t L = labels(u, v);
    if (L == kUnscoredLabel) return;
    ++area;
    if (L >= 20 && L / 10 == ob.id) ++inter;
  });
  const double uni = double(area) + P - double(inter);
  return uni > 0 && double(inter) >= min_iou * uni;
}

/// Per object: whether some shape matches it (shape_matches). Run over the unranked candidates
/// (AnytimeGrouper::candidate_shapes, in input-image pixels) it gives the detection a perfect
/// selection would reach: what ranking, masking and checks lose against what the grouping never
/// hypothesised.
inline std::vector<bool> objects_reached(const std::vector<grouping2d::Shape>& shapes, const std::vector<GtObject>& objects, const LabelImage& labels,
                                         double min_iou = 0.5) {
  std::vector<bool> reached(objects.size(), false);
  for (std::size_t o = 0; o < objects.size(); ++o)
    for (const auto& sh : shapes)
      if (shape_matches(sh, objects[o], labels, min_iou)) {
        reached[o] = true;
        break;
      }
  return reached;
}

/// Detection counts of one set of shapes on one frame.
struct ShapeScore {
  std::size_t objects = 0;             ///< ground-truth objects
  std::size_t detected = 0;            ///< objects matched by a shape of their expected class
  std::size_t detected_any_class = 0;  ///< objects matched by a shape of any class
  std::size_t shapes = 0;              ///< shapes reported
  std::size_t correct = 0;             ///< shapes matched to an object, class included
  std::size_t correct_any_class = 0;   ///< shapes matched to an object of any class
  std::vector<int> object_shape;       ///< per object: the class-aware matched shape, or −1
  /// Adds o's counts (not object_shape): the totals of several frames.
  ShapeScore& operator+=(const ShapeScore& o) {
    objects += o.objects, detected += o.detected, detected_any_class += o.detected_any_class;
    shapes += o.shapes, correct += o.correct, correct_any_class += o.correct_any_class;
    return *this;
  }
  /// detected / objects (0 without objects).
  double detection_rate() const { return objects ? double(detected) / double(objects) : 0.0; }
  /// correct / shapes (0 without shapes).
  double precision() const { return shapes ? double(correct) / double(shapes) : 0.0; }
  /// detected_any_class / objects.
  double detection_rate_any_class() const { return objects ? double(detected_any_class) / double(objects) : 0.0; }
  /// correct_any_class / shapes.
  double precision_any_class() const { return shapes ? double(correct_any_class) / double(shapes) : 0.0; }
};

namespace detail {
/// One-to-one matching of objects (rows) to shapes among the eligible pairs: the most pairs, and
/// of those the largest summed IoU (weight 1 + IoU, so one more pair outweighs any IoU gain).
/// Returns per object the matched shape or −1.
template <class Eligible>
std::vector<int> match_objects_to_shapes(const std::vector<std::vector<double>>& iou, std::size_t objects, std::size_t shapes, Eligible&& eligible) {
  std::vector<std::vector<double>> w(objects, std::vector<double>(shapes, 0.0));
  for (std::size_t o = 0; o < objects; ++o)
    for (std::size_t s = 0; s < shapes; ++s)
      if (eligible(o, s)) w[o][s] = 1.0 + iou[s][o];
  std::vector<int> m = hungarian_max(w, shapes);
  m.resize(objects, -1);
  for (std::size_t o = 0; o < objects; ++o)
    if (m[o] >= 0 && w[o][std::size_t(m[o])] <= 0) m[o] = -1;
  return m;
}
}  // namespace detail

/// Scores shapes against objects, matched one to one among the pairs with IoU ≥ min_iou;
/// class-aware where an object's expected class is set (the any-class figures match again
/// without that condition).
inline ShapeScore score_shapes(const std::vector<grouping2d::Shape>& shapes, const std::vector<GtObject>& objects, const LabelImage& labels,
                               double min_iou = 0.5) {
  ShapeScore sc;
  sc.objects = objects.size();
  sc.shapes = shapes.size();
  const auto iou = shape_object_iou(shapes, objects, labels);
  const auto overlaps = [&](std::size_t o, std::size_t s) { return iou[s][o] >= min_iou; };
  sc.object_shape = detail::match_objects_to_shapes(iou, objects.size(), shapes.size(), [&](std::size_t o, std::size_t s) {
    return overlaps(o, s) && (!objects[o].expected || *objects[o].expected == shapes[s].cls);
  });
  const std::vector<int> any = detail::match_objects_to_shapes(iou, objects.size(), shapes.size(), overlaps);
  for (std::size_t o = 0; o < objects.size(); ++o) {
    sc.detected += sc.object_shape[o] >= 0;
    sc.detected_any_class += any[o] >= 0;
  }
  sc.correct = sc.detected;  // one to one: every matched shape is a correct one
  sc.correct_any_class = sc.detected_any_class;
  return sc;
}

/// An object's exact box (camera frame), where it is known, as on synthetic scenes: centre of
/// the box, axes (columns: footprint axis 1, footprint axis 2, up), full extents along them.
struct TrueBox {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< centre of the box, metres
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< columns: footprint axis 1, footprint axis 2, up
  Eigen::Vector3d size = Eigen::Vector3d::Zero();      ///< full extents along the axes, metres
  bool has_yaw = true;  ///< false for bodies of revolution, whose footprint axes are arbitrary
};

/// 3D error of a lifted shape against the object's exact box.
struct ExactLiftError {
  double centroid_m = 0;  ///< distance between the lifted and the true box centres
  double size_m = 0;      ///< largest absolute difference of height and of the sorted footprint sides
  double yaw_rad = 0;     ///< footprint orientation error modulo a quarter turn (0 where the true box has no yaw)
};

/// The error of L against the exact box T.
inline ExactLiftError lift_error_exact(const grouping2d::LiftedShape& L, const TrueBox& T) {
  ExactLiftError e;
  e.centroid_m = (L.centroid - T.centroid).norm();
  const double l0 = std::min(L.size.x(), L.size.y()), l1 = std::max(L.size.x(), L.size.y());
  const double t0 = std::min(T.size.x(), T.size.y()), t1 = std::max(T.size.x(), T.size.y());
  e.size_m = std::max({std::abs(l0 - t0), std::abs(l1 - t1), std::abs(L.size.z() - T.size.z())});
  if (T.has_yaw) {
    // The lifted footprint axis in the true box's footprint coordinates; a box looks the same
    // turned by a quarter, so the angle is taken modulo pi/2 into [0, pi/4].
    const Eigen::Vector3d a = L.axes.col(0);
    const double ang = std::atan2(a.dot(T.axes.col(1)), a.dot(T.axes.col(0)));
    const double q = std::fmod(std::abs(ang), M_PI / 2);
    e.yaw_rad = std::min(q, M_PI / 2 - q);
  }
  return e;
}

/// 3D error of a lifted shape against the object's points (agreement with the visible points,
/// not accuracy: the lifted box is fitted to largely the same points): the ground-truth box is the
/// object's points expressed in the lifted shape's axes, its footprint their extent along the
/// two plane axes, its height their largest distance above the plane (the box stands on it).
struct LiftError {
  double centroid_m = 0;  ///< distance between lifted and ground-truth box centres
  double size_m = 0;      ///< largest absolute difference of the three sizes
};

/// The error of L on plane P against the points of object object_id (label / 10, parts 20 and
/// up) in f; nullopt when fewer than 10 of its points are valid.
inline std::optional<LiftError> lift_error(const grouping2d::LiftedShape& L, const grouping2d::SupportPlane& P, const RgbdFrame& f,
                                           const LabelImage& labels, std::uint32_t object_id) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  std::size_t n = 0;
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u) {
      if (labels(u, v) / 10 != object_id || labels(u, v) < 20 || !f.valid(u, v)) continue;
      const Eigen::Vector3d X = f.point(u, v).cast<double>();
      const Eigen::Vector3d c(L.axes.col(0).dot(X), L.axes.col(1).dot(X), P.distance(X));
      lo = lo.cwiseMin(c);
      hi = hi.cwiseMax(c);
      ++n;
    }
  if (n < 10) return std::nullopt;
  lo.z() = 0;  // the object stands on the plane
  const Eigen::Vector3d mid = 0.5 * (lo + hi), size = hi - lo;
  // Back to camera coordinates: X = a0 c0 + a1 c1 + n (c2 − d).
  const Eigen::Vector3d gt = L.axes.col(0) * mid.x() + L.axes.col(1) * mid.y() + P.n * (mid.z() - P.d);
  LiftError e;
  e.centroid_m = (gt - L.centroid).norm();
  e.size_m = (size - L.size).cwiseAbs().maxCoeff();
  return e;
}

}  // namespace gestalt
