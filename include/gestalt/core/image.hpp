#pragma once
/// \file image.hpp
/// A minimal owning 2D image, row-major, used for label images, masks and scalar maps.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "gestalt/core/error.hpp"

namespace gestalt {

/// Owning row-major image of T with width × height pixels. Pixel (u, v) is column u, row v.
template <class T>
class Image {
public:
  using value_type = T;  ///< the pixel type
  Image() = default;
  /// width × height pixels of fill.
  Image(int width, int height, T fill = T{}) { resize(width, height, fill); }

  /// Resizes and fills; reuses the allocation when the pixel count does not grow.
  void resize(int width, int height, T fill = T{}) {
    detail::require(width >= 0 && height >= 0, "Image::resize: width and height must be >= 0");
    width_ = width;
    height_ = height;
    data_.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), fill);
  }
  /// Resizes without filling, for a caller that writes every pixel next: pixels kept from the
  /// previous size hold stale values until then (new ones are value-initialised).
  void resize_no_fill(int width, int height) {
    detail::require(width >= 0 && height >= 0, "Image::resize_no_fill: width and height must be >= 0");
    width_ = width;
    height_ = height;
    data_.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  }
  /// Sets every pixel to value.
  void fill(T value) { std::fill(data_.begin(), data_.end(), value); }

  int width() const noexcept { return width_; }               ///< columns
  int height() const noexcept { return height_; }             ///< rows
  std::size_t size() const noexcept { return data_.size(); }  ///< pixels
  bool empty() const noexcept { return data_.empty(); }       ///< no pixels

  T& operator()(int u, int v) noexcept { return data_[index(u, v)]; }              ///< pixel (u, v), unchecked
  const T& operator()(int u, int v) const noexcept { return data_[index(u, v)]; }  ///< pixel (u, v), unchecked
  T& operator[](std::size_t i) noexcept { return data_[i]; }                       ///< pixel index i = v·width + u, unchecked
  const T& operator[](std::size_t i) const noexcept { return data_[i]; }           ///< pixel index i, unchecked
  /// The pixel index v·width + u.
  std::size_t index(int u, int v) const noexcept {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(u);
  }
  /// (u, v) lies inside the image.
  bool contains(int u, int v) const noexcept { return u >= 0 && v >= 0 && u < width_ && v < height_; }

  T* data() noexcept { return data_.data(); }                       ///< the pixels, row-major
  const T* data() const noexcept { return data_.data(); }           ///< the pixels, row-major
  std::vector<T>& storage() noexcept { return data_; }              ///< the pixel vector itself
  const std::vector<T>& storage() const noexcept { return data_; }  ///< the pixel vector itself

private:
  int width_ = 0;
  int height_ = 0;
  std::vector<T> data_;
};

/// Label image: 0 means "no label" unless a stage documents otherwise.
using LabelImage = Image<std::uint32_t>;

}  // namespace gestalt
