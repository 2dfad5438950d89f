#pragma once
/// \file objects.hpp
/// The output of segmentation: object hypotheses with their surfaces, 3D centroid and oriented
/// bounding box, and the label image. "Nothing found" is a normal result (no objects).
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/image.hpp"
#include "gestalt/core/surface_set.hpp"

namespace gestalt {

/// Oriented bounding box: centre, axes (columns, unit, right-handed) and half extents (metres).
struct OrientedBox {
  Eigen::Vector3f center = Eigen::Vector3f::Zero();        ///< box centre, camera frame (metres)
  Eigen::Matrix3f axes = Eigen::Matrix3f::Identity();      ///< box axes as columns (unit, right-handed)
  Eigen::Vector3f half_extents = Eigen::Vector3f::Zero();  ///< half sizes along the axes (metres)
};

/// One object hypothesis.
struct ObjectHypothesis {
  std::vector<int> surfaces;        ///< indices into ObjectHypotheses::surfaces
  std::size_t pixels = 0;           ///< pixels of its surfaces
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< mean point (metres, camera frame)
  OrientedBox box;                                     ///< oriented bounding box of its points (PCA axes)
};

/// Segmentation of one frame.
struct ObjectHypotheses {
  LabelImage labels;                   ///< 0: no object (invalid, support plane or too small), k + 1: object k
  std::vector<ObjectHypothesis> objects;  ///< the objects, in label order
  SurfaceSet surfaces;                 ///< all surfaces with their parametric models
  bool has_support = false;            ///< a supporting plane (table) was found and excluded
  Eigen::Vector4f support_plane = Eigen::Vector4f::Zero();  ///< (n, d) with n·p + d = 0, n towards the camera
  /// Every support: support_plane first, then flat surfaces parallel to it at other heights (a
  /// desk above the floor) that were left out of the objects too (pipeline/support.hpp).
  std::vector<Eigen::Vector4f> support_planes;
  std::size_t support_pixels = 0;                 ///< pixels of the support planes
  bool empty() const { return objects.empty(); }  ///< no object found
};

}  // namespace gestalt
