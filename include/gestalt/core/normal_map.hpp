#pragma once
/// \file normal_map.hpp
/// Per-pixel surface normals and curvature of an organized frame: the output of the signal level's
/// normal estimation, input of the normals clustering.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace gestalt {

/// Unit normals (camera frame, oriented towards the camera), curvature λ0 / (λ0 + λ1 + λ2) in
/// [0, 1/3], and validity per pixel, row-major. Buffers are reused across frames.
struct NormalMap {
  int width = 0;                         ///< columns
  int height = 0;                        ///< rows
  std::vector<Eigen::Vector3f> normals;  ///< unit normal per pixel (where valid)
  std::vector<float> curvature;          ///< λ0 / (λ0 + λ1 + λ2) per pixel (where valid)
  std::vector<std::uint8_t> valid;       ///< 1 where the pixel has a normal

  std::size_t size() const { return std::size_t(width) * std::size_t(height); }  ///< pixels
  /// Sets the size; the values are stale until the estimator writes them.
  void resize(int w, int h) {
    width = w;
    height = h;
    normals.resize(size());
    curvature.resize(size());
    valid.resize(size());
  }
  /// Pixels with a normal.
  std::size_t valid_count() const {
    std::size_t n = 0;
    for (auto v : valid) n += v;
    return n;
  }
};

}  // namespace gestalt
