#pragma once
/// \file scene.hpp
/// Deterministic synthetic table-top RGB-D scenes: a table plane with boxes, cylinders, spheres
/// and cones, stacked, side by side and mutually occluding, plain or textured, ray-cast through a
/// pinhole camera and degraded with a Kinect-like sensor model (axial noise growing with z²,
/// disparity quantization, NaN shadows along depth discontinuities). Ground truth uses mOSD's
/// label scheme: 0 invalid, 1 table, object k (1-based) visible pieces 10k+10, 10k+11, …
/// This is gestalt's embedded default wherever no dataset is present.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "gestalt/core/error.hpp"
#include "gestalt/core/constants.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/random.hpp"

namespace gestalt {

/// One synthetic object in the world frame (table top is z = 0, z up, metres).
struct SynthObject {
  /// The object's shape.
  enum class Kind {
    box,       ///< a box standing on the table, turned by yaw
    cylinder,  ///< an upright cylinder
    sphere,    ///< a ball resting on the table
    cone,      ///< an upright cone on its base
    cup,       ///< an open-topped hollow cylinder
    bowl       ///< the lower half of a hollow sphere
  };
  Kind kind = Kind::box;            ///< its shape
  Eigen::Vector3d center{0, 0, 0};  ///< box/cylinder/sphere centre; cone base centre
  double yaw = 0;                   ///< rotation about world z (radians), boxes only
  /// box: half extents; cylinder and cup: (r, r, half height); sphere and bowl: (r, r, r); cone: (r, r, height)
  Eigen::Vector3d size{0.05, 0.05, 0.05};
  /// cup and bowl: wall thickness (metres). A cup is an open-topped hollow cylinder (a pot, a mug
  /// without its handle), a bowl the lower half of a hollow sphere (its centre is at the rim's
  /// height): their inside is a concave surface of the same object.
  double wall = 0.005;
  Rgb8 color{200, 60, 60};  ///< its base colour
  bool textured = false;    ///< a procedural texture over the colour

  /// Distance (metres, >= 0) from a world point to this object's visible surface (not the
  /// hidden bottom face); used to check rendered points against the analytic geometry.
  double surface_distance(const Eigen::Vector3d& pw) const {
    const Eigen::Vector3d q = local(pw);
    switch (kind) {
      case Kind::box: {
        const Eigen::Vector3d d = q.cwiseAbs() - size;
        const double outside = d.cwiseMax(0.0).norm();
        const double inside = std::min(d.maxCoeff(), 0.0);
        return std::abs(outside + inside);
      }
      case Kind::cylinder: {
        const double r = std::hypot(q.x(), q.y());
        const double dr = r - size.x(), dz = std::abs(q.z()) - size.z();
        const double outside = std::hypot(std::max(dr, 0.0), std::max(dz, 0.0));
        return std::abs(outside + std::min(std::max(dr, dz), 0.0));
      }
      case Kind::sphere: return std::abs(q.norm() - size.x());
      case Kind::cup: {
        const double r = std::hypot(q.x(), q.y()), ro = size.x(), ri = size.x() - wall, hz = size.z(), zb = -hz + wall;
        double d = std::numeric_limits<double>::infinity();
        if (std::abs(q.z()) <= hz) d = std::min(d, std::abs(r - ro));       // outer side
        if (q.z() >= zb && q.z() <= hz) d = std::min(d, std::abs(r - ri));  // inner side
        if (r >= ri && r <= ro) d = std::min(d, std::abs(q.z() - hz));      // rim
        if (r <= ri) d = std::min(d, std::abs(q.z() - zb));                 // inner bottom
        return std::isfinite(d) ? d : std::hypot(std::max(r - ro, 0.0), std::max(std::abs(q.z()) - hz, 0.0));
      }
      case Kind::bowl: {
        const double r = std::hypot(q.x(), q.y()), ro = size.x(), ri = size.x() - wall, d3 = q.norm();
        double d = std::numeric_limits<double>::infinity();
        if (q.z() <= 0) d = std::min(std::abs(d3 - ro), std::abs(d3 - ri));  // outer and inner sphere
        if (r >= ri && r <= ro) d = std::min(d, std::abs(q.z()));            // the rim
        return std::isfinite(d) ? d : std::hypot(std::max({r - ro, ri - r, 0.0}), q.z());
      }
      case Kind::cone: {
        // Distance to the slanted side in the (r, z) half plane.
        const double r = std::hypot(q.x(), q.y());
        const Eigen::Vector2d a(size.x(), 0.0), b(0.0, size.z()), p(r, q.z());
        const Eigen::Vector2d ab = b - a;
        const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
        return (a + t * ab - p).norm();
      }
    }
    return 0;
  }

  /// Ray (world) intersection: smallest t > 0 with the visible surface, or +inf; n = outward normal.
  double intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, Eigen::Vector3d& n, Eigen::Vector3d& local_hit) const {
    const double inf = std::numeric_limits<double>::infinity();
    const Eigen::Vector3d lo = local(o), ld = local_dir(d);
    double best = inf;
    Eigen::Vector3d bn(0, 0, 1);
    auto consider = [&](double t, const Eigen::Vector3d& nn) {
      if (t > 1e-9 && t < best) { best = t; bn = nn; }
    };
    switch (kind) {
      case Kind::box: {
        double t0 = -inf, t1 = inf;
        int axis0 = 0;
        double sign0 = 1;
        for (int k = 0; k < 3; ++k) {
          if (std::abs(ld[k]) < 1e-15) {
            if (std::abs(lo[k]) > size[k]) return inf;
            continue;
          }
          double ta = (-size[k] - lo[k]) / ld[k], tb = (size[k] - lo[k]) / ld[k];
          double s = -1;
          if (ta > tb) { std::swap(ta, tb); s = 1; }
          if (ta > t0) { t0 = ta; axis0 = k; sign0 = s; }
          t1 = std::min(t1, tb);
        }
        if (t0 <= t1 && t0 > 1e-9) {
          Eigen::Vector3d nn = Eigen::Vector3d::Zero();
          nn[axis0] = sign0;
          consider(t0, nn);
        }
        break;
      }
      case Kind::cylinder: {
        const double r = size.x(), hz = size.z();
        const double a = ld.x() * ld.x() + ld.y() * ld.y();
        const double b = 2 * (lo.x() * ld.x() + lo.y() * ld.y());
        const double c = lo.x() * lo.x() + lo.y() * lo.y() - r * r;
        const double disc = b * b - 4 * a * c;
        if (a > 1e-15 && disc >= 0) {
          const double t = (-b - std::sqrt(disc)) / (2 * a);
          const Eigen::Vector3d p = lo + t * ld;
          if (std::abs(p.z()) <= hz) consider(t, Eigen::Vector3d(p.x(), p.y(), 0).normalized());
        }
        if (std::abs(ld.z()) > 1e-15) {
          const double t = (hz - lo.z()) / ld.z();
          const Eigen::Vector3d p = lo + t * ld;
          if (p.x() * p.x() + p.y() * p.y() <= r * r) consider(t, Eigen::Vector3d(0, 0, 1));
        }
        break;
      }
      case Kind::cup: {
        // Outer side (entering), the rim annulus, the inner side seen from inside (leaving the
        // inner cylinder: a ray reaches it only through the opening) and the inner bottom.
        const double ro = size.x(), ri = size.x() - wall, hz = size.z(), zb = -hz + wall;
        const double a = ld.x() * ld.x() + ld.y() * ld.y();
        const double b = 2 * (lo.x() * ld.x() + lo.y() * ld.y());
        const double r2 = lo.x() * lo.x() + lo.y() * lo.y();
        if (a > 1e-15) {
          const double disc_o = b * b - 4 * a * (r2 - ro * ro);
          if (disc_o >= 0) {
            const double t = (-b - std::sqrt(disc_o)) / (2 * a);
            const Eigen::Vector3d p = lo + t * ld;
            if (std::abs(p.z()) <= hz) consider(t, Eigen::Vector3d(p.x(), p.y(), 0).normalized());
          }
          const double disc_i = b * b - 4 * a * (r2 - ri * ri);
          if (disc_i >= 0) {
            const double t = (-b + std::sqrt(disc_i)) / (2 * a);
            const Eigen::Vector3d p = lo + t * ld;
            if (p.z() >= zb && p.z() <= hz) consider(t, Eigen::Vector3d(-p.x(), -p.y(), 0).normalized());
          }
        }
        if (std::abs(ld.z()) > 1e-15) {
          const double t = (hz - lo.z()) / ld.z();
          const Eigen::Vector3d p = lo + t * ld;
          const double q2 = p.x() * p.x() + p.y() * p.y();
          if (q2 <= ro * ro && q2 >= ri * ri) consider(t, Eigen::Vector3d(0, 0, 1));
          const double tb = (zb - lo.z()) / ld.z();
          const Eigen::Vector3d pb = lo + tb * ld;
          if (pb.x() * pb.x() + pb.y() * pb.y() <= ri * ri) consider(tb, Eigen::Vector3d(0, 0, 1));
        }
        break;
      }
      case Kind::bowl: {
        // The outer sphere below the rim (entering), the inner sphere below the rim seen from
        // inside (leaving it: reached through the opening), and the rim annulus.
        const double ro = size.x(), ri = size.x() - wall, dd = ld.squaredNorm(), b = lo.dot(ld);
        const double disc_o = b * b - dd * (lo.squaredNorm() - ro * ro);
        if (disc_o >= 0) {
          const double t = (-b - std::sqrt(disc_o)) / dd;
          const Eigen::Vector3d p = lo + t * ld;
          if (p.z() <= 0) consider(t, p.normalized());
        }
        const double disc_i = b * b - dd * (lo.squaredNorm() - ri * ri);
        if (disc_i >= 0) {
          const double t = (-b + std::sqrt(disc_i)) / dd;
          const Eigen::Vector3d p = lo + t * ld;
          if (p.z() <= 0) consider(t, -p.normalized());
        }
        if (std::abs(ld.z()) > 1e-15) {
          const double t = -lo.z() / ld.z();
          const Eigen::Vector3d p = lo + t * ld;
          const double q2 = p.x() * p.x() + p.y() * p.y();
          if (q2 <= ro * ro && q2 >= ri * ri) consider(t, Eigen::Vector3d(0, 0, 1));
        }
        break;
      }
      case Kind::sphere: {
        const double r = size.x();
        const double b = lo.dot(ld), c = lo.squaredNorm() - r * r, disc = b * b - ld.squaredNorm() * c;
        if (disc >= 0) {
          const double t = (-b - std::sqrt(disc)) / ld.squaredNorm();
          consider(t, (lo + t * ld).normalized());
        }
        break;
      }
      case Kind::cone: {
        const double r = size.x(), h = size.z(), k = r / h;
        const double w0 = h - lo.z();
        const double a = ld.x() * ld.x() + ld.y() * ld.y() - k * k * ld.z() * ld.z();
        const double b = 2 * (lo.x() * ld.x() + lo.y() * ld.y() + k * k * w0 * ld.z());
        const double c = lo.x() * lo.x() + lo.y() * lo.y() - k * k * w0 * w0;
        const double disc = b * b - 4 * a * c;
        if (std::abs(a) > 1e-15 && disc >= 0) {
          const double sq = std::sqrt(disc);
          for (double t : {(-b - sq) / (2 * a), (-b + sq) / (2 * a)}) {
            const Eigen::Vector3d p = lo + t * ld;
            if (p.z() >= 0 && p.z() <= h) {
              const double rr = std::hypot(p.x(), p.y());
              Eigen::Vector3d nn(p.x(), p.y(), k * rr);
              consider(t, nn.normalized());
            }
          }
        }
        break;
      }
    }
    if (best < inf) {
      n = world_dir(bn);
      local_hit = lo + best * ld;
    }
    return best;
  }

private:
  Eigen::Vector3d local(const Eigen::Vector3d& pw) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    const Eigen::Vector3d d = pw - center;
    return {c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z()};
  }
  Eigen::Vector3d local_dir(const Eigen::Vector3d& dw) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {c * dw.x() + s * dw.y(), -s * dw.x() + c * dw.y(), dw.z()};
  }
  Eigen::Vector3d world_dir(const Eigen::Vector3d& dl) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {c * dl.x() - s * dl.y(), s * dl.x() + c * dl.y(), dl.z()};
  }
};

/// Sensor and scene options of the generator.
struct SynthParams {
  int width = 640;                               ///< image width, pixels
  int height = 480;                              ///< image height, pixels
  Intrinsics intrinsics = Intrinsics::kinect();  ///< the rendering camera
  int min_objects = 2;          ///< objects per scene, drawn uniformly in [min, max]
  int max_objects = 4;          ///< see min_objects
  double textured_share = 0.5;  ///< probability that an object (and the table) is textured
  /// Probability that an object is a cup (open-topped hollow cylinder) instead of the kind drawn
  /// among box, cylinder, sphere and cone. 0 (the default) draws no cups, and the scenes of a
  /// seed are those without the option.
  double cup_share = 0;
  /// Likewise for bowls (the lower half of a hollow sphere), drawn after the cups.
  double bowl_share = 0;
  double noise_scale = 1.0;     ///< multiplies the axial noise σ(z) = 0.0012 + 0.0019 (z − 0.4)² m
  int noise_radius = 2;         ///< noise correlation: box filter radius in pixels (0 = white noise)
  bool quantize = true;         ///< Kinect disparity quantization (1/8 px, baseline 7.5 cm)
  bool holes = true;            ///< NaN shadows on the far side of depth discontinuities
  int hole_width = 2;           ///< shadow width in pixels
  double camera_distance = 0.72; ///< camera distance to the table centre (metres)
  double camera_tilt = 0.85;    ///< angle below the horizontal (radians)
  /// Probability that a scene gets a thin pole (a tall narrow cylinder) standing just in front of
  /// one of its objects, which then shows as two disjoint parts: the assembly level's case.
  /// Drawn after everything else, so 0 (the default) leaves the scenes of a seed as they were.
  double occluder_share = 0;
};

/// A sampled scene: the table, the objects, and the camera pose.
struct SynthScene {
  /// How the objects were placed.
  enum class Layout {
    side_by_side,  ///< apart on the table
    stacked,       ///< one on another
    occluding,     ///< one in front of another from the camera
    mixed          ///< some of each
  };
  Layout layout = Layout::side_by_side;   ///< how the objects were placed
  std::vector<SynthObject> objects;       ///< the objects, world frame
  Eigen::Vector2d table_half{0.55, 0.4};  ///< table top half extents in x, y (metres)
  Rgb8 table_color{170, 140, 100};        ///< the table's base colour
  bool table_textured = false;            ///< a procedural texture over it
  Eigen::Matrix3d R_wc = Eigen::Matrix3d::Identity();  ///< camera axes in world coordinates (columns x, y, z)
  Eigen::Vector3d t_wc{0, 0, 0};                       ///< camera centre in world coordinates

  Eigen::Vector3d to_world(const Eigen::Vector3d& pc) const { return R_wc * pc + t_wc; }                 ///< camera → world
  Eigen::Vector3d to_camera(const Eigen::Vector3d& pw) const { return R_wc.transpose() * (pw - t_wc); }  ///< world → camera
  /// Table plane in the camera frame as (n, d) with n·p + d = 0, n towards the camera.
  Eigen::Vector4d table_plane_camera() const {
    const Eigen::Vector3d n = R_wc.transpose() * Eigen::Vector3d(0, 0, 1);
    return {n.x(), n.y(), n.z(), -n.dot(to_camera(Eigen::Vector3d::Zero()))};
  }
};

/// Draws a scene for seed: layout, object kinds, sizes, colours, textures and the camera.
inline SynthScene make_synth_scene(std::uint64_t seed, const SynthParams& p = {}) {
  detail::require(p.min_objects >= 0 && p.max_objects >= p.min_objects && p.max_objects <= 12,
                  "SynthParams: need 0 <= min_objects <= max_objects <= 12");
  detail::require(p.cup_share >= 0 && p.cup_share <= 1 && p.bowl_share >= 0 && p.bowl_share <= 1 && p.occluder_share >= 0 && p.occluder_share <= 1,
                  "SynthParams: cup_share, bowl_share and occluder_share must be in [0, 1]");
  detail::Rng rng(seed);
  SynthScene s;
  s.layout = SynthScene::Layout(rng.integer(0, 3));
  const int n = rng.integer(p.min_objects, p.max_objects);
  static const Rgb8 palette[] = {{200, 40, 40}, {40, 160, 60}, {40, 70, 200}, {220, 200, 40}, {230, 120, 30},
                                 {140, 50, 170}, {30, 170, 180}, {235, 235, 235}, {90, 90, 90}, {240, 110, 160}};
  s.table_textured = rng.uniform() < p.textured_share;
  auto random_object = [&](SynthObject::Kind kind) {
    SynthObject o;
    o.kind = kind;
    o.color = palette[rng.integer(0, 9)];
    o.textured = rng.uniform() < p.textured_share;
    switch (kind) {
      case SynthObject::Kind::box:
        o.size = {rng.uniform(0.03, 0.09), rng.uniform(0.03, 0.08), rng.uniform(0.03, 0.09)};
        o.yaw = rng.uniform(-1.2, 1.2);
        o.center.z() = o.size.z();
        break;
      case SynthObject::Kind::cylinder: {
        const double r = rng.uniform(0.03, 0.06);
        o.size = {r, r, rng.uniform(0.04, 0.11)};
        o.center.z() = o.size.z();
        break;
      }
      case SynthObject::Kind::sphere: {
        const double r = rng.uniform(0.035, 0.07);
        o.size = {r, r, r};
        o.center.z() = r;
        break;
      }
      case SynthObject::Kind::cone: {
        const double r = rng.uniform(0.035, 0.06);
        o.size = {r, r, rng.uniform(0.08, 0.16)};
        o.center.z() = 0;
        break;
      }
      case SynthObject::Kind::bowl: {
        const double r = rng.uniform(0.04, 0.08);
        o.size = {r, r, r};
        o.wall = std::max(0.004, 0.06 * r);
        o.center.z() = r;  // the sphere's centre at the rim, its lowest point on the table
        break;
      }
      case SynthObject::Kind::cup: {  // low and wide, like a pot, or tall like a mug
        const double r = rng.uniform(0.035, 0.075);
        o.size = {r, r, rng.uniform(0.02, 0.055)};
        o.wall = std::max(0.004, 0.08 * r);
        o.center.z() = o.size.z();
        break;
      }
    }
    return o;
  };
  auto footprint = [](const SynthObject& o) {
    return o.kind == SynthObject::Kind::box ? std::hypot(o.size.x(), o.size.y()) : o.size.x();
  };
  auto height_of = [](const SynthObject& o) {
    switch (o.kind) {
      case SynthObject::Kind::box:
      case SynthObject::Kind::cylinder:
      case SynthObject::Kind::cup: return 2 * o.size.z();
      case SynthObject::Kind::sphere: return 2 * o.size.x();
      default: return o.size.z();
    }
  };
  double x = -0.05 * (n - 1) * 2.2;
  for (int k = 0; k < n; ++k) {
    SynthObject::Kind kind = SynthObject::Kind(rng.integer(0, 3));
    if (p.cup_share > 0 && rng.uniform() < p.cup_share) kind = SynthObject::Kind::cup;
    if (p.bowl_share > 0 && rng.uniform() < p.bowl_share) kind = SynthObject::Kind::bowl;
    SynthObject o = random_object(kind);
    bool placed = false;
    if (s.layout == SynthScene::Layout::stacked && k % 2 == 1 && !s.objects.empty() &&
        s.objects.back().kind == SynthObject::Kind::box && o.kind != SynthObject::Kind::cone) {
      // On top of the previous box.
      const SynthObject& b = s.objects.back();
      if (o.kind == SynthObject::Kind::box) {
        o.size.x() = std::min(o.size.x(), b.size.x());
        o.size.y() = std::min(o.size.y(), b.size.y());
      }
      const double base = b.center.z() + b.size.z();
      o.center.x() = b.center.x() + rng.uniform(-0.01, 0.01);
      o.center.y() = b.center.y() + rng.uniform(-0.01, 0.01);
      o.center.z() += base;
      placed = true;
    } else if (s.layout == SynthScene::Layout::occluding && k % 2 == 1 && !s.objects.empty()) {
      // In front of (closer to the camera than) the previous object, partly covering it.
      const SynthObject& b = s.objects.back();
      o.center.x() = b.center.x() + rng.uniform(-0.05, 0.05);
      o.center.y() = b.center.y() - footprint(b) - footprint(o) - rng.uniform(0.005, 0.03);
      if (height_of(o) > height_of(b) * 0.9 && o.kind == SynthObject::Kind::box) o.size.z() = 0.4 * height_of(b), o.center.z() = o.size.z();
      placed = true;
    }
    if (!placed) {
      o.center.x() = x + footprint(o);
      o.center.y() = rng.uniform(-0.05, 0.12);
      x = o.center.x() + footprint(o) + rng.uniform(0.02, 0.06);
    }
    s.objects.push_back(o);
  }
  // Centre the arrangement on the table.
  if (!s.objects.empty()) {
    double lo = 1e9, hi = -1e9;
    for (const auto& o : s.objects) {
      lo = std::min(lo, o.center.x() - footprint(o));
      hi = std::max(hi, o.center.x() + footprint(o));
    }
    const double shift = -(lo + hi) / 2;
    for (auto& o : s.objects) o.center.x() += shift;
  }
  // Camera above the table edge, looking at the table centre.
  const double tilt = p.camera_tilt + rng.uniform(-0.08, 0.08);
  const double dist = p.camera_distance + rng.uniform(-0.08, 0.08);
  const double yaw = rng.uniform(-0.25, 0.25);
  const Eigen::Vector3d target(0, 0.03, 0.03);
  s.t_wc = target + dist * Eigen::Vector3d(std::sin(yaw) * std::cos(tilt), -std::cos(yaw) * std::cos(tilt), std::sin(tilt));
  const Eigen::Vector3d z = (target - s.t_wc).normalized();
  const Eigen::Vector3d xx = z.cross(Eigen::Vector3d(0, 0, 1)).normalized();
  const Eigen::Vector3d y = z.cross(xx);
  s.R_wc.col(0) = xx;
  s.R_wc.col(1) = y;
  s.R_wc.col(2) = z;
  if (p.occluder_share > 0 && !s.objects.empty() && rng.uniform() < p.occluder_share) {
    const SynthObject b = s.objects[std::size_t(rng.integer(0, int(s.objects.size()) - 1))];
    SynthObject pole = random_object(SynthObject::Kind::cylinder);
    const double r = rng.uniform(0.008, 0.02);
    pole.size = {r, r, rng.uniform(0.12, 0.18)};
    pole.center.z() = pole.size.z();
    pole.center.x() = b.center.x() + rng.uniform(-0.4, 0.4) * footprint(b);
    pole.center.y() = b.center.y() - footprint(b) - r - rng.uniform(0.01, 0.06);
    s.objects.push_back(pole);
  }
  return s;
}

/// Axial Kinect noise σ(z) in metres (core/constants.hpp, kinect_depth_sigma).
inline double kinect_sigma(double z) { return kinect_depth_sigma(z); }

/// Disparity quantization of a depth (metres) for focal length fx (pixels): 1/8 px steps of
/// disparity with a 7.5 cm baseline.
inline double kinect_quantize(double z, double fx) {
  const double bf = 0.075 * fx;
  const double d = std::round(bf / z * 8.0) / 8.0;
  return d > 0 ? bf / d : z;
}

/// Renders a scene into a labelled frame; seed drives the sensor noise only.
/// (~130 lines on purpose: one ray-casting pass per pixel with the noise model applied in place;
/// the steps share the per-pixel state.)
inline LabeledFrame render_synth_scene(const SynthScene& s, std::uint64_t seed, const SynthParams& p = {}) {
  detail::require(p.width > 0 && p.height > 0 && p.width <= 8192 && p.height <= 8192, "SynthParams: width and height must be in [1, 8192]");
  detail::require(p.noise_scale >= 0 && std::isfinite(p.noise_scale), "SynthParams: noise_scale must be finite and >= 0");
  p.intrinsics.validate();
  detail::Rng rng(seed ^ 0xA5A5A5A5DEADBEEFull);
  const int W = p.width, H = p.height;
  LabeledFrame out;
  out.frame = RgbdFrame::allocate(W, H, true);
  out.frame.intrinsics = p.intrinsics;
  out.labels.resize(W, H, 0);
  std::vector<double> depth(std::size_t(W) * std::size_t(H), std::numeric_limits<double>::quiet_NaN());
  std::vector<int> owner(depth.size(), -1);  // -1 none, 0 table, k object k
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, -0.5, 1.0).normalized();
  auto shade = [&](Rgb8 base, const Eigen::Vector3d& n, double tex) {
    const double l = (0.45 + 0.55 * std::max(0.0, n.dot(light))) * tex;
    auto ch = [&](std::uint8_t c) { return std::uint8_t(std::clamp(double(c) * l, 0.0, 255.0)); };
    return Rgb8{ch(base.r), ch(base.g), ch(base.b)};
  };
  auto texture = [](const Eigen::Vector3d& q, bool on) {
    if (!on) return 1.0;
    // 2 cm checker mixed with fine stripes: plenty of edges for texture relations.
    const int cx = int(std::floor(q.x() / 0.02)), cy = int(std::floor(q.y() / 0.02)), cz = int(std::floor(q.z() / 0.02));
    const double checker = ((cx + cy + cz) & 1) ? 0.6 : 1.0;
    const double stripes = 0.85 + 0.15 * std::sin(q.x() * 900.0 + q.z() * 400.0);
    return checker * stripes;
  };
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
      const Eigen::Vector3d dir_c = p.intrinsics.ray(u, v);
      const Eigen::Vector3d dir_w = s.R_wc * dir_c;
      double best = std::numeric_limits<double>::infinity();
      int who = -1;
      Eigen::Vector3d nbest(0, 0, 1), lbest(0, 0, 0);
      // Table top z = 0.
      if (std::abs(dir_w.z()) > 1e-12) {
        const double t = -s.t_wc.z() / dir_w.z();
        const Eigen::Vector3d q = s.t_wc + t * dir_w;
        if (t > 0 && std::abs(q.x()) <= s.table_half.x() && std::abs(q.y()) <= s.table_half.y()) {
          best = t; who = 0; nbest = {0, 0, 1}; lbest = q;
        }
      }
      for (std::size_t k = 0; k < s.objects.size(); ++k) {
        Eigen::Vector3d n, lh;
        const double t = s.objects[k].intersect(s.t_wc, dir_w, n, lh);
        if (t < best) { best = t; who = int(k) + 1; nbest = n; lbest = lh; }
      }
      if (who < 0) continue;
      depth[i] = best;  // ray parameter along dir_c, whose z component is 1: t is depth z
      owner[i] = who;
      const Rgb8 base = who == 0 ? s.table_color : s.objects[std::size_t(who - 1)].color;
      const bool tex = who == 0 ? s.table_textured : s.objects[std::size_t(who - 1)].textured;
      out.frame.set_color(u, v, shade(base, nbest, texture(lbest, tex)));
    }
  // Shadows: pixels right of a foreground edge (projector offset along +x) lose their depth.
  std::vector<std::uint8_t> hole(depth.size(), 0);
  if (p.holes)
    for (int v = 0; v < H; ++v)
      for (int u = 1; u < W; ++u) {
        const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
        const double a = depth[i - 1], b = depth[i];
        if (std::isnan(a)) continue;
        if (std::isnan(b) || b - a > 0.02 * a)
          for (int k = 0; k < p.hole_width && u + k < W; ++k) hole[i + std::size_t(k)] = 1;
      }
  // Kinect depth comes from block matching over a window, so its noise is spatially correlated:
  // white noise box-filtered over (2·noise_radius + 1)² pixels, rescaled to unit variance.
  std::vector<double> noise(depth.size(), 0.0);
  if (p.noise_scale > 0) {
    // White noise on a grid padded by r on every side, so every pixel averages exactly
    // (2r + 1)² independent samples and has unit variance.
    const int r = std::max(0, p.noise_radius);
    const std::size_t PW = std::size_t(W + 2 * r), PH = std::size_t(H + 2 * r);
    std::vector<double> white(PW * PH), tmp(PW * std::size_t(H));
    for (double& w : white) w = rng.normal();
    for (int v = 0; v < H; ++v)
      for (std::size_t c = 0; c < PW; ++c) {
        double acc = 0;
        for (int k = 0; k <= 2 * r; ++k) acc += white[std::size_t(v + k) * PW + c];
        tmp[std::size_t(v) * PW + c] = acc;
      }
    const double norm = 1.0 / double(2 * r + 1);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        double acc = 0;
        for (int k = 0; k <= 2 * r; ++k) acc += tmp[std::size_t(v) * PW + std::size_t(u + k)];
        noise[std::size_t(v) * std::size_t(W) + std::size_t(u)] = acc * norm;
      }
  }
  float* xyz = out.frame.points_data();
  for (std::size_t i = 0; i < depth.size(); ++i) {
    if (std::isnan(depth[i]) || hole[i]) continue;
    double z = depth[i];
    z += p.noise_scale * kinect_sigma(z) * noise[i];
    if (p.quantize) z = kinect_quantize(z, p.intrinsics.fx);
    const int u = int(i % std::size_t(W)), v = int(i / std::size_t(W));
    const Eigen::Vector3d q = p.intrinsics.back_project(u, v, z);
    xyz[3 * i] = float(q.x()); xyz[3 * i + 1] = float(q.y()); xyz[3 * i + 2] = float(q.z());
    out.labels[i] = owner[i] == 0 ? 1u : 0xffffffffu - std::uint32_t(owner[i]);  // object marker, resolved below
  }
  out.frame.update_validity();
  // Visible disjoint pieces of each object get consecutive part labels, largest first.
  std::vector<int> comp(depth.size(), -1);
  std::vector<std::size_t> stack;
  for (std::size_t k = 1; k <= s.objects.size(); ++k) {
    const std::uint32_t marker = 0xffffffffu - std::uint32_t(k);
    std::vector<std::vector<std::size_t>> parts;
    for (std::size_t i = 0; i < depth.size(); ++i) {
      if (out.labels[i] != marker || comp[i] >= 0) continue;
      parts.emplace_back();
      stack.assign(1, i);
      comp[i] = int(parts.size());
      while (!stack.empty()) {
        const std::size_t j = stack.back();
        stack.pop_back();
        parts.back().push_back(j);
        const int u = int(j % std::size_t(W)), v = int(j / std::size_t(W));
        const int nu[4] = {u - 1, u + 1, u, u}, nv[4] = {v, v, v - 1, v + 1};
        for (int q = 0; q < 4; ++q) {
          if (nu[q] < 0 || nv[q] < 0 || nu[q] >= W || nv[q] >= H) continue;
          const std::size_t m = std::size_t(nv[q]) * std::size_t(W) + std::size_t(nu[q]);
          if (out.labels[m] == marker && comp[m] < 0) { comp[m] = comp[i]; stack.push_back(m); }
        }
      }
    }
    std::sort(parts.begin(), parts.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
    for (std::size_t q = 0; q < parts.size(); ++q) {
      const std::uint32_t lab = std::uint32_t(10 * k + 10 + std::min<std::size_t>(q, 9));
      for (std::size_t j : parts[q]) out.labels[j] = lab;
    }
  }
  return out;
}

/// make_synth_scene + render_synth_scene with one seed.
inline LabeledFrame synth_frame(std::uint64_t seed, const SynthParams& p = {}) {
  return render_synth_scene(make_synth_scene(seed, p), seed, p);
}

}  // namespace gestalt
