// libFuzzer target: the PCD parser and the cloud -> frame conversion must never crash, leak or
// trip a sanitizer on any input; they either succeed or throw gestalt::Error.
#include <cstddef>
#include <cstdint>

#include "gestalt/io/pcd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const gestalt::PcdCloud c = gestalt::parse_pcd(data, size, "fuzz");
    if (c.points() <= 4096) {
      const auto frame = gestalt::to_labeled_frame(c, {}, "fuzz");
      (void)frame.frame.valid_count();
      const auto again = gestalt::serialize_pcd(c, gestalt::PcdEncoding::binary_compressed);
      (void)again;
    }
  } catch (const gestalt::Error&) {
  }
  return 0;
}
