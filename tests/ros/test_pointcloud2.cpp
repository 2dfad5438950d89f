#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "gestalt/io/pcd.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/ros/pointcloud2.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
/// The members of sensor_msgs/PointCloud2 and PointField (ROS 1 and ROS 2 spell them alike).
struct Field {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;
  std::uint32_t count = 1;
};
struct Cloud2 {
  std::uint32_t height = 0, width = 0;
  std::vector<Field> fields;
  bool is_bigendian = false;
  std::uint32_t point_step = 0, row_step = 0;
  std::vector<std::uint8_t> data;
  bool is_dense = false;
};

/// A cloud filled the way a driver fills one: x y z, 4 bytes of padding, packed rgb as float32 at
/// 16, intensity at 20, 32 bytes a point (PCL's PointXYZRGB layout plus an extra field), rows
/// padded by row_pad bytes. Point (u, v) is at (u, v, 1 + v) / 100 m-ish with colour (u, v, 7);
/// pixel (1, 0) has no return (NaN).
Cloud2 driver_cloud(std::uint32_t w, std::uint32_t h, std::uint32_t row_pad = 0, const char* color = "rgb", std::uint8_t color_type = 7) {
  Cloud2 m;
  m.width = w;
  m.height = h;
  m.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}, {color, 16, color_type, 1}, {"intensity", 20, 7, 1}};
  m.point_step = 32;
  m.row_step = 32 * w + row_pad;
  m.data.assign(std::size_t(m.row_step) * h, 0xAB);
  for (std::uint32_t v = 0; v < h; ++v)
    for (std::uint32_t u = 0; u < w; ++u) {
      std::uint8_t* p = m.data.data() + v * m.row_step + u * m.point_step;
      float xyz[3] = {0.01f * float(u), 0.01f * float(v), 1.0f + 0.01f * float(v)};
      if (u == 1 && v == 0) xyz[0] = xyz[1] = xyz[2] = std::nanf("");
      std::memcpy(p, xyz, 12);
      const std::uint32_t rgb = (std::uint32_t(u) << 16) | (std::uint32_t(v) << 8) | 7u;  // 0x00RRGGBB
      std::memcpy(p + 16, &rgb, 4);
    }
  return m;
}
}  // namespace

TEST_CASE("pointcloud2: an organized driver cloud is viewed without copying, colours unpacked", "[ros]") {
  const Cloud2 m = driver_cloud(8, 5, 12);
  const RgbdFrame f = frame_from_pointcloud2(m);
  REQUIRE(f.width() == 8);
  REQUIRE(f.height() == 5);
  CHECK_FALSE(f.owns());
  // The frame reads the message's own bytes.
  CHECK(static_cast<const void*>(f.point_ptr(0, 0)) == static_cast<const void*>(m.data.data()));
  CHECK(static_cast<const void*>(f.point_ptr(3, 2)) == static_cast<const void*>(m.data.data() + 2 * m.row_step + 3 * 32));
  CHECK(f.point(3, 2).x() == Approx(0.03f));
  CHECK(f.point(3, 2).z() == Approx(1.02f));
  CHECK(f.color(3, 2) == Rgb8{3, 2, 7});
  CHECK_FALSE(f.valid(1, 0));  // no return
  CHECK(f.valid(2, 0));
  CHECK(f.valid_count() == 8 * 5 - 1);
  // Copies and moves of the view keep reading b, g, r.
  RgbdFrame copy;
  copy = f;
  CHECK(copy.color(3, 2) == Rgb8{3, 2, 7});
  const RgbdFrame moved = std::move(copy);
  CHECK(moved.color(3, 2) == Rgb8{3, 2, 7});
  // rgba as uint32 reads the same.
  const Cloud2 m2 = driver_cloud(8, 5, 0, "rgba", 6);
  CHECK(frame_from_pointcloud2(m2).color(5, 4) == Rgb8{5, 4, 7});
  // Without a colour field: a depth-only frame.
  Cloud2 m3 = driver_cloud(4, 3);
  m3.fields.erase(m3.fields.begin() + 3);
  CHECK_FALSE(frame_from_pointcloud2(m3).has_color());
}

TEST_CASE("pointcloud2: every malformed layout is refused with an error naming what is wrong", "[ros]") {
  struct Case {
    const char* what;
    std::function<void(Cloud2&)> spoil;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"missing field", [](Cloud2& m) { m.fields.erase(m.fields.begin() + 2); }, "no field 'z'"},
      {"wrong datatype", [](Cloud2& m) { m.fields[0].datatype = 8; }, "field 'x' has datatype 8 (float64)"},
      {"colour of bytes", [](Cloud2& m) { m.fields[3].datatype = 2; }, "field 'rgb' has datatype 2 (uint8)"},
      {"count of two", [](Cloud2& m) { m.fields[1].count = 2; }, "field 'y' has count 2"},
      {"x y z apart", [](Cloud2& m) { m.fields[2].offset = 12; }, "are not consecutive float32"},
      {"point_step too small", [](Cloud2& m) { m.point_step = 8; }, "point_step 8 is smaller than x, y, z"},
      {"field beyond the point", [](Cloud2& m) { m.fields[3].offset = 30; }, "does not fit in point_step 32"},
      {"misaligned field", [](Cloud2& m) { m.fields[3].offset = 13; }, "field 'rgb' at offset 13 is not 4-byte aligned"},
      {"row_step inconsistent", [](Cloud2& m) { m.row_step = 100; }, "row_step 100 is smaller than point_step * width (128)"},
      {"data too short", [](Cloud2& m) { m.data.resize(m.data.size() - 1); }, "data holds 383 bytes, the layout needs 384"},
      {"big-endian", [](Cloud2& m) { m.is_bigendian = true; }, "big-endian"},
      {"empty", [](Cloud2& m) { m.width = 0; }, "empty cloud (width 0, height 3)"},
      {"unaligned step", [](Cloud2& m) { m.point_step = 30; }, "must be multiples of 4"},
      {"twice",
       [](Cloud2& m) {
         m.fields.push_back({"x", 24, 7, 1});
       },
       "field 'x' appears twice"},
      {"rgb and rgba",
       [](Cloud2& m) {
         m.fields.push_back({"rgba", 24, 6, 1});
       },
       "field 'rgba' appears twice"},
  };
  for (const auto& c : cases) {
    Cloud2 m = driver_cloud(4, 3);
    c.spoil(m);
    INFO(c.what);
    CHECK_THROWS_WITH(frame_from_pointcloud2(m), Catch::Contains(c.message));
    CHECK_THROWS_AS(frame_from_pointcloud2(m), InvalidArgument);
  }
}

namespace {
/// A message whose bytes start one past an aligned address (a view into a larger buffer).
struct Misaligned {
  std::vector<std::uint8_t> bytes;
  const std::uint8_t* data() const { return bytes.data() + 1; }
  std::size_t size() const { return bytes.size() - 1; }
};
struct MisalignedCloud2 {
  std::uint32_t height = 0, width = 0;
  std::vector<Field> fields;
  bool is_bigendian = false;
  std::uint32_t point_step = 0, row_step = 0;
  Misaligned data;
  bool is_dense = false;
};
}  // namespace

TEST_CASE("pointcloud2: an organized cloud in a misaligned buffer is refused, not read as floats", "[ros]") {
  const Cloud2 good = driver_cloud(4, 3);
  MisalignedCloud2 m;
  m.height = good.height;
  m.width = good.width;
  m.fields = good.fields;
  m.point_step = good.point_step;
  m.row_step = good.row_step;
  m.data.bytes.assign(good.data.size() + 1, 0);
  CHECK_THROWS_WITH(frame_from_pointcloud2(m), Catch::Contains("data is not 4-byte aligned"));
}

TEST_CASE("pointcloud2: an unorganized cloud is projected with the given intrinsics", "[ros]") {
  Cloud2 m = driver_cloud(6, 1);
  PointCloud2Options o;
  o.intrinsics.fx = o.intrinsics.fy = 100;
  o.intrinsics.cx = 10;
  o.intrinsics.cy = 5;
  o.width = 20;
  o.height = 10;
  const RgbdFrame f = frame_from_pointcloud2(m, o);
  REQUIRE(f.width() == 20);
  REQUIRE(f.height() == 10);
  CHECK(f.owns());
  CHECK(f.valid_count() == 5);  // six points, one without a return
  // Point u = 4: (0.04, 0, 1) projects to pixel (10 + 4, 5).
  REQUIRE(f.valid(14, 5));
  CHECK(f.point(14, 5).x() == Approx(0.04f));
  CHECK(f.color(14, 5) == Rgb8{4, 0, 7});
}

TEST_CASE("pointcloud2: labelled clouds out round-trip points, colours and labels", "[ros]") {
  const Cloud2 m = driver_cloud(8, 5);
  const RgbdFrame f = frame_from_pointcloud2(m);
  LabelImage labels(8, 5, 0);
  labels(3, 2) = 42;
  Cloud2 out;
  write_labeled_pointcloud2(f, labels, out);
  REQUIRE(out.point_step == 20);
  REQUIRE(out.fields.size() == 5);
  CHECK(out.fields[4].name == "label");
  const RgbdFrame g = frame_from_pointcloud2(out);
  for (int v = 0; v < 5; ++v)
    for (int u = 0; u < 8; ++u) {
      REQUIRE(g.valid(u, v) == f.valid(u, v));
      if (f.valid(u, v)) CHECK(g.point(u, v) == f.point(u, v));
      CHECK(g.color(u, v) == f.color(u, v));
    }
  std::uint32_t label = 0;
  std::memcpy(&label, out.data.data() + 20 * (2 * 8 + 3) + 16, 4);
  CHECK(label == 42);
  CHECK_THROWS_AS(write_labeled_pointcloud2(f, LabelImage(3, 3, 0), out), InvalidArgument);
}

TEST_CASE("pointcloud2: an mOSD frame sent as a PointCloud2 segments as read from its PCD file", "[ros][dataset]") {
  const auto path = test::data_file("mOSD/learn/learn30.pcd");
  if (!path) return;
  const LabeledFrame lf = read_pcd_frame(*path);
  Cloud2 m;
  write_labeled_pointcloud2(lf.frame, {}, m);
  const RgbdFrame f = frame_from_pointcloud2(m, PointCloud2Options{lf.frame.intrinsics});
  Segmenter<> seg;
  load_model_folder(seg, std::string(GESTALT_SOURCE_DIR) + "/models/structural");
  Segmenter<>::Workspace ws;
  const LabelImage a = seg.segment(lf.frame, ws).labels;
  const LabelImage b = seg.segment(f, ws).labels;
  REQUIRE(a.size() == b.size());
  CHECK(a.storage() == b.storage());
}
