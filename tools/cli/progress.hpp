#pragma once
// A progress bar on stderr, shown only when stderr is a terminal.
#include <cstdio>
#include <string>
#include <unistd.h>

namespace gestalt::cli {

class Progress {
public:
  explicit Progress(std::size_t total) : total_(total), tty_(isatty(fileno(stderr)) != 0) {}
  void step(const std::string& what) {
    ++done_;
    if (!tty_) return;
    const int width = 30, filled = total_ ? int(width * done_ / total_) : width;
    std::fprintf(stderr, "\r[%s%s] %zu/%zu %-24.24s", std::string(std::size_t(filled), '#').c_str(),
                 std::string(std::size_t(width - filled), '.').c_str(), done_, total_, what.c_str());
    if (done_ == total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

private:
  std::size_t total_, done_ = 0;
  bool tty_;
};

}  // namespace gestalt::cli
