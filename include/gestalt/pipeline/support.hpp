#pragma once
/// \file support.hpp
/// Which surfaces hold the objects up: the support plane (a table, a floor) and the other
/// supports parallel to it at other heights (a desk seen above the floor). The segmenter leaves
/// them out of the objects.
///
/// The support plane is the largest surface that covers min_share of the valid pixels, is flat
/// (its least-squares plane's RMS is within max_rms, or within rms_sigmas times the sensor's
/// depth noise at the surface's mean depth when that is larger: a floor 2.5 m away is as flat as
/// a table at 1 m, but its points are noisier) and, when the caller knows which way is up, faces
/// up (normal within max_tilt of `up`). Further supports are flat surfaces parallel to it (within
/// parallel_angle), off its plane, that cover at least min_area square metres: larger than the
/// tops of the objects a robot picks up.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/constants.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/surface_set.hpp"
#include "gestalt/core/thread_pool.hpp"

namespace gestalt {

/// The rule of choose_support(); Segmenter::Params holds the values it uses.
struct SupportRule {
  double min_share = 0.10;                       ///< the support plane covers at least this share of the valid pixels
  double max_rms = 0.01;                         ///< flat: plane RMS within this (metres)...
  double rms_sigmas = 3.0;                       ///< ...or within this many kinect_depth_sigma(z) at its mean depth (0: max_rms alone)
  Eigen::Vector3f up = Eigen::Vector3f::Zero();  ///< camera-frame up (gravity reversed); zero: unknown
  double max_tilt = 0.5;                         ///< with `up`: the support's normal within this angle of it (radians)
  double parallel_angle = 0.26;                  ///< further supports: normals within this angle of the support plane's...
  double min_distance = 0.02;                    ///< ...more than this off its plane (metres)...
  double min_area = 0.25;                        ///< ...and at least this large (square metres; 0: no further supports)
};

/// The supports of one frame: surface indices into the SurfaceSet and their planes, the support
/// plane first. Empty when no surface qualifies.
struct SupportChoice {
  std::vector<int> surfaces;                        ///< the support surfaces, the support plane first
  std::vector<Eigen::Vector4f> planes;              ///< their planes (n, d), n towards the camera
  bool found() const { return !surfaces.empty(); }  ///< a support plane was found
};

/// Metric area (square metres) of surface k: each pixel covers (z / fx)(z / fy) of a
/// fronto-parallel plane, divided by the cosine between the surface's normal and the pixel's
/// viewing ray (at most 10 × for grazing views).
inline double surface_area(const RgbdFrame& f, const SurfaceSet& S, std::size_t k) {
  const Eigen::Vector3f n = S.surfaces[k].plane.head<3>();
  const double fxy = f.intrinsics.fx * f.intrinsics.fy;
  double a = 0;
  for (auto it = S.map.begin(k); it != S.map.end(k); ++it) {
    const Eigen::Vector3f p = f.point(std::size_t(*it));
    const double z = p.z(), len = p.norm();
    if (!(z > 0) || !(len > 0)) continue;
    const double c = std::max(0.1, double(std::abs(n.dot(p))) / len);
    a += z * z / (fxy * c);
  }
  return a;
}

/// Picks the supports of a frame's surfaces by `r` (see the file comment). With a pool, the
/// areas of the surfaces that could be further supports are summed on its threads, each
/// surface's as without one: the same choice.
inline SupportChoice choose_support(const RgbdFrame& f, const SurfaceSet& S, const SupportRule& r, ThreadPool* pool = nullptr) {
  SupportChoice out;
  const auto& P = S.map.patches;
  std::size_t valid = 0;
  for (const auto& p : P) valid += p.count;
  auto flat = [&](std::size_t k) {
    const double limit = std::max(r.max_rms, r.rms_sigmas * kinect_depth_sigma(double(P[k].centroid.z())));
    return double(P[k].plane_rms) <= limit;
  };
  const float up_norm = r.up.norm();
  auto faces_up = [&](std::size_t k) {
    if (!(up_norm > 0)) return true;
    return double(S.surfaces[k].plane.head<3>().dot(r.up / up_norm)) >= std::cos(r.max_tilt);
  };
  int best = -1;
  for (std::size_t k = 0; k < S.size(); ++k) {
    if (double(P[k].count) < r.min_share * double(valid) || !flat(k) || !faces_up(k)) continue;
    if (best < 0 || P[k].count > P[std::size_t(best)].count) best = int(k);
  }
  if (best < 0) return out;
  const Eigen::Vector4f plane = S.surfaces[std::size_t(best)].plane;
  out.surfaces.push_back(best);
  out.planes.push_back(plane);
  if (!(r.min_area > 0)) return out;
  // Flat surfaces parallel to the support plane and off it, in order; then their areas.
  std::vector<int> candidates;
  for (std::size_t k = 0; k < S.size(); ++k) {
    if (int(k) == best) continue;
    const Eigen::Vector4f& q = S.surfaces[k].plane;
    if (double(std::abs(q.head<3>().dot(plane.head<3>()))) < std::cos(r.parallel_angle)) continue;
    if (double(std::abs(plane.head<3>().dot(P[k].centroid) + plane.w())) <= r.min_distance) continue;
    if (flat(k)) candidates.push_back(int(k));
  }
  std::vector<double> area(candidates.size());
  parallel_for(pool, candidates.size(), [&](std::size_t c) { area[c] = surface_area(f, S, std::size_t(candidates[c])); });
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    if (area[c] < r.min_area) continue;
    out.surfaces.push_back(candidates[c]);
    out.planes.push_back(S.surfaces[std::size_t(candidates[c])].plane);
  }
  return out;
}

}  // namespace gestalt
