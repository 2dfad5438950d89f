// libFuzzer target: the camera JSON parser must never crash, hang or trip a sanitizer; it either
// returns a camera whose intrinsics are valid or throws gestalt::Error.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "gestalt/io/camera.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const gestalt::CameraInfo c = gestalt::parse_camera_json(text, "fuzz");
    c.intrinsics.validate();  // what the parser returned must be valid; otherwise this throws and aborts below
  } catch (const gestalt::InvalidArgument&) {
    std::abort();
  } catch (const gestalt::Error&) {}
  return 0;
}
