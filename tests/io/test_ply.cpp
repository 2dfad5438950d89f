// The labelled-points PLY: the header announces what the body holds, each valid point comes back
// with its coordinates, its object's colour (its own where it has no object) and its label.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "gestalt/io/ply.hpp"
#include "gestalt/synth/scene.hpp"

using namespace gestalt;

TEST_CASE("ply: labelled points read back as written", "[io][ply]") {
  const LabeledFrame lf = synth_frame(2);
  const auto path = (std::filesystem::temp_directory_path() / "gestalt_test_labels.ply").string();
  write_labeled_ply(path, lf.frame, lf.labels);
  std::ifstream in(path, std::ios::binary);
  std::string line, header;
  std::size_t n = 0;
  while (std::getline(in, line) && line != "end_header") {
    header += line + "\n";
    if (line.rfind("element vertex ", 0) == 0) n = std::stoul(line.substr(15));
  }
  REQUIRE(line == "end_header");
  CHECK(header.rfind("ply\nformat binary_little_endian 1.0\n", 0) == 0);
  CHECK(header.find("property int label\n") != std::string::npos);
  REQUIRE(n == lf.frame.valid_count());
  std::size_t k = 0, labelled = 0;
  char rec[19];
  for (int v = 0; v < lf.frame.height(); ++v)
    for (int u = 0; u < lf.frame.width(); ++u) {
      if (!lf.frame.valid(u, v)) continue;
      REQUIRE(in.read(rec, sizeof rec));
      float xyz[3];
      std::uint32_t l = 0;
      std::memcpy(xyz, rec, 12);
      std::memcpy(&l, rec + 15, 4);
      CHECK(xyz[0] == lf.frame.point(u, v).x());
      CHECK(xyz[2] == lf.frame.point(u, v).z());
      CHECK(l == lf.labels(u, v));
      const Rgb8 c = l ? label_color(l) : lf.frame.color(u, v);
      CHECK(std::uint8_t(rec[12]) == c.r);
      CHECK(std::uint8_t(rec[14]) == c.b);
      labelled += l != 0;
      ++k;
    }
  CHECK(k == n);
  CHECK(labelled > 0);
  CHECK(in.peek() == std::char_traits<char>::eof());
  CHECK_THROWS_AS(write_labeled_ply(path, lf.frame, LabelImage(3, 3)), InvalidArgument);
  CHECK_THROWS_AS(write_labeled_ply("/nonexistent/dir/x.ply", lf.frame, lf.labels), IoError);
}
