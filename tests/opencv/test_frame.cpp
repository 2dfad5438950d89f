#include "gestalt/opencv/frame.hpp"
#include "test_util.hpp"

using namespace gestalt;

TEST_CASE("opencv: a cv::Mat point image is viewed without copying", "[opencv]") {
  cv::Mat xyz(3, 4, CV_32FC3, cv::Scalar(0.1, 0.2, 1.5));
  xyz.at<cv::Vec3f>(1, 2) = cv::Vec3f(0, 0, std::nanf(""));
  cv::Mat rgb(3, 4, CV_8UC3, cv::Scalar(10, 20, 30));
  const RgbdFrame f = cv_adapter::view_frame(xyz, rgb);
  CHECK(f.point_ptr(2, 1) == xyz.ptr<float>(1) + 6);
  CHECK(f.valid_count() == 11);
  CHECK(f.color(0, 0) == Rgb8{10, 20, 30});
  CHECK_THROWS_AS(cv_adapter::view_frame(cv::Mat(3, 4, CV_8UC3)), InvalidArgument);
  CHECK_THROWS_AS(cv_adapter::view_frame(xyz, cv::Mat(2, 4, CV_8UC3)), InvalidArgument);
}

TEST_CASE("opencv: depth PNG pairs with a depth scale", "[opencv][dataset]") {
  auto c = test::data_file("tum-sample/TUM_color.png");
  auto d = test::data_file("tum-sample/TUM_depth.png");
  if (!c || !d) return;
  const RgbdFrame f = cv_adapter::read_rgbd_png(*c, *d, 5000.0);
  CHECK(f.width() == 640);
  CHECK(f.height() == 480);
  // SOURCE.md: 19 % of the pixels are missing; depths between 1.46 and 9.3 m.
  const double missing = 1.0 - double(f.valid_count()) / double(f.size());
  CHECK(missing == Approx(0.19).margin(0.01));
  float zmin = 1e9f, zmax = 0;
  for (std::size_t i = 0; i < f.size(); ++i)
    if (f.valid(i)) { zmin = std::min(zmin, f.point(i).z()); zmax = std::max(zmax, f.point(i).z()); }
  CHECK(zmin == Approx(7320 / 5000.0));
  CHECK(zmax == Approx(46655 / 5000.0));
  CHECK_THROWS_AS(cv_adapter::read_rgbd_png(*c, "/nonexistent.png", 5000.0), IoError);
  CHECK_THROWS_AS(cv_adapter::frame_from_depth(cv::Mat(2, 2, CV_8UC3), cv::Mat(3, 3, CV_16UC1, cv::Scalar(1)), 1000, Intrinsics{}), InvalidArgument);
}
