#pragma once
// Building blocks of the CLI's static HTML reports (gestalt eval --report, gestalt shapes
// --report): escaping, images embedded as base64 PNG data URIs, and plots as inline SVG, so that
// a report is one file that opens anywhere without a server or a script library.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/io/png.hpp"

namespace gestalt::cli {

inline std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}

inline std::string base64(const std::vector<std::uint8_t>& b) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string o;
  o.reserve((b.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < b.size(); i += 3) {
    const std::uint32_t v = std::uint32_t(b[i]) << 16 | (i + 1 < b.size() ? std::uint32_t(b[i + 1]) << 8 : 0) | (i + 2 < b.size() ? b[i + 2] : 0);
    o += k[(v >> 18) & 63];
    o += k[(v >> 12) & 63];
    o += i + 1 < b.size() ? k[(v >> 6) & 63] : '=';
    o += i + 2 < b.size() ? k[v & 63] : '=';
  }
  return o;
}

/// An <img> whose source is the image itself, PNG-encoded.
inline std::string png_img_tag(const Image<Rgb8>& img, const std::string& alt) {
  std::vector<std::uint8_t> px(img.size() * 3);
  for (std::size_t i = 0; i < img.size(); ++i) px[3 * i] = img[i].r, px[3 * i + 1] = img[i].g, px[3 * i + 2] = img[i].b;
  const auto png = detail::encode_png(img.width(), img.height(), 8, 2, 3, px);
  return "<img alt=\"" + html_escape(alt) + "\" width=\"" + std::to_string(img.width()) + "\" height=\"" + std::to_string(img.height()) +
         "\" src=\"data:image/png;base64," + base64(png) + "\">";
}

/// The image at half size (2 × 2 means) with colour kept to 5 bits a channel: the sensor noise in
/// the low bits is most of a PNG's size, and a thumbnail does not show it.
inline Image<Rgb8> thumbnail(const Image<Rgb8>& in) {
  const int w = std::max(1, in.width() / 2), h = std::max(1, in.height() / 2);
  Image<Rgb8> out(w, h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      int r = 0, g = 0, b = 0, n = 0;
      for (int dv = 0; dv < 2; ++dv)
        for (int du = 0; du < 2; ++du) {
          const Rgb8 c = in(std::min(in.width() - 1, 2 * u + du), std::min(in.height() - 1, 2 * v + dv));
          r += c.r, g += c.g, b += c.b, ++n;
        }
      auto q = [&](int sum) { return std::uint8_t(std::min(255, (sum / n + 4) & ~7)); };
      out(u, v) = Rgb8{q(r), q(g), q(b)};
    }
  return out;
}

inline std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

inline std::string css_color(Rgb8 c) { return "rgb(" + std::to_string(c.r) + "," + std::to_string(c.g) + "," + std::to_string(c.b) + ")"; }

/// A point of a scatter plot: position in [0, 1]², its series (colour and legend) and a tooltip.
struct ScatterPoint {
  double x = 0, y = 0;
  std::size_t series = 0;
  std::string title;
};

/// A square scatter plot of points in [lo, 1]² (points below lo drawn on the lower edge) with axis
/// labels, grid and a legend of the series.
inline std::string svg_scatter(const std::vector<ScatterPoint>& pts, const std::vector<std::string>& series, const std::string& xlabel,
                               const std::string& ylabel, double lo, const std::string& id) {
  const int S = 360, L = 48, T = 12, W = L + S + 150, H = T + S + 40;
  auto px = [&](double v) { return L + (v - lo) / (1 - lo) * S; };
  auto py = [&](double v) { return T + S - (v - lo) / (1 - lo) * S; };
  std::string o = "<svg id=\"" + id + "\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(W) + "\" height=\"" + std::to_string(H) +
                  "\" font-family=\"sans-serif\" font-size=\"11\">";
  o += "<rect x=\"" + std::to_string(L) + "\" y=\"" + std::to_string(T) + "\" width=\"" + std::to_string(S) + "\" height=\"" + std::to_string(S) +
       "\" fill=\"#fafafa\" stroke=\"#888\"/>";
  for (int k = 0; k <= 5; ++k) {
    const double v = lo + (1 - lo) * k / 5;
    o += "<line x1=\"" + fmt("%.1f", px(v)) + "\" y1=\"" + std::to_string(T) + "\" x2=\"" + fmt("%.1f", px(v)) + "\" y2=\"" + std::to_string(T + S) +
         "\" stroke=\"#ddd\"/>";
    o += "<line x1=\"" + std::to_string(L) + "\" y1=\"" + fmt("%.1f", py(v)) + "\" x2=\"" + std::to_string(L + S) + "\" y2=\"" + fmt("%.1f", py(v)) +
         "\" stroke=\"#ddd\"/>";
    o += "<text x=\"" + fmt("%.1f", px(v)) + "\" y=\"" + std::to_string(T + S + 14) + "\" text-anchor=\"middle\">" + fmt("%.1f", v) + "</text>";
    o += "<text x=\"" + std::to_string(L - 4) + "\" y=\"" + fmt("%.1f", py(v) + 4) + "\" text-anchor=\"end\">" + fmt("%.1f", v) + "</text>";
  }
  o += "<text x=\"" + std::to_string(L + S / 2) + "\" y=\"" + std::to_string(T + S + 32) + "\" text-anchor=\"middle\">" + html_escape(xlabel) +
       "</text>";
  o += "<text transform=\"translate(12," + std::to_string(T + S / 2) + ") rotate(-90)\" text-anchor=\"middle\">" + html_escape(ylabel) + "</text>";
  for (const auto& p : pts) {
    const Rgb8 c = label_color(std::uint32_t(p.series + 2));
    o += "<circle cx=\"" + fmt("%.1f", px(std::max(lo, p.x))) + "\" cy=\"" + fmt("%.1f", py(std::max(lo, p.y))) + "\" r=\"3.5\" fill=\"" +
         css_color(c) + "\" fill-opacity=\"0.8\" stroke=\"#333\" stroke-width=\"0.5\"><title>" + html_escape(p.title) + "</title></circle>";
  }
  for (std::size_t k = 0; k < series.size(); ++k) {
    const int y = T + 10 + int(k) * 16;
    o += "<circle cx=\"" + std::to_string(L + S + 16) + "\" cy=\"" + std::to_string(y) + "\" r=\"4\" fill=\"" +
         css_color(label_color(std::uint32_t(k + 2))) + "\"/>";
    o += "<text x=\"" + std::to_string(L + S + 26) + "\" y=\"" + std::to_string(y + 4) + "\">" + html_escape(series[k]) + "</text>";
  }
  return o + "</svg>";
}

/// A line plot of series over shared x values (y in [0, 1]), with markers, grid and legend.
inline std::string svg_lines(const std::vector<double>& xs, const std::vector<std::pair<std::string, std::vector<double>>>& series,
                             const std::string& xlabel, const std::string& ylabel, const std::string& id) {
  const int PW = 420, PH = 260, L = 48, T = 12, W = L + PW + 170, H = T + PH + 40;
  double x0 = xs.empty() ? 0 : xs.front(), x1 = xs.empty() ? 1 : xs.back();
  if (x1 <= x0) x1 = x0 + 1;
  auto px = [&](double v) { return L + (v - x0) / (x1 - x0) * PW; };
  auto py = [&](double v) { return T + PH - std::clamp(v, 0.0, 1.0) * PH; };
  std::string o = "<svg id=\"" + id + "\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(W) + "\" height=\"" + std::to_string(H) +
                  "\" font-family=\"sans-serif\" font-size=\"11\">";
  o += "<rect x=\"" + std::to_string(L) + "\" y=\"" + std::to_string(T) + "\" width=\"" + std::to_string(PW) + "\" height=\"" + std::to_string(PH) +
       "\" fill=\"#fafafa\" stroke=\"#888\"/>";
  for (int k = 0; k <= 5; ++k) {
    const double v = k / 5.0;
    o += "<line x1=\"" + std::to_string(L) + "\" y1=\"" + fmt("%.1f", py(v)) + "\" x2=\"" + std::to_string(L + PW) + "\" y2=\"" + fmt("%.1f", py(v)) +
         "\" stroke=\"#ddd\"/><text x=\"" + std::to_string(L - 4) + "\" y=\"" + fmt("%.1f", py(v) + 4) + "\" text-anchor=\"end\">" + fmt("%.1f", v) +
         "</text>";
  }
  for (double x : xs)
    o += "<text x=\"" + fmt("%.1f", px(x)) + "\" y=\"" + std::to_string(T + PH + 14) + "\" text-anchor=\"middle\">" + fmt("%g", x) + "</text>";
  o += "<text x=\"" + std::to_string(L + PW / 2) + "\" y=\"" + std::to_string(T + PH + 32) + "\" text-anchor=\"middle\">" + html_escape(xlabel) +
       "</text>";
  o += "<text transform=\"translate(12," + std::to_string(T + PH / 2) + ") rotate(-90)\" text-anchor=\"middle\">" + html_escape(ylabel) + "</text>";
  for (std::size_t k = 0; k < series.size(); ++k) {
    const std::string c = css_color(label_color(std::uint32_t(k + 2)));
    std::string pts;
    for (std::size_t i = 0; i < xs.size() && i < series[k].second.size(); ++i) {
      pts += fmt("%.1f", px(xs[i])) + "," + fmt("%.1f", py(series[k].second[i])) + " ";
      o += "<circle cx=\"" + fmt("%.1f", px(xs[i])) + "\" cy=\"" + fmt("%.1f", py(series[k].second[i])) + "\" r=\"3\" fill=\"" + c + "\"><title>" +
           html_escape(series[k].first) + " at " + fmt("%g", xs[i]) + ": " + fmt("%.3f", series[k].second[i]) + "</title></circle>";
    }
    o += "<polyline points=\"" + pts + "\" fill=\"none\" stroke=\"" + c + "\" stroke-width=\"2\"/>";
    const int y = T + 10 + int(k) * 16;
    o += "<line x1=\"" + std::to_string(L + PW + 10) + "\" y1=\"" + std::to_string(y) + "\" x2=\"" + std::to_string(L + PW + 26) + "\" y2=\"" +
         std::to_string(y) + "\" stroke=\"" + c + "\" stroke-width=\"2\"/><text x=\"" + std::to_string(L + PW + 30) + "\" y=\"" +
         std::to_string(y + 4) + "\">" + html_escape(series[k].first) + "</text>";
  }
  return o + "</svg>";
}

/// Horizontal bars, one per (name, value), scaled to the largest value, with the value written.
inline std::string svg_bars(const std::vector<std::pair<std::string, double>>& bars, const std::string& unit, const std::string& id) {
  double top = 0;
  for (const auto& b : bars) top = std::max(top, b.second);
  const int L = 150, B = 300, row = 18, H = int(bars.size()) * row + 8, W = L + B + 80;
  std::string o = "<svg id=\"" + id + "\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(W) + "\" height=\"" + std::to_string(H) +
                  "\" font-family=\"sans-serif\" font-size=\"11\">";
  for (std::size_t k = 0; k < bars.size(); ++k) {
    const int y = 4 + int(k) * row;
    const double w = top > 0 ? bars[k].second / top * B : 0;
    o += "<text x=\"" + std::to_string(L - 6) + "\" y=\"" + std::to_string(y + 12) + "\" text-anchor=\"end\">" + html_escape(bars[k].first) +
         "</text>";
    o += "<rect x=\"" + std::to_string(L) + "\" y=\"" + std::to_string(y + 2) + "\" width=\"" + fmt("%.1f", w) + "\" height=\"" +
         std::to_string(row - 5) + "\" fill=\"#4a7fb5\"/>";
    o += "<text x=\"" + fmt("%.1f", L + w + 4) + "\" y=\"" + std::to_string(y + 12) + "\">" + fmt("%.2f", bars[k].second) + " " + html_escape(unit) +
         "</text>";
  }
  return o + "</svg>";
}

/// The page around a report's body. The script in the head records script errors and images
/// that fail to decode, and marks the body data-ready="1" data-errors="N" once the page has
/// loaded, with data-layout giving the page boxes of the tables and plots, so that a headless
/// browser can check the page (tests/opencv/test_report.cpp).
inline std::string html_page(const std::string& title, const std::string& body) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + html_escape(title) +
         "</title>\n<style>body{font-family:sans-serif;margin:24px;color:#222;max-width:1400px}"
         "table{border-collapse:collapse;margin:8px 0 16px}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
         "th{background:#eee}td:first-child,th:first-child{text-align:left}.ref td{color:#666;font-style:italic}"
         ".strip figure{display:inline-block;margin:0 12px 16px 0;vertical-align:top}.strip img{margin-right:2px}"
         "figcaption{font-size:12px}h2{margin-top:28px}</style>\n"
         "<script>(function(){var "
         "errors=[];window.addEventListener('error',function(e){errors.push(String(e.message||(e.target&&e.target.alt)||e.type));},true);"
         "window.addEventListener('load',function(){var im=document.images;for(var i=0;i<im.length;i++)if(!im[i].complete||im[i].naturalWidth===0)"
         "errors.push('image '+im[i].alt+' did not decode');var b=document.body;b.setAttribute('data-images',String(im.length));"
         "b.setAttribute('data-errors',String(errors.length));if(errors.length)b.setAttribute('data-error-list',errors.join('; '));"
         "var ids=['summary','per-category','scatter','timings','budgets','budget-curve'],lay=[];ids.forEach(function(id){var "
         "e=document.getElementById(id);if(e){var "
         "r=e.getBoundingClientRect();"
         "lay.push(id+':'+[r.left,r.top,r.width,r.height].map(Math.round).join(','));}});b.setAttribute('data-layout',lay.join(';'));"
         "b.setAttribute('data-ready','1');});})();</script>\n</head><body>\n" +
         body + "\n</body></html>\n";
}

/// Creates a report's folder (and its parents) or throws naming it.
inline void make_report_folder(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) throw IoError(dir, "cannot create the report folder");
}

/// Writes DIR/index.html (html_page around body) and returns its path.
inline std::string write_report_page(const std::string& dir, const std::string& title, const std::string& body) {
  const std::string path = (std::filesystem::path(dir) / "index.html").string();
  std::ofstream out(path, std::ios::binary);
  if (!out) throw IoError(path, "cannot open for writing");
  out << html_page(title, body);
  if (!out) throw IoError(path, "write failed");
  return path;
}

}  // namespace gestalt::cli
