#pragma once
// `gestalt eval --stage shapes --report DIR`: a static HTML page of one shapes evaluation,
// DIR/index.html: detection and precision against the time budget (table and SVG curve), the
// per-category table at the largest budget, and the frames with the shapes drawn over the image,
// the frames with the most missed objects first.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/eval/shapes.hpp"
#include "gestalt/grouping2d/draw.hpp"
#include "report_html.hpp"

namespace gestalt::cli {

class ShapesReport {
public:
  /// dir: created if missing; max_frames: frames the strip shows (0 = all).
  ShapesReport(std::string dir, std::size_t max_frames) : dir_(std::move(dir)), max_frames_(max_frames) { make_report_folder(dir_); }

  /// One frame at the largest budget: its shapes drawn over the colour image, and a white box
  /// around each object no shape detected (score.object_shape[o] < 0).
  void add(const std::string& name, const std::string& category, const Image<Rgb8>& color, const grouping2d::AnytimeGrouper& g,
           const grouping2d::GroupingResult& r, const std::vector<GtObject>& objects, const ShapeScore& score) {
    Image<Rgb8> full = color;
    grouping2d::draw_grouping(full, g, r);
    Image<Rgb8> img = thumbnail(full);
    std::size_t missed = 0;
    for (std::size_t o = 0; o < objects.size(); ++o) {
      if (o < score.object_shape.size() && score.object_shape[o] >= 0) continue;
      ++missed;
      const GtObject& b = objects[o];
      using grouping2d::Vec2;
      const Vec2 p0(b.u0 / 2.0, b.v0 / 2.0), p1(b.u1 / 2.0, b.v1 / 2.0);
      grouping2d::draw_polygon(img, {p0, Vec2(p1.x(), p0.y()), p1, Vec2(p0.x(), p1.y())}, Rgb8{255, 255, 255});
    }
    frames_.push_back({name, category, objects.size(), missed, r.shapes.size(), png_img_tag(img, "shapes " + name)});
  }

  /// Writes DIR/index.html; totals[b] is the score at budgets[b], per_cat the largest budget's.
  std::string write(const std::string& title, const std::vector<double>& budgets, const std::vector<ShapeScore>& totals,
                    const std::map<std::string, ShapeScore>& per_cat) const {
    std::string b = "<h1>" + html_escape(title) + "</h1>\n<h2>Against the time budget</h2>\n";
    b += "<p>Detection: objects matched by a shape of their class (IoU &ge; 0.5); precision: shapes that match an object. "
         "Any class: the same without the class (docs/shapes.md).</p>\n<table id=\"budgets\"><tr><th>budget ms</th><th>objects</th><th>shapes</th>"
         "<th>detection %</th><th>precision %</th><th>detection any class %</th><th>precision any class %</th></tr>";
    std::vector<double> det, prec, det_any;
    for (std::size_t k = 0; k < budgets.size() && k < totals.size(); ++k) {
      const ShapeScore& s = totals[k];
      b += "<tr><td>" + fmt("%g", budgets[k]) + "</td><td>" + std::to_string(s.objects) + "</td><td>" + std::to_string(s.shapes) + "</td><td>" +
           fmt("%.1f", 100 * s.detection_rate()) + "</td><td>" + fmt("%.1f", 100 * s.precision()) + "</td><td>" +
           fmt("%.1f", 100 * s.detection_rate_any_class()) + "</td><td>" + fmt("%.1f", 100 * s.precision_any_class()) + "</td></tr>";
      det.push_back(s.detection_rate());
      prec.push_back(s.precision());
      det_any.push_back(s.detection_rate_any_class());
    }
    b += "</table>\n";
    if (budgets.size() > 1)
      b += svg_lines(budgets, {{"detection", det}, {"precision", prec}, {"detection, any class", det_any}}, "budget (ms)", "share", "budget-curve") +
           "\n";
    b += "<h2>Per category at " + fmt("%g", budgets.empty() ? 0.0 : budgets.back()) +
         " ms</h2>\n<table id=\"per-category\"><tr><th>category</th><th>objects</th><th>shapes</th><th>detection %</th><th>precision %</th></tr>";
    for (const auto& [cat, s] : per_cat)
      b += "<tr><td>" + html_escape(cat) + "</td><td>" + std::to_string(s.objects) + "</td><td>" + std::to_string(s.shapes) + "</td><td>" +
           fmt("%.1f", 100 * s.detection_rate()) + "</td><td>" + fmt("%.1f", 100 * s.precision()) + "</td></tr>";
    b += "</table>\n" + strip();
    return write_report_page(dir_, title, b);
  }

private:
  struct Frame {
    std::string name, category;
    std::size_t objects = 0, missed = 0, shapes = 0;
    std::string img;
  };

  std::string strip() const {
    std::vector<const Frame*> order;
    for (const auto& f : frames_) order.push_back(&f);
    std::stable_sort(order.begin(), order.end(), [](const Frame* a, const Frame* b) { return a->missed > b->missed; });
    const std::size_t n = max_frames_ == 0 ? order.size() : std::min(max_frames_, order.size());
    std::string s =
        "<h2>Frames, most missed objects first</h2>\n<p>Shapes at the largest budget: cuboids red, cylinders green, cones orange, spheres "
        "magenta, closures yellow, rectangles blue, search lines grey; a white box marks each object no shape detected. " +
        std::to_string(n) + " of " + std::to_string(order.size()) + " frames" + (n < order.size() ? " (--report-frames sets how many)" : "") +
        ".</p>\n<div class=\"strip\">";
    for (std::size_t k = 0; k < n; ++k) {
      const Frame& f = *order[k];
      s += "<figure>" + f.img + "<figcaption>" + html_escape(f.name) + " (" + html_escape(f.category) + "): " + std::to_string(f.objects - f.missed) +
           " of " + std::to_string(f.objects) + " objects detected, " + std::to_string(f.shapes) + " shapes</figcaption></figure>";
    }
    return s + "</div>\n";
  }

  std::string dir_;
  std::size_t max_frames_;
  std::vector<Frame> frames_;
};

}  // namespace gestalt::cli
