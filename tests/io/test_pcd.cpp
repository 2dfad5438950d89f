#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "gestalt/io/pcd.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
std::vector<std::uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

PcdCloud small_cloud() {
  PcdCloud c;
  c.add_field("x", 4, 'F');
  c.add_field("y", 4, 'F');
  c.add_field("z", 4, 'F');
  c.add_field("rgb", 4, 'F');
  c.add_field("label", 4, 'U');
  c.add_field("normal", 4, 'F', 3);
  c.add_field("curvature", 8, 'F');
  c.add_field("i8", 1, 'I');
  c.add_field("u16", 2, 'U');
  c.resize(5, 3);
  for (std::size_t i = 0; i < c.points(); ++i) {
    const float x = float(i) * 0.1f - 0.3f, y = 1.0f / float(i + 3), z = i == 4 ? std::nanf("") : 0.5f + float(i);
    std::memcpy(c.element(i, c.fields[0]), &x, 4);
    std::memcpy(c.element(i, c.fields[1]), &y, 4);
    std::memcpy(c.element(i, c.fields[2]), &z, 4);
    const std::uint32_t rgb = 0x00102030u + std::uint32_t(i) * 0x010101u;  // a denormal as float
    std::memcpy(c.element(i, c.fields[3]), &rgb, 4);
    const std::uint32_t lab = std::uint32_t(i * 10);
    std::memcpy(c.element(i, c.fields[4]), &lab, 4);
    for (int k = 0; k < 3; ++k) {
      const float n = float(k) - 0.333333f * float(i);
      std::memcpy(c.element(i, c.fields[5], k), &n, 4);
    }
    const double cu = 1e-7 * double(i) + 1.0 / 3.0;
    std::memcpy(c.element(i, c.fields[6]), &cu, 8);
    const std::int8_t s8 = std::int8_t(-int(i) * 9);
    std::memcpy(c.element(i, c.fields[7]), &s8, 1);
    const std::uint16_t u16 = std::uint16_t(65535 - i);
    std::memcpy(c.element(i, c.fields[8]), &u16, 2);
  }
  return c;
}

PcdCloud reparse(const PcdCloud& c, PcdEncoding e) {
  const auto b = serialize_pcd(c, e);
  return parse_pcd(b.data(), b.size(), "roundtrip");
}

void expect_error(const std::string& text, const std::string& fragment) {
  const auto b = bytes_of(text);
  try {
    parse_pcd(b.data(), b.size(), "bad.pcd");
    FAIL("no IoError for a file that should contain: " << fragment);
  } catch (const IoError& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find("bad.pcd") != std::string::npos);
    CHECK(std::string(e.what()).find(fragment) != std::string::npos);
  }
}

const char* kHeader =
    "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\n";
}  // namespace

TEST_CASE("pcd: write -> read round trips are bit-exact in all encodings", "[io][pcd]") {
  const PcdCloud c = small_cloud();
  for (auto e : {PcdEncoding::ascii, PcdEncoding::binary, PcdEncoding::binary_compressed}) {
    INFO(to_string(e));
    const PcdCloud r = reparse(c, e);
    REQUIRE(r.fields.size() == c.fields.size());
    REQUIRE(r.point_size == c.point_size);
    CHECK(r.width == 5);
    CHECK(r.height == 3);
    CHECK(r.encoding == e);
    CHECK(r.data == c.data);
  }
}

TEST_CASE("pcd: field accessors convert every type", "[io][pcd]") {
  const PcdCloud c = small_cloud();
  CHECK(c.value(2, *c.find("label")) == 20.0);
  CHECK(c.value(3, *c.find("i8")) == -27.0);
  CHECK(c.value(1, *c.find("u16")) == 65534.0);
  CHECK(c.value(1, *c.find("normal"), 2) == Approx(2.0 - 0.333333).epsilon(1e-6));
  CHECK(c.bits32(1, *c.find("rgb")) == 0x00112131u);
}

TEST_CASE("pcd: frame -> cloud -> frame keeps points, colours and labels", "[io][pcd]") {
  SynthParams p;
  p.width = 64;
  p.height = 48;
  p.intrinsics = {52.5, 52.5, 31.5, 23.5};
  const LabeledFrame lf = synth_frame(7, p);
  const PcdCloud c = to_pcd_cloud(lf.frame, &lf.labels);
  const PcdCloud r = reparse(c, PcdEncoding::binary_compressed);
  const LabeledFrame back = to_labeled_frame(r);
  REQUIRE(back.frame.width() == 64);
  CHECK(back.frame.valid_count() == lf.frame.valid_count());
  CHECK(back.labels.storage() == lf.labels.storage());
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) {
      CHECK(back.frame.color(u, v) == lf.frame.color(u, v));
      if (lf.frame.valid(u, v)) CHECK((back.frame.point(u, v) - lf.frame.point(u, v)).norm() == 0.0f);
    }
  CHECK(back.frame.intrinsics.fx == Approx(52.5).epsilon(1e-4));
}

TEST_CASE("pcd: malformed files give IoError naming the problem", "[io][pcd]") {
  const std::string h = kHeader;
  SECTION("no DATA line") { expect_error(h, "no DATA"); }
  SECTION("unknown encoding") { expect_error(h + "DATA lzma\n", "unsupported DATA encoding"); }
  SECTION("POINTS disagrees with WIDTH*HEIGHT") {
    std::string t = h;
    t.replace(t.find("POINTS 2"), 8, "POINTS 3");
    expect_error(t + "DATA ascii\n1 2 3\n4 5 6\n", "disagrees");
  }
  SECTION("unsupported TYPE") {
    std::string t = h;
    t.replace(t.find("TYPE F F F"), 10, "TYPE F Q F");
    expect_error(t + "DATA ascii\n", "unsupported TYPE/SIZE");
  }
  SECTION("unsupported SIZE") {
    std::string t = h;
    t.replace(t.find("SIZE 4 4 4"), 10, "SIZE 4 3 4");
    expect_error(t + "DATA ascii\n", "unsupported TYPE/SIZE");
  }
  SECTION("bad COUNT") {
    std::string t = h;
    t.replace(t.find("COUNT 1 1 1"), 11, "COUNT 1 0 1");
    expect_error(t + "DATA ascii\n", "COUNT");
  }
  SECTION("SIZE entry count disagrees with FIELDS") {
    std::string t = h;
    t.replace(t.find("SIZE 4 4 4"), 10, "SIZE 4 4");
    expect_error(t + "DATA ascii\n", "SIZE has 2 entries");
  }
  SECTION("malformed ascii number") { expect_error(h + "DATA ascii\n1 2 3\n4 x5 6\n", "malformed"); }
  SECTION("ascii point with a value missing") { expect_error(h + "DATA ascii\n1 2 3\n4 5          \n", "has 2 values"); }
  SECTION("truncated ascii") { expect_error(h + "DATA ascii\n1 2 3\n", "ascii"); }
  SECTION("out-of-range unsigned") {
    expect_error(
        "FIELDS l\nSIZE 1\nTYPE U\nCOUNT 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n256\n", "out-of-range");
  }
  SECTION("truncated binary") { expect_error(h + "DATA binary\n" + std::string(23, '\0'), "truncated binary"); }
  SECTION("absurd dimensions are refused before allocating") {
    std::string t = h;
    t.replace(t.find("WIDTH 2"), 7, "WIDTH 4000000000");
    t.replace(t.find("HEIGHT 1"), 8, "HEIGHT 4000000000");
    t.replace(t.find("POINTS 2"), 8, "POINTS 16000000000000000000");
    expect_error(t + "DATA binary\n", "absurd");
  }
  SECTION("compressed: sizes missing") { expect_error(h + "DATA binary_compressed\n" + std::string(5, '\0'), "8-byte size"); }
  SECTION("compressed: uncompressed size disagrees") {
    std::string t = h + "DATA binary_compressed\n";
    const std::uint32_t cs = 4, us = 99;
    t.append(reinterpret_cast<const char*>(&cs), 4).append(reinterpret_cast<const char*>(&us), 4).append("abcd");
    expect_error(t, "disagrees");
  }
  SECTION("compressed: compressed size beyond the file") {
    std::string t = h + "DATA binary_compressed\n";
    const std::uint32_t cs = 1000, us = 24;
    t.append(reinterpret_cast<const char*>(&cs), 4).append(reinterpret_cast<const char*>(&us), 4).append("abcd");
    expect_error(t, "truncated binary_compressed");
  }
  SECTION("compressed: LZF back reference overruns") {
    std::string t = h + "DATA binary_compressed\n";
    const std::uint32_t cs = 4, us = 24;
    // literal of 1 byte, then a back reference 200 bytes before the output start.
    const char stream[4] = {0, 'a', char(0x20), char(200)};
    t.append(reinterpret_cast<const char*>(&cs), 4).append(reinterpret_cast<const char*>(&us), 4).append(stream, 4);
    expect_error(t, "corrupt LZF");
  }
  SECTION("bad VIEWPOINT") {
    std::string t = h;
    t.replace(t.find("VIEWPOINT 0 0 0 1 0 0 0"), 23, "VIEWPOINT 0 0 0 1 0 0 zz");
    expect_error(t + "DATA ascii\n", "VIEWPOINT");
  }
  SECTION("unknown keyword") { expect_error("FOO 1\n" + h, "unknown header keyword"); }
}

TEST_CASE("pcd: a missing file names the file", "[io][pcd]") {
  CHECK_THROWS_WITH(read_pcd("/nonexistent/x.pcd"), Catch::Contains("/nonexistent/x.pcd") && Catch::Contains("cannot open"));
}

TEST_CASE("pcd: cloud without x y z cannot become a frame", "[io][pcd]") {
  const auto b = bytes_of("FIELDS a\nSIZE 4\nTYPE F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1\n");
  const PcdCloud c = parse_pcd(b.data(), b.size(), "a.pcd");
  CHECK_THROWS_AS(to_labeled_frame(c, {}, "a.pcd"), IoError);
}

TEST_CASE("pcd: reads every dataset file and the label histograms are right", "[io][pcd][dataset][slow]") {
  auto dir = test::data_dir();
  if (!dir) {
    WARN("skipped: ../shared/data not found");
    return;
  }
  // scenes.tsv lists every mOSD file with its valid point count.
  std::ifstream tsv(*dir + "/mOSD/scenes.tsv");
  REQUIRE(tsv);
  std::string line;
  std::getline(tsv, line);
  int files = 0;
  while (std::getline(tsv, line)) {
    std::istringstream is(line);
    std::string file, split, cat, organized;
    int w, h;
    std::size_t valid;
    is >> file >> split >> cat >> w >> h >> organized >> valid;
    const LabeledFrame lf = read_pcd_frame(*dir + "/mOSD/" + file);
    INFO(file);
    CHECK(lf.frame.width() == 640);
    CHECK(lf.frame.height() == 480);
    CHECK(lf.frame.valid_count() == valid);
    // Label 0 matches the invalid points exactly.
    std::size_t zero = 0;
    for (std::size_t i = 0; i < lf.labels.size(); ++i) zero += lf.labels[i] == 0 && lf.frame.valid(i);
    CHECK(zero == 0);
    CHECK(lf.frame.intrinsics.fx == Approx(525.0).epsilon(1e-4));
    ++files;
  }
  CHECK(files == 78);
  const PcdCloud c = read_pcd(*dir + "/mOSD/learn/learn1.pcd");
  std::map<std::uint32_t, std::size_t> hist;
  for (std::size_t i = 0; i < c.points(); ++i) ++hist[std::uint32_t(c.value(i, *c.find("label")))];
  CHECK(hist == std::map<std::uint32_t, std::size_t>{{0, 125792}, {1, 144488}, {20, 20409}, {30, 16511}});
  for (const char* f : {"frame_20121214T142255.814212.pcd", "milk_cartoon_all_small_clorox.pcd", "table_scene_mug_stereo_textured.pcd"}) {
    const LabeledFrame lf = read_pcd_frame(*dir + "/pcl-samples/" + f);
    CHECK(lf.frame.width() == 640);
    CHECK(lf.frame.valid_count() > 200000);
  }
}

TEST_CASE("pcd: real files round-trip bit-exactly in all three encodings", "[io][pcd][dataset]") {
  for (const char* rel : {"mOSD/learn/learn1.pcd", "mOSD/test/test56.pcd", "pcl-samples/table_scene_mug_stereo_textured.pcd"}) {
    auto path = test::data_file(rel);
    if (!path) return;
    const PcdCloud c = read_pcd(*path);
    for (auto e : {PcdEncoding::ascii, PcdEncoding::binary, PcdEncoding::binary_compressed}) {
      INFO(rel << " " << to_string(e));
      const PcdCloud r = reparse(c, e);
      CHECK(r.data == c.data);
    }
  }
}
