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

namespace {
std::vector<std::uint8_t> encode(const std::string& ext, const cv::Mat& m) {
  std::vector<std::uint8_t> b;
  REQUIRE(cv::imencode(ext, m, b));
  return b;
}
// A PNG whose IHDR claims w × h (with the CRC left wrong): only the header is valid.
std::vector<std::uint8_t> png_claiming(std::uint32_t w, std::uint32_t h, std::uint8_t bits, std::uint8_t type) {
  std::vector<std::uint8_t> b = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a, 0, 0, 0, 13, 'I', 'H', 'D', 'R'};
  for (std::uint32_t v : {w, h})
    for (int s = 24; s >= 0; s -= 8) b.push_back(std::uint8_t(v >> s));
  b.insert(b.end(), {bits, type, 0, 0, 0, 0, 0, 0, 0});
  return b;
}
}  // namespace

TEST_CASE("opencv: RGB-D pairs in memory are checked by their headers before decoding", "[opencv]") {
  cv::Mat depth(6, 8, CV_16UC1, cv::Scalar(1500));
  cv::Mat bgr(6, 8, CV_8UC3, cv::Scalar(10, 20, 30));
  const auto d = encode(".png", depth);
  const auto c = encode(".png", bgr);
  const auto j = encode(".jpg", bgr);
  const auto jinfo = cv_adapter::encoded_image_info(j.data(), j.size());
  CHECK(jinfo.format == cv_adapter::EncodedImageInfo::Format::jpeg);
  CHECK(jinfo.width == 8);
  CHECK(jinfo.height == 6);
  const RgbdFrame f = cv_adapter::decode_rgbd_png(c.data(), c.size(), d.data(), d.size(), 1000.0);
  CHECK(f.valid_count() == 48);
  CHECK(f.point(0).z() == Approx(1.5));
  CHECK(f.color(0, 0) == Rgb8{30, 20, 10});
  CHECK(cv_adapter::decode_rgbd_png(j.data(), j.size(), d.data(), d.size(), 1000.0).valid_count() == 48);
  CHECK(cv_adapter::decode_rgbd_png(nullptr, 0, d.data(), d.size(), 1000.0).colors_data() == nullptr);
  auto fails_with = [&](const std::vector<std::uint8_t>& col, const std::vector<std::uint8_t>& dep, const std::string& what) {
    try {
      (void)cv_adapter::decode_rgbd_png(col.data(), col.size(), dep.data(), dep.size(), 1000.0, Intrinsics::kinect(), "C", "D");
      FAIL("accepted: " << what);
    } catch (const IoError& e) {
      CHECK_THAT(e.what(), Catch::Contains(what));
    }
  };
  fails_with(c, c, "16-bit greyscale");                            // an 8-bit colour PNG as depth
  fails_with(c, j, "not a PNG");                                   // a JPEG as depth
  fails_with(encode(".png", cv::Mat(5, 8, CV_8UC3)), d, "8 x 5");  // sizes differ
  fails_with(encode(".bmp", bgr), d, "neither a PNG nor a JPEG");
  fails_with({}, png_claiming(60000, 60000, 16, 0), "exceeds 2^26 pixels");  // refused before OpenCV allocates 7 GB
  fails_with({}, png_claiming(8, 6, 16, 0), "cannot decode");                // a header without image data
}
