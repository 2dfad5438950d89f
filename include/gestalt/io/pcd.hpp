#pragma once
/// \file pcd.hpp
/// PCD v0.5–0.7 reader and writer: DATA ascii, binary and binary_compressed (LZF), any field of
/// TYPE F (size 4, 8), U or I (size 1, 2, 4, 8) with any COUNT. Every byte is treated as hostile:
/// sizes are checked against the file before anything is allocated, and every problem throws
/// gestalt::IoError naming the file and what was wrong.
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/text.hpp"
#include "gestalt/io/detail/lzf.hpp"

namespace gestalt {

/// How a PCD stores its points.
enum class PcdEncoding {
  ascii,             ///< one text line per point
  binary,            ///< the points as raw bytes, array of structs
  binary_compressed  ///< LZF-compressed, structure of arrays
};

/// The encoding's name as the PCD header's DATA line writes it.
inline const char* to_string(PcdEncoding e) {
  switch (e) {
    case PcdEncoding::ascii: return "ascii";
    case PcdEncoding::binary: return "binary";
    default: return "binary_compressed";
  }
}

/// One PCD field: name, bytes per element (SIZE), TYPE ('F', 'U', 'I'), COUNT, and its byte
/// offset inside a point of the in-memory (array-of-structs) layout.
struct PcdField {
  std::string name;        ///< FIELDS entry, e.g. "x", "rgb", "label"
  int size = 4;            ///< SIZE: bytes per element (1, 2, 4 or 8)
  char type = 'F';         ///< TYPE: 'F' float, 'U' unsigned, 'I' signed
  int count = 1;           ///< COUNT: elements per point
  std::size_t offset = 0;  ///< byte offset inside a point of the in-memory layout
  /// Bytes the field takes in a point.
  std::size_t bytes() const { return std::size_t(size) * std::size_t(count); }
};

/// A PCD cloud held as its header plus point data in array-of-structs layout (point_size bytes per
/// point, fields at their offsets), whatever encoding it came from.
struct PcdCloud {
  std::string version = "0.7";                            ///< VERSION
  std::vector<PcdField> fields;                           ///< the fields, in point order
  std::uint32_t width = 0;                                ///< WIDTH: points per row (all points when unorganized)
  std::uint32_t height = 0;                               ///< HEIGHT: rows (1: unorganized)
  double viewpoint[7] = {0, 0, 0, 1, 0, 0, 0};            ///< VIEWPOINT: translation x y z, quaternion w x y z
  PcdEncoding encoding = PcdEncoding::binary_compressed;  ///< encoding it was read with
  std::size_t point_size = 0;                             ///< bytes per point, every field
  std::vector<std::uint8_t> data;                         ///< the points, point_size bytes each

  std::size_t points() const { return std::size_t(width) * std::size_t(height); }  ///< width × height
  bool organized() const { return height > 1; }                                    ///< an image of points (HEIGHT > 1)
  /// The field called name, or nullptr.
  const PcdField* find(const std::string& name) const {
    for (const auto& f : fields)
      if (f.name == name) return &f;
    return nullptr;
  }
  /// Appends a field at the end of each point (only on an empty cloud).
  void add_field(const std::string& name, int size, char type, int count = 1) {
    detail::require(data.empty(), "PcdCloud::add_field: add fields before resizing");
    PcdField f{name, size, type, count, point_size};
    fields.push_back(f);
    point_size += f.bytes();
  }
  /// Sets the size and zeroes every point (after the fields are added).
  void resize(std::uint32_t w, std::uint32_t h) {
    width = w;
    height = h;
    data.assign(points() * point_size, 0);
  }
  /// The bytes of element k of field f of point i (unchecked).
  const std::uint8_t* element(std::size_t i, const PcdField& f, int k = 0) const {
    return data.data() + i * point_size + f.offset + std::size_t(k) * std::size_t(f.size);
  }
  /// The bytes of element k of field f of point i, writable (unchecked).
  std::uint8_t* element(std::size_t i, const PcdField& f, int k = 0) {
    return data.data() + i * point_size + f.offset + std::size_t(k) * std::size_t(f.size);
  }
  /// Element k of field f of point i converted to double.
  double value(std::size_t i, const PcdField& f, int k = 0) const {
    const std::uint8_t* p = element(i, f, k);
    auto rd = [p](auto t) { std::memcpy(&t, p, sizeof t); return t; };
    switch (f.type) {
      case 'F': return f.size == 4 ? double(rd(float{})) : rd(double{});
      case 'U':
        switch (f.size) {
          case 1: return rd(std::uint8_t{});
          case 2: return rd(std::uint16_t{});
          case 4: return rd(std::uint32_t{});
          default: return double(rd(std::uint64_t{}));
        }
      default:
        switch (f.size) {
          case 1: return rd(std::int8_t{});
          case 2: return rd(std::int16_t{});
          case 4: return rd(std::int32_t{});
          default: return double(rd(std::int64_t{}));
        }
    }
  }
  /// The raw 32 bits of a 4-byte field (packed rgb / rgba whatever its TYPE).
  std::uint32_t bits32(std::size_t i, const PcdField& f) const {
    std::uint32_t v;
    std::memcpy(&v, element(i, f), 4);
    return v;
  }
};

namespace detail {

/// Limits that keep a hostile header from making us allocate absurd amounts.
constexpr std::uint64_t kPcdMaxPoints = std::uint64_t(1) << 28;
constexpr std::uint64_t kPcdMaxPointBytes = 1u << 16;

inline bool is_rgb_name(const std::string& n) { return n == "rgb" || n == "rgba"; }

/// Parses one ASCII token into element storage of field f.
inline bool parse_ascii_element(const std::string& tok, const PcdField& f, std::uint8_t* dst) {
  if (f.type == 'F') {
    if (f.size == 4) {
      float v;
      std::uint64_t bits;
      // Packed colour written as its integer bit pattern (PCL does this for rgb/rgba).
      if (is_rgb_name(f.name) && parse_u64(tok, bits) && bits <= 0xffffffffu) {
        const std::uint32_t b32 = std::uint32_t(bits);
        std::memcpy(dst, &b32, 4);
        return true;
      }
      if (!parse_f32(tok, v)) return false;
      std::memcpy(dst, &v, 4);
    } else {
      double v;
      if (!parse_f64(tok, v)) return false;
      std::memcpy(dst, &v, 8);
    }
    return true;
  }
  if (f.type == 'U') {
    std::uint64_t v;
    if (!parse_u64(tok, v)) return false;
    if (f.size < 8 && v >> (8 * f.size)) return false;
    // Little-endian hosts only (checked at compile time below).
    std::memcpy(dst, &v, std::size_t(f.size));
    return true;
  }
  std::int64_t v;
  if (!parse_i64(tok, v)) return false;
  if (f.size < 8) {
    const std::int64_t lim = std::int64_t(1) << (8 * f.size - 1);
    if (v < -lim || v >= lim) return false;
  }
  std::memcpy(dst, &v, std::size_t(f.size));
  return true;
}

inline std::string format_ascii_element(const PcdField& f, const std::uint8_t* src) {
  char buf[64];
  if (f.type == 'F') {
    if (f.size == 4) {
      if (is_rgb_name(f.name)) {
        std::uint32_t b;
        std::memcpy(&b, src, 4);
        std::snprintf(buf, sizeof buf, "%u", b);
        return buf;
      }
      float v;
      std::memcpy(&v, src, 4);
      if (std::isnan(v)) return std::signbit(v) ? "-nan" : "nan";
      std::snprintf(buf, sizeof buf, "%.9g", double(v));
    } else {
      double v;
      std::memcpy(&v, src, 8);
      if (std::isnan(v)) return std::signbit(v) ? "-nan" : "nan";
      std::snprintf(buf, sizeof buf, "%.17g", v);
    }
    return buf;
  }
  if (f.type == 'U') {
    std::uint64_t v = 0;
    std::memcpy(&v, src, std::size_t(f.size));
    std::snprintf(buf, sizeof buf, "%llu", static_cast<unsigned long long>(v));
    return buf;
  }
  std::int64_t v = 0;
  std::memcpy(&v, src, std::size_t(f.size));
  if (f.size < 8) {  // sign-extend
    const int shift = 64 - 8 * f.size;
    v = std::int64_t(std::uint64_t(v) << shift) >> shift;
  }
  std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(v));
  return buf;
}

}  // namespace detail

/// Parses a PCD held in memory. name is used in error messages only.
/// (One function, ~150 lines, on purpose: it walks the header fields in file order and checks
/// each size before the next allocation; split, the checks would no longer read next to what
/// they guard. fuzz/fuzz_pcd.cpp covers it.)
inline PcdCloud parse_pcd(const std::uint8_t* bytes, std::size_t n, const std::string& name = "<memory>") {
  static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE float and double expected");
  auto fail = [&](const std::string& what) -> IoError { return IoError(name, what); };
  PcdCloud c;
  std::size_t pos = 0;
  std::vector<std::string> names, sizes, types, counts;
  bool have_width = false, have_height = false, have_points = false, have_data = false;
  std::uint64_t width = 0, height = 0, npoints = 0;
  int line_no = 0;
  while (pos < n && !have_data) {
    std::size_t eol = pos;
    while (eol < n && bytes[eol] != '\n') ++eol;
    if (eol - pos > 65536) throw fail("header line " + std::to_string(line_no + 1) + " is longer than 64 KiB");
    std::string line(reinterpret_cast<const char*>(bytes + pos), eol - pos);
    pos = eol < n ? eol + 1 : n;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    auto tok = detail::split_ws(line);
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::string key = tok[0];
    std::vector<std::string> rest(tok.begin() + 1, tok.end());
    auto need_one = [&](std::uint64_t& out) {
      if (rest.size() != 1 || !detail::parse_u64(rest[0], out))
        throw fail("header " + key + " expects one non-negative integer, got '" + line + "'");
    };
    if (key == "VERSION") {
      if (rest.size() != 1) throw fail("header VERSION expects one value");
      c.version = rest[0];
    } else if (key == "FIELDS" || key == "COLUMNS") {
      names = rest;
    } else if (key == "SIZE") {
      sizes = rest;
    } else if (key == "TYPE") {
      types = rest;
    } else if (key == "COUNT") {
      counts = rest;
    } else if (key == "WIDTH") {
      need_one(width);
      have_width = true;
    } else if (key == "HEIGHT") {
      need_one(height);
      have_height = true;
    } else if (key == "POINTS") {
      need_one(npoints);
      have_points = true;
    } else if (key == "VIEWPOINT") {
      if (rest.size() != 7) throw fail("header VIEWPOINT expects 7 numbers");
      for (int k = 0; k < 7; ++k)
        if (!detail::parse_f64(rest[std::size_t(k)], c.viewpoint[k]))
          throw fail("header VIEWPOINT has a malformed number '" + rest[std::size_t(k)] + "'");
    } else if (key == "DATA") {
      if (rest.size() != 1) throw fail("header DATA expects one of ascii, binary, binary_compressed");
      if (rest[0] == "ascii") c.encoding = PcdEncoding::ascii;
      else if (rest[0] == "binary") c.encoding = PcdEncoding::binary;
      else if (rest[0] == "binary_compressed") c.encoding = PcdEncoding::binary_compressed;
      else throw fail("unsupported DATA encoding '" + rest[0] + "' (expected ascii, binary or binary_compressed)");
      have_data = true;
    } else {
      throw fail("unknown header keyword '" + key + "' on line " + std::to_string(line_no));
    }
  }
  if (!have_data) throw fail("header has no DATA line (truncated or not a PCD file)");
  if (names.empty()) throw fail("header has no FIELDS");
  if (sizes.size() != names.size()) throw fail("header SIZE has " + std::to_string(sizes.size()) + " entries, FIELDS has " + std::to_string(names.size()));
  if (types.size() != names.size()) throw fail("header TYPE has " + std::to_string(types.size()) + " entries, FIELDS has " + std::to_string(names.size()));
  if (!counts.empty() && counts.size() != names.size()) throw fail("header COUNT has " + std::to_string(counts.size()) + " entries, FIELDS has " + std::to_string(names.size()));
  if (!have_width) throw fail("header has no WIDTH");
  if (!have_height) height = 1;  // PCD v0.5 allows it
  if (width > 0xffffffffu || height > 0xffffffffu) throw fail("WIDTH or HEIGHT exceeds 2^32-1");
  if (width != 0 && height > detail::kPcdMaxPoints / width) throw fail("WIDTH*HEIGHT is absurd (more than 2^28 points)");
  if (have_points && npoints != width * height)
    throw fail("POINTS " + std::to_string(npoints) + " disagrees with WIDTH*HEIGHT = " + std::to_string(width * height));
  std::size_t off = 0;
  for (std::size_t k = 0; k < names.size(); ++k) {
    PcdField f;
    f.name = names[k];
    std::uint64_t sz, cnt = 1;
    if (!detail::parse_u64(sizes[k], sz)) throw fail("SIZE of field '" + f.name + "' is not an integer: '" + sizes[k] + "'");
    if (!counts.empty() && (!detail::parse_u64(counts[k], cnt) || cnt == 0 || cnt > 65536))
      throw fail("COUNT of field '" + f.name + "' must be an integer in [1, 65536], got '" + counts[k] + "'");
    if (types[k].size() != 1) throw fail("TYPE of field '" + f.name + "' must be F, U or I, got '" + types[k] + "'");
    f.type = types[k][0];
    f.size = int(sz);
    f.count = int(cnt);
    const bool ok = (f.type == 'F' && (sz == 4 || sz == 8)) ||
                    ((f.type == 'U' || f.type == 'I') && (sz == 1 || sz == 2 || sz == 4 || sz == 8));
    if (!ok) throw fail("unsupported TYPE/SIZE " + types[k] + "/" + sizes[k] + " for field '" + f.name + "' (F: 4, 8; U, I: 1, 2, 4, 8)");
    f.offset = off;
    off += f.bytes();
    if (off > detail::kPcdMaxPointBytes) throw fail("a point is larger than 64 KiB (too many or too large fields)");
    c.fields.push_back(f);
  }
  c.point_size = off;
  c.width = std::uint32_t(width);
  c.height = std::uint32_t(height);
  const std::size_t np = c.points();
  const std::size_t body = np * c.point_size;
  const std::size_t remaining = n - pos;

  if (c.encoding == PcdEncoding::binary) {
    if (remaining < body)
      throw fail("truncated binary data: header promises " + std::to_string(np) + " points of " + std::to_string(c.point_size) +
                 " bytes (" + std::to_string(body) + " bytes), file has " + std::to_string(remaining));
    c.data.assign(bytes + pos, bytes + pos + body);
  } else if (c.encoding == PcdEncoding::binary_compressed) {
    if (remaining < 8) throw fail("truncated binary_compressed data: missing the 8-byte size header");
    std::uint32_t csize, usize;
    std::memcpy(&csize, bytes + pos, 4);
    std::memcpy(&usize, bytes + pos + 4, 4);
    pos += 8;
    if (usize != body)
      throw fail("binary_compressed uncompressed size " + std::to_string(usize) + " disagrees with POINTS*point size = " + std::to_string(body));
    if (csize > n - pos)
      throw fail("truncated binary_compressed data: compressed size " + std::to_string(csize) + " but only " + std::to_string(n - pos) + " bytes remain");
    if (body > 0 && (csize == 0 || std::uint64_t(usize) > std::uint64_t(csize) * 100 + 1024))
      throw fail("binary_compressed sizes are implausible (LZF cannot expand " + std::to_string(csize) + " bytes to " + std::to_string(usize) + ")");
    // Not value-initialised: the decompressor writes every byte or the read fails.
    const std::unique_ptr<std::uint8_t[]> soa(new std::uint8_t[body > 0 ? body : 1]);
    if (body > 0 && !detail::lzf_decompress(bytes + pos, csize, soa.get(), body))
      throw fail("corrupt LZF stream in binary_compressed data (overrun or wrong length)");
    // Fields are stored one after another (struct of arrays); interleave into points. Four-byte
    // fields (nearly all) get a copy of constant size, which compiles to a single move.
    c.data.resize(body);
    const std::uint8_t* src = soa.get();
    for (const auto& f : c.fields) {
      const std::size_t fb = f.bytes();
      std::uint8_t* dst = c.data.data() + f.offset;
      if (fb == 4)
        for (std::size_t i = 0; i < np; ++i, src += 4, dst += c.point_size) std::memcpy(dst, src, 4);
      else
        for (std::size_t i = 0; i < np; ++i, src += fb, dst += c.point_size) std::memcpy(dst, src, fb);
    }
  } else {
    std::size_t values_per_point = 0;
    for (const auto& f : c.fields) values_per_point += std::size_t(f.count);
    // Each value needs at least one character and one separator.
    if (np > 0 && remaining / (2 * values_per_point) < np)
      throw fail("truncated ascii data: header promises " + std::to_string(np) + " points, file is too short");
    c.data.assign(body, 0);
    std::size_t p = pos;
    for (std::size_t i = 0; i < np; ++i) {
      // One point per line.
      while (p < n && (bytes[p] == '\n' || bytes[p] == '\r' || bytes[p] == ' ' || bytes[p] == '\t')) ++p;
      std::size_t eol = p;
      while (eol < n && bytes[eol] != '\n') ++eol;
      auto tok = detail::split_ws(std::string(reinterpret_cast<const char*>(bytes + p), eol - p));
      if (tok.size() != values_per_point)
        throw fail("ascii point " + std::to_string(i) + " has " + std::to_string(tok.size()) + " values, expected " +
                   std::to_string(values_per_point) + (p >= n ? " (file truncated)" : ""));
      std::size_t t = 0;
      for (const auto& f : c.fields)
        for (int k = 0; k < f.count; ++k, ++t)
          if (!detail::parse_ascii_element(tok[t], f, c.element(i, f, k)))
            throw fail("ascii point " + std::to_string(i) + " field '" + f.name + "': malformed or out-of-range value '" + tok[t] + "'");
      p = eol;
    }
  }
  return c;
}

/// Reads a PCD file. Throws IoError naming the file on any problem.
inline PcdCloud read_pcd(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, "cannot open file");
  in.seekg(0, std::ios::end);
  const std::streamoff len = in.tellg();
  if (len < 0) throw IoError(path, "cannot determine file size");
  if (std::uint64_t(len) > (std::uint64_t(1) << 34)) throw IoError(path, "file larger than 16 GiB");
  in.seekg(0);
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(len));
  if (len > 0 && !in.read(reinterpret_cast<char*>(buf.data()), len)) throw IoError(path, "read failed");
  return parse_pcd(buf.data(), buf.size(), path);
}

/// Serializes a cloud in the given encoding (its header fields, any point data).
inline std::vector<std::uint8_t> serialize_pcd(const PcdCloud& c, PcdEncoding enc) {
  detail::require(c.data.size() == c.points() * c.point_size, "serialize_pcd: data size disagrees with width*height*point_size");
  std::ostringstream h;
  h << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS";
  for (const auto& f : c.fields) h << ' ' << f.name;
  h << "\nSIZE";
  for (const auto& f : c.fields) h << ' ' << f.size;
  h << "\nTYPE";
  for (const auto& f : c.fields) h << ' ' << f.type;
  h << "\nCOUNT";
  for (const auto& f : c.fields) h << ' ' << f.count;
  h << "\nWIDTH " << c.width << "\nHEIGHT " << c.height << "\nVIEWPOINT";
  for (double v : c.viewpoint) {
    char b[32];
    std::snprintf(b, sizeof b, " %.17g", v);
    h << b;
  }
  h << "\nPOINTS " << c.points() << "\nDATA " << to_string(enc) << "\n";
  const std::string head = h.str();
  std::vector<std::uint8_t> out(head.begin(), head.end());
  const std::size_t np = c.points();
  if (enc == PcdEncoding::binary) {
    out.insert(out.end(), c.data.begin(), c.data.end());
  } else if (enc == PcdEncoding::binary_compressed) {
    std::vector<std::uint8_t> soa(c.data.size());
    std::size_t dst = 0;
    for (const auto& f : c.fields) {
      const std::size_t fb = f.bytes();
      for (std::size_t i = 0; i < np; ++i, dst += fb) std::memcpy(soa.data() + dst, c.data.data() + i * c.point_size + f.offset, fb);
    }
    const auto comp = detail::lzf_compress(soa.data(), soa.size());
    const std::uint32_t cs = std::uint32_t(comp.size()), us = std::uint32_t(soa.size());
    const auto* a = reinterpret_cast<const std::uint8_t*>(&cs);
    const auto* b = reinterpret_cast<const std::uint8_t*>(&us);
    out.insert(out.end(), a, a + 4);
    out.insert(out.end(), b, b + 4);
    out.insert(out.end(), comp.begin(), comp.end());
  } else {
    std::string line;
    for (std::size_t i = 0; i < np; ++i) {
      line.clear();
      for (const auto& f : c.fields)
        for (int k = 0; k < f.count; ++k) {
          if (!line.empty()) line += ' ';
          line += detail::format_ascii_element(f, c.element(i, f, k));
        }
      line += '\n';
      out.insert(out.end(), line.begin(), line.end());
    }
  }
  return out;
}

/// Writes a cloud to path in the given encoding. Throws IoError when the file cannot be written.
inline void write_pcd(const std::string& path, const PcdCloud& c, PcdEncoding enc = PcdEncoding::binary_compressed) {
  const auto bytes = serialize_pcd(c, enc);
  std::ofstream out(path, std::ios::binary);
  if (!out) throw IoError(path, "cannot open file for writing");
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  if (!out) throw IoError(path, "write failed");
}

/// Options for turning a PCD cloud into an organized frame.
struct PcdFrameOptions {
  /// Intrinsics used to organize an unorganized cloud (HEIGHT 1), and the fall-back when the
  /// intrinsics of an organized cloud cannot be fitted.
  Intrinsics intrinsics = Intrinsics::kinect();
  int width = 640;   ///< image size used to organize an unorganized cloud
  int height = 480;  ///< see width
};

/// Turns a cloud with fields x y z (F) and optionally rgb/rgba and label into an organized frame
/// plus labels. Organized clouds keep their layout and get intrinsics fitted to their points;
/// unorganized clouds are projected with opts.intrinsics. Throws IoError when x, y or z is missing.
inline LabeledFrame to_labeled_frame(const PcdCloud& c, const PcdFrameOptions& opts = {}, const std::string& name = "<cloud>") {
  const PcdField* fx = c.find("x");
  const PcdField* fy = c.find("y");
  const PcdField* fz = c.find("z");
  if (!fx || !fy || !fz) throw IoError(name, "cloud has no x, y and z fields");
  const PcdField* fc = c.find("rgba");
  if (!fc) fc = c.find("rgb");
  if (fc && fc->size != 4) fc = nullptr;
  const PcdField* fl = c.find("label");
  const std::size_t np = c.points();
  auto color_of = [&](std::size_t i) {
    const std::uint32_t v = c.bits32(i, *fc);
    return Rgb8{std::uint8_t((v >> 16) & 0xff), std::uint8_t((v >> 8) & 0xff), std::uint8_t(v & 0xff)};
  };
  // x, y, z as 4-byte floats (what every sensor writes) are read as such; other types convert.
  const bool xyz_f4 = fx->type == 'F' && fx->size == 4 && fy->type == 'F' && fy->size == 4 && fz->type == 'F' && fz->size == 4;
  auto point_of = [&](std::size_t i) {
    if (xyz_f4) {
      Eigen::Vector3f p;
      std::memcpy(&p.x(), c.element(i, *fx), 4);
      std::memcpy(&p.y(), c.element(i, *fy), 4);
      std::memcpy(&p.z(), c.element(i, *fz), 4);
      return p;
    }
    return Eigen::Vector3f(float(c.value(i, *fx)), float(c.value(i, *fy)), float(c.value(i, *fz)));
  };
  const bool label_u4 = fl && fl->type == 'U' && fl->size == 4;
  auto label_of = [&](std::size_t i) {
    if (label_u4) return c.bits32(i, *fl);
    const double l = c.value(i, *fl);
    return (l >= 0 && l < 4294967296.0) ? std::uint32_t(l) : 0u;
  };
  if (!c.organized()) {
    std::vector<Eigen::Vector3f> pts(np);
    std::vector<Rgb8> cols(fc ? np : 0);
    std::vector<std::uint32_t> labs(fl ? np : 0);
    for (std::size_t i = 0; i < np; ++i) {
      pts[i] = point_of(i);
      if (fc) cols[i] = color_of(i);
      if (fl) labs[i] = label_of(i);
    }
    return organize(pts, cols, labs, opts.intrinsics, opts.width, opts.height);
  }
  if (c.width > 1u << 16 || c.height > 1u << 16) throw IoError(name, "organized cloud wider or taller than 65536");
  LabeledFrame out;
  const int w = int(c.width), h = int(c.height);
  out.frame = RgbdFrame::allocate(w, h, fc != nullptr);
  if (fl) out.labels.resize(w, h, 0);
  float* xyz = out.frame.points_data();
  Rgb8* rgb = out.frame.colors_data();
  for (std::size_t i = 0; i < np; ++i) {
    const Eigen::Vector3f p = point_of(i);
    xyz[3 * i] = p.x(); xyz[3 * i + 1] = p.y(); xyz[3 * i + 2] = p.z();
    if (fc) rgb[i] = color_of(i);
    if (fl) out.labels[i] = label_of(i);
  }
  out.frame.update_validity();
  const auto fit = fit_intrinsics(w, h, [&](int u, int v) { return Eigen::Vector3f(out.frame.point(u, v)); });
  out.frame.intrinsics = (fit && fit->rms_px < 0.5) ? fit->intrinsics : opts.intrinsics;
  return out;
}

/// Reads a PCD file straight into a labelled organized frame.
inline LabeledFrame read_pcd_frame(const std::string& path, const PcdFrameOptions& opts = {}) {
  return to_labeled_frame(read_pcd(path), opts, path);
}

/// Builds a cloud (x y z F, rgba U as 0x00RRGGBB, label U when labels are given) from a frame.
/// Invalid points are written as NaN.
inline PcdCloud to_pcd_cloud(const RgbdFrame& f, const LabelImage* labels = nullptr) {
  detail::require(!labels || labels->empty() || (labels->width() == f.width() && labels->height() == f.height()),
                  "to_pcd_cloud: labels must have the frame's size");
  const bool with_labels = labels && !labels->empty();
  PcdCloud c;
  c.add_field("x", 4, 'F');
  c.add_field("y", 4, 'F');
  c.add_field("z", 4, 'F');
  if (f.has_color()) c.add_field("rgba", 4, 'U');
  if (with_labels) c.add_field("label", 4, 'U');
  c.resize(std::uint32_t(f.width()), std::uint32_t(f.height()));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(f.width()) + std::size_t(u);
      std::uint8_t* p = c.data.data() + i * c.point_size;
      float xyz[3] = {nan, nan, nan};
      if (f.valid(u, v)) {
        const auto q = f.point(u, v);
        xyz[0] = q.x(); xyz[1] = q.y(); xyz[2] = q.z();
      }
      std::memcpy(p, xyz, 12);
      std::size_t o = 12;
      if (f.has_color()) {
        const Rgb8 col = f.color(u, v);
        const std::uint32_t packed = std::uint32_t(col.r) << 16 | std::uint32_t(col.g) << 8 | col.b;
        std::memcpy(p + o, &packed, 4);
        o += 4;
      }
      if (with_labels) std::memcpy(p + o, &(*labels)[i], 4);
    }
  return c;
}

}  // namespace gestalt
