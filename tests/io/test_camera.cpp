// Camera files: gestalt's flat form and Open3D's intrinsic_matrix form read to the same camera;
// every malformed file is refused with an IoError naming the file and what was wrong.
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include "gestalt/io/camera.hpp"

using namespace gestalt;

TEST_CASE("camera json: the flat form and Open3D's form give the same camera", "[io][camera]") {
  const CameraInfo a = parse_camera_json(R"({"fx": 613.5, "fy": 612.25, "cx": 321, "cy": 238.75, "width": 640, "height": 480,
                                            "depth_scale": 1000, "serial": "f0012", "distortion": [0, 0, 0, 0, 0], "rectified": true})");
  CHECK(a.intrinsics.fx == 613.5);
  CHECK(a.intrinsics.fy == 612.25);
  CHECK(a.intrinsics.cx == 321);
  CHECK(a.intrinsics.cy == 238.75);
  CHECK(a.width == 640);
  CHECK(a.height == 480);
  CHECK(a.depth_scale == 1000);
  // Open3D writes K column-major: fx, 0, 0, 0, fy, 0, cx, cy, 1.
  const CameraInfo b = parse_camera_json(
      R"({"width": 640, "height": 480, "intrinsic_matrix": [613.5, 0.0, 0.0, 0.0, 612.25, 0.0, 321.0, 238.75, 1.0], "depth_scale": 1e3})");
  CHECK(b.intrinsics.fx == a.intrinsics.fx);
  CHECK(b.intrinsics.fy == a.intrinsics.fy);
  CHECK(b.intrinsics.cx == a.intrinsics.cx);
  CHECK(b.intrinsics.cy == a.intrinsics.cy);
  CHECK(b.depth_scale == a.depth_scale);
  // Size and depth scale may be left to the caller.
  const CameraInfo c = parse_camera_json(R"({"fx":525,"fy":525,"cx":319.5,"cy":239.5})");
  CHECK(c.width == 0);
  CHECK(c.depth_scale == 0);
  CHECK_THROWS_AS(c.validate(), InvalidArgument);  // a usable camera needs its depth scale
  CHECK_NOTHROW(a.validate());
}

TEST_CASE("camera json: malformed files name what is wrong", "[io][camera]") {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"", "expected '{'"},
      {"[525]", "expected '{'"},
      {R"({"fx": 525, "fy": 525, "cx": 319.5})", "intrinsics are missing"},
      {R"({"fx": "525", "fy": 525, "cx": 319.5, "cy": 239.5})", "\"fx\" must be a number"},
      {R"({"fx": -525, "fy": 525, "cx": 319.5, "cy": 239.5})", "fx and fy must be > 0"},
      {R"({"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "depth_scale": 0})", "\"depth_scale\" must be > 0"},
      {R"({"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "width": 640.5})", "\"width\" must be a whole number"},
      {R"({"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "height": 0})", "\"height\" must be a whole number"},
      {R"({"intrinsic_matrix": [525, 0, 0, 0, 525, 0, 319.5]})", "must be 9 numbers"},
      {R"({"intrinsic_matrix": {"fx": 525}})", "nested object"},
      {R"({"fx": 525, "fx": 526, "fy": 525, "cx": 319.5, "cy": 239.5})", "appears twice"},
      {R"({"fx": 525 "fy": 525})", "expected '}'"},
      {R"({"fx": 1e999, "fy": 525, "cx": 319.5, "cy": 239.5})", "not a finite number"},
      {R"({"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5} trailing)", "text after the closing brace"},
      {R"({"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5)", "expected '}'"},
      {R"({"na\u00efve": 1})", "\\u escapes"},
  };
  for (const auto& [text, expect] : bad) {
    INFO(text);
    try {
      parse_camera_json(text, "cam.json");
      FAIL("accepted");
    } catch (const IoError& e) {
      const std::string what = e.what();
      CHECK(what.rfind("cam.json: ", 0) == 0);
      CHECK(what.find(expect) != std::string::npos);
    }
  }
  CHECK_THROWS_AS(read_camera_json("/nonexistent/cam.json"), IoError);
}
