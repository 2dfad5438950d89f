// libFuzzer target: decoding an RGB-D image pair (opencv/frame.hpp's decode_rgbd_png, what
// read_rgbd_png and `gestalt segment COLOR.png --depth DEPTH.png` run) must never crash, trip a
// sanitizer or allocate for a size a header only claims; it either gives a frame or throws
// gestalt::Error. The input is a 4-byte little-endian length of the colour image (0: none), the
// colour image's bytes, then the depth image's. OpenCV's decoders are not instrumented: the
// fuzzer covers our header checks and conversion, and the allocation limit covers OpenCV.
#include <cstddef>
#include <cstdint>

#include "gestalt/opencv/frame.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  cv::setNumThreads(0);  // one thread: the fuzzer's memory and time limits see all of the work
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 4) return 0;
  std::size_t n = std::size_t(data[0]) | std::size_t(data[1]) << 8 | std::size_t(data[2]) << 16 | std::size_t(data[3]) << 24;
  if (n > size - 4) n = size - 4;
  try {
    const gestalt::RgbdFrame f =
        gestalt::cv_adapter::decode_rgbd_png(data + 4, n, data + 4 + n, size - 4 - n, 1000.0, gestalt::Intrinsics{52.5, 52.5, 31.5, 23.5});
    (void)f.valid_count();
  } catch (const gestalt::Error&) {}
  return 0;
}
