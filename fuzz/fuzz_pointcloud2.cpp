// libFuzzer target: the sensor_msgs/PointCloud2 adapter must never crash, read out of bounds or
// trip a sanitizer on any message; it either gives a frame or throws gestalt::Error. The input's
// first bytes set the message's members (up to six fields with names from a small set, so that
// the fuzzer reaches layouts with x, y, z and colour), the rest is its data.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "gestalt/ros/pointcloud2.hpp"

namespace {
struct Field {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;
  std::uint32_t count = 0;
};
struct Message {
  std::vector<Field> fields;
  std::vector<std::uint8_t> data;
  std::uint32_t point_step = 0, row_step = 0, width = 0, height = 0;
  bool is_bigendian = false, is_dense = false;
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::size_t i = 0;
  auto byte = [&]() -> std::uint8_t { return i < size ? data[i++] : 0; };
  auto u16 = [&]() { return std::uint32_t(byte()) | std::uint32_t(byte()) << 8; };
  Message m;
  m.width = u16();
  m.height = u16();
  m.point_step = byte();
  m.row_step = u16();
  m.is_bigendian = byte() == 1;
  static const char* names[] = {"x", "y", "z", "rgb", "rgba", "intensity", "", "label"};
  const int n = byte() % 7;
  for (int k = 0; k < n; ++k) {
    Field f;
    f.name = names[byte() % 8];
    f.offset = byte();
    f.datatype = byte() % 10;
    f.count = byte() % 3;
    m.fields.push_back(f);
  }
  if (i < size) m.data.assign(data + i, data + size);
  try {
    gestalt::PointCloud2Options o;
    o.width = 32;
    o.height = 24;
    o.intrinsics = {26.0, 26.0, 15.5, 11.5};
    const gestalt::RgbdFrame f = gestalt::frame_from_pointcloud2(m, o);
    (void)f.valid_count();
    gestalt::LabelImage labels(f.width(), f.height(), 1);
    Message out;
    gestalt::write_labeled_pointcloud2(f, labels, out);
    const gestalt::RgbdFrame back = gestalt::frame_from_pointcloud2(out, o);
    if (back.valid_count() != f.valid_count()) __builtin_trap();  // what we write, we read back
  } catch (const gestalt::Error&) {}
  return 0;
}
