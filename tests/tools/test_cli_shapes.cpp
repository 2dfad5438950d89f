// The CLI's shapes command: the support plane estimated from depth gives the upright-rim test and
// the support region, each of which its flag switches off; the JSON says which were used.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

#include "test_util.hpp"

namespace {
int run(const std::string& args) {
  const std::string cmd = std::string("\"") + GESTALT_CLI + "\" " + args + " >/dev/null 2>&1";
  return std::system(cmd.c_str());
}
std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto k = s.find(what); k != std::string::npos; k = s.find(what, k + 1)) ++n;
  return n;
}
}  // namespace
using gestalt::test::slurp;

TEST_CASE("cli: shapes uses the support plane for the upright-rim test and the support region", "[cli][grouping2d]") {
  const auto dir = std::filesystem::temp_directory_path() / ("gestalt_cli_shapes_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto shapes = [&](const std::string& opts) {
    REQUIRE(run("shapes --steps 30000 " + opts + " --out \"" + dir.string() + "\"") == 0);
    return slurp(dir / "synth_1_shapes.json");
  };
  const std::string on = shapes("");
  CHECK(on.find("\"support_plane_found\":true") != std::string::npos);
  CHECK(on.find("\"upright\":true") != std::string::npos);
  CHECK(on.find("\"support_region\":true") != std::string::npos);
  const std::string off = shapes("--no-support-region --no-upright");
  CHECK(off.find("\"upright\":false") != std::string::npos);
  CHECK(off.find("\"support_region\":false") != std::string::npos);
  CHECK(count(off, "\"class\":") >= 1);
  // Lifted shapes say how high above the plane they stand (0 on it).
  CHECK(count(on, "\"lifted\":") >= 1);
  CHECK(count(on, "\"support_height_m\":") == count(on, "\"lifted\":"));
  // With depth, the straight outlines it shows are grouped too: more lines than the colour edges give.
  CHECK(on.find("\"depth_lines\":true") != std::string::npos);
  const std::string colour_only = shapes("--no-depth-lines");
  CHECK(colour_only.find("\"depth_lines\":false") != std::string::npos);
  auto lines = [](const std::string& j) {
    const auto k = j.find("\"lines\":");
    REQUIRE(k != std::string::npos);
    return std::stod(j.substr(k + 8));
  };
  CHECK(lines(on) > lines(colour_only));
  // Rim cylinders take their height from depth unless told not to.
  CHECK(on.find("\"rim_depth\":true") != std::string::npos);
  CHECK(shapes("--no-rim-depth").find("\"rim_depth\":false") != std::string::npos);
  CHECK(off.find("\"rim_depth\":false") != std::string::npos);  // needs the upright rim
  std::filesystem::remove_all(dir);
}

TEST_CASE("cli: eval --stage shapes reports the candidates' reach, at least the detection", "[cli][grouping2d]") {
  const auto dir = std::filesystem::temp_directory_path() / ("gestalt_cli_shapes_eval_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto json = dir / "e.json";
  REQUIRE(run("eval --stage shapes --synth 3 --budget-ms 100,400 --json \"" + json.string() + "\"") == 0);
  const std::string j = slurp(json);
  // The first occurrences are the top level's (the last budget's) figures.
  auto number = [&](const std::string& key) {
    const auto k = j.find("\"" + key + "\":");
    REQUIRE(k != std::string::npos);
    return std::stod(j.substr(k + key.size() + 3));
  };
  const double reach = number("candidate_detection_rate"), det = number("detection_rate");
  CHECK(reach > 0);
  CHECK(reach <= 1);
  CHECK(reach >= det);  // reported shapes are candidates
  CHECK(j.find("\"candidate_detection_rate_per_category\":{\"synthetic\":") != std::string::npos);
  // Depth support is on by default; what it raised is among what was lifted.
  CHECK(j.find("\"depth_support\":true") != std::string::npos);
  CHECK(number("raised") >= 0);
  CHECK(number("raised") <= number("lifted"));
  REQUIRE(run("eval --stage shapes --synth 3 --budget-ms 100,400 --no-depth-support --json \"" + json.string() + "\"") == 0);
  const std::string j2 = slurp(json);
  CHECK(j2.find("\"depth_support\":false") != std::string::npos);
  CHECK(j.find("\"depth_height\":true") != std::string::npos);  // cuboids get the height depth shows
  CHECK(j2.find("\"depth_height\":false") != std::string::npos);
  REQUIRE(run("eval --stage shapes --synth 1 --budget-ms 100 --no-depth-height --json \"" + json.string() + "\"") == 0);
  CHECK(slurp(json).find("\"depth_height\":false") != std::string::npos);
  CHECK(j2.find("\"raised\":0,") != std::string::npos);
  // The depth check's settings are reported; a cuboid's inside must be connected unless told not to.
  CHECK(j.find("\"connected_share\":0.8") != std::string::npos);
  REQUIRE(run("eval --stage shapes --synth 1 --budget-ms 100 --connected-share 0 --json \"" + json.string() + "\"") == 0);
  CHECK(slurp(json).find("\"connected_share\":0,") != std::string::npos);
  CHECK(run("eval --stage shapes --synth 1 --budget-ms 100 --connected-share 1.5 --json \"" + json.string() + "\"") != 0);
  // Shapes rank weighed by their depth contrast unless told not to.
  CHECK(j.find("\"contrast_weight\":1") != std::string::npos);
  REQUIRE(run("eval --stage shapes --synth 1 --budget-ms 100 --contrast-weight 0 --json \"" + json.string() + "\"") == 0);
  CHECK(slurp(json).find("\"contrast_weight\":0") != std::string::npos);
  CHECK(run("eval --stage shapes --synth 1 --budget-ms 100 --contrast-weight -1 --json \"" + json.string() + "\"") != 0);
  // Depth lines are on by default and reported.
  CHECK(j.find("\"depth_lines\":true") != std::string::npos);
  REQUIRE(run("eval --stage shapes --synth 1 --budget-ms 100 --no-depth-lines --json \"" + json.string() + "\"") == 0);
  CHECK(slurp(json).find("\"depth_lines\":false") != std::string::npos);
  CHECK(j.find("\"rim_depth\":true") != std::string::npos);
  REQUIRE(run("eval --stage shapes --synth 1 --budget-ms 100 --no-rim-depth --json \"" + json.string() + "\"") == 0);
  CHECK(slurp(json).find("\"rim_depth\":false") != std::string::npos);
  std::filesystem::remove_all(dir);
}
