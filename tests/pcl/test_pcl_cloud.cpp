// gestalt/pcl/cloud.hpp against real PCL point types and the PCL sample clouds
// (../shared/data/pcl-samples, loaded with pcl::io::loadPCDFile): organized clouds are viewed
// without copying and segment label for label as gestalt's own reader of the same file;
// unorganized clouds go through the projection; the labelled cloud keeps the input's points.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>

#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "gestalt/io/pcd.hpp"
#include "gestalt/pcl/cloud.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
/// The PCL sample cloud, or a synthetic scene written to a PCD when the data is absent.
std::string sample_cloud_path(const std::string& name) {
  if (const auto p = test::data_file("pcl-samples/" + name)) return *p;
  const std::string tmp = (std::filesystem::temp_directory_path() / ("gestalt_pcl_" + name)).string();
  const LabeledFrame lf = synth_frame(5);
  write_pcd(tmp, to_pcd_cloud(lf.frame));
  return tmp;
}

std::size_t count_differences(const LabelImage& a, const LabelImage& b) {
  REQUIRE(a.size() == b.size());
  std::size_t d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d += a[i] != b[i];
  return d;
}

Segmenter<>& segmenter() {
  static Segmenter<> seg = [] {
    Segmenter<> s;
    load_model_folder(s, GESTALT_SOURCE_DIR "/models/structural");
    return s;
  }();
  return seg;
}
}  // namespace

TEMPLATE_TEST_CASE("an organized PCL cloud is viewed without copying and segments as its PCD file", "[pcl]", pcl::PointXYZRGBA, pcl::PointXYZRGB,
                   pcl::PointXYZRGBL) {
  const std::string path = sample_cloud_path("milk_cartoon_all_small_clorox.pcd");
  pcl::PointCloud<TestType> cloud;
  REQUIRE(pcl::io::loadPCDFile(path, cloud) == 0);
  REQUIRE(cloud.isOrganized());
  const LabeledFrame own = read_pcd_frame(path);

  const RgbdFrame f = frame_from_pcl(cloud);
  CHECK(f.width() == int(cloud.width));
  CHECK(f.height() == int(cloud.height));
  CHECK(f.point(0, 0).data() == &cloud.points[0].x);  // no copy: the frame reads the cloud
  CHECK(f.point(5, 7).data() == &cloud.at(5, 7).x);   // with PCL's 32-byte stride
  CHECK(f.valid_count() == own.frame.valid_count());
  CHECK(f.intrinsics.fx == Approx(own.frame.intrinsics.fx));
  CHECK(f.intrinsics.cy == Approx(own.frame.intrinsics.cy));
  const int u = 321, v = 207;
  CHECK(f.color(u, v).r == cloud.at(u, v).r);
  CHECK(f.color(u, v).g == cloud.at(u, v).g);
  CHECK(f.color(u, v).b == cloud.at(u, v).b);
  CHECK(f.color(u, v).r == own.frame.color(u, v).r);

  Segmenter<>::Workspace ws;
  const LabelImage from_file = segmenter().segment(own.frame, ws).labels;
  const LabelImage from_pcl = segmenter().segment(f, ws).labels;
  CHECK(count_differences(from_pcl, from_file) == 0);

  const pcl::PointCloud<pcl::PointXYZRGBL> out = to_labeled_pcl(cloud, f, from_pcl);
  REQUIRE(out.width == cloud.width);
  REQUIRE(out.height == cloud.height);
  std::size_t same = 0;
  for (std::size_t i = 0; i < out.size(); ++i) same += out.points[i].label == from_pcl[i];
  CHECK(same == out.size());
  CHECK(out.at(u, v).r == cloud.at(u, v).r);
  CHECK(out.at(u, v).z == cloud.at(u, v).z);
}

TEST_CASE("the PCL sample clouds of other sensors get their own fitted intrinsics", "[pcl]") {
  const auto mug = test::data_file("pcl-samples/table_scene_mug_stereo_textured.pcd");
  const auto grabber = test::data_file("pcl-samples/frame_20121214T142255.814212.pcd");
  if (!mug || !grabber) return;
  pcl::PointCloud<pcl::PointXYZRGBA> a, b;
  REQUIRE(pcl::io::loadPCDFile(*mug, a) == 0);
  REQUIRE(pcl::io::loadPCDFile(*grabber, b) == 0);
  const RgbdFrame fa = frame_from_pcl(a), fb = frame_from_pcl(b);
  // Fitted as docs of the data say (SOURCE.md): the stereo rig's focal length is not Kinect's.
  CHECK(fa.intrinsics.fx == Approx(964.4).margin(1.0));
  CHECK(fa.intrinsics.cy == Approx(223.4).margin(1.0));
  CHECK(fb.intrinsics.fx == Approx(525.0).margin(1.0));
  CHECK(fb.intrinsics.cx == Approx(320.0).margin(1.0));
  CHECK(fa.valid_count() == 209280);
  Segmenter<>::Workspace ws;
  CHECK(segmenter().segment(fb, ws).objects.size() >= 1);
}

TEST_CASE("an unorganized PCL cloud is projected with given intrinsics and labelled point by point", "[pcl]") {
  const std::string path = sample_cloud_path("milk_cartoon_all_small_clorox.pcd");
  pcl::PointCloud<pcl::PointXYZRGB> organized;
  REQUIRE(pcl::io::loadPCDFile(path, organized) == 0);
  const RgbdFrame fo = frame_from_pcl(organized);
  // The valid points, shuffled, as one row: what a filter or a lidar driver hands over.
  pcl::PointCloud<pcl::PointXYZRGB> flat;
  std::vector<std::size_t> origin;
  for (std::size_t i = 0; i < organized.size(); ++i)
    if (std::isfinite(organized.points[i].z)) {
      flat.points.push_back(organized.points[i]);
      origin.push_back(i);
    }
  std::vector<std::size_t> order(flat.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), std::mt19937(7));
  pcl::PointCloud<pcl::PointXYZRGB> shuffled;
  std::vector<std::size_t> shuffled_origin;
  for (std::size_t k : order) {
    shuffled.points.push_back(flat.points[k]);
    shuffled_origin.push_back(origin[k]);
  }
  shuffled.width = std::uint32_t(shuffled.points.size());
  shuffled.height = 1;
  REQUIRE_FALSE(shuffled.isOrganized());

  PclFrameOptions o;
  o.intrinsics = fo.intrinsics;
  o.width = fo.width();
  o.height = fo.height();
  const RgbdFrame fu = frame_from_pcl(shuffled, o);
  CHECK(fu.owns());
  // Each point projects back onto its own pixel (the intrinsics were fitted to within 0.5 px).
  CHECK(double(fu.valid_count()) >= 0.999 * double(fo.valid_count()));

  Segmenter<>::Workspace ws;
  const LabelImage lo = segmenter().segment(fo, ws).labels;
  const LabelImage lu = segmenter().segment(fu, ws).labels;
  const pcl::PointCloud<pcl::PointXYZRGBL> out = to_labeled_pcl(shuffled, fu, lu);
  REQUIRE(out.size() == shuffled.size());
  REQUIRE(out.height == 1);
  // Each point takes the label of the pixel it came from (it projects back onto it), and the
  // projected frame segments almost as the organized one (0.1 % of the points are lost to
  // rounding, which moves a few boundaries).
  std::size_t mapped = 0, as_organized = 0, kept = 0;
  for (std::size_t k = 0; k < out.size(); ++k) {
    kept += out.points[k].x == shuffled.points[k].x && out.points[k].z == shuffled.points[k].z;
    mapped += out.points[k].label == lu[shuffled_origin[k]];
    as_organized += out.points[k].label == lo[shuffled_origin[k]];
  }
  CHECK(kept == out.size());
  CHECK(double(mapped) >= 0.999 * double(out.size()));
  CHECK(double(as_organized) >= 0.97 * double(out.size()));
}

TEST_CASE("a PCL cloud without colour gives a frame without colour", "[pcl]") {
  const LabeledFrame lf = synth_frame(2);
  pcl::PointCloud<pcl::PointXYZ> cloud(std::uint32_t(lf.frame.width()), std::uint32_t(lf.frame.height()));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < lf.frame.height(); ++v)
    for (int u = 0; u < lf.frame.width(); ++u) {
      const bool ok = lf.frame.valid(u, v);
      cloud.at(u, v).x = ok ? lf.frame.point(u, v).x() : nan;
      cloud.at(u, v).y = ok ? lf.frame.point(u, v).y() : nan;
      cloud.at(u, v).z = ok ? lf.frame.point(u, v).z() : nan;
    }
  const RgbdFrame f = frame_from_pcl(cloud);
  CHECK_FALSE(f.has_color());
  CHECK(f.point(3, 4).data() == &cloud.at(3, 4).x);
  CHECK(f.valid_count() == lf.frame.valid_count());
  const auto out = to_labeled_pcl(f, LabelImage{});
  CHECK(out.isOrganized());
  CHECK(out.at(3, 4).label == 0u);
}

TEST_CASE("malformed PCL clouds and mismatched labels are refused with the reason", "[pcl][errors]") {
  pcl::PointCloud<pcl::PointXYZRGB> empty;
  CHECK_THROWS_WITH(frame_from_pcl(empty), Catch::Contains("empty cloud"));
  pcl::PointCloud<pcl::PointXYZRGB> short_cloud(8, 4);
  short_cloud.points.resize(20);  // width * height says 32
  CHECK_THROWS_WITH(frame_from_pcl(short_cloud), Catch::Contains("holds 20 points, width * height is 32"));
  CHECK_THROWS_AS(frame_from_pcl(short_cloud), InvalidArgument);

  pcl::PointCloud<pcl::PointXYZRGB> ok(8, 4);
  for (auto& p : ok.points) p.x = p.y = 0.f, p.z = 1.f;
  const RgbdFrame f = frame_from_pcl(ok);
  LabelImage wrong(4, 4, 0);
  CHECK_THROWS_WITH(to_labeled_pcl(ok, f, wrong), Catch::Contains("labels must be empty or the frame's size"));
  CHECK_THROWS_WITH(to_labeled_pcl(f, wrong), Catch::Contains("labels must be empty or the frame's size"));
  pcl::PointCloud<pcl::PointXYZRGB> other(4, 8);
  CHECK_THROWS_WITH(to_labeled_pcl(other, f, LabelImage{}), Catch::Contains("must have the frame's size"));
  PclFrameOptions bad;
  bad.intrinsics.fx = -1;
  pcl::PointCloud<pcl::PointXYZRGB> row(3, 1);
  for (auto& p : row.points) p.z = 1.f;
  CHECK_THROWS_WITH(frame_from_pcl(row, bad), Catch::Contains("fx and fy must be > 0"));
}
