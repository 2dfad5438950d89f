#pragma once
/// \file sensor_noise.hpp
/// Measures a depth sensor's noise on frames of a flat surface (a wall, a floor, a bare table)
/// and suggests the depth-dependent thresholds for it (`gestalt calibrate`; docs/parameters.md).
///
/// The library's defaults are set for the Kinect v1 of mOSD, whose axial noise is
/// kinect_depth_sigma(z) = 0.0012 + 0.0019 (z − 0.4)² metres at depth z. For each frame the
/// meter finds the dominant plane (RANSAC, then least squares on its inliers), takes every valid
/// point's distance to it along its viewing ray (the axial error: depth noise moves a point
/// along its ray), and bins the errors by depth. Per bin the noise is the robust σ, 1.4826 times
/// the median absolute deviation, so that clutter on the surface (a minority of the points)
/// does not count. Its ratio to kinect_depth_sigma, taken as the median over the bins, is the
/// sensor's noise ratio ρ. The thresholds that scale with depth noise are scaled by ρ over what
/// the same measurement gives on mOSD (kReferenceNoiseRatio), and those that count pixels by
/// 525 / fx.
///
///   gestalt::SensorNoiseMeter meter;
///   for (const auto& f : flat_frames) meter.add(f);   // throws nothing for a frame without a plane
///   const gestalt::SensorNoiseProfile p = meter.profile();
///   const gestalt::SensorSuggestion s = gestalt::suggest_parameters(p);
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/constants.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/grouping2d/support_plane.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/primitive/mdl_surface_model.hpp"
#include "gestalt/signal/normals.hpp"
#include "gestalt/signal/normals_clustering.hpp"

namespace gestalt {

/// The noise measured in one depth range.
struct SensorNoiseBin {
  double z_lo = 0;                ///< the range's near end (metres)
  double z_hi = 0;                ///< its far end (metres)
  double z_median = 0;            ///< median depth of its points (metres)
  std::size_t points = 0;         ///< surface points in it
  double sigma = 0;               ///< axial noise: 1.4826 × median absolute deviation of the errors (metres)
  double kinect_sigma = 0;        ///< kinect_depth_sigma at z_median (metres)
  std::size_t normals = 0;        ///< surface points with a normal
  double normal_p50 = 0;          ///< median angle between a point's normal and the plane's (radians)
  double normal_p95 = 0;          ///< 95th percentile of that angle (radians)
  double normal_valid_share = 0;  ///< share of the surface points that got a normal
};

/// The noise of a sensor over all the frames a SensorNoiseMeter was given.
struct SensorNoiseProfile {
  std::vector<SensorNoiseBin> bins;  ///< depth ranges with at least Options::min_points points, near to far
  std::size_t frames = 0;            ///< frames given
  std::size_t planes = 0;            ///< of them, frames in which a plane was found
  double fx = 0;                     ///< mean focal length of the frames with a plane (pixels)
  /// ρ: the median over the bins of sigma / kinect_sigma (0 without bins).
  double noise_ratio() const {
    std::vector<double> r;
    for (const auto& b : bins)
      if (b.kinect_sigma > 0) r.push_back(b.sigma / b.kinect_sigma);
    return median(r);
  }
  /// The median over the bins of normal_p95 (radians; 0 without bins).
  double normal_p95() const {
    std::vector<double> r;
    for (const auto& b : bins)
      if (b.normals > 0) r.push_back(b.normal_p95);
    return median(r);
  }

private:
  static double median(std::vector<double> r) {
    if (r.empty()) return 0;
    std::nth_element(r.begin(), r.begin() + std::ptrdiff_t(r.size() / 2), r.end());
    const double hi = r[r.size() / 2];
    if (r.size() % 2) return hi;
    return 0.5 * (hi + *std::max_element(r.begin(), r.begin() + std::ptrdiff_t(r.size() / 2)));
  }
};

/// Collects the errors of frames of a flat surface (see the file comment).
class SensorNoiseMeter {
public:
  /// How the surface is found and the errors binned.
  struct Options {
    double bin_m = 0.25;            ///< width of a depth range (metres)
    std::size_t min_points = 500;   ///< ranges with fewer points are not reported
    double ransac_inlier_m = 0.03;  ///< RANSAC inlier distance of the plane search (metres)
    double min_plane_share = 0.3;   ///< the plane must hold this share of the valid points
    double max_error_m = 0.15;      ///< points farther from the plane along their ray are not the surface (metres)
    int normal_step = 2;            ///< normals are compared at every normal_step-th pixel in each direction
  };
  Options options;               ///< checked by add()
  DepthAdaptiveNormals normals;  ///< the estimator whose normals are compared with the plane's

  SensorNoiseMeter() = default;
  /// A meter with options o.
  explicit SensorNoiseMeter(const Options& o) : options(o) {}

  /// Adds frame f: its dominant plane and the errors of its points. Returns false (and keeps
  /// nothing of f) when no plane holds min_plane_share of its valid points.
  bool add(const RgbdFrame& f) {
    validate();
    ++frames_;
    const auto plane = grouping2d::estimate_support_plane(f, options.ransac_inlier_m, options.min_plane_share);
    if (!plane) return false;
    ++planes_;
    fx_sum_ += f.intrinsics.fx;
    normals.compute(f, nm_, ws_);
    for (int v = 0; v < f.height(); ++v)
      for (int u = 0; u < f.width(); ++u) {
        if (!f.valid(u, v)) continue;
        const Eigen::Vector3d X = f.point(u, v).cast<double>();
        if (!(X.z() > 0 && X.z() < 100)) continue;     // beyond any depth sensor's range: not binned (bounds the bins)
        const double along = plane->n.dot(X / X.z());  // n·ray, ray = X / z
        if (std::abs(along) < 0.1) continue;           // grazing view: an error there is not axial noise
        const double e = plane->distance(X) / along;   // depth change that puts X on the plane
        if (!(std::abs(e) <= options.max_error_m)) continue;
        const std::size_t b = std::size_t(X.z() / options.bin_m);
        if (b >= bins_.size()) bins_.resize(b + 1);
        Acc& a = bins_[b];
        a.errors.push_back(float(e));
        a.depths.push_back(float(X.z()));
        if (u % options.normal_step || v % options.normal_step) continue;
        const std::size_t i = std::size_t(v) * std::size_t(f.width()) + std::size_t(u);
        const double c = std::clamp(std::abs(double(nm_.normals[i].cast<double>().dot(plane->n))), 0.0, 1.0);
        a.angles.push_back({float(e), nm_.valid[i] ? float(std::acos(c)) : std::numeric_limits<float>::quiet_NaN()});
      }
    return true;
  }

  /// The noise per depth range of all frames added so far.
  SensorNoiseProfile profile() const {
    SensorNoiseProfile p;
    p.frames = frames_;
    p.planes = planes_;
    p.fx = planes_ ? fx_sum_ / double(planes_) : 0;
    for (std::size_t k = 0; k < bins_.size(); ++k) {
      const Acc& a = bins_[k];
      if (a.errors.size() < options.min_points) continue;
      SensorNoiseBin b;
      b.z_lo = double(k) * options.bin_m;
      b.z_hi = b.z_lo + options.bin_m;
      b.points = a.errors.size();
      b.z_median = quantile(a.depths, 0.5);
      // σ from the median absolute deviation, then again over the errors within 4σ of the
      // median, twice: points of objects standing on the surface lie within max_error_m of it
      // and would otherwise widen the deviation.
      double med = quantile(a.errors, 0.5), sigma = options.max_error_m;
      std::vector<float> kept, dev;
      for (int pass = 0; pass < 3; ++pass) {
        kept.clear();
        for (float e : a.errors)
          if (std::abs(e - med) <= 4 * sigma) kept.push_back(e);
        if (kept.empty()) break;
        med = quantile(kept, 0.5);
        dev.resize(kept.size());
        for (std::size_t i = 0; i < kept.size(); ++i) dev[i] = float(std::abs(kept[i] - med));
        sigma = 1.4826 * quantile(dev, 0.5);
      }
      b.sigma = sigma;
      b.kinect_sigma = kinect_depth_sigma(b.z_median);
      // Normals of the points within 2σ of the plane only: those are on the surface.
      std::vector<float> ang;
      std::size_t tried = 0;
      for (const auto& [e, angle] : a.angles) {
        if (std::abs(e - med) > 2 * sigma) continue;
        ++tried;
        if (!std::isnan(angle)) ang.push_back(angle);
      }
      b.normals = ang.size();
      b.normal_valid_share = tried ? double(ang.size()) / double(tried) : 0;
      if (!ang.empty()) {
        b.normal_p50 = quantile(ang, 0.5);
        b.normal_p95 = quantile(ang, 0.95);
      }
      p.bins.push_back(b);
    }
    return p;
  }

private:
  struct Acc {
    std::vector<float> errors, depths;
    std::vector<std::pair<float, float>> angles;  ///< sampled points: (error, normal angle or NaN without a normal)
  };
  void validate() const {
    detail::require_in(options.bin_m, 1e-3, 10, "SensorNoiseMeter::Options::bin_m");
    detail::require(options.min_points >= 1, "SensorNoiseMeter::Options::min_points must be >= 1");
    detail::require_in(options.ransac_inlier_m, 1e-4, 1, "SensorNoiseMeter::Options::ransac_inlier_m");
    detail::require_in(options.min_plane_share, 0, 1, "SensorNoiseMeter::Options::min_plane_share");
    detail::require_in(options.max_error_m, 1e-4, 10, "SensorNoiseMeter::Options::max_error_m");
    detail::require(options.normal_step >= 1, "SensorNoiseMeter::Options::normal_step must be >= 1");
  }
  static double quantile(std::vector<float> v, double q) {
    if (v.empty()) return 0;
    const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size() - 1) + 0.5));
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    return double(v[k]);
  }
  std::vector<Acc> bins_;
  std::size_t frames_ = 0, planes_ = 0;
  double fx_sum_ = 0;
  NormalMap nm_;
  DepthAdaptiveNormals::Workspace ws_;
};

/// ρ of the Kinect of mOSD, the sensor the defaults were chosen on, measured by this meter on
/// the 45 learn frames (their table is the flat surface): `gestalt calibrate
/// ../shared/data/mOSD/learn`. It is above 1 because the real sensor is noisier than the
/// kinect_depth_sigma model and a table top is not exactly flat; suggest_parameters scales by
/// a sensor's ρ over this one, so that mOSD's own frames would keep the defaults.
inline constexpr double kReferenceNoiseRatio = 1.541;
/// SensorNoiseProfile::normal_p95 of the same measurement on mOSD learn (radians; the same
/// command prints it in degrees): the normal noise the clustering's angle thresholds were
/// chosen with.
inline constexpr double kReferenceNormalP95 = 0.2236;

/// The depth-dependent parameters suggested for a measured sensor, each beside the default it
/// replaces (the defaults are those of a default-constructed stage).
struct SensorSuggestion {
  double measured_ratio = 0;  ///< ρ: measured noise / kinect_depth_sigma (SensorNoiseProfile::noise_ratio)
  double noise_ratio = 0;     ///< ρ / kReferenceNoiseRatio: how much noisier than mOSD's Kinect (the scale applied)
  double fx_ratio = 0;        ///< fx / 525: pixel spacing of the reference Kinect over this sensor's
  /// The normals' 95th-percentile deviation over mOSD's (kReferenceNormalP95). Reported, not
  /// applied: the angle thresholds also pass the curvature of the surfaces they were chosen on
  /// (docs/parameters.md).
  double angle_ratio = 1;
  /// One parameter: its name as in the code, the default and the suggested value.
  struct Value {
    const char* field;  ///< e.g. "NormalsClusterer::Params::dist_gain"
    double current;     ///< the default
    double suggested;   ///< for the measured sensor
    const char* why;    ///< which measurement scales it
  };
  std::vector<Value> values;  ///< every suggested parameter
  /// Depth ranges whose 95th-percentile normal deviation reaches the clustering's angle
  /// threshold γ(z): there flat surfaces break into patches, and angle_offset should rise.
  std::vector<double> angle_warnings;
};

/// Scales the noise-driven thresholds by the profile's ρ over mOSD's (kReferenceNoiseRatio)
/// and the pixel-counting ones by 525 / fx (see the file comment). Throws InvalidArgument for a
/// profile without bins.
inline SensorSuggestion suggest_parameters(const SensorNoiseProfile& p) {
  const double measured = p.noise_ratio();
  detail::require(measured > 0 && p.fx > 0, "suggest_parameters: the profile has no depth range with enough points on a plane");
  SensorSuggestion s;
  s.measured_ratio = measured;
  const double rho = measured / kReferenceNoiseRatio;
  s.noise_ratio = rho;
  s.fx_ratio = p.fx / 525.0;
  const NormalsClusterer::Params nc;
  const DepthAdaptiveNormals::Params dn;
  auto add = [&](const char* f, double cur, double sug, const char* why) { s.values.push_back({f, cur, sug, why}); };
  add("NormalsClusterer::Params::dist_offset", nc.dist_offset, nc.dist_offset * rho, "× ρ/ρ_mOSD: the point-to-plane threshold follows depth noise");
  add("NormalsClusterer::Params::dist_gain", nc.dist_gain, nc.dist_gain * rho, "× ρ/ρ_mOSD");
  add("NormalsClusterer::Params::dist_floor", nc.dist_floor, nc.dist_floor * rho, "× ρ/ρ_mOSD");
  const MdlSurfaceModel::Params mdl;
  const typename Segmenter<>::Params seg;
  add("MdlSurfaceModel::Params::sigma_scale", mdl.sigma_scale, mdl.sigma_scale * rho, "× ρ/ρ_mOSD: the MDL error model's σ(z)");
  add("Segmenter::Params::support_rms_sigmas", seg.support_rms_sigmas, seg.support_rms_sigmas * rho, "× ρ/ρ_mOSD: the support plane's RMS allowance");
  add("DepthAdaptiveNormals::Params::kappa", dn.kappa, dn.kappa / s.fx_ratio, "× 525 / fx: the inlier distance in pixel spacings");
  // The 3D-neighbour distance factor·z is 3.7 pixel spacings at fx = 525: raised for a sensor of
  // coarser pixels, not lowered for a finer one (it also absorbs depth noise).
  add("NormalsClusterer::Params::neighbor_3d_factor", nc.neighbor_3d_factor, nc.neighbor_3d_factor * std::max(1.0, 1.0 / s.fx_ratio),
      "× 525 / fx when that is above 1: 3D neighbours in pixel spacings");
  // The kernel grows with depth where the normals' noise, ∝ σ(z) · fx / z, reaches what it is
  // on the Kinect at the default step depths: solve ρ · (fx / 525) · σ_k(z') / z' = σ_k(z) / z.
  const double g = rho * s.fx_ratio;
  static const char* step_names[4] = {"DepthAdaptiveNormals::Params::radius_steps[0]", "DepthAdaptiveNormals::Params::radius_steps[1]",
                                      "DepthAdaptiveNormals::Params::radius_steps[2]", "DepthAdaptiveNormals::Params::radius_steps[3]"};
  for (int k = 0; k < 4; ++k) {
    const double z = dn.radius_steps[std::size_t(k)];
    const double target = kinect_depth_sigma(z) / z;
    double lo = 0.9, hi = 12.0;  // σ_k(z) / z is least near 0.9 m and rises from there: no step is suggested nearer
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (g * kinect_depth_sigma(mid) / mid < target ? lo : hi) = mid;
    }
    add(step_names[k], z, 0.5 * (lo + hi), "where the normals' noise reaches the Kinect's at the default");
  }
  s.angle_ratio = p.normal_p95() / kReferenceNormalP95;
  NormalsClusterer c;
  for (const auto& b : p.bins)
    if (b.normals > 0 && b.normal_p95 >= c.angle_threshold(b.z_median)) s.angle_warnings.push_back(b.z_median);
  return s;
}

/// Sets the suggested values in seg: the normals, the clusterer (when it is a NormalsClusterer),
/// the surface model (when it is an MdlSurfaceModel) and the support rule. Other stages keep
/// their parameters.
template <class Seg>
void apply_suggestion(const SensorSuggestion& s, Seg& seg) {
  for (const auto& v : s.values) {
    const std::string f = v.field;
    if (f == "DepthAdaptiveNormals::Params::kappa") seg.normals.params.kappa = v.suggested;
    for (std::size_t k = 0; k < 4; ++k)
      if (f == "DepthAdaptiveNormals::Params::radius_steps[" + std::to_string(k) + "]") seg.normals.params.radius_steps[k] = float(v.suggested);
    if (f == "Segmenter::Params::support_rms_sigmas") seg.params.support_rms_sigmas = v.suggested;
    if constexpr (std::is_same_v<std::decay_t<decltype(seg.clusterer)>, NormalsClusterer>) {
      if (f == "NormalsClusterer::Params::dist_offset") seg.clusterer.params.dist_offset = v.suggested;
      if (f == "NormalsClusterer::Params::dist_gain") seg.clusterer.params.dist_gain = v.suggested;
      if (f == "NormalsClusterer::Params::dist_floor") seg.clusterer.params.dist_floor = v.suggested;
      if (f == "NormalsClusterer::Params::neighbor_3d_factor") seg.clusterer.params.neighbor_3d_factor = v.suggested;
    }
    if constexpr (std::is_same_v<std::decay_t<decltype(seg.surface_model)>, MdlSurfaceModel>) {
      if (f == "MdlSurfaceModel::Params::sigma_scale") seg.surface_model.params.sigma_scale = v.suggested;
      if (f == "NormalsClusterer::Params::neighbor_3d_factor") seg.surface_model.params.neighbor_3d_factor = v.suggested;
    }
  }
}

}  // namespace gestalt
