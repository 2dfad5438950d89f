// gestalt eval on a folder of scenes (how the results scripts call it) for every stage that takes
// --data, and on a file that is neither a .pcd nor an image pair.
#include <filesystem>
#include <string>

#include <unistd.h>

#include "test_util.hpp"

using gestalt::test::run_cli;
using gestalt::test::slurp;

TEST_CASE("cli: eval reads a folder of .pcd scenes at each stage", "[cli][eval]") {
  const auto dir = std::filesystem::temp_directory_path() / ("gestalt_cli_eval_folder_" + std::to_string(::getpid()));
  const auto scenes = dir / "scenes";
  std::filesystem::create_directories(scenes);
  for (const char* seed : {"3", "4"}) REQUIRE(run_cli(std::string("synth --seed ") + seed + " --out \"" + scenes.string() + "\"", dir).rc == 0);
  for (const char* stage : {"objects", "presegment", "surfaces"}) {
    INFO(stage);
    const auto json = dir / (std::string(stage) + ".json");
    const gestalt::test::CliRun r =
        run_cli("eval --stage " + std::string(stage) + " --data \"" + scenes.string() + "\" --json \"" + json.string() + "\"", dir);
    INFO(r.err);
    CHECK(r.rc == 0);
    const std::string j = slurp(json);
    CHECK(j.find("synth_3") != std::string::npos);
    CHECK(j.find("synth_4") != std::string::npos);
  }
  const gestalt::test::CliRun s = run_cli("eval --stage shapes --steps 200 --data \"" + scenes.string() + "\"", dir);
  INFO(s.err);
  CHECK(s.rc == 0);
  std::filesystem::remove_all(dir);
}
