#include "gestalt/opencv/filters.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

TEST_CASE("opencv: our Canny agrees with cv::Canny", "[opencv][canny]") {
  // A textured synthetic colour image; the grey values are rounded to 8 bits for both, since
  // cv::Canny takes 8-bit input.
  const LabeledFrame lf = synth_frame(5);
  Image<float> grey, blurred;
  grey_image(lf.frame, grey);
  gaussian_blur(grey, blurred, 1.0);
  for (auto& x : blurred.storage()) x = std::round(std::clamp(x, 0.f, 255.f));
  CannyParams p;
  p.blur_sigma = 0;  // blurred already
  Image<std::uint8_t> ours, theirs;
  canny(blurred, ours, p);
  cv_adapter::canny(blurred, theirs, p);
  std::size_t both = 0, only_ours = 0, only_theirs = 0;
  for (std::size_t i = 0; i < ours.size(); ++i) {
    both += ours[i] && theirs[i];
    only_ours += ours[i] && !theirs[i];
    only_theirs += !ours[i] && theirs[i];
  }
  INFO("both " << both << " only ours " << only_ours << " only OpenCV " << only_theirs);
  REQUIRE(both > 1000);
  const double f = 2.0 * double(both) / double(2 * both + only_ours + only_theirs);
  CHECK(f > 0.99);
}
