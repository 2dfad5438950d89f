#pragma once
/// \file smo.hpp
/// Sequential minimal optimisation for the C-SVC dual with an RBF kernel:
///   min ½ αᵀQα − eᵀα,  0 ≤ α_i ≤ C_i,  yᵀα = 0,  Q_ij = y_i y_j exp(−γ‖x_i − x_j‖²),
/// with second-order working-set selection (Fan, Chen & Lin, JMLR 2005), shrinking, and a kernel
/// column cache of bounded memory (least recently used columns are dropped), as libsvm does.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace gestalt::detail {

/// LRU cache of kernel columns (floats), at most `bytes` of column data.
class KernelCache {
public:
  KernelCache(std::size_t l, std::size_t bytes) : heads_(l + 1) {
    budget_ = std::max<std::size_t>(bytes / sizeof(float), 2 * l);  // always room for two full columns
    sentinel_ = l;
    heads_[sentinel_].prev = heads_[sentinel_].next = sentinel_;
  }
  /// Makes column i hold at least len entries; returns the number already valid.
  std::size_t get(std::size_t i, float*& data, std::size_t len) {
    Head& h = heads_[i];
    if (h.len) unlink(i);
    std::size_t valid = h.len;
    if (len > h.len) {
      const std::size_t more = len - h.len;
      while (budget_ < more) {
        const std::size_t old = heads_[sentinel_].next;
        unlink(old);
        budget_ += heads_[old].len;
        heads_[old].data.clear();
        heads_[old].data.shrink_to_fit();
        heads_[old].len = 0;
      }
      h.data.resize(len);
      budget_ -= more;
      h.len = len;
    }
    link(i);
    data = h.data.data();
    return valid;
  }
  /// Swaps the roles of indices i and j in every cached column.
  void swap_index(std::size_t i, std::size_t j) {
    if (i == j) return;
    if (heads_[i].len) unlink(i);
    if (heads_[j].len) unlink(j);
    std::swap(heads_[i].data, heads_[j].data);
    std::swap(heads_[i].len, heads_[j].len);
    if (heads_[i].len) link(i);
    if (heads_[j].len) link(j);
    if (i > j) std::swap(i, j);
    for (std::size_t h = heads_[sentinel_].next; h != sentinel_;) {
      const std::size_t nx = heads_[h].next;
      if (heads_[h].len > i) {
        if (heads_[h].len > j) {
          std::swap(heads_[h].data[i], heads_[h].data[j]);
        } else {
          unlink(h);
          budget_ += heads_[h].len;
          heads_[h].data.clear();
          heads_[h].data.shrink_to_fit();
          heads_[h].len = 0;
        }
      }
      h = nx;
    }
  }

private:
  struct Head {
    std::size_t prev = 0, next = 0;
    std::vector<float> data;
    std::size_t len = 0;
  };
  void unlink(std::size_t i) {
    heads_[heads_[i].prev].next = heads_[i].next;
    heads_[heads_[i].next].prev = heads_[i].prev;
  }
  void link(std::size_t i) {  // at the most-recently-used end
    heads_[i].next = sentinel_;
    heads_[i].prev = heads_[sentinel_].prev;
    heads_[heads_[i].prev].next = i;
    heads_[sentinel_].prev = i;
  }
  std::vector<Head> heads_;
  std::size_t sentinel_;
  std::size_t budget_;
};

/// Result of one SMO run: α in the original sample order, ρ, iterations.
struct SmoResult {
  std::vector<double> alpha;
  double rho = 0;
  double objective = 0;
  long iterations = 0;
  bool reached_max_iterations = false;
};

/// Solves the C-SVC dual for samples x (l × d row-major), labels y ∈ {+1, −1}, bounds C_i.
class SmoSolver {
public:
  SmoSolver(const double* x, std::size_t l, std::size_t d, const std::vector<signed char>& y, const std::vector<double>& C,
            double gamma, double eps, std::size_t cache_bytes, bool shrinking)
      : l_(l), d_(d), x_(x, x + l * d), y_(y), C_(C), gamma_(gamma), eps_(eps), shrinking_(shrinking), cache_(l, cache_bytes) {
    xsq_.resize(l);
    for (std::size_t i = 0; i < l; ++i) {
      double s = 0;
      for (std::size_t k = 0; k < d; ++k) s += x_[i * d + k] * x_[i * d + k];
      xsq_[i] = s;
    }
    // Diagonal from the same formula as every other entry (≈ 1 up to rounding), as libsvm does.
    QD_.resize(l);
    for (std::size_t i = 0; i < l; ++i) QD_[i] = kernel(i, i);
  }

  SmoResult solve() {
    const std::size_t l = l_;
    alpha_.assign(l, 0.0);
    status_.assign(l, kLower);
    active_.resize(l);
    for (std::size_t i = 0; i < l; ++i) {
      active_[i] = i;
      update_status(i);
    }
    active_size_ = l;
    G_.assign(l, -1.0);  // p = −e
    G_bar_.assign(l, 0.0);
    long iter = 0;
    const long max_iter = std::max<long>(10000000, l > std::size_t(std::numeric_limits<int>::max() / 100) ? std::numeric_limits<int>::max() : 100 * long(l));
    long counter = std::min<long>(long(l), 1000) + 1;
    SmoResult res;
    while (iter < max_iter) {
      if (--counter == 0) {
        counter = std::min<long>(long(l), 1000);
        if (shrinking_) do_shrinking();
      }
      std::size_t i, j;
      if (select_working_set(i, j)) {
        reconstruct_gradient();
        active_size_ = l;
        if (select_working_set(i, j)) break;
        counter = 1;  // shrink again next iteration
      }
      ++iter;
      const float* Qi = get_Q(i, active_size_);
      const float* Qj = get_Q(j, active_size_);
      const double Ci = C_[i], Cj = C_[j];
      const double old_ai = alpha_[i], old_aj = alpha_[j];
      double& ai = alpha_[i];
      double& aj = alpha_[j];
      if (y_[i] != y_[j]) {
        double quad = QD_[i] + QD_[j] + 2.0 * double(Qi[j]);
        if (quad <= 0) quad = kTau;
        const double delta = (-G_[i] - G_[j]) / quad;
        const double diff = ai - aj;
        ai += delta;
        aj += delta;
        if (diff > 0) {
          if (aj < 0) { aj = 0; ai = diff; }
        } else {
          if (ai < 0) { ai = 0; aj = -diff; }
        }
        if (diff > Ci - Cj) {
          if (ai > Ci) { ai = Ci; aj = Ci - diff; }
        } else {
          if (aj > Cj) { aj = Cj; ai = Cj + diff; }
        }
      } else {
        double quad = QD_[i] + QD_[j] - 2.0 * double(Qi[j]);
        if (quad <= 0) quad = kTau;
        const double delta = (G_[i] - G_[j]) / quad;
        const double sum = ai + aj;
        ai -= delta;
        aj += delta;
        if (sum > Ci) {
          if (ai > Ci) { ai = Ci; aj = sum - Ci; }
        } else {
          if (aj < 0) { aj = 0; ai = sum; }
        }
        if (sum > Cj) {
          if (aj > Cj) { aj = Cj; ai = sum - Cj; }
        } else {
          if (ai < 0) { ai = 0; aj = sum; }
        }
      }
      const double dai = ai - old_ai, daj = aj - old_aj;
      for (std::size_t k = 0; k < active_size_; ++k) G_[k] += double(Qi[k]) * dai + double(Qj[k]) * daj;
      const bool ui = is_upper(i), uj = is_upper(j);
      update_status(i);
      update_status(j);
      if (ui != is_upper(i)) {
        const float* Qf = get_Q(i, l);
        const double s = ui ? -Ci : Ci;
        for (std::size_t k = 0; k < l; ++k) G_bar_[k] += s * double(Qf[k]);
      }
      if (uj != is_upper(j)) {
        const float* Qf = get_Q(j, l);
        const double s = uj ? -Cj : Cj;
        for (std::size_t k = 0; k < l; ++k) G_bar_[k] += s * double(Qf[k]);
      }
    }
    if (iter >= max_iter) {
      res.reached_max_iterations = true;
      if (active_size_ < l) {
        reconstruct_gradient();
        active_size_ = l;
      }
    }
    res.rho = calculate_rho();
    double obj = 0;
    for (std::size_t i = 0; i < l; ++i) obj += alpha_[i] * (G_[i] - 1.0);
    res.objective = obj / 2;
    res.alpha.assign(l, 0.0);
    for (std::size_t i = 0; i < l; ++i) res.alpha[active_[i]] = alpha_[i];
    res.iterations = iter;
    return res;
  }

private:
  static constexpr double kTau = 1e-12;
  enum : unsigned char { kLower, kUpper, kFree };

  double kernel(std::size_t i, std::size_t j) const {
    const double* a = &x_[i * d_];
    const double* b = &x_[j * d_];
    double dot = 0;
    for (std::size_t k = 0; k < d_; ++k) dot += a[k] * b[k];
    return std::exp(-gamma_ * (xsq_[i] + xsq_[j] - 2 * dot));
  }
  const float* get_Q(std::size_t i, std::size_t len) {
    float* data;
    const std::size_t start = cache_.get(i, data, len);
    const double yi = y_[i];
    for (std::size_t j = start; j < len; ++j) data[j] = float(yi * y_[j] * kernel(i, j));
    return data;
  }
  void swap_index(std::size_t i, std::size_t j) {
    cache_.swap_index(i, j);
    for (std::size_t k = 0; k < d_; ++k) std::swap(x_[i * d_ + k], x_[j * d_ + k]);
    std::swap(xsq_[i], xsq_[j]);
    std::swap(QD_[i], QD_[j]);
    std::swap(y_[i], y_[j]);
    std::swap(C_[i], C_[j]);
    std::swap(G_[i], G_[j]);
    std::swap(status_[i], status_[j]);
    std::swap(alpha_[i], alpha_[j]);
    std::swap(active_[i], active_[j]);
    std::swap(G_bar_[i], G_bar_[j]);
  }
  void update_status(std::size_t i) {
    status_[i] = alpha_[i] >= C_[i] ? kUpper : alpha_[i] <= 0 ? kLower : kFree;
  }
  bool is_upper(std::size_t i) const { return status_[i] == kUpper; }
  bool is_lower(std::size_t i) const { return status_[i] == kLower; }
  bool is_free(std::size_t i) const { return status_[i] == kFree; }

  void reconstruct_gradient() {
    if (active_size_ == l_) return;
    for (std::size_t j = active_size_; j < l_; ++j) G_[j] = G_bar_[j] - 1.0;
    std::size_t nr_free = 0;
    for (std::size_t j = 0; j < active_size_; ++j) nr_free += is_free(j);
    if (nr_free * l_ > 2 * active_size_ * (l_ - active_size_)) {
      for (std::size_t i = active_size_; i < l_; ++i) {
        const float* Qi = get_Q(i, active_size_);
        for (std::size_t j = 0; j < active_size_; ++j)
          if (is_free(j)) G_[i] += alpha_[j] * double(Qi[j]);
      }
    } else {
      for (std::size_t i = 0; i < active_size_; ++i)
        if (is_free(i)) {
          const float* Qi = get_Q(i, l_);
          const double ai = alpha_[i];
          for (std::size_t j = active_size_; j < l_; ++j) G_[j] += ai * double(Qi[j]);
        }
    }
  }

  // Returns true when the KKT conditions hold to eps (optimal); else picks (i, j).
  bool select_working_set(std::size_t& out_i, std::size_t& out_j) {
    double Gmax = -std::numeric_limits<double>::infinity();
    std::ptrdiff_t Gmax_idx = -1;
    for (std::size_t t = 0; t < active_size_; ++t) {
      if (y_[t] == 1) {
        if (!is_upper(t) && -G_[t] >= Gmax) { Gmax = -G_[t]; Gmax_idx = std::ptrdiff_t(t); }
      } else {
        if (!is_lower(t) && G_[t] >= Gmax) { Gmax = G_[t]; Gmax_idx = std::ptrdiff_t(t); }
      }
    }
    const std::size_t i = Gmax_idx < 0 ? 0 : std::size_t(Gmax_idx);
    const float* Qi = Gmax_idx >= 0 ? get_Q(i, active_size_) : nullptr;
    double Gmax2 = -std::numeric_limits<double>::infinity();
    std::ptrdiff_t Gmin_idx = -1;
    double obj_diff_min = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < active_size_; ++j) {
      if (y_[j] == 1) {
        if (!is_lower(j)) {
          const double grad_diff = Gmax + G_[j];
          if (G_[j] >= Gmax2) Gmax2 = G_[j];
          if (grad_diff > 0 && Qi) {
            const double quad = QD_[i] + QD_[j] - 2.0 * y_[i] * double(Qi[j]);
            const double obj_diff = -(grad_diff * grad_diff) / (quad > 0 ? quad : kTau);
            if (obj_diff <= obj_diff_min) { Gmin_idx = std::ptrdiff_t(j); obj_diff_min = obj_diff; }
          }
        }
      } else {
        if (!is_upper(j)) {
          const double grad_diff = Gmax - G_[j];
          if (-G_[j] >= Gmax2) Gmax2 = -G_[j];
          if (grad_diff > 0 && Qi) {
            const double quad = QD_[i] + QD_[j] + 2.0 * y_[i] * double(Qi[j]);
            const double obj_diff = -(grad_diff * grad_diff) / (quad > 0 ? quad : kTau);
            if (obj_diff <= obj_diff_min) { Gmin_idx = std::ptrdiff_t(j); obj_diff_min = obj_diff; }
          }
        }
      }
    }
    if (Gmax + Gmax2 < eps_ || Gmin_idx == -1) return true;
    out_i = i;
    out_j = std::size_t(Gmin_idx);
    return false;
  }

  bool be_shrunk(std::size_t i, double Gmax1, double Gmax2) const {
    if (is_upper(i)) return y_[i] == 1 ? -G_[i] > Gmax1 : -G_[i] > Gmax2;
    if (is_lower(i)) return y_[i] == 1 ? G_[i] > Gmax2 : G_[i] > Gmax1;
    return false;
  }

  void do_shrinking() {
    double Gmax1 = -std::numeric_limits<double>::infinity(), Gmax2 = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < active_size_; ++i) {
      if (y_[i] == 1) {
        if (!is_upper(i)) Gmax1 = std::max(Gmax1, -G_[i]);
        if (!is_lower(i)) Gmax2 = std::max(Gmax2, G_[i]);
      } else {
        if (!is_upper(i)) Gmax2 = std::max(Gmax2, -G_[i]);
        if (!is_lower(i)) Gmax1 = std::max(Gmax1, G_[i]);
      }
    }
    if (!unshrink_ && Gmax1 + Gmax2 <= eps_ * 10) {
      unshrink_ = true;
      reconstruct_gradient();
      active_size_ = l_;
    }
    for (std::size_t i = 0; i < active_size_; ++i) {
      if (!be_shrunk(i, Gmax1, Gmax2)) continue;
      --active_size_;
      while (active_size_ > i) {
        if (!be_shrunk(active_size_, Gmax1, Gmax2)) {
          swap_index(i, active_size_);
          break;
        }
        --active_size_;
      }
    }
  }

  double calculate_rho() const {
    std::size_t nr_free = 0;
    double ub = std::numeric_limits<double>::infinity(), lb = -std::numeric_limits<double>::infinity(), sum_free = 0;
    for (std::size_t i = 0; i < active_size_; ++i) {
      const double yG = y_[i] * G_[i];
      if (is_upper(i)) {
        if (y_[i] == -1) ub = std::min(ub, yG);
        else lb = std::max(lb, yG);
      } else if (is_lower(i)) {
        if (y_[i] == 1) ub = std::min(ub, yG);
        else lb = std::max(lb, yG);
      } else {
        ++nr_free;
        sum_free += yG;
      }
    }
    return nr_free > 0 ? sum_free / double(nr_free) : (ub + lb) / 2;
  }

  std::size_t l_, d_;
  std::vector<double> x_, xsq_, QD_;
  std::vector<signed char> y_;
  std::vector<double> C_;
  double gamma_, eps_;
  bool shrinking_;
  bool unshrink_ = false;
  KernelCache cache_;
  std::vector<double> alpha_, G_, G_bar_;
  std::vector<unsigned char> status_;
  std::vector<std::size_t> active_;
  std::size_t active_size_ = 0;
};

}  // namespace gestalt::detail
