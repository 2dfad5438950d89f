#pragma once
/// \file opencv/filters.hpp
/// OpenCV-backed variants of the core's image filters (optional; link gestalt::opencv), for users
/// who already hold cv::Mat images. tests/opencv/test_filters.cpp shows they agree with ours.
#include <opencv2/imgproc.hpp>

#include "gestalt/core/image.hpp"
#include "gestalt/signal/image_filters.hpp"

namespace gestalt::cv_adapter {

/// cv::Canny with the L2 gradient on an 8-bit copy of grey, after the same Gaussian pre-blur as
/// gestalt::canny when p.blur_sigma > 0; out is 1 on edges.
inline void canny(const Image<float>& grey, Image<std::uint8_t>& out, const CannyParams& p = {}) {
  Image<float> blurred;
  const Image<float>* src = &grey;
  if (p.blur_sigma > 0) {
    gaussian_blur(grey, blurred, p.blur_sigma);
    src = &blurred;
  }
  cv::Mat g(src->height(), src->width(), CV_32F, const_cast<float*>(src->data()));
  cv::Mat g8;
  g.convertTo(g8, CV_8U);
  cv::Mat e;
  cv::Canny(g8, e, p.low, p.high, 3, true);
  out.resize(grey.width(), grey.height(), 0);
  for (int v = 0; v < e.rows; ++v)
    for (int u = 0; u < e.cols; ++u) out(u, v) = e.at<std::uint8_t>(v, u) ? 1 : 0;
}

}  // namespace gestalt::cv_adapter
