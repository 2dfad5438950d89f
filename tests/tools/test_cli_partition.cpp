// The CLI's partition options: bad values are usage errors (exit code 2) naming the option, and
// the chosen partition is what the report says it used.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include "test_util.hpp"

using gestalt::test::run_cli;
using gestalt::test::slurp;

TEST_CASE("cli: partition options are checked and reported", "[cli][partition]") {
  const auto dir = std::filesystem::temp_directory_path() / ("gestalt_cli_partition_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  REQUIRE(run_cli("synth --seed 3 --out \"" + dir.string() + "\"", dir).rc == 0);
  const std::string scene = (dir / "synth_3.pcd").string();
  REQUIRE(std::filesystem::exists(scene));
  const std::string model = std::string(GESTALT_SOURCE_DIR) + "/models/structural";

  // A bad value is a usage error (exit code 2) whose message names the option.
  auto usage_error = [&](const std::string& opts, const std::string& option) {
    const gestalt::test::CliRun r = run_cli("eval --data \"" + scene + "\" --model \"" + model + "\" " + opts, dir);
    CHECK(r.rc == 2);
    CHECK(r.err.find(option) != std::string::npos);
  };
  usage_error("--partitioner bogus", "--partitioner");
  usage_error("--prior 1.5", "--prior");
  usage_error("--min-pixels -3", "--min-pixels");
  usage_error("--border-exponent 3", "--border-exponent");
  usage_error("--depth-step-p 1", "--depth-step-p");
  usage_error("--partitioner fh --size-measure furlongs", "--size-measure");

  const auto json = dir / "r.json";
  REQUIRE(run_cli("eval --data \"" + scene + "\" --model \"" + model + "\" --json \"" + json.string() + "\"", dir).rc == 0);
  std::string j = slurp(json);
  CHECK(j.find("\"partitioner\":\"greedy\"") != std::string::npos);
  CHECK(j.find("p0 = 0.85") != std::string::npos);
  CHECK(j.find("\"border_exponent\":0") != std::string::npos);
  // The committed model records the depth-step P its trainer estimated; --depth-step-p overrides it.
  std::string step;  // as the manifest writes it
  {
    std::ifstream in(model + "/manifest.txt");
    for (std::string key; in >> key;)
      if (key == "depth_step_same") in >> step;
  }
  REQUIRE(!step.empty());
  CHECK(j.find("\"depth_step_same\":" + step) != std::string::npos);
  char shown[64];
  std::snprintf(shown, sizeof shown, "depth steps P = %.3g", std::stod(step));  // as the report describes the partition
  CHECK(j.find(shown) != std::string::npos);
  REQUIRE(run_cli("eval --data \"" + scene + "\" --model \"" + model + "\" --depth-step-p 0 --json \"" + json.string() + "\"", dir).rc == 0);
  CHECK(slurp(json).find("\"depth_step_same\":0,") != std::string::npos);
  CHECK(slurp(json).find("depth steps") == std::string::npos);
  // A model folder whose manifest has a line the loader does not know is rejected, naming it.
  const auto bad_model = dir / "model";
  std::filesystem::create_directories(bad_model);
  for (const char* f : {"structural.model", "structural.scale"}) std::filesystem::copy_file(model + "/" + f, bad_model / f);
  {
    std::ofstream m(bad_model / "manifest.txt");
    m << slurp(model + "/manifest.txt") << "depth_step_same 7\n";
  }
  const gestalt::test::CliRun bad = run_cli("eval --data \"" + scene + "\" --model \"" + bad_model.string() + "\"", dir);
  CHECK(bad.rc != 0);
  CHECK(bad.err.find("depth_step_same 7") != std::string::npos);
  REQUIRE(run_cli("eval --data \"" + scene + "\" --model \"" + model + "\" --border-exponent 0.5 --json \"" + json.string() + "\"", dir).rc == 0);
  CHECK(slurp(json).find("(3D border px)^0.5") != std::string::npos);
  REQUIRE(run_cli("eval --data \"" + scene + "\" --model \"" + model + "\" --partitioner fh --partition-k 0.5 --size-measure patches --json \"" +
                      json.string() + "\"",
                  dir).rc == 0);
  j = slurp(json);
  CHECK(j.find("\"partitioner\":\"fh\"") != std::string::npos);
  CHECK(j.find("k = 0.5 over patches") != std::string::npos);
  std::filesystem::remove_all(dir);
}
