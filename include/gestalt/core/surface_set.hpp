#pragma once
/// \file surface_set.hpp
/// The result of the primitive level: parametric surfaces (planes or B-splines), each covering a
/// set of pixels, with residual statistics and the adjacency between surfaces.
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/patch_map.hpp"

namespace gestalt {

/// Opaque B-spline surface data (defined at the primitive level); null for planes.
struct BSplineSurface;

/// One surface. Its pixels, centroid, mean normal, bounding box and adjacency are those of the
/// corresponding patch in SurfaceSet::map.
struct Surface {
  /// The surface's parametric model.
  enum class Kind {
    plane,   ///< a plane (Surface::plane)
    bspline  ///< a B-spline surface (Surface::bspline)
  };
  Kind kind = Kind::plane;                          ///< the model MDL chose
  Eigen::Vector4f plane = Eigen::Vector4f::Zero();  ///< least-squares plane n·p + d = 0 (always set)
  float rms = 0;            ///< RMS distance of its points to the model (metres)
  double mdl_savings = 0;   ///< savings S_H of the chosen model (Eq. 4.9), 0 if not computed
  std::shared_ptr<const BSplineSurface> bspline;  ///< set when kind == bspline
};

/// Surfaces of one frame: map holds labels (surface index per pixel), pixel lists, per-surface
/// statistics and 2D/3D adjacency; surfaces[k] is the model of map.patches[k].
struct SurfaceSet {
  PatchMap map;                                         ///< the surfaces' pixels, statistics and adjacency
  std::vector<Surface> surfaces;                        ///< the models, one per entry of map.patches
  std::size_t size() const { return surfaces.size(); }  ///< surfaces
};

}  // namespace gestalt
