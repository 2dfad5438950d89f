// gestalt/ros/pointcloud2.hpp against the real ROS 1 message type (Debian's libsensor-msgs-dev):
// a cloud filled as a driver fills it, with sensor_msgs::PointCloud2Modifier and the
// PointCloud2Iterator, is viewed without copying and segments label for label as the frame it
// came from; the labelled cloud written back reads with the iterators.
#include <cmath>
#include <cstdint>
#include <limits>

#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include "gestalt/io/pcd.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/ros/pointcloud2.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
/// An organized x y z rgb cloud of a frame, filled through the ROS iterators (what openni and
/// realsense drivers do): PCL's 32-byte layout, NaN where there is no return.
sensor_msgs::PointCloud2 to_message(const RgbdFrame& f) {
  sensor_msgs::PointCloud2 msg;
  msg.header.frame_id = "camera_rgb_optical_frame";
  sensor_msgs::PointCloud2Modifier mod(msg);
  mod.setPointCloud2FieldsByString(2, "xyz", "rgb");
  mod.resize(std::size_t(f.width()) * std::size_t(f.height()));
  msg.height = std::uint32_t(f.height());
  msg.width = std::uint32_t(f.width());
  msg.row_step = msg.width * msg.point_step;
  msg.is_dense = false;
  sensor_msgs::PointCloud2Iterator<float> x(msg, "x"), y(msg, "y"), z(msg, "z");
  sensor_msgs::PointCloud2Iterator<std::uint8_t> r(msg, "r"), g(msg, "g"), b(msg, "b");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u, ++x, ++y, ++z, ++r, ++g, ++b) {
      const bool ok = f.valid(u, v);
      *x = ok ? f.point(u, v).x() : nan;
      *y = ok ? f.point(u, v).y() : nan;
      *z = ok ? f.point(u, v).z() : nan;
      const Rgb8 c = f.color(u, v);
      *r = c.r, *g = c.g, *b = c.b;
    }
  return msg;
}
}  // namespace

TEST_CASE("sensor_msgs::PointCloud2 from a driver is viewed without copying and segments as its source", "[ros][ros1]") {
  const auto path = test::data_file("mOSD/learn/learn30.pcd");
  const LabeledFrame lf = path ? read_pcd_frame(*path) : synth_frame(3);
  if (!path) WARN("mOSD learn30 not found: a synthetic scene instead");
  const sensor_msgs::PointCloud2 msg = to_message(lf.frame);
  REQUIRE(msg.point_step == 32);  // x y z, padding, rgb at 16 (PCL's PointXYZRGB)
  const RgbdFrame f = frame_from_pointcloud2(msg);
  CHECK(reinterpret_cast<const std::uint8_t*>(f.point(0, 0).data()) == msg.data.data());
  CHECK(f.valid_count() == lf.frame.valid_count());
  CHECK(f.color(17, 23).r == lf.frame.color(17, 23).r);
  CHECK(f.color(17, 23).b == lf.frame.color(17, 23).b);

  Segmenter<> seg;
  load_model_folder(seg, GESTALT_SOURCE_DIR "/models/structural");
  Segmenter<>::Workspace ws;
  const LabelImage from_file = seg.segment(lf.frame, ws).labels;
  const LabelImage from_msg = seg.segment(f, ws).labels;
  REQUIRE(from_msg.size() == from_file.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < from_msg.size(); ++i) differ += from_msg[i] != from_file[i];
  CHECK(differ == 0);

  sensor_msgs::PointCloud2 out;
  write_labeled_pointcloud2(f, from_msg, out);
  sensor_msgs::PointCloud2ConstIterator<std::uint32_t> label(out, "label");
  sensor_msgs::PointCloud2ConstIterator<float> z(out, "z");
  std::size_t same = 0, n = 0;
  for (std::size_t i = 0; i < from_msg.size(); ++i, ++label, ++z, ++n) {
    same += *label == from_msg[i];
    if (!f.valid(i)) CHECK(std::isnan(*z));
  }
  CHECK(n == from_msg.size());
  CHECK(same == n);
}
