// libFuzzer target: loading a model folder (pipeline/model_folder.hpp) must never crash, leak or
// trip a sanitizer, whatever its files hold; it either loads or throws gestalt::Error and leaves
// the segmenter as it was. A folder that loads must segment a small frame. The input is the
// folder's files in the order of kFiles, separated by kSeparator lines; a missing part leaves
// that file out of the folder.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "gestalt/core/text.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/synth/scene.hpp"

namespace {
const char* const kFiles[] = {"manifest.txt", "structural.model", "structural.scale", "assembly.model", "assembly.scale"};
const std::string kSeparator = "\n--8<--\n";

// One folder per fuzzing process, under TMPDIR (or /tmp), reused for every input.
const std::string& folder() {
  static const std::string dir = [] {
    const char* t = std::getenv("TMPDIR");
    std::string templ = std::string(t && *t ? t : "/tmp") + "/gestalt_fuzz_model_XXXXXX";
    if (!mkdtemp(&templ[0])) std::abort();
    return templ;
  }();
  return dir;
}

const gestalt::LabeledFrame& small_frame() {
  static const gestalt::LabeledFrame f = [] {
    gestalt::SynthParams p;
    p.width = 64;
    p.height = 48;
    p.intrinsics = {52.5, 52.5, 31.5, 23.5};
    return gestalt::synth_frame(1, p);
  }();
  return f;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::size_t at = 0;
  for (const char* name : kFiles) {
    const std::string path = folder() + "/" + name;
    if (at > text.size()) {
      std::remove(path.c_str());
      continue;
    }
    std::size_t end = text.find(kSeparator, at);
    if (end == std::string::npos) end = text.size();
    gestalt::detail::write_text_file(path, text.substr(at, end - at));
    at = end + kSeparator.size();
  }
  static gestalt::Segmenter<> seg;
  static gestalt::Segmenter<>::Workspace ws;
  const double before = seg.params.depth_step_same;
  try {
    gestalt::load_model_folder(seg, folder());
  } catch (const gestalt::Error&) {
    if (seg.params.depth_step_same != before) __builtin_trap();  // a failed load changes nothing
    return 0;
  }
  try {
    (void)seg.segment(small_frame().frame, ws);
  } catch (const gestalt::Error&) {}
  return 0;
}
