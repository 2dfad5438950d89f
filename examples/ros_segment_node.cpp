// A ROS 1 node: subscribes to an organized sensor_msgs/PointCloud2 (a Kinect or RealSense driver's
// "points"), segments it, and publishes the labelled cloud (x y z rgb label) and one oriented box
// marker per object. Built when roscpp and visualization_msgs are found (Debian: libroscpp-dev,
// libvisualization-msgs-dev); gestalt itself depends on neither.
//
//   rosrun ... example_ros_segment_node points:=/camera/depth_registered/points _model:=/path/to/model
//   example_ros_segment_node --selftest FILE.pcd   # the callback on a file, without a ROS master
#include <cstdio>
#include <cstring>
#include <string>

#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <visualization_msgs/MarkerArray.h>

#include "gestalt/io/pcd.hpp"
#include "gestalt/io/png.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/ros/pointcloud2.hpp"

namespace {

/// One box marker per object, in the cloud's frame; a DELETEALL first clears the last frame's.
visualization_msgs::MarkerArray box_markers(const gestalt::ObjectHypotheses& r, const std_msgs::Header& header) {
  visualization_msgs::MarkerArray out;
  visualization_msgs::Marker clear;
  clear.header = header;
  clear.action = visualization_msgs::Marker::DELETEALL;
  out.markers.push_back(clear);
  for (std::size_t k = 0; k < r.objects.size(); ++k) {
    const auto& box = r.objects[k].box;
    visualization_msgs::Marker m;
    m.header = header;
    m.ns = "gestalt_objects";
    m.id = int(k + 1);  // the object's label
    m.type = visualization_msgs::Marker::CUBE;
    m.action = visualization_msgs::Marker::ADD;
    m.pose.position.x = box.center.x();
    m.pose.position.y = box.center.y();
    m.pose.position.z = box.center.z();
    Eigen::Matrix3f axes = box.axes;
    if (axes.determinant() < 0) axes.col(2) = -axes.col(2);  // a rotation for the quaternion
    const Eigen::Quaternionf q(axes);
    m.pose.orientation.x = q.x();
    m.pose.orientation.y = q.y();
    m.pose.orientation.z = q.z();
    m.pose.orientation.w = q.w();
    m.scale.x = 2 * box.half_extents.x();
    m.scale.y = 2 * box.half_extents.y();
    m.scale.z = 2 * box.half_extents.z();
    const gestalt::Rgb8 c = gestalt::label_color(std::uint32_t(k + 1));
    m.color.r = float(c.r) / 255.f, m.color.g = float(c.g) / 255.f, m.color.b = float(c.b) / 255.f, m.color.a = 0.5f;
    out.markers.push_back(m);
  }
  return out;
}

struct Node {
  gestalt::Segmenter<> seg;
  gestalt::Segmenter<>::Workspace ws;  // one per callback thread (the default spinner has one)
  gestalt::PointCloud2Options options;

  /// Segments one cloud; the outputs carry its header. Throws gestalt::Error on a layout it
  /// cannot read (the caller logs it and waits for the next cloud).
  void process(const sensor_msgs::PointCloud2& msg, sensor_msgs::PointCloud2& labelled, visualization_msgs::MarkerArray& markers) {
    const gestalt::RgbdFrame f = gestalt::frame_from_pointcloud2(msg, options);  // a view of msg.data
    const gestalt::ObjectHypotheses& r = seg.segment(f, ws);
    gestalt::write_labeled_pointcloud2(f, r.labels, labelled);
    labelled.header = msg.header;
    markers = box_markers(r, msg.header);
  }
};

}  // namespace

int main(int argc, char** argv) {
  Node node;
  if (argc == 3 && std::strcmp(argv[1], "--selftest") == 0) {
    try {
      gestalt::load_model_folder(node.seg, GESTALT_SOURCE_DIR "/models/structural");
      const gestalt::LabeledFrame lf = gestalt::read_pcd_frame(argv[2]);
      // The file as a driver's organized x y z rgb cloud (gestalt's writer; its label field, all
      // 0 here, is one more field the reader passes over).
      sensor_msgs::PointCloud2 in, labelled;
      gestalt::write_labeled_pointcloud2(lf.frame, gestalt::LabelImage(lf.frame.width(), lf.frame.height()), in);
      visualization_msgs::MarkerArray markers;
      node.process(in, labelled, markers);
      std::printf("labelled cloud %ux%u, %zu fields; %zu object markers\n", labelled.width, labelled.height, labelled.fields.size(),
                  markers.markers.size() - 1);
      return 0;
    } catch (const gestalt::Error& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 1;
    }
  }
  ros::init(argc, argv, "gestalt_segment");
  ros::NodeHandle nh, pnh("~");
  std::string model = GESTALT_SOURCE_DIR "/models/structural";
  pnh.param("model", model, model);
  pnh.param("fx", node.options.intrinsics.fx, node.options.intrinsics.fx);
  pnh.param("fy", node.options.intrinsics.fy, node.options.intrinsics.fy);
  pnh.param("cx", node.options.intrinsics.cx, node.options.intrinsics.cx);
  pnh.param("cy", node.options.intrinsics.cy, node.options.intrinsics.cy);
  try {
    gestalt::load_model_folder(node.seg, model);
  } catch (const gestalt::Error& e) {
    ROS_FATAL("%s", e.what());
    return 1;
  }
  ros::Publisher labelled_pub = nh.advertise<sensor_msgs::PointCloud2>("objects/points", 1);
  ros::Publisher marker_pub = nh.advertise<visualization_msgs::MarkerArray>("objects/markers", 1);
  ros::Subscriber sub = nh.subscribe<sensor_msgs::PointCloud2>("points", 1, [&](const sensor_msgs::PointCloud2::ConstPtr& msg) {
    sensor_msgs::PointCloud2 labelled;
    visualization_msgs::MarkerArray markers;
    try {
      node.process(*msg, labelled, markers);
    } catch (const gestalt::Error& e) {
      ROS_WARN_THROTTLE(5.0, "gestalt: %s", e.what());
      return;
    }
    labelled_pub.publish(labelled);
    marker_pub.publish(markers);
  });
  ros::spin();
  return 0;
}
