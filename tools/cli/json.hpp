#pragma once
// Minimal JSON writer for the CLI's reports (objects, arrays, numbers, strings).
#include <cmath>
#include <cstdio>
#include <string>

namespace gestalt::cli {

class Json {
public:
  Json& begin_object() { sep(); out_ += '{'; first_ = true; return *this; }
  Json& end_object() { out_ += '}'; first_ = false; return *this; }
  Json& begin_array() { sep(); out_ += '['; first_ = true; return *this; }
  Json& end_array() { out_ += ']'; first_ = false; return *this; }
  Json& key(const std::string& k) { sep(); str(k); out_ += ':'; first_ = true; return *this; }
  Json& value(double v) {
    sep();
    if (!std::isfinite(v)) { out_ += "null"; return *this; }
    char b[32];
    std::snprintf(b, sizeof b, "%.6g", v);
    out_ += b;
    return *this;
  }
  Json& value(const std::string& s) { sep(); str(s); return *this; }
  Json& value(const char* s) { return value(std::string(s)); }
  Json& value(bool b) { sep(); out_ += b ? "true" : "false"; return *this; }
  template <class T>
  Json& field(const std::string& k, const T& v) { key(k); return value(v); }
  const std::string& str() const { return out_; }

private:
  void sep() {
    if (!first_) out_ += ',';
    first_ = false;
  }
  void str(const std::string& s) {
    out_ += '"';
    for (char c : s) {
      if (c == '"' || c == '\\') { out_ += '\\'; out_ += c; }
      else if (static_cast<unsigned char>(c) < 0x20) { char b[8]; std::snprintf(b, sizeof b, "\\u%04x", c); out_ += b; }
      else out_ += c;
    }
    out_ += '"';
  }
  std::string out_;
  bool first_ = true;
};

}  // namespace gestalt::cli
