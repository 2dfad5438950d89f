#pragma once
/// \file ply.hpp
/// The labelled points of a segmentation as a binary little-endian PLY file: x y z (float32,
/// metres, camera frame), red green blue (uint8: the object's label_color, the point's own colour
/// where it belongs to no object) and label (int32: 0 = no object, k = object k; int rather than uint because Open3D reads only the signed one). Only points
/// with a return are written. MeshLab, CloudCompare, Open3D and PCL read it as it is.
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/io/png.hpp"

namespace gestalt {

/// Writes the valid points of f with their labels (see the file comment). Throws InvalidArgument
/// when labels and frame differ in size, IoError when the file cannot be written.
inline void write_labeled_ply(const std::string& path, const RgbdFrame& f, const LabelImage& labels) {
  detail::require(labels.width() == f.width() && labels.height() == f.height(),
                  "write_labeled_ply: labels (" + std::to_string(labels.width()) + "x" + std::to_string(labels.height()) + ") and frame (" +
                      std::to_string(f.width()) + "x" + std::to_string(f.height()) + ") differ in size");
  constexpr std::size_t kRecord = 3 * 4 + 3 + 4;
  std::vector<char> body;
  body.reserve(f.valid_count() * kRecord);
  char rec[kRecord];
  std::size_t n = 0;
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u) {
      if (!f.valid(u, v)) continue;
      const auto p = f.point(u, v);
      const std::uint32_t l = labels(u, v);
      detail::require(l <= 0x7fffffffu, "write_labeled_ply: a label is above 2^31 - 1 (the PLY's int)");
      const Rgb8 c = l ? label_color(l) : f.color(u, v);
      const float xyz[3] = {p.x(), p.y(), p.z()};
      std::memcpy(rec, xyz, 12);  // little-endian on the machines gestalt builds for (x86-64, ARM64)
      rec[12] = char(c.r), rec[13] = char(c.g), rec[14] = char(c.b);
      std::memcpy(rec + 15, &l, 4);
      body.insert(body.end(), rec, rec + kRecord);
      ++n;
    }
  const std::string header = "ply\nformat binary_little_endian 1.0\ncomment gestalt labelled points (label 0: no object)\nelement vertex " +
                             std::to_string(n) +
                             "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
                             "property uchar blue\nproperty int label\nend_header\n";
  std::ofstream out(path, std::ios::binary);
  if (!out) throw IoError(path, "cannot open file for writing");
  out.write(header.data(), std::streamsize(header.size()));
  out.write(body.data(), std::streamsize(body.size()));
  if (!out) throw IoError(path, "write failed");
}

}  // namespace gestalt
