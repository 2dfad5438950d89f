// The PNG writer's own deflate and filters, decoded by an independent reader (OpenCV's libpng):
// every pixel must come back, and natural and label images must actually compress.
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "gestalt/io/pcd.hpp"
#include "gestalt/io/png.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
cv::Mat decode(const std::vector<std::uint8_t>& png) {
  return cv::imdecode(cv::Mat(1, int(png.size()), CV_8U, const_cast<std::uint8_t*>(png.data())), cv::IMREAD_UNCHANGED);
}

std::vector<std::uint8_t> rgb_bytes(const Image<Rgb8>& img) {
  std::vector<std::uint8_t> px(img.size() * 3);
  for (std::size_t i = 0; i < img.size(); ++i) px[3 * i] = img[i].r, px[3 * i + 1] = img[i].g, px[3 * i + 2] = img[i].b;
  return px;
}

// Encodes img, decodes it with OpenCV and counts the pixels that differ; returns the PNG's size.
std::size_t roundtrip_rgb(const Image<Rgb8>& img, std::size_t& differing) {
  const auto png = detail::encode_png(img.width(), img.height(), 8, 2, 3, rgb_bytes(img));
  const cv::Mat m = decode(png);
  REQUIRE(!m.empty());
  REQUIRE(m.cols == img.width());
  REQUIRE(m.rows == img.height());
  REQUIRE(m.type() == CV_8UC3);
  differing = 0;
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) {
      const auto& b = m.at<cv::Vec3b>(y, x);  // OpenCV decodes to BGR
      const Rgb8 p = img(x, y);
      differing += b[2] != p.r || b[1] != p.g || b[0] != p.b;
    }
  return png.size();
}
}  // namespace

TEST_CASE("png: random, flat, gradient and tiny images decode to the same pixels", "[io][png][opencv]") {
  std::mt19937 rng(5);
  std::vector<Image<Rgb8>> images;
  images.emplace_back(1, 1);
  images.emplace_back(70000 / 3, 2);  // one row longer than a deflate block's 64 Ki symbols
  images.emplace_back(97, 61);        // noise: no matches, every byte a literal
  images.emplace_back(640, 480);      // flat: the longest matches
  images.emplace_back(333, 200);      // gradients: filters at work
  for (std::size_t i = 0; i < images[1].size(); ++i) images[1][i] = Rgb8{std::uint8_t(i), std::uint8_t(i >> 8), 7};
  for (std::size_t i = 0; i < images[2].size(); ++i) images[2][i] = Rgb8{std::uint8_t(rng()), std::uint8_t(rng()), std::uint8_t(rng())};
  for (std::size_t i = 0; i < images[3].size(); ++i) images[3][i] = Rgb8{40, 200, 90};
  for (int y = 0; y < images[4].height(); ++y)
    for (int x = 0; x < images[4].width(); ++x) images[4](x, y) = Rgb8{std::uint8_t(x), std::uint8_t(y + x / 3), std::uint8_t(x * y)};
  for (const auto& img : images) {
    std::size_t differing = 1;
    const std::size_t bytes = roundtrip_rgb(img, differing);
    CHECK(differing == 0u);
    if (img.width() == 640) CHECK(bytes < 5000u);  // a flat VGA image is a few long matches
  }
}

TEST_CASE("png: 16-bit label images decode to the same values", "[io][png][opencv]") {
  Image<std::uint16_t> img(320, 240);
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) img(x, y) = std::uint16_t((x / 40) * 1000 + (y / 30) + (x == y ? 65535 - 1000 * 7 : 0));
  const auto path = (std::filesystem::temp_directory_path() / "gestalt_png16_roundtrip.png").string();
  write_png_gray16(path, img);
  const cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
  std::filesystem::remove(path);
  REQUIRE(m.type() == CV_16UC1);
  REQUIRE(m.cols == img.width());
  std::size_t differing = 0;
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) differing += m.at<std::uint16_t>(y, x) != img(x, y);
  CHECK(differing == 0u);
}

TEST_CASE("png: a Kinect colour image and its label overlay decode exactly and compress", "[io][png][opencv][dataset]") {
  const auto file = test::data_file("mOSD/learn/learn1.pcd");
  if (!file) return;
  const LabeledFrame lf = read_pcd_frame(*file);
  const Image<Rgb8> color = color_image(lf.frame);
  std::size_t differing = 1;
  const std::size_t natural = roundtrip_rgb(color, differing);
  CHECK(differing == 0u);
  const std::size_t raw = color.size() * 3;
  CHECK(natural < raw * 7 / 10);
  Image<Rgb8> flat(lf.labels.width(), lf.labels.height());
  for (std::size_t i = 0; i < flat.size(); ++i) flat[i] = label_color(lf.labels[i]);
  const std::size_t labels = roundtrip_rgb(flat, differing);
  CHECK(differing == 0u);
  CHECK(labels < raw / 50);
  WARN("learn1 colour " << natural << " B, label colours " << labels << " B, raw " << raw << " B");
}
