#pragma once
/// \file composite.hpp
/// Copy-paste augmentation of labelled RGB-D frames: more pairs of touching objects for training
/// the grouping classifier (paste_object), and objects cut in two by an occluder in front of them
/// for the assembly level (occlude_object).
///
/// The mOSD learn split has few borders between two objects: of its 1 154 neighbouring surface
/// pairs, 376 are object–table and only 75 object–object (boxes side by side, stacked, occluded).
/// Crowded scenes are made of the latter, and a classifier that has seen so few of them calls
/// most of them "same object". paste_object() takes a real object out of one labelled frame and
/// stands it on the table of another, touching one of that frame's objects, so that the classifier
/// learns from real colours, textures and Kinect noise on both sides of the new border.
///
/// Geometry: the source's table plane and camera foot point (the camera centre projected onto the
/// table) are mapped onto the destination's; the object is then turned about the table normal
/// through the foot point and shifted a little along the ray from it. The turn is exactly a pan of
/// the camera, so the camera sees the same side of the object it saw in the source frame (no
/// hidden faces come into view); the small radial shift changes the viewing elevation by a few
/// degrees. The object is slid sideways towards a target object until the gap between them falls
/// below PasteParams::gap and is rendered with a z-buffer (nearer points win, single missing
/// pixels inside it are filled), so it occludes and is occluded correctly.
///
///   auto r = gestalt::paste_object(dst, src, /*object*/ 3, /*seed*/ 7);
///   if (r) { /* r->frame: dst with the object added under label 10 · r->object_id */ }
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/pca.hpp"
#include "gestalt/core/mosd.hpp"
#include "gestalt/core/random.hpp"

namespace gestalt {

/// A table plane n·p + offset = 0 (metres), the unit normal n towards the camera.
struct TablePlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit normal, towards the camera
  double offset = 0;                                  ///< the plane's offset (metres)
  double rms = 0;           ///< RMS distance of the table points to the plane (metres)
  std::size_t points = 0;   ///< table points used
  /// Signed distance (metres), positive on the camera's side.
  double distance(const Eigen::Vector3d& p) const { return normal.dot(p) + offset; }
  /// The camera centre projected onto the plane.
  Eigen::Vector3d foot() const { return -offset * normal; }
};

/// Least-squares plane through the table pixels (mOSD labels 1–9) of a labelled frame; nullopt
/// without labels or with fewer than 500 valid table pixels.
inline std::optional<TablePlane> fit_table_plane(const LabeledFrame& lf) {
  if (lf.labels.empty()) return std::nullopt;
  detail::require(lf.labels.width() == lf.frame.width() && lf.labels.height() == lf.frame.height(),
                  "fit_table_plane: labels and frame differ in size");
  const detail::PointScatter ps = detail::point_scatter([&](auto&& fn) {
    for (std::size_t i = 0; i < lf.labels.size(); ++i)
      if (gt_object_id(lf.labels[i]) == 1 && lf.frame.valid(i)) fn(Eigen::Vector3d(lf.frame.point(i).cast<double>()));
  });
  const std::size_t n = ps.n;
  if (n < 500) return std::nullopt;
  const Eigen::Vector3d& c = ps.mean;
  const auto es = ps.solve();
  TablePlane t;
  t.normal = es.eigenvectors().col(0);
  if (t.normal.dot(-c) < 0) t.normal = -t.normal;
  t.offset = -t.normal.dot(c);
  t.rms = std::sqrt(std::max(0.0, es.eigenvalues()(0)) / double(n));
  t.points = n;
  return t;
}

/// Parameters of paste_object() and pasteable_objects().
struct PasteParams {
  double gap = 0.003;                   ///< the slid object stops when it comes this close (metres) to an object
  std::size_t min_object_pixels = 800;  ///< smaller objects are not pasted
  double max_table_rms = 0.01;          ///< frames whose table is not this flat (metres RMS) are not used
  double standing_distance = 0.015;     ///< an object stands on the table if points lie this close to it (metres)
  double max_radial_shift = 0.5;        ///< radial shift, as a share of the two objects' radii summed
  double occluder_step = 0.015;         ///< an object's pixel this much nearer (metres) beside another occludes it
  int attempts = 12;                    ///< placements tried before giving up
  std::size_t sample_points = 400;      ///< object points used for the contact test
};

namespace detail {
struct ObjectPoints {
  std::vector<Eigen::Vector3d> points;
  std::vector<Rgb8> colors;
};
inline ObjectPoints object_points(const LabeledFrame& lf, std::uint32_t object) {
  ObjectPoints o;
  for (std::size_t i = 0; i < lf.labels.size(); ++i)
    if (gt_object_id(lf.labels[i]) == object && lf.frame.valid(i)) {
      o.points.push_back(lf.frame.point(i).cast<double>());
      o.colors.push_back(lf.frame.has_color() ? lf.frame.color(i) : Rgb8{128, 128, 128});
    }
  return o;
}
/// A frame that owns its memory with the points, colours and intrinsics of f (which may view
/// caller memory).
inline RgbdFrame owned_copy(const RgbdFrame& f) {
  RgbdFrame o = RgbdFrame::allocate(f.width(), f.height(), f.has_color());
  o.intrinsics = f.intrinsics;
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u) {
      o.set_point(u, v, f.point(u, v));
      if (f.has_color()) o.set_color(u, v, f.color(u, v));
    }
  o.update_validity();
  return o;
}
/// Every step-th element of pts (at least one when pts is non-empty).
inline std::vector<Eigen::Vector3d> subsample(const std::vector<Eigen::Vector3d>& pts, std::size_t want) {
  std::vector<Eigen::Vector3d> out;
  if (pts.empty()) return out;
  const std::size_t step = std::max<std::size_t>(1, pts.size() / std::max<std::size_t>(want, 1));
  for (std::size_t i = 0; i < pts.size(); i += step) out.push_back(pts[i]);
  return out;
}
}  // namespace detail

/// Objects (gt_object_id ≥ 2) of a labelled frame that paste_object() can take: at least
/// min_object_pixels, standing on the table, not cut by the image border, and not occluded: no
/// other object's pixel beside it is nearer by more than occluder_step (an occluder would have
/// cut a piece out of it; objects merely touching it are fine).
inline std::vector<std::uint32_t> pasteable_objects(const LabeledFrame& lf, const PasteParams& p = {}) {
  std::vector<std::uint32_t> out;
  const auto table = fit_table_plane(lf);
  if (!table || table->rms > p.max_table_rms) return out;
  const int W = lf.frame.width(), H = lf.frame.height();
  std::uint32_t max_id = 0;
  for (std::size_t i = 0; i < lf.labels.size(); ++i) max_id = std::max(max_id, gt_object_id(lf.labels[i]));
  std::vector<std::size_t> pixels(max_id + 1, 0), standing(max_id + 1, 0);
  std::vector<char> spoiled(max_id + 1, 0);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
      const std::uint32_t g = gt_object_id(lf.labels[i]);
      if (g < 2 || !lf.frame.valid(i)) continue;
      ++pixels[g];
      if (std::abs(table->distance(lf.frame.point(i).cast<double>())) < p.standing_distance) ++standing[g];
      if (u < 2 || v < 2 || u >= W - 2 || v >= H - 2) spoiled[g] = 1;
      const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
      for (int k = 0; k < 4; ++k) {
        const int uu = u + du[k], vv = v + dv[k];
        if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
        const std::uint32_t h = gt_object_id(lf.labels(uu, vv));
        if (h >= 2 && h != g && lf.frame.valid(uu, vv) &&
            lf.frame.point(uu, vv).z() < lf.frame.point(u, v).z() - float(p.occluder_step))
          spoiled[g] = 1;
      }
    }
  for (std::uint32_t g = 2; g <= max_id; ++g)
    if (pixels[g] >= p.min_object_pixels && !spoiled[g] && standing[g] >= std::max<std::size_t>(20, pixels[g] / 100)) out.push_back(g);
  return out;
}

/// What paste_object() and occlude_object() made.
struct PasteResult {
  LabeledFrame frame;           ///< dst with the pasted object (label 10 · object_id)
  std::uint32_t object_id = 0;  ///< gt_object_id of the pasted object in frame
  std::uint32_t touching = 0;   ///< paste_object: gt_object_id of the dst object it touches (the first one met while sliding)
  std::uint32_t occluded = 0;   ///< occlude_object: gt_object_id of the dst object it cuts in two
};

namespace detail {
/// What paste_object() and occlude_object() share: the source object moved onto dst's table, the
/// polar placement about dst's camera foot point, the contact test against dst's objects, the
/// image and table checks, and the z-buffered rendering.
class PasteScene {
public:
  /// false when a frame has no usable table, the object is too small, or dst has no object of
  /// at least min_object_pixels.
  bool init(const LabeledFrame& dst, const LabeledFrame& src, std::uint32_t object, const PasteParams& p) {
    dst_ = &dst;
    p_ = &p;
    const auto td = fit_table_plane(dst), ts = fit_table_plane(src);
    if (!td || !ts || td->rms > p.max_table_rms || ts->rms > p.max_table_rms) return false;
    table_ = *td;
    obj_ = object_points(src, object);
    if (obj_.points.size() < p.min_object_pixels) return false;
    // Source table and foot point onto the destination's.
    const Eigen::Matrix3d R0 = Eigen::Quaterniond::FromTwoVectors(ts->normal, td->normal).toRotationMatrix();
    const Eigen::Vector3d fs = ts->foot();
    fd_ = td->foot();
    n_ = td->normal;
    e1_ = n_.unitOrthogonal();
    e2_ = n_.cross(e1_);
    aligned_.resize(obj_.points.size());
    for (std::size_t i = 0; i < aligned_.size(); ++i) aligned_[i] = R0 * (obj_.points[i] - fs) + fd_;
    footprint(aligned_, rs_, phis_, rads_);
    if (!(rs_ > 0.05)) return false;
    // Destination objects: candidates to place against, and obstacles for the contact test.
    for (std::size_t i = 0; i < dst.labels.size(); ++i) max_id_ = std::max(max_id_, gt_object_id(dst.labels[i]));
    for (std::uint32_t g = 2; g <= max_id_; ++g) {
      const ObjectPoints o = object_points(dst, g);
      if (o.points.size() >= p.min_object_pixels) targets_.push_back(g);
      const auto sub = subsample(o.points, 1500);
      obstacles_.insert(obstacles_.end(), sub.begin(), sub.end());
      obstacle_id_.resize(obstacles_.size(), g);
    }
    if (targets_.empty()) return false;
    sample_ = subsample(aligned_, p.sample_points);
    return true;
  }

  double radius() const { return rads_; }  ///< the object's footprint radius about its centre (metres)

  /// Footprint of points on the table: distance r and angle phi of its centre from the foot
  /// point, and its radius about the centre.
  void footprint(const std::vector<Eigen::Vector3d>& pts, double& r, double& phi, double& radius) const {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& q : pts) c += Eigen::Vector2d((q - fd_).dot(e1_), (q - fd_).dot(e2_));
    c /= double(pts.size());
    radius = 0;
    for (const auto& q : pts) radius = std::max(radius, (Eigen::Vector2d((q - fd_).dot(e1_), (q - fd_).dot(e2_)) - c).norm());
    r = c.norm();
    phi = std::atan2(c.y(), c.x());
  }
  void target_footprint(std::uint32_t g, double& r, double& phi, double& radius) const { footprint(object_points(*dst_, g).points, r, phi, radius); }
  /// One of the targets drawn with rng, and its footprint.
  std::uint32_t pick_target(Rng& rng, double& r, double& phi, double& radius) const {
    const std::uint32_t g = targets_[std::size_t(rng.integer(0, int(targets_.size()) - 1))];
    target_footprint(g, r, phi, radius);
    return g;
  }

  /// A source point with the object's centre at polar position (r, phi), turned about the table
  /// normal through the foot point (a pan of the camera), shifted radially, and raised `lift`
  /// metres off the table (0: standing on it).
  Eigen::Vector3d place(const Eigen::Vector3d& q, double r, double phi) const {
    const Eigen::Matrix3d Rz = Eigen::AngleAxisd(phi - phis_, n_).toRotationMatrix();
    const Eigen::Vector3d u = std::cos(phi) * e1_ + std::sin(phi) * e2_;
    return Eigen::Vector3d(Rz * (q - fd_) + fd_ + (r - rs_) * u + lift_ * n_);
  }
  void set_lift(double lift) { lift_ = lift; }
  /// Render points brought nearer than in the source as splats of their magnification (off:
  /// one pixel each, as paste_object() does).
  void set_splat(bool on) { splat_ = on; }

  /// Smallest distance (metres) from the placed sample to any obstacle, stopping early below
  /// `stop`; *nearest* is the object of the nearest obstacle point.
  double clearance(double r, double phi, double stop, std::uint32_t* nearest = nullptr) const {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& q0 : sample_) {
      const Eigen::Vector3d q = place(q0, r, phi);
      for (std::size_t k = 0; k < obstacles_.size(); ++k) {
        const double d2 = (q - obstacles_[k]).squaredNorm();
        if (d2 < best * best) {
          best = std::sqrt(d2);
          if (nearest) *nearest = obstacle_id_[k];
          if (best < stop) return best;
        }
      }
    }
    return best;
  }

  /// The placed object stays inside the image and, unless lifted, stands on dst's table (or on
  /// what covers it).
  bool fits(double r, double phi) const {
    const Intrinsics& K = dst_->frame.intrinsics;
    const int W = dst_->frame.width(), H = dst_->frame.height();
    std::size_t inside = 0, bottom = 0, bottom_ok = 0;
    for (const auto& q0 : aligned_) {
      const Eigen::Vector3d q = place(q0, r, phi);
      if (!(q.z() > 0)) continue;
      const Eigen::Vector2d px = K.project(q);
      const long u = std::lround(px.x()), v = std::lround(px.y());
      const bool in = u >= 2 && v >= 2 && u < W - 2 && v < H - 2;
      inside += in;
      if (std::abs(table_.distance(q)) < p_->standing_distance) {
        ++bottom;
        if (in && dst_->labels(int(u), int(v)) != 0) ++bottom_ok;
      }
    }
    return inside >= aligned_.size() * 98 / 100 && (lift_ > 0 || (bottom > 0 && bottom_ok >= bottom * 8 / 10));
  }

  /// Image bounding box (u0, v0, u1, v1) of the placed contact-test sample.
  Eigen::Vector4d image_box(double r, double phi) const {
    Eigen::Vector4d b(1e9, 1e9, -1e9, -1e9);
    for (const auto& q0 : sample_) {
      const Eigen::Vector3d q = place(q0, r, phi);
      if (!(q.z() > 0)) continue;
      const Eigen::Vector2d px = dst_->frame.intrinsics.project(q);
      b = Eigen::Vector4d(std::min(b[0], px.x()), std::min(b[1], px.y()), std::max(b[2], px.x()), std::max(b[3], px.y()));
    }
    return b;
  }

  /// dst with the object placed at (r, phi) under a new object id, rendered with a z-buffer
  /// (nearer points win; single missing pixels inside it are filled).
  PasteResult render(double r, double phi) const;

private:
  const LabeledFrame* dst_ = nullptr;
  const PasteParams* p_ = nullptr;
  TablePlane table_;
  ObjectPoints obj_;
  Eigen::Vector3d fd_, n_, e1_, e2_;
  std::vector<Eigen::Vector3d> aligned_, sample_, obstacles_;
  std::vector<std::uint32_t> obstacle_id_, targets_;
  std::uint32_t max_id_ = 0;
  double rs_ = 0, phis_ = 0, rads_ = 0, lift_ = 0;
  bool splat_ = false;
};

inline PasteResult PasteScene::render(double r, double phi) const {
  const LabeledFrame& dst = *dst_;
  const Intrinsics& K = dst.frame.intrinsics;
  const int W = dst.frame.width(), H = dst.frame.height();
  PasteResult res;
  res.frame.frame = owned_copy(dst.frame);
  res.frame.labels = dst.labels;
  res.object_id = max_id_ + 1;
  const std::uint32_t label = 10 * res.object_id;
  LabeledFrame& out = res.frame;
  std::vector<float> zbuf(out.frame.size(), std::numeric_limits<float>::infinity());
  std::vector<std::int32_t> from(out.frame.size(), -1);
  for (std::size_t i = 0; i < aligned_.size(); ++i) {
    const Eigen::Vector3d q = place(aligned_[i], r, phi);
    if (!(q.z() > 0)) continue;
    const Eigen::Vector2d px = K.project(q);
    // Brought nearer than in its source frame, a point covers more than one pixel: a splat of the
    // magnification (source depth over new depth) keeps the object solid.
    const long size = splat_ ? std::max(1L, long(std::ceil(obj_.points[i].z() / q.z() - 1e-6))) : 1;
    const long u0 = std::lround(px.x() - 0.5 * double(size - 1)), v0 = std::lround(px.y() - 0.5 * double(size - 1));
    for (long v = v0; v < v0 + size; ++v)
      for (long u = u0; u < u0 + size; ++u) {
        if (u < 0 || v < 0 || u >= W || v >= H) continue;
        const std::size_t k = std::size_t(v) * std::size_t(W) + std::size_t(u);
        if (float(q.z()) >= zbuf[k]) continue;
        zbuf[k] = float(q.z());
        from[k] = std::int32_t(i);
      }
  }
  std::vector<char> written(out.frame.size(), 0);
  for (std::size_t k = 0; k < from.size(); ++k) {
    if (from[k] < 0) continue;
    const int u = int(k % std::size_t(W)), v = int(k / std::size_t(W));
    if (dst.frame.valid(k) && dst.frame.point(k).z() <= zbuf[k]) continue;  // dst occludes it
    const Eigen::Vector3d q = place(aligned_[std::size_t(from[k])], r, phi);
    // Keep the organized-cloud invariant: the point lies on its pixel's ray.
    out.frame.set_point(u, v, K.back_project(u, v, q.z()).cast<float>());
    if (out.frame.has_color()) out.frame.set_color(u, v, obj_.colors[std::size_t(from[k])]);
    out.labels(u, v) = label;
    written[k] = 1;
  }
  // Pixels the resampling missed inside the object (at least 5 of 8 neighbours written).
  std::vector<std::size_t> fill;
  for (int v = 1; v < H - 1; ++v)
    for (int u = 1; u < W - 1; ++u) {
      const std::size_t k = std::size_t(v) * std::size_t(W) + std::size_t(u);
      if (written[k]) continue;
      int cnt = 0;
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du) cnt += written[k + std::size_t(std::ptrdiff_t(dv) * W + du)];
      if (cnt >= 5) fill.push_back(k);
    }
  for (std::size_t k : fill) {
    const int u = int(k % std::size_t(W)), v = int(k / std::size_t(W));
    double zs = 0;
    int cnt = 0, nearest = -1;
    for (int dv = -1; dv <= 1; ++dv)
      for (int du = -1; du <= 1; ++du) {
        const std::size_t q = k + std::size_t(std::ptrdiff_t(dv) * W + du);
        if (!written[q]) continue;
        zs += out.frame.point(q).z();
        ++cnt;
        if (nearest < 0 || du == 0 || dv == 0) nearest = int(q);
      }
    const double z = zs / cnt;
    if (dst.frame.valid(k) && dst.frame.point(k).z() <= z) continue;
    out.frame.set_point(u, v, K.back_project(u, v, z).cast<float>());
    if (out.frame.has_color()) out.frame.set_color(u, v, out.frame.color(std::size_t(nearest)));
    out.labels(u, v) = label;
  }
  out.frame.update_validity();
  return res;
}

inline void check_paste_input(const LabeledFrame& dst, const LabeledFrame& src, std::uint32_t object, const PasteParams& p, const char* who) {
  const std::string w = who;
  require(!dst.labels.empty() && !src.labels.empty(), w + ": both frames need ground-truth labels");
  require(object >= 2, w + ": object must be an object id (>= 2), not table or none");
  require(p.gap > 0 && p.sample_points > 0 && p.attempts > 0, w + ": gap, sample_points and attempts must be > 0");
  dst.frame.intrinsics.validate();
}

/// Image bounding box (u0, v0, u1, v1) of object g's pixels in lf.
inline Eigen::Vector4d label_box(const LabeledFrame& lf, std::uint32_t g) {
  Eigen::Vector4d b(1e9, 1e9, -1e9, -1e9);
  const int W = lf.labels.width();
  for (std::size_t k = 0; k < lf.labels.size(); ++k)
    if (gt_object_id(lf.labels[k]) == g) {
      const double u = double(k % std::size_t(W)), v = double(k / std::size_t(W));
      b = Eigen::Vector4d(std::min(b[0], u), std::min(b[1], v), std::max(b[2], u), std::max(b[3], v));
    }
  return b;
}

/// Sizes of the 8-connected pieces of object g's pixels in lf, largest first.
inline std::vector<std::size_t> object_pieces(const LabeledFrame& lf, std::uint32_t g) {
  const int W = lf.labels.width(), H = lf.labels.height();
  std::vector<char> seen(lf.labels.size(), 0);
  std::vector<std::size_t> sizes, stack;
  for (std::size_t s = 0; s < lf.labels.size(); ++s) {
    if (seen[s] || gt_object_id(lf.labels[s]) != g) continue;
    std::size_t n = 0;
    seen[s] = 1;
    stack.assign(1, s);
    while (!stack.empty()) {
      const std::size_t k = stack.back();
      stack.pop_back();
      ++n;
      const int u = int(k % std::size_t(W)), v = int(k / std::size_t(W));
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
          const std::size_t q = std::size_t(vv) * std::size_t(W) + std::size_t(uu);
          if (seen[q] || gt_object_id(lf.labels[q]) != g) continue;
          seen[q] = 1;
          stack.push_back(q);
        }
    }
    sizes.push_back(n);
  }
  std::sort(sizes.rbegin(), sizes.rend());
  return sizes;
}
}  // namespace detail

/// Pastes object `object` (a gt_object_id of src, see pasteable_objects()) into dst: it stands on
/// dst's table and touches one of dst's objects (chosen with seed, like the side it comes from and
/// the radial shift). nullopt when a frame has no usable table, dst has no object of at least
/// min_object_pixels, or no placement worked within `attempts` (the object would leave the image
/// or the table, or overlaps an object from the start). Both frames need labels and the same
/// intrinsics model (the result uses dst's).
inline std::optional<PasteResult> paste_object(const LabeledFrame& dst, const LabeledFrame& src, std::uint32_t object, std::uint64_t seed,
                                               const PasteParams& p = {}) {
  detail::check_paste_input(dst, src, object, p, "paste_object");
  detail::PasteScene scene;
  if (!scene.init(dst, src, object, p)) return std::nullopt;
  detail::Rng rng(seed);
  for (int attempt = 0; attempt < p.attempts; ++attempt) {
    double rt, phit, radt;
    const std::uint32_t target = scene.pick_target(rng, rt, phit, radt);
    if (!(rt > 0.05)) continue;
    const double r = rt + rng.uniform(-1.0, 1.0) * p.max_radial_shift * (radt + scene.radius());
    if (!(r > 0.05)) continue;
    const double side = rng.uniform() < 0.5 ? -1.0 : 1.0;
    // Start well clear of the target and turn towards it: coarse steps of 1 cm, then 0.5 mm.
    double phi = phit + side * (1.5 * (radt + scene.radius()) + 0.05) / r;
    if (scene.clearance(r, phi, 0.02) < 0.02) continue;
    const double coarse = 0.01 / r, fine = 0.0005 / r;
    double last_clear = phi;
    bool touched = false;
    while (side * (phi - phit) > 0) {
      const double d = scene.clearance(r, phi, p.gap);
      if (d < p.gap) {
        touched = true;
        break;
      }
      last_clear = phi;
      phi -= side * (d < p.gap + 0.015 ? fine : coarse);
    }
    if (!touched) continue;
    phi = last_clear;
    std::uint32_t touching = target;  // the first object met on the way, usually the target
    scene.clearance(r, phi, 0, &touching);
    if (!scene.fits(r, phi)) continue;
    PasteResult res = scene.render(r, phi);
    res.touching = touching;
    return res;
  }
  return std::nullopt;
}

/// Parameters of occlude_object() beyond PasteParams.
struct OccludeParams {
  double min_gap = 0.02;    ///< clearance (metres) between the occluder's and the target's footprints: the first tried...
  double gap_step = 0.03;   ///< ...then in these steps towards the camera...
  double max_gap = 0.4;     ///< ...up to this
  double max_offset = 0.3;  ///< sideways offset from the line of sight, as a share of the target's radius
  /// A camera looking down on the table sees an object standing in front of another as high as
  /// the other only if it is taller; the occluder is raised off the table in lift_step steps up
  /// to max_lift (metres) until it cuts the target in two (an object held or hanging in front).
  double lift_step = 0.03;
  double max_lift = 0.3;               ///< see lift_step
  std::size_t min_piece_pixels = 400;  ///< both visible pieces of the target at least this big
};

/// Places object `object` of src in front of one of dst's objects (the target, chosen with seed),
/// between it and the camera, so that the target is seen in two pieces of at least
/// min_piece_pixels each: an occluded object, the assembly level's case (thesis §4.7), made of
/// real surfaces on both sides of the occluder. The occluder stands on the table, or is raised
/// off it as little as cuts the target in two; it touches nothing and is rendered with the same
/// z-buffer as paste_object(). nullopt when no placement within `attempts` cuts a target in two.
/// Same input rules as paste_object().
inline std::optional<PasteResult> occlude_object(const LabeledFrame& dst, const LabeledFrame& src, std::uint32_t object, std::uint64_t seed,
                                                 const PasteParams& p = {}, const OccludeParams& o = {}) {
  detail::check_paste_input(dst, src, object, p, "occlude_object");
  detail::require(
      o.min_gap > 0 && o.gap_step > 0 && o.max_gap >= o.min_gap && o.max_offset >= 0 && o.lift_step > 0 && o.max_lift >= 0 && o.min_piece_pixels > 0,
      "occlude_object: need 0 < min_gap <= max_gap, gap_step > 0, max_offset >= 0, lift_step > 0, max_lift >= 0 and min_piece_pixels > 0");
  detail::PasteScene scene;
  if (!scene.init(dst, src, object, p)) return std::nullopt;
  scene.set_splat(true);
  detail::Rng rng(seed);
  for (int attempt = 0; attempt < p.attempts; ++attempt) {
    double rt, phit, radt;
    const std::uint32_t target = scene.pick_target(rng, rt, phit, radt);
    const std::size_t before = detail::object_pieces(dst, target).size();
    const Eigen::Vector4d tb = detail::label_box(dst, target);
    // Nearer to the camera's foot point than the target, on (about) its line of sight.
    const double phi = phit + rng.uniform(-1.0, 1.0) * o.max_offset * radt / std::max(rt, 0.05);
    // Nearest to the target first, lowest first: the least change that cuts it in two. Placements
    // whose image box does not span the target's rows, or leaves no room beside it, are not rendered.
    for (double gap = o.min_gap; gap <= o.max_gap + 1e-9; gap += o.gap_step) {
      const double r = rt - radt - scene.radius() - gap;
      if (!(r > 0.05)) break;
      for (double lift = 0; lift <= o.max_lift + 1e-9; lift += o.lift_step) {
        scene.set_lift(lift);
        const Eigen::Vector4d ob = scene.image_box(r, phi);
        const double h = tb[3] - tb[1], side = 0.1 * (tb[2] - tb[0]);
        if (ob[1] > tb[1] + 0.1 * h) continue;                    // not high enough yet
        if (ob[3] < tb[3] - 0.1 * h) break;                       // lifted past the target's bottom
        if (ob[0] < tb[0] + side || ob[2] > tb[2] - side) break;  // wider than the target
        if (scene.clearance(r, phi, p.gap) < p.gap || !scene.fits(r, phi)) continue;
        PasteResult res = scene.render(r, phi);
        const auto pieces = detail::object_pieces(res.frame, target);
        if (pieces.size() < 2 || pieces.size() <= before || pieces[1] < o.min_piece_pixels) continue;
        res.occluded = target;
        return res;
      }
    }
  }
  return std::nullopt;
}

}  // namespace gestalt
