#pragma once
/// \file camera.hpp
/// A depth camera's calibration as image-pair recordings (TUM, OCID, RealSense) need it: pinhole
/// intrinsics, the image size they hold for, and the depth scale of the 16-bit depth images
/// (depth[m] = value / depth_scale). Read from a small JSON file, either gestalt's flat form
///   {"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480, "depth_scale": 5000}
/// or Open3D's PinholeCameraIntrinsic form
///   {"width": 640, "height": 480, "intrinsic_matrix": [fx, 0, 0, 0, fy, 0, cx, cy, 1]}
/// (column-major 3x3, as Open3D writes it) with "depth_scale" beside it. Other keys are ignored, so
/// a file with more in it (a distortion model, a serial number) reads as long as these are there.
#include <cmath>
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/intrinsics.hpp"
#include "gestalt/core/text.hpp"

namespace gestalt {

/// Intrinsics, image size and depth scale of one camera.
struct CameraInfo {
  Intrinsics intrinsics;  ///< fx, fy, cx, cy
  int width = 0;  ///< pixels; 0 when not stated (then any image size is accepted)
  int height = 0;          ///< pixels; 0 when not stated
  double depth_scale = 0;  ///< depth image units per metre (TUM 5000, millimetres 1000); 0 when not stated

  /// Throws InvalidArgument unless the intrinsics are valid, the size is non-negative and the depth
  /// scale is positive and finite.
  void validate() const {
    intrinsics.validate();
    detail::require(width >= 0 && height >= 0, "CameraInfo: width and height must be >= 0");
    detail::require(std::isfinite(depth_scale) && depth_scale > 0, "CameraInfo: depth_scale must be > 0 (depth units per metre)");
  }
};

namespace detail {

/// A JSON value of the forms a camera file uses: a number, a string, a flat array of numbers, or
/// anything else (true, false, null), which is kept only as "present".
struct CameraJsonValue {
  enum class Kind { number, string, numbers, other } kind = Kind::other;
  double number = 0;
  std::vector<double> numbers;
};

/// Strict reader of one top-level JSON object; nested objects and arrays of non-numbers are
/// refused with the byte offset, which is all a camera file needs and all a hostile file gets.
class CameraJsonReader {
public:
  CameraJsonReader(const std::string& text, std::string file) : s_(text), file_(std::move(file)) {}

  std::map<std::string, CameraJsonValue> read_object() {
    std::map<std::string, CameraJsonValue> out;
    skip_ws();
    expect('{');
    skip_ws();
    if (peek() == '}') {
      ++i_;
    } else {
      for (;;) {
        skip_ws();
        std::string key = read_string();
        skip_ws();
        expect(':');
        skip_ws();
        if (out.count(key)) fail("key \"" + key + "\" appears twice");
        out[key] = read_value(key);
        skip_ws();
        if (peek() == ',') {
          ++i_;
          continue;
        }
        expect('}');
        break;
      }
    }
    skip_ws();
    if (i_ != s_.size()) fail("text after the closing brace");
    return out;
  }

private:
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  [[noreturn]] void fail(const std::string& what) const { throw IoError(file_, "camera JSON: " + what + " (at byte " + std::to_string(i_) + ")"); }
  void skip_ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  void expect(char c) {
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++i_;
  }
  std::string read_string() {
    expect('"');
    std::string r;
    while (i_ < s_.size() && s_[i_] != '"') {
      if (s_[i_] == '\\') {
        if (++i_ >= s_.size()) break;
        if (s_[i_] == 'u') fail("\\u escapes are not supported in a camera file");
      }
      r += s_[i_++];
    }
    expect('"');
    return r;
  }
  double read_number() {
    const std::size_t b = i_;
    while (i_ < s_.size() &&
           (std::isdigit(static_cast<unsigned char>(s_[i_])) || s_[i_] == '-' || s_[i_] == '+' || s_[i_] == '.' || s_[i_] == 'e' || s_[i_] == 'E'))
      ++i_;
    double v = 0;
    if (b == i_ || !parse_f64(s_.substr(b, i_ - b), v) || !std::isfinite(v)) {
      i_ = b;
      fail("not a finite number");
    }
    return v;
  }
  CameraJsonValue read_value(const std::string& key) {
    CameraJsonValue v;
    const char c = peek();
    if (c == '"') {
      v.kind = CameraJsonValue::Kind::string;
      read_string();
    } else if (c == '[') {
      ++i_;
      v.kind = CameraJsonValue::Kind::numbers;
      skip_ws();
      if (peek() == ']') {
        ++i_;
        return v;
      }
      for (;;) {
        skip_ws();
        if (v.numbers.size() >= 64) fail("array \"" + key + "\" is longer than a camera file needs");
        v.numbers.push_back(read_number());
        skip_ws();
        if (peek() == ',') {
          ++i_;
          continue;
        }
        expect(']');
        break;
      }
    } else if (c == '{') {
      fail("nested object under \"" + key + "\" (a camera file is one flat object)");
    } else if (s_.compare(i_, 4, "true") == 0 || s_.compare(i_, 4, "null") == 0) {
      i_ += 4;
    } else if (s_.compare(i_, 5, "false") == 0) {
      i_ += 5;
    } else {
      v.kind = CameraJsonValue::Kind::number;
      v.number = read_number();
    }
    return v;
  }

  const std::string& s_;
  std::string file_;
  std::size_t i_ = 0;
};

}  // namespace detail

/// Parses a camera file's text (see the file comment); `file` names it in errors. The intrinsics
/// must be there (all of fx, fy, cx, cy, or intrinsic_matrix); the size and the depth scale may be
/// left out (0 = not stated), so a caller can take them from elsewhere. Every value is checked.
/// Throws IoError naming the file and the field.
inline CameraInfo parse_camera_json(const std::string& text, const std::string& file = "camera JSON") {
  const auto obj = detail::CameraJsonReader(text, file).read_object();
  CameraInfo c;
  auto number = [&](const char* key, double& out) {
    const auto it = obj.find(key);
    if (it == obj.end()) return false;
    if (it->second.kind != detail::CameraJsonValue::Kind::number) throw IoError(file, std::string("\"") + key + "\" must be a number");
    out = it->second.number;
    return true;
  };
  auto size = [&](const char* key, int& out) {
    double v = 0;
    if (!number(key, v)) return;
    if (!(v >= 1 && v <= 65535 && v == std::floor(v)))
      throw IoError(file, std::string("\"") + key + "\" must be a whole number of pixels in 1..65535");
    out = int(v);
  };
  size("width", c.width);
  size("height", c.height);
  const auto m = obj.find("intrinsic_matrix");
  if (m != obj.end()) {
    const auto& a = m->second.numbers;
    if (m->second.kind != detail::CameraJsonValue::Kind::numbers || a.size() != 9)
      throw IoError(file, "\"intrinsic_matrix\" must be 9 numbers (Open3D's column-major 3x3)");
    // Column-major: a[0] = K(0,0) = fx, a[4] = K(1,1) = fy, a[6] = K(0,2) = cx, a[7] = K(1,2) = cy.
    c.intrinsics = Intrinsics{a[0], a[4], a[6], a[7]};
  }
  int stated = 0;
  stated += number("fx", c.intrinsics.fx) ? 1 : 0;
  stated += number("fy", c.intrinsics.fy) ? 1 : 0;
  stated += number("cx", c.intrinsics.cx) ? 1 : 0;
  stated += number("cy", c.intrinsics.cy) ? 1 : 0;
  if (stated != 4 && m == obj.end())
    throw IoError(file, "the intrinsics are missing: give all of \"fx\", \"fy\", \"cx\", \"cy\" (or Open3D's \"intrinsic_matrix\")");
  if (number("depth_scale", c.depth_scale) && !(c.depth_scale > 0))
    throw IoError(file, "\"depth_scale\" must be > 0 (depth units per metre: TUM 5000, millimetres 1000)");
  try {
    c.intrinsics.validate();
  } catch (const InvalidArgument& e) {
    throw IoError(file, e.what());
  }
  return c;
}

/// Reads a camera file (at most 1 MiB). Throws IoError naming the file.
inline CameraInfo read_camera_json(const std::string& path) { return parse_camera_json(detail::read_text_file(path, std::size_t(1) << 20), path); }

}  // namespace gestalt
