#pragma once
// `gestalt eval --stage objects --report DIR`: a static HTML page of one evaluation run, written
// to DIR/index.html: the summary beside the thesis' figures, the per-category table, the
// precision–recall scatter of every object (as the thesis' Fig. 4.13), the frames as overlays
// (result | ground truth) with the worst first, and the stage timings.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/mosd.hpp"
#include "gestalt/eval/objects.hpp"
#include "gestalt/io/overlay.hpp"
#include "report_html.hpp"
#include "timing.hpp"

namespace gestalt::cli {

/// A frame's picture at half size for the report: the thumbnail of its colour, with labels taken
/// at the even pixels blended and outlined as `gestalt segment`'s overlay.
inline Image<Rgb8> half_size_overlay(const RgbdFrame& f, const LabelImage& labels) {
  Image<Rgb8> img = thumbnail(color_image(f));
  LabelImage lab(img.width(), img.height());
  for (int v = 0; v < img.height(); ++v)
    for (int u = 0; u < img.width(); ++u) {
      const std::uint32_t l = labels(std::min(f.width() - 1, 2 * u), std::min(f.height() - 1, 2 * v));
      lab(u, v) = l;
      if (l == 0) continue;
      const Rgb8 k = label_color(l), c = img(u, v);
      img(u, v) = Rgb8{std::uint8_t(0.6 * k.r + 0.4 * c.r), std::uint8_t(0.6 * k.g + 0.4 * c.g), std::uint8_t(0.6 * k.b + 0.4 * c.b)};
    }
  draw_label_outlines(img, lab);
  return img;
}

/// The result's labels renamed so that a segment has the colour of the ground-truth object it
/// covers best (of the objects whose best match it is, the largest); other segments get labels
/// above every object id, so colours differ from every object's.
inline LabelImage matched_colors(const LabelImage& result, const std::vector<ObjectMatch>& objects) {
  std::map<std::uint32_t, std::pair<double, std::uint32_t>> to_object;
  for (const auto& o : objects) {
    if (o.label == 0) continue;
    auto& slot = to_object[o.label];
    if (o.pixels > slot.first) slot = {o.pixels, o.object};
  }
  LabelImage out = result;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out[i] == 0) continue;
    const auto it = to_object.find(out[i]);
    out[i] = it != to_object.end() ? it->second.second : 100000 + out[i];
  }
  return out;
}

/// Ground-truth objects as labels (object id, 0 for background and unscored points).
inline LabelImage truth_objects(const LabelImage& scored) {
  LabelImage out(scored.width(), scored.height());
  for (std::size_t i = 0; i < scored.size(); ++i) {
    const std::uint32_t g = gt_object_id(scored[i]);
    out[i] = g >= 2 ? g : 0;
  }
  return out;
}

class ObjectsReport {
public:
  /// dir: created if missing; max_frames: how many frames the overlay strip shows (worst first;
  /// 0 = all).
  ObjectsReport(std::string dir, std::size_t max_frames) : dir_(std::move(dir)), max_frames_(max_frames) { make_report_folder(dir_); }

  void add(const std::string& file, const ObjectScores& s, const std::vector<ObjectMatch>& objects, const RgbdFrame& f, const LabelImage& result,
           const LabelImage& scored_truth, double ms) {
    Frame fr;
    fr.name = std::filesystem::path(file).filename().string();
    fr.category = mosd_category(file);
    fr.scores = s;
    fr.objects = objects;
    fr.ms = ms;
    fr.result = png_img_tag(half_size_overlay(f, matched_colors(result, objects)), "result " + fr.name);
    fr.truth = png_img_tag(half_size_overlay(f, truth_objects(scored_truth)), "ground truth " + fr.name);
    frames_.push_back(std::move(fr));
  }

  /// Writes DIR/index.html and returns its path.
  std::string write(const std::string& title, const ObjectScores& total, const std::map<std::string, ObjectScores>& per_cat,
                    const StageTimes& times) const {
    std::string b = "<h1>" + html_escape(title) + "</h1>\n";
    b += "<h2>Summary</h2>\n" + summary_table(total) + "\n";
    b += "<h2>Per category</h2>\n<table id=\"per-category\"><tr>" + score_header("category") + "</tr>";
    for (const auto& [cat, s] : per_cat) b += "<tr>" + score_cells(cat, s) + "</tr>";
    b += "<tr>" + score_cells("<b>all</b>", total) + "</tr></table>\n";
    b += scatter();
    b += strip();
    b += "<h2>Stage timings</h2>\n<p>Median milliseconds per frame over the " + std::to_string(frames_.size()) + " frames.</p>\n";
    std::vector<std::pair<std::string, double>> bars;
    for (const auto& st : times.stages()) bars.emplace_back(st, times.median(st));
    b += svg_bars(bars, "ms", "timings") + "\n";
    return write_report_page(dir_, title, b);
  }

private:
  struct Frame {
    std::string name, category;
    ObjectScores scores;
    std::vector<ObjectMatch> objects;
    double ms = 0;
    std::string result, truth;  // <img> tags
  };

  static std::string score_header(const std::string& first) {
    return "<th>" + first +
           "</th><th>frames</th><th>P %</th><th>R %</th><th>P+sp %</th><th>spurious</th><th>overlap F</th><th>boundary F</th><th>F &ge; 0.75</th>";
  }
  static std::string score_cells(const std::string& name, const ObjectScores& s) {
    return "<td>" + name + "</td><td>" + std::to_string(s.frames) + "</td><td>" + fmt("%.2f", 100 * s.precision()) + "</td><td>" +
           fmt("%.2f", 100 * s.recall()) + "</td><td>" + fmt("%.2f", 100 * s.precision_with_spurious()) + "</td><td>" + fmt("%.0f", s.spurious) +
           "</td><td>" + fmt("%.3f", s.mean(s.overlap_f)) + "</td><td>" + fmt("%.3f", s.mean(s.boundary_f)) + "</td><td>" +
           fmt("%.3f", s.share_f75()) + "</td>";
  }

  static std::string summary_table(const ObjectScores& total) {
    // The thesis' figures for its segmenter (SVM_st+as, Table 4.7), measured on OSD, whose scenes
    // differ from mOSD's: a reference point, not a like-for-like comparison (docs/results.md).
    std::string t = "<table id=\"summary\"><tr>" + score_header("") + "</tr><tr>" + score_cells("this run", total) + "</tr>";
    t += "<tr class=\"ref\"><td>Richtsfeld 2013, Table 4.7, SVM_st+as on "
         "OSD</td><td></td><td>89.95</td><td>95.00</td><td></td><td></td><td></td><td></td><td></td></tr>";
    return t +
           "</table>\n<p>P/R: the seed's metric (each object's best-overlapping segment, pixel-weighted). P+sp: the same with spurious objects' "
           "pixels as "
           "false positives. Overlap and boundary F: Hungarian matching, means over frames (docs/protocol.md).</p>";
  }

  std::string scatter() const {
    std::vector<std::string> cats;
    for (const auto& f : frames_)
      if (std::find(cats.begin(), cats.end(), f.category) == cats.end()) cats.push_back(f.category);
    std::sort(cats.begin(), cats.end());
    std::vector<ScatterPoint> pts;
    for (const auto& f : frames_)
      for (const auto& o : f.objects) {
        const std::size_t k = std::size_t(std::find(cats.begin(), cats.end(), f.category) - cats.begin());
        pts.push_back({o.recall, o.precision, k,
                       f.name + " object " + std::to_string(o.object) + " (" + fmt("%.0f", o.pixels) + " px): P " + fmt("%.3f", o.precision) +
                           ", R " + fmt("%.3f", o.recall)});
      }
    std::string s = "<h2>Precision and recall per object</h2>\n<p>Each ground-truth object's best-overlapping segment, " +
                    std::to_string(pts.size()) + " objects (an object nothing overlaps is at the origin). Hover a point for its frame.</p>\n";
    return s + svg_scatter(pts, cats, "recall", "precision", 0.0, "scatter") + "\n";
  }

  std::string strip() const {
    std::vector<const Frame*> order;
    for (const auto& f : frames_) order.push_back(&f);
    std::stable_sort(order.begin(), order.end(), [](const Frame* a, const Frame* b) { return a->scores.overlap_f < b->scores.overlap_f; });
    const std::size_t n = max_frames_ == 0 ? order.size() : std::min(max_frames_, order.size());
    std::string s =
        "<h2>Frames, worst first</h2>\n<p>Result | ground truth, ordered by overlap F; a segment has the colour of the object it covers best, others "
        "colours of their own; " +
        std::to_string(n) + " of " + std::to_string(order.size()) + " frames" + (n < order.size() ? " (--report-frames sets how many)" : "") +
        ".</p>\n<div class=\"strip\">";
    for (std::size_t k = 0; k < n; ++k) {
      const Frame& f = *order[k];
      s += "<figure>" + f.result + f.truth + "<figcaption>" + html_escape(f.name) + " (" + html_escape(f.category) + "): overlap F " +
           fmt("%.3f", f.scores.overlap_f) + ", P " + fmt("%.1f", 100 * f.scores.precision()) + " %, R " + fmt("%.1f", 100 * f.scores.recall()) +
           " %, " + fmt("%.0f", f.scores.spurious) + " spurious, " + fmt("%.1f", f.ms) + " ms</figcaption></figure>";
    }
    return s + "</div>\n";
  }

  std::string dir_;
  std::size_t max_frames_;
  std::vector<Frame> frames_;
};

}  // namespace gestalt::cli
