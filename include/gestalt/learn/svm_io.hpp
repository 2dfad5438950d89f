#pragma once
/// \file svm_io.hpp
/// libsvm's text model format (c_svc, rbf, two classes) and svm-scale's range format, so a model
/// trained with libsvm can be used and ours can be read by libsvm. The parsers treat every byte
/// as hostile: every number is checked, counts are bounded by the text's size before anything is
/// allocated, and problems throw IoError naming the file and line.
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/text.hpp"
#include "gestalt/learn/scaling.hpp"
#include "gestalt/learn/svm.hpp"

namespace gestalt {

/// The model as libsvm's svm-train writes it (svm_type c_svc, kernel_type rbf, probA/probB
/// when fitted), readable by libsvm's svm-predict.
inline std::string format_svm_model(const SvmModel& m) {
  std::string s;
  char buf[64];
  auto num = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return std::string(buf);
  };
  const int other = 1 - m.positive_label;
  s += "svm_type c_svc\nkernel_type rbf\ngamma " + num(m.gamma) + "\nnr_class 2\ntotal_sv " + std::to_string(m.coef.size()) +
       "\nrho " + num(m.rho) + "\nlabel " + std::to_string(m.positive_label) + " " + std::to_string(other) + "\n";
  if (m.has_probability) s += "probA " + num(m.prob_a) + "\nprobB " + num(m.prob_b) + "\n";
  s += "nr_sv " + std::to_string(m.n_sv_positive) + " " + std::to_string(m.coef.size() - m.n_sv_positive) + "\nSV\n";
  for (std::size_t i = 0; i < m.coef.size(); ++i) {
    s += num(m.coef[i]);
    for (std::size_t k = 0; k < m.dim; ++k) s += " " + std::to_string(k + 1) + ":" + num(m.sv(Eigen::Index(i), Eigen::Index(k)));
    s += "\n";
  }
  return s;
}

/// Parses a libsvm model text. Labels must be {0, 1} or {−1, +1} (+1 is read as class 1).
inline SvmModel parse_svm_model(const std::string& text, const std::string& name = "<model>") {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& what) { return IoError(name, "line " + std::to_string(line_no) + ": " + what); };
  SvmModel m;
  bool have_gamma = false, have_rho = false, have_label = false, have_total = false, have_nr_sv = false, have_a = false, have_b = false;
  std::uint64_t total = 0, nr0 = 0, nr1 = 0;
  int lab0 = 0, lab1 = 0;
  auto one_double = [&](const std::vector<std::string>& t, double& out) {
    if (t.size() != 2 || !detail::parse_f64(t[1], out) || !std::isfinite(out)) throw fail("'" + t[0] + "' expects one finite number");
  };
  bool in_sv = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto t = detail::split_ws(line);
    if (t.empty()) continue;
    const std::string& k = t[0];
    if (k == "SV") { in_sv = true; break; }
    if (k == "svm_type") {
      if (t.size() != 2 || t[1] != "c_svc") throw fail("unsupported svm_type (only c_svc)");
    } else if (k == "kernel_type") {
      if (t.size() != 2 || t[1] != "rbf") throw fail("unsupported kernel_type (only rbf)");
    } else if (k == "gamma") {
      one_double(t, m.gamma);
      if (m.gamma <= 0) throw fail("gamma must be > 0");
      have_gamma = true;
    } else if (k == "nr_class") {
      if (t.size() != 2 || t[1] != "2") throw fail("only two-class models are supported (nr_class 2)");
    } else if (k == "total_sv") {
      if (t.size() != 2 || !detail::parse_u64(t[1], total)) throw fail("total_sv expects a count");
      if (total > text.size() / 2) throw fail("total_sv " + t[1] + " is larger than the file can hold");
      have_total = true;
    } else if (k == "rho") {
      one_double(t, m.rho);
      have_rho = true;
    } else if (k == "label") {
      std::int64_t a, b;
      if (t.size() != 3 || !detail::parse_i64(t[1], a) || !detail::parse_i64(t[2], b)) throw fail("label expects two integers");
      auto map = [&](std::int64_t v) -> int {
        if (v == 1) return 1;
        if (v == 0 || v == -1) return 0;
        throw fail("labels must be 0/1 or -1/+1, got " + std::to_string(v));
      };
      lab0 = map(a);
      lab1 = map(b);
      if (lab0 == lab1) throw fail("the two labels map to the same class");
      have_label = true;
    } else if (k == "probA") {
      one_double(t, m.prob_a);
      have_a = true;
    } else if (k == "probB") {
      one_double(t, m.prob_b);
      have_b = true;
    } else if (k == "nr_sv") {
      if (t.size() != 3 || !detail::parse_u64(t[1], nr0) || !detail::parse_u64(t[2], nr1)) throw fail("nr_sv expects two counts");
      have_nr_sv = true;
    } else {
      throw fail("unknown keyword '" + k + "'");
    }
  }
  if (!in_sv) throw fail("no SV section (truncated model)");
  if (!have_gamma || !have_rho || !have_label || !have_total || !have_nr_sv)
    throw fail("header lacks one of gamma, rho, label, total_sv, nr_sv");
  if (have_a != have_b) throw fail("probA and probB must come together");
  if (nr0 + nr1 != total) throw fail("nr_sv counts do not add up to total_sv");
  m.has_probability = have_a;
  m.positive_label = lab0;
  (void)lab1;
  m.n_sv_positive = std::size_t(nr0);
  std::vector<std::vector<std::pair<std::size_t, double>>> rows;
  rows.reserve(std::size_t(total));
  std::size_t dim = 0;
  while (rows.size() < total) {
    if (!std::getline(in, line)) throw fail("truncated: " + std::to_string(rows.size()) + " of " + std::to_string(total) + " support vectors");
    ++line_no;
    const auto t = detail::split_ws(line);
    if (t.empty()) throw fail("empty support vector line");
    double c;
    if (!detail::parse_f64(t[0], c) || !std::isfinite(c)) throw fail("malformed coefficient '" + t[0] + "'");
    m.coef.push_back(c);
    rows.emplace_back();
    std::size_t last = 0;
    for (std::size_t q = 1; q < t.size(); ++q) {
      const auto colon = t[q].find(':');
      std::uint64_t idx;
      double v;
      if (colon == std::string::npos || !detail::parse_u64(t[q].substr(0, colon), idx) || !detail::parse_f64(t[q].substr(colon + 1), v) ||
          !std::isfinite(v))
        throw fail("malformed feature '" + t[q] + "' (expected index:value)");
      if (idx == 0 || idx <= last || idx > 100000) throw fail("feature indices must increase from 1 and stay <= 100000");
      last = std::size_t(idx);
      rows.back().push_back({std::size_t(idx), v});
      dim = std::max(dim, std::size_t(idx));
    }
  }
  while (std::getline(in, line)) {
    ++line_no;
    if (!detail::split_ws(line).empty()) throw fail("text after the last support vector");
  }
  m.dim = dim;
  m.sv = FeatureMatrix::Zero(Eigen::Index(total), Eigen::Index(dim));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (const auto& [idx, v] : rows[i]) m.sv(Eigen::Index(i), Eigen::Index(idx - 1)) = v;
  m.prepare();
  return m;
}

/// svm-scale's range format: "x", "lower upper", then "index min max" per feature.
inline std::string format_scaler(const FeatureScaler& s) {
  std::string out = "x\n";
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.17g %.17g\n", s.lower, s.upper);
  out += buf;
  for (std::size_t k = 0; k < s.dim(); ++k) {
    std::snprintf(buf, sizeof buf, "%zu %.17g %.17g\n", k + 1, s.min[k], s.max[k]);
    out += buf;
  }
  return out;
}

/// Parses svm-scale's range file (an "x" line, lower upper, then "index min max" lines); throws
/// IoError naming `name` and the line at fault.
inline FeatureScaler parse_scaler(const std::string& text, const std::string& name = "<scale>") {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& what) { return IoError(name, "line " + std::to_string(line_no) + ": " + what); };
  FeatureScaler s;
  auto next = [&]() -> std::vector<std::string> {
    while (std::getline(in, line)) {
      ++line_no;
      auto t = detail::split_ws(line);
      if (!t.empty()) return t;
    }
    return {};
  };
  auto t = next();
  if (t.size() != 1 || t[0] != "x") throw fail("expected 'x' (svm-scale feature ranges)");
  t = next();
  if (t.size() != 2 || !detail::parse_f64(t[0], s.lower) || !detail::parse_f64(t[1], s.upper) || !(s.lower < s.upper))
    throw fail("expected 'lower upper' with lower < upper");
  std::size_t expect = 1;
  while (!(t = next()).empty()) {
    std::uint64_t idx;
    double lo, hi;
    if (t.size() != 3 || !detail::parse_u64(t[0], idx) || !detail::parse_f64(t[1], lo) || !detail::parse_f64(t[2], hi) ||
        !std::isfinite(lo) || !std::isfinite(hi) || lo > hi)
      throw fail("expected 'index min max' with min <= max");
    if (idx != expect) throw fail("feature indices must be 1, 2, 3, ... without gaps");
    if (idx > 100000) throw fail("too many features");
    s.min.push_back(lo);
    s.max.push_back(hi);
    ++expect;
  }
  if (s.min.empty()) throw fail("no feature ranges");
  return s;
}

/// parse_svm_model of the file at path.
inline SvmModel read_svm_model(const std::string& path) { return parse_svm_model(detail::read_text_file(path), path); }
/// format_svm_model into the file at path.
inline void write_svm_model(const std::string& path, const SvmModel& m) { detail::write_text_file(path, format_svm_model(m)); }
/// parse_scaler of the file at path.
inline FeatureScaler read_scaler(const std::string& path) { return parse_scaler(detail::read_text_file(path), path); }
/// format_scaler into the file at path.
inline void write_scaler(const std::string& path, const FeatureScaler& s) { detail::write_text_file(path, format_scaler(s)); }

}  // namespace gestalt
