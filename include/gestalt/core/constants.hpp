#pragma once
/// \file constants.hpp
/// Constants of the seed that several levels share, so each is written once.

namespace gestalt {

/// 3D neighbourhood (seed §4.7): two border points are 3D neighbours when closer than
/// kNeighbor3dFactor · z metres, z the nearer point's depth (the Kinect's depth noise grows
/// with z). Clustering, MDL surface merging, the patch graph and the relations all use it.
inline constexpr double kNeighbor3dFactor = 0.007;

/// Axial depth noise σ(z) of a Kinect-type structured-light sensor, in metres at depth z metres
/// (Nguyen, Izadi & Lovell 2012): the synthetic scenes' noise and the support plane's flatness
/// test at the plane's depth.
inline double kinect_depth_sigma(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

}  // namespace gestalt
