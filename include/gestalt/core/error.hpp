#pragma once
/// \file error.hpp
/// The exceptions gestalt throws. Every message names what was wrong (file, field or parameter)
/// and what was expected; the library never prints to stderr.
#include <cstdio>
#include <stdexcept>
#include <string>

namespace gestalt {

/// Base of every exception thrown by gestalt for misuse or bad input.
class Error : public std::runtime_error {
public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}  ///< what: the message, naming what was wrong
};

/// Malformed, truncated or unsupported file contents, or a file that cannot be opened.
class IoError : public Error {
public:
  /// The message is "file: problem".
  IoError(const std::string& file, const std::string& problem)
      : Error(file + ": " + problem), file_(file) {}
  /// The file the problem was found in.
  const std::string& file() const noexcept { return file_; }

private:
  std::string file_;
};

/// A parameter or argument outside its documented domain.
class InvalidArgument : public Error {
public:
  explicit InvalidArgument(const std::string& what) : Error(what) {}  ///< what: names the parameter and its domain
};

namespace detail {
/// Throws InvalidArgument(what) unless cond holds.
inline void require(bool cond, const char* what) {
  if (!cond) throw InvalidArgument(what);
}
inline void require(bool cond, const std::string& what) {
  if (!cond) throw InvalidArgument(what);
}
/// Requires lo <= v <= hi (NaN fails), else InvalidArgument "FIELD must be in [lo, hi], got v":
/// the check of a Params field that names it.
inline void require_in(double v, double lo, double hi, const char* field) {
  if (v >= lo && v <= hi) return;
  char range[96];
  std::snprintf(range, sizeof range, " must be in [%g, %g], got %g", lo, hi, v);
  throw InvalidArgument(field + std::string(range));
}
}  // namespace detail
}  // namespace gestalt
