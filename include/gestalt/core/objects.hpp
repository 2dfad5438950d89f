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
  Eigen::Vector3f center = Eigen::Vector3f::Zero();
  Eigen::Matrix3f axes = Eigen::Matrix3f::Identity();
  Eigen::Vector3f half_extents = Eigen::Vector3f::Zero();
};

/// One object hypothesis.
struct ObjectHypothesis {
  std::vector<int> surfaces;        ///< indices into ObjectHypotheses::surfaces
  std::size_t pixels = 0;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< mean point (metres, camera frame)
  OrientedBox box;
};

/// Segmentation of one frame.
struct ObjectHypotheses {
  LabelImage labels;                   ///< 0: no object (invalid, support plane or too small), k + 1: object k
  std::vector<ObjectHypothesis> objects;
  SurfaceSet surfaces;                 ///< all surfaces with their parametric models
  bool has_support = false;            ///< a supporting plane (table) was found and excluded
  Eigen::Vector4f support_plane = Eigen::Vector4f::Zero();
  /// Every support: support_plane first, then flat surfaces parallel to it at other heights (a
  /// desk above the floor) that were left out of the objects too (pipeline/support.hpp).
  std::vector<Eigen::Vector4f> support_planes;
  std::size_t support_pixels = 0;
  bool empty() const { return objects.empty(); }
};

}  // namespace gestalt
