#pragma once
/// \file pointcloud2.hpp
/// sensor_msgs/PointCloud2 in and out, without depending on ROS: the functions take any message
/// type with the PointCloud2 members (ROS 1's and ROS 2's both have them):
///   fields (each with name, offset, datatype, count), data (contiguous bytes), point_step,
///   row_step, width, height, is_bigendian, is_dense.
/// An organized cloud (height > 1) with x, y, z as consecutive float32 is viewed without copying:
/// the frame reads the message's buffer, which must outlive it. A cloud of one row is taken as
/// unorganized and projected into an image with given intrinsics (a copy). Colour comes from an
/// "rgb" or "rgba" field packed as drivers write it (float32 or uint32, 0x00RRGGBB on a
/// little-endian machine: bytes b, g, r); other fields (intensity, ring, padding) are ignored.
/// Any other layout is refused with an InvalidArgument naming what is wrong.
///
///   const gestalt::RgbdFrame f = gestalt::frame_from_pointcloud2(*msg);   // a view of msg->data
///   const auto& r = seg.segment(f, ws);
///   sensor_msgs::PointCloud2 out;
///   gestalt::write_labeled_pointcloud2(f, r.labels, out);                  // x y z rgb label
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/core/intrinsics.hpp"

namespace gestalt {

/// sensor_msgs/PointField datatypes.
namespace point_field {
enum : std::uint8_t { int8 = 1, uint8 = 2, int16 = 3, uint16 = 4, int32 = 5, uint32 = 6, float32 = 7, float64 = 8 };
/// The datatype's name ("float32", ...); "unknown" outside 1–8.
inline const char* type_name(int t) {
  static const char* names[] = {"unknown", "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  return t >= 1 && t <= 8 ? names[t] : names[0];
}
/// Bytes of one element of the datatype; 0 outside 1–8.
inline std::size_t type_size(int t) {
  static const std::size_t sizes[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
  return t >= 1 && t <= 8 ? sizes[t] : 0;
}
}  // namespace point_field

/// Where a PointCloud2's points and colours are, as checked by pointcloud2_layout().
struct PointCloud2Layout {
  int width = 0;                 ///< the message's width
  int height = 0;                ///< the message's height (1: unorganized)
  std::size_t point_step = 0;    ///< bytes per point
  std::size_t row_step = 0;      ///< bytes per row
  std::size_t xyz_offset = 0;    ///< byte offset of x; y and z follow as float32
  bool has_color = false;        ///< an rgb or rgba field was found
  std::size_t color_offset = 0;  ///< byte offset of the packed colour (bytes b, g, r)
  bool organized() const { return height > 1; }  ///< an image of points
};

/// How frame_from_pointcloud2 treats an unorganized cloud (height 1): projected into a
/// width × height image with these intrinsics.
struct PointCloud2Options {
  Intrinsics intrinsics{};  ///< the projection (and, organized, the frame's intrinsics)
  int width = 640;          ///< image width an unorganized cloud is projected into
  int height = 480;         ///< image height an unorganized cloud is projected into
};

/// Checks a PointCloud2's layout; throws InvalidArgument naming the field or member at fault.
template <class Msg>
PointCloud2Layout pointcloud2_layout(const Msg& m) {
  auto fail = [](const std::string& what) { throw InvalidArgument("PointCloud2: " + what); };
  PointCloud2Layout L;
  if (m.is_bigendian) fail("big-endian data (is_bigendian) is not supported");
  if (m.width == 0 || m.height == 0) fail("empty cloud (width " + std::to_string(m.width) + ", height " + std::to_string(m.height) + ")");
  if (std::size_t(m.width) * std::size_t(m.height) > (std::size_t(1) << 28)) fail("width * height exceeds 2^28 points");
  L.width = int(m.width);
  L.height = int(m.height);
  L.point_step = std::size_t(m.point_step);
  L.row_step = std::size_t(m.row_step);
  if (L.point_step < 12) fail("point_step " + std::to_string(L.point_step) + " is smaller than x, y, z (12 bytes)");
  if (L.point_step % 4 != 0 || L.row_step % 4 != 0)
    fail("point_step " + std::to_string(L.point_step) + " and row_step " + std::to_string(L.row_step) +
         " must be multiples of 4 (float32 alignment)");
  if (L.row_step < L.point_step * std::size_t(L.width))
    fail("row_step " + std::to_string(L.row_step) + " is smaller than point_step * width (" + std::to_string(L.point_step * std::size_t(L.width)) +
         ")");
  const std::size_t need = L.row_step * std::size_t(L.height - 1) + L.point_step * std::size_t(L.width);
  if (m.data.size() < need)
    fail("data holds " + std::to_string(m.data.size()) + " bytes, the layout needs " + std::to_string(need) +
         " (row_step * (height - 1) + point_step * width)");
  // Find x, y, z and the colour; check each one used.
  const void* found[4] = {nullptr, nullptr, nullptr, nullptr};
  std::size_t offset[4] = {0, 0, 0, 0};
  const char* wanted[3] = {"x", "y", "z"};
  for (const auto& f : m.fields) {
    const std::string name(f.name);
    int slot = -1;
    for (int k = 0; k < 3; ++k)
      if (name == wanted[k]) slot = k;
    if (name == "rgb" || name == "rgba") slot = 3;
    if (slot < 0) continue;  // intensity, ring, padding, ...
    if (found[slot]) fail("field '" + name + "' appears twice" + (slot == 3 ? " (rgb and rgba count as one colour)" : ""));
    found[slot] = &f;
    const int type = int(f.datatype);
    const bool ok = slot < 3 ? type == point_field::float32 : (type == point_field::float32 || type == point_field::uint32);
    if (!ok)
      fail("field '" + name + "' has datatype " + std::to_string(type) + " (" + point_field::type_name(type) + "), expected " +
           (slot < 3 ? "7 (float32)" : "7 (float32) or 6 (uint32), packed 0x00RRGGBB"));
    if (f.count != 1) fail("field '" + name + "' has count " + std::to_string(f.count) + ", expected 1");
    offset[slot] = std::size_t(f.offset);
    if (offset[slot] + 4 > L.point_step)
      fail("field '" + name + "' (offset " + std::to_string(offset[slot]) + ", 4 bytes) does not fit in point_step " + std::to_string(L.point_step));
    if (offset[slot] % 4 != 0) fail("field '" + name + "' at offset " + std::to_string(offset[slot]) + " is not 4-byte aligned");
  }
  for (int k = 0; k < 3; ++k)
    if (!found[k]) fail(std::string("no field '") + wanted[k] + "'");
  if (offset[1] != offset[0] + 4 || offset[2] != offset[0] + 8)
    fail("fields 'x', 'y', 'z' at offsets " + std::to_string(offset[0]) + ", " + std::to_string(offset[1]) + ", " + std::to_string(offset[2]) +
         " are not consecutive float32");
  L.xyz_offset = offset[0];
  L.has_color = found[3] != nullptr;
  L.color_offset = offset[3];
  return L;
}

/// The frame of a PointCloud2. Organized (height > 1): a view of m.data, no copy (m must outlive
/// the frame), with o.intrinsics (the projection the stages use). Unorganized (height 1): its
/// points projected into an o.width × o.height image with o.intrinsics (an owning frame).
template <class Msg>
RgbdFrame frame_from_pointcloud2(const Msg& m, const PointCloud2Options& o = {}) {
  const PointCloud2Layout L = pointcloud2_layout(m);
  const std::uint8_t* base = reinterpret_cast<const std::uint8_t*>(m.data.data());
  if (L.organized()) {
    detail::require(reinterpret_cast<std::uintptr_t>(base) % alignof(float) == 0,
                    "PointCloud2: data is not 4-byte aligned (a float32 view needs it; copy the bytes into an aligned buffer)");
    RgbdFrame f = RgbdFrame::view(L.width, L.height, reinterpret_cast<const float*>(base + L.xyz_offset), std::ptrdiff_t(L.point_step),
                                  std::ptrdiff_t(L.row_step), L.has_color ? base + L.color_offset : nullptr, std::ptrdiff_t(L.point_step),
                                  std::ptrdiff_t(L.row_step), ColorOrder::bgr);
    f.intrinsics = o.intrinsics;
    return f;
  }
  std::vector<Eigen::Vector3f> pts(std::size_t(L.width));
  std::vector<Rgb8> cols(L.has_color ? std::size_t(L.width) : 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::uint8_t* p = base + i * L.point_step;
    std::memcpy(pts[i].data(), p + L.xyz_offset, 12);
    if (L.has_color) cols[i] = Rgb8{p[L.color_offset + 2], p[L.color_offset + 1], p[L.color_offset]};
  }
  return organize(pts, cols, {}, o.intrinsics, o.width, o.height).frame;
}

/// Fills `out` (any PointCloud2 type) with the frame's points, colours and a label per point:
/// fields x, y, z (float32), rgb (float32, packed), label (uint32), organized like the frame,
/// 20 bytes a point; points without depth are NaN. labels: one per pixel, or empty (label 0).
template <class Msg>
void write_labeled_pointcloud2(const RgbdFrame& f, const LabelImage& labels, Msg& out) {
  detail::require(labels.empty() || (labels.width() == f.width() && labels.height() == f.height()),
                  "write_labeled_pointcloud2: labels must be empty or the frame's size");
  using Field = typename std::decay_t<decltype(out.fields)>::value_type;
  out.fields.clear();
  const char* names[5] = {"x", "y", "z", "rgb", "label"};
  for (int k = 0; k < 5; ++k) {
    Field fd;
    fd.name = names[k];
    fd.offset = decltype(fd.offset)(4 * k);
    fd.datatype = k < 4 ? point_field::float32 : point_field::uint32;
    fd.count = 1;
    out.fields.push_back(fd);
  }
  out.height = decltype(out.height)(f.height());
  out.width = decltype(out.width)(f.width());
  out.is_bigendian = false;
  out.point_step = 20;
  out.row_step = decltype(out.row_step)(20 * f.width());
  out.is_dense = false;
  out.data.assign(std::size_t(20) * f.size(), 0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u) {
      std::uint8_t* p = reinterpret_cast<std::uint8_t*>(out.data.data()) + 20 * (std::size_t(v) * std::size_t(f.width()) + std::size_t(u));
      const float xyz[3] = {f.valid(u, v) ? f.point(u, v).x() : nan, f.valid(u, v) ? f.point(u, v).y() : nan,
                            f.valid(u, v) ? f.point(u, v).z() : nan};
      std::memcpy(p, xyz, 12);
      const Rgb8 c = f.color(u, v);
      p[12] = c.b;
      p[13] = c.g;
      p[14] = c.r;
      const std::uint32_t label = labels.empty() ? 0u : std::uint32_t(labels(u, v));
      std::memcpy(p + 16, &label, 4);
    }
}

}  // namespace gestalt
