// libFuzzer target: the libsvm model parser and the svm-scale range parser must never crash,
// leak or trip a sanitizer; they either succeed or throw gestalt::Error.
#include <cstddef>
#include <cstdint>
#include <string>

#include "gestalt/learn/svm_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const gestalt::SvmModel m = gestalt::parse_svm_model(text, "fuzz");
    if (m.has_probability && m.dim > 0 && m.dim < 64) {
      std::vector<double> x(m.dim, 0.5);
      (void)m.probability(x.data(), x.size());
    }
  } catch (const gestalt::Error&) {
  }
  try {
    (void)gestalt::parse_scaler(text, "fuzz");
  } catch (const gestalt::Error&) {
  }
  return 0;
}
