#pragma once
/// \file frame.hpp
/// The organized RGB-D frame every stage takes: width × height camera-frame points in metres,
/// optional RGB8 colour and a validity mask computed once, at ingestion.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gestalt/core/error.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/core/intrinsics.hpp"

namespace gestalt {

/// 8-bit RGB colour.
struct Rgb8 {
  std::uint8_t r = 0;  ///< red
  std::uint8_t g = 0;  ///< green
  std::uint8_t b = 0;  ///< blue
  /// Equal in all three channels.
  friend bool operator==(Rgb8 a, Rgb8 b) { return a.r == b.r && a.g == b.g && a.b == b.b; }
  /// Different in some channel.
  friend bool operator!=(Rgb8 a, Rgb8 b) { return !(a == b); }
};

/// Byte order of a viewed colour: r, g, b (most images) or b, g, r (OpenCV, and PCL's and ROS's
/// packed rgb field on little-endian machines).
enum class ColorOrder { rgb, bgr };

/// An organized RGB-D frame. It either owns its points and colours or views caller memory
/// (raw pointer + element and row strides in bytes) without copying. The validity mask is always
/// owned and is computed when the frame is made: a point is valid when x, y, z are finite and
/// z > 0 (NaN, ±inf and 0 depth are all "no measurement"). Later stages may assume finite values
/// wherever valid(i) is true.
class RgbdFrame {
public:
  RgbdFrame() = default;

  /// An owning frame of width × height invalid (NaN) points and black colour.
  static RgbdFrame allocate(int width, int height, bool with_color = true) {
    check_size(width, height);
    RgbdFrame f;
    f.width_ = width;
    f.height_ = height;
    const std::size_t n = f.size();
    f.xyz_store_.assign(3 * n, std::numeric_limits<float>::quiet_NaN());
    if (with_color) f.rgb_store_.assign(n, Rgb8{});
    f.bind_owned();
    f.valid_.resize(width, height, 0);
    return f;
  }

  /// A frame viewing caller memory. xyz points to the x of pixel (0,0); x, y, z are consecutive
  /// floats; point_stride and row_stride are in bytes (e.g. 16 and 16·width for PCL's
  /// PointXYZRGB). rgb may be null (depth-only frame); its three bytes are r, g, b consecutive,
  /// or b, g, r with ColorOrder::bgr. The memory must outlive the frame.
  static RgbdFrame view(int width, int height, const float* xyz, std::ptrdiff_t point_stride, std::ptrdiff_t row_stride,
                        const std::uint8_t* rgb = nullptr, std::ptrdiff_t color_stride = 3, std::ptrdiff_t color_row_stride = 0,
                        ColorOrder order = ColorOrder::rgb) {
    check_size(width, height);
    detail::require(xyz != nullptr, "RgbdFrame::view: xyz must not be null");
    detail::require(point_stride >= std::ptrdiff_t(3 * sizeof(float)),
                    "RgbdFrame::view: point_stride must be >= 12 bytes");
    detail::require(row_stride >= point_stride * width, "RgbdFrame::view: row_stride must be >= point_stride * width");
    RgbdFrame f;
    f.width_ = width;
    f.height_ = height;
    f.xyz_ = reinterpret_cast<const unsigned char*>(xyz);
    f.xyz_elem_ = point_stride;
    f.xyz_row_ = row_stride;
    if (rgb) {
      if (color_row_stride == 0) color_row_stride = color_stride * width;
      detail::require(color_stride >= 3, "RgbdFrame::view: color_stride must be >= 3 bytes");
      detail::require(color_row_stride >= color_stride * width,
                      "RgbdFrame::view: color_row_stride must be >= color_stride * width");
      f.rgb_ = rgb;
      f.rgb_elem_ = color_stride;
      f.rgb_row_ = color_row_stride;
      f.bgr_ = order == ColorOrder::bgr;
    }
    f.update_validity();
    return f;
  }

  /// A copy: of the storage for an owning frame, of the view (the same external buffers) otherwise.
  RgbdFrame(const RgbdFrame& o) { *this = o; }
  /// Copies as the copy constructor does.
  RgbdFrame& operator=(const RgbdFrame& o) {
    if (this == &o) return *this;
    width_ = o.width_; height_ = o.height_;
    xyz_store_ = o.xyz_store_; rgb_store_ = o.rgb_store_; valid_ = o.valid_;
    intrinsics = o.intrinsics;
    if (o.owns()) {
      bind_owned();
      if (o.rgb_ == nullptr) rgb_ = nullptr;
    } else {
      xyz_ = o.xyz_; xyz_elem_ = o.xyz_elem_; xyz_row_ = o.xyz_row_;
      rgb_ = o.rgb_; rgb_elem_ = o.rgb_elem_; rgb_row_ = o.rgb_row_;
      bgr_ = o.bgr_;
    }
    return *this;
  }
  /// Takes o's storage or view; o is left empty.
  RgbdFrame(RgbdFrame&& o) noexcept { *this = std::move(o); }
  /// Moves as the move constructor does.
  RgbdFrame& operator=(RgbdFrame&& o) noexcept {
    // Moving a std::vector keeps its buffer, so pointers into owned storage stay valid.
    width_ = o.width_; height_ = o.height_;
    xyz_store_ = std::move(o.xyz_store_); rgb_store_ = std::move(o.rgb_store_);
    valid_ = std::move(o.valid_); intrinsics = o.intrinsics;
    xyz_ = o.xyz_; xyz_elem_ = o.xyz_elem_; xyz_row_ = o.xyz_row_;
    rgb_ = o.rgb_;
    rgb_elem_ = o.rgb_elem_;
    rgb_row_ = o.rgb_row_;
    bgr_ = o.bgr_;
    o.xyz_ = nullptr; o.rgb_ = nullptr; o.width_ = o.height_ = 0;
    return *this;
  }

  int width() const noexcept { return width_; }                                             ///< pixels per row
  int height() const noexcept { return height_; }                                           ///< rows
  std::size_t size() const noexcept { return std::size_t(width_) * std::size_t(height_); }  ///< pixels
  bool empty() const noexcept { return size() == 0; }                                       ///< no pixels
  bool has_color() const noexcept { return rgb_ != nullptr; }                               ///< false for a depth-only frame
  /// True when the frame owns its point and colour storage (and so may be written).
  bool owns() const noexcept { return !xyz_store_.empty() || (width_ == 0); }

  /// Camera-frame point of pixel (u, v) in metres. NaN or garbage where !valid(u, v).
  Eigen::Map<const Eigen::Vector3f> point(int u, int v) const noexcept {
    return Eigen::Map<const Eigen::Vector3f>(point_ptr(u, v));
  }
  /// Point of pixel index i = v·width + u (no division when the frame's rows are contiguous).
  Eigen::Map<const Eigen::Vector3f> point(std::size_t i) const noexcept {
    if (xyz_row_ == xyz_elem_ * width_)
      return Eigen::Map<const Eigen::Vector3f>(reinterpret_cast<const float*>(xyz_ + std::ptrdiff_t(i) * xyz_elem_));
    return point(int(i % std::size_t(width_)), int(i / std::size_t(width_)));
  }
  /// The x, y, z floats of pixel (u, v), where they lie in the owned or viewed buffer.
  const float* point_ptr(int u, int v) const noexcept {
    return reinterpret_cast<const float*>(xyz_ + v * xyz_row_ + u * xyz_elem_);
  }
  /// Bytes from one pixel's point to the next one's in a row.
  std::ptrdiff_t point_stride() const noexcept { return xyz_elem_; }
  /// Colour of pixel (u, v); black for a depth-only frame.
  Rgb8 color(int u, int v) const noexcept {
    if (!rgb_) return Rgb8{};
    const std::uint8_t* c = rgb_ + v * rgb_row_ + u * rgb_elem_;
    return bgr_ ? Rgb8{c[2], c[1], c[0]} : Rgb8{c[0], c[1], c[2]};
  }
  /// Colour of pixel index i = v·width + u (no division when the frame's rows are contiguous).
  Rgb8 color(std::size_t i) const noexcept {
    if (!rgb_) return Rgb8{};
    if (rgb_row_ != rgb_elem_ * width_) return color(int(i % std::size_t(width_)), int(i / std::size_t(width_)));
    const std::uint8_t* c = rgb_ + std::ptrdiff_t(i) * rgb_elem_;
    return bgr_ ? Rgb8{c[2], c[1], c[0]} : Rgb8{c[0], c[1], c[2]};
  }
  /// The colour bytes of pixel (u, v) where they lie in the owned or viewed buffer (nullptr for a
  /// depth-only frame): red, green, blue, or blue, green, red when color_is_bgr().
  const std::uint8_t* color_ptr(int u, int v) const noexcept { return rgb_ ? rgb_ + v * rgb_row_ + u * rgb_elem_ : nullptr; }
  /// Bytes from one pixel's colour to the next one's in a row.
  std::ptrdiff_t color_stride() const noexcept { return rgb_elem_; }
  /// The colour bytes are in blue, green, red order (an OpenCV view).
  bool color_is_bgr() const noexcept { return bgr_; }

  bool valid(int u, int v) const noexcept { return valid_(u, v) != 0; }  ///< pixel (u, v) has a measured point
  bool valid(std::size_t i) const noexcept { return valid_[i] != 0; }    ///< pixel index i has a measured point
  /// 1 where the point is a measurement, 0 elsewhere.
  const Image<std::uint8_t>& valid_mask() const noexcept { return valid_; }
  /// Pixels with a measured point.
  std::size_t valid_count() const noexcept {
    std::size_t n = 0;
    for (auto m : valid_.storage()) n += m;
    return n;
  }

  // ---- writing (owning frames only) ----
  /// Sets a point; call update_validity() when done writing.
  void set_point(int u, int v, const Eigen::Vector3f& p) {
    require_owned("set_point");
    float* d = &xyz_store_[3 * (std::size_t(v) * std::size_t(width_) + std::size_t(u))];
    d[0] = p.x(); d[1] = p.y(); d[2] = p.z();
  }
  /// Sets a colour (a frame allocated with colour).
  void set_color(int u, int v, Rgb8 c) {
    require_owned("set_color");
    detail::require(!rgb_store_.empty(), "RgbdFrame::set_color: frame was allocated without colour");
    rgb_store_[std::size_t(v) * std::size_t(width_) + std::size_t(u)] = c;
  }
  /// Mutable x, y, z floats (3 per pixel, row-major) of an owning frame.
  float* points_data() { require_owned("points_data"); return xyz_store_.data(); }
  /// Mutable colours (one per pixel, row-major) of an owning frame; nullptr without colour.
  Rgb8* colors_data() { require_owned("colors_data"); return rgb_store_.empty() ? nullptr : rgb_store_.data(); }

  /// Recomputes the validity mask from the points (the single place invalid depth is handled).
  void update_validity() {
    valid_.resize(width_, height_, 0);
    for (int v = 0; v < height_; ++v)
      for (int u = 0; u < width_; ++u) {
        const float* p = point_ptr(u, v);
        valid_(u, v) = (std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]) && p[2] > 0.f) ? 1 : 0;
      }
  }

  /// Camera intrinsics of this frame (used by stages that project; Kinect defaults).
  Intrinsics intrinsics;

private:
  static void check_size(int width, int height) {
    detail::require(width >= 0 && height >= 0, "RgbdFrame: width and height must be >= 0");
    detail::require(std::size_t(width) * std::size_t(height) <= (std::size_t(1) << 28),
                    "RgbdFrame: width * height exceeds 2^28 pixels");
  }
  void require_owned(const char* what) const {
    if (xyz_store_.empty()) throw InvalidArgument(std::string("RgbdFrame::") + what + ": frame views caller memory and is read-only");
  }
  void bind_owned() {
    xyz_ = reinterpret_cast<const unsigned char*>(xyz_store_.data());
    xyz_elem_ = 3 * sizeof(float);
    xyz_row_ = xyz_elem_ * width_;
    rgb_ = rgb_store_.empty() ? nullptr : reinterpret_cast<const std::uint8_t*>(rgb_store_.data());
    rgb_elem_ = sizeof(Rgb8);
    rgb_row_ = rgb_elem_ * width_;
    bgr_ = false;
  }

  int width_ = 0, height_ = 0;
  std::vector<float> xyz_store_;
  std::vector<Rgb8> rgb_store_;
  const unsigned char* xyz_ = nullptr;
  std::ptrdiff_t xyz_elem_ = 12, xyz_row_ = 0;
  const std::uint8_t* rgb_ = nullptr;
  std::ptrdiff_t rgb_elem_ = 3, rgb_row_ = 0;
  bool bgr_ = false;  ///< viewed colour bytes are b, g, r
  Image<std::uint8_t> valid_;
};
static_assert(sizeof(Rgb8) == 3, "Rgb8 must be 3 packed bytes");

/// A frame together with its per-pixel ground-truth labels (mOSD scheme: 0 none, 1–9 table,
/// 10k+10 … object k parts). labels is empty when the source has none.
struct LabeledFrame {
  RgbdFrame frame;    ///< the points and colours
  LabelImage labels;  ///< one label per pixel, or empty
};

/// Builds an organized frame from an unorganized cloud by projecting each point with the given
/// intrinsics (u = round(fx·x/z + cx), v = round(fy·y/z + cy)). Points outside the image or
/// invalid are dropped; on a collision the nearer point wins. colors and labels may be empty.
inline LabeledFrame organize(const std::vector<Eigen::Vector3f>& points, const std::vector<Rgb8>& colors,
                             const std::vector<std::uint32_t>& labels, const Intrinsics& K, int width,
                             int height) {
  K.validate();
  detail::require(colors.empty() || colors.size() == points.size(), "organize: colors must be empty or one per point");
  detail::require(labels.empty() || labels.size() == points.size(), "organize: labels must be empty or one per point");
  LabeledFrame out;
  out.frame = RgbdFrame::allocate(width, height, !colors.empty());
  out.frame.intrinsics = K;
  if (!labels.empty()) out.labels.resize(width, height, 0);
  float* xyz = out.frame.points_data();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!(std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()) && p.z() > 0)) continue;
    const double uf = std::round(K.fx * p.x() / p.z() + K.cx), vf = std::round(K.fy * p.y() / p.z() + K.cy);
    if (!(uf >= 0 && vf >= 0 && uf < width && vf < height)) continue;
    const int u = int(uf), v = int(vf);
    float* d = xyz + 3 * (std::size_t(v) * std::size_t(width) + std::size_t(u));
    if (std::isfinite(d[2]) && d[2] <= p.z()) continue;
    d[0] = p.x(); d[1] = p.y(); d[2] = p.z();
    if (!colors.empty()) out.frame.set_color(u, v, colors[i]);
    if (!labels.empty()) out.labels(u, v) = labels[i];
  }
  out.frame.update_validity();
  return out;
}

/// Colour image of a frame (black where the frame has no colour).
inline Image<Rgb8> color_image(const RgbdFrame& f) {
  Image<Rgb8> img(f.width(), f.height());
  for (int v = 0; v < f.height(); ++v)
    for (int u = 0; u < f.width(); ++u) img(u, v) = f.color(u, v);
  return img;
}

}  // namespace gestalt
