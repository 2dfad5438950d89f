#pragma once
// Per-stage wall-clock timing with medians, for the CLI's reports.
#include <algorithm>
#include <chrono>
#include <map>
#include <string>
#include <vector>

namespace gestalt::cli {

class StageTimes {
public:
  template <class F>
  auto time(const std::string& stage, F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    if constexpr (std::is_void_v<decltype(f())>) {
      f();
      add(stage, t0);
    } else {
      auto r = f();
      add(stage, t0);
      return r;
    }
  }
  void add_ms(const std::string& stage, double ms) {
    if (!samples_.count(stage)) order_.push_back(stage);
    samples_[stage].push_back(ms);
  }
  double median(const std::string& stage) const {
    auto it = samples_.find(stage);
    if (it == samples_.end() || it->second.empty()) return 0;
    std::vector<double> v = it->second;
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    double m = v[v.size() / 2];
    if (v.size() % 2 == 0) {
      const double lo = *std::max_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2));
      m = (m + lo) / 2;
    }
    return m;
  }
  const std::vector<std::string>& stages() const { return order_; }

private:
  void add(const std::string& stage, std::chrono::steady_clock::time_point t0) {
    add_ms(stage, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::map<std::string, std::vector<double>> samples_;
  std::vector<std::string> order_;
};

}  // namespace gestalt::cli
