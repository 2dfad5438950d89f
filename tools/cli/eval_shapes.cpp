// gestalt eval --stage shapes: the RGB-D shape pipeline (grouping2d::RgbdShapeDetector, the one
// `gestalt shapes` runs) on labelled mOSD scenes or synthetic ones, scored against ground truth.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "args.hpp"
#include "commands.hpp"
#include "gestalt/core/mosd.hpp"
#include "gestalt/eval/ground_truth.hpp"
#include "gestalt/eval/shapes.hpp"
#include "gestalt/grouping2d/rgbd_shape_detector.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/synth/scene.hpp"
#include "json.hpp"
#include "progress.hpp"
#include "shape_options.hpp"
#include "shapes_report.hpp"

namespace gestalt::cli {
namespace {

/// One evaluated frame: image, ground truth, category, expected classes.
struct ShapeEvalFrame {
  std::string name, category;
  LabeledFrame lf;
  LabelImage truth;  ///< lf.labels without the points that have no depth (scored_labels)
  std::vector<GtObject> objects;
  std::optional<SynthScene> scene;  ///< synthetic frames: the exact geometry
};

std::optional<grouping2d::ShapeClass> expected_class_for_category(const std::string& cat) {
  if (cat == "boxes" || cat == "stacked") return grouping2d::ShapeClass::cuboid;
  if (cat == "cylindric") return grouping2d::ShapeClass::cylinder;
  return std::nullopt;
}

/// The exact box of synthetic object k in the camera frame.
TrueBox true_box(const SynthScene& scene, std::size_t k) {
  const SynthObject& o = scene.objects[k];
  TrueBox t;
  const Eigen::Matrix3d Rcw = scene.R_wc.transpose();
  const Eigen::Vector3d x(std::cos(o.yaw), std::sin(o.yaw), 0), y(-std::sin(o.yaw), std::cos(o.yaw), 0), up(0, 0, 1);
  t.axes.col(0) = Rcw * x;
  t.axes.col(1) = Rcw * y;
  t.axes.col(2) = Rcw * up;
  Eigen::Vector3d c = o.center;
  switch (o.kind) {
    case SynthObject::Kind::box: t.size = 2 * o.size; break;
    case SynthObject::Kind::cylinder:
    case SynthObject::Kind::cup: t.size = {2 * o.size.x(), 2 * o.size.x(), 2 * o.size.z()}, t.has_yaw = false; break;
    case SynthObject::Kind::sphere: t.size = Eigen::Vector3d::Constant(2 * o.size.x()), t.has_yaw = false; break;
    case SynthObject::Kind::bowl:
      t.size = {2 * o.size.x(), 2 * o.size.x(), o.size.x()}, t.has_yaw = false;
      c.z() -= 0.5 * o.size.x();  // the bowl's centre is at its rim; the box's half its height below
      break;
    case SynthObject::Kind::cone:
      t.size = {2 * o.size.x(), 2 * o.size.x(), o.size.z()}, t.has_yaw = false;
      c.z() += 0.5 * o.size.z();  // the cone's centre is its base centre; the box's is half its height up
      break;
  }
  t.centroid = scene.to_camera(c);
  return t;
}

/// Objects some candidate matches that were not reported, by the first step that loses every
/// matching candidate: the support region (off_region), the depth check, masking by a reported
/// shape (an IoU above GroupingParams::max_shape_overlap with it, or a shared element), or none
/// of these (ranked: below the relative cut, or not weighed before the budget ran out).
struct LostObjects {
  std::size_t off_region = 0, depth_check = 0, masked = 0, ranked = 0;
  LostObjects& operator+=(const LostObjects& o) {
    off_region += o.off_region, depth_check += o.depth_check, masked += o.masked, ranked += o.ranked;
    return *this;
  }
  std::size_t total() const { return off_region + depth_check + masked + ranked; }
};

template <class Frame>
LostObjects why_lost(const grouping2d::AnytimeGrouper& g, const std::vector<grouping2d::Shape>& cands, const std::vector<bool>& reached,
                     const ShapeScore& s, const std::vector<GtObject>& objs, const Frame& F, const grouping2d::GroupingResult& snap,
                     const grouping2d::SupportPlane* plane, bool depth_checked, const grouping2d::RgbdShapeDetector::Params& dp) {
  LostObjects l;
  std::optional<grouping2d::DepthCheck> dc;
  if (depth_checked && plane) dc.emplace(F.lf.frame, *plane, dp.depth_check);
  for (std::size_t o = 0; o < objs.size(); ++o) {
    if (!reached[o] || s.object_shape[o] >= 0) continue;
    bool on_region = false, accepted = false, unmasked = false;
    for (std::size_t i = 0; i < cands.size() && !unmasked; ++i) {
      if (!shape_matches(cands[i], objs[o], F.truth)) continue;
      const double score = g.ranking_score(i);
      if (score < 0) continue;
      on_region = true;
      if (dc) {
        grouping2d::Shape in = cands[i];
        in.significance = score;
        if ((*dc)(i, in) <= 0) continue;
      }
      accepted = true;
      const bool masked = std::any_of(snap.shapes.begin(), snap.shapes.end(), [&](const grouping2d::Shape& k) {
        if (grouping2d::detail::convex_iou(k.outline, cands[i].outline) > dp.grouping.max_shape_overlap) return true;
        return std::any_of(k.elements.begin(), k.elements.end(),
                           [&](int e) { return std::find(cands[i].elements.begin(), cands[i].elements.end(), e) != cands[i].elements.end(); });
      });
      if (!masked) unmasked = true;
    }
    if (!on_region)
      ++l.off_region;
    else if (!accepted)
      ++l.depth_check;
    else if (!unmasked)
      ++l.masked;
    else
      ++l.ranked;
  }
  return l;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int eval_shapes(const Args& a) {
  std::vector<double> budgets = parse_number_list(a.get("budget-ms"), "--budget-ms");
  for (std::size_t k = 0; k < budgets.size(); ++k)
    if (budgets[k] < 0 || (k && budgets[k] < budgets[k - 1])) throw UsageError("--budget-ms: budgets must be >= 0 and ascending");
  grouping2d::Budget budget = grouping2d::Budget::polls(budgets);
  if (a.has("steps")) {  // one poll after a fixed number of steps: reproducible (reported as budget 0)
    const long n = a.get_int("steps");
    if (n < 0) throw UsageError("--steps must be >= 0");
    budget = grouping2d::Budget::step_count(std::size_t(n));
    budgets = {0};
  }
  const bool roi = a.has("roi-from-gt");
  const grouping2d::RgbdShapeDetector detector = shape_detector_from(a);
  const auto& dp = detector.params;
  const bool depth_support = !dp.lift.stacking && dp.depth_lift;
  std::vector<std::string> files;
  long synth = 0;
  const long synth_first = a.get_int("synth-first");
  if (a.has("synth")) {
    synth = a.get_int("synth");
    if (synth <= 0) throw UsageError("--synth must be > 0");
    if (synth_first <= 0) throw UsageError("--synth-first must be > 0");
  } else {
    if (!a.has("data")) throw UsageError("--data DIR or --synth N is required");
    files = list_pcd_files(a.get("data"));
    if (files.empty()) throw IoError(a.get("data"), "contains no .pcd files");
  }
  std::set<std::string> cats;
  if (a.has("categories"))
    for (std::stringstream ss(a.get("categories")); ss.good();) {
      std::string c;
      std::getline(ss, c, ',');
      if (!c.empty()) cats.insert(c);
    }
  const long seed = a.get_int("seed");
  std::optional<ShapesReport> report;
  if (a.has("report")) {
    if (roi) throw UsageError("--report draws one run per frame: it cannot be combined with --roi-from-gt (one run per object)");
    if (a.get_int("report-frames") < 0) throw UsageError("--report-frames must be 0 (all) or more, got " + a.get("report-frames"));
    report.emplace(a.get("report"), std::size_t(a.get_int("report-frames")));
  }
  struct Acc {
    ShapeScore total;
    std::map<std::string, ShapeScore> per_cat;
    std::vector<double> centroid_err, size_err;
    std::vector<double> plain_centroid_err, plain_size_err;             // the same shapes lifted alone onto the plane, without refinement
    std::vector<double> exact_centroid_err, exact_size_err, exact_yaw_err;  // synthetic: against the exact object box
    std::size_t lift_tried = 0, stacked = 0, raised = 0;                // raised: lifted onto the surface depth shows under it
    std::map<std::string, std::vector<double>> centroid_err_per_class;  // cuboid, cylinder
  };
  std::vector<Acc> acc(budgets.size());
  std::size_t reachable = 0;  // objects some candidate matches at the last budget
  LostObjects lost;           // of those, the ones not detected, by why
  std::map<std::string, LostObjects> lost_per_cat;
  std::map<std::string, std::size_t> reachable_per_cat;
  std::size_t frames = 0;
  const std::size_t n_items = synth ? std::size_t(synth) : files.size();
  Progress progress(n_items);
  Json pf;
  pf.begin_array();
  for (std::size_t it = 0; it < n_items; ++it) {
    ShapeEvalFrame F;
    if (synth) {
      const std::uint64_t scene_seed = std::uint64_t(synth_first) + it;
      const auto scene = make_synth_scene(scene_seed);
      F.lf = render_synth_scene(scene, scene_seed);
      F.truth = scored_labels(F.lf);
      F.scene = scene;
      F.name = "synth_" + std::to_string(scene_seed);
      F.category = "synthetic";
      F.objects = gt_objects(F.truth);
      for (auto& o : F.objects) {
        const std::size_t k = std::size_t(o.id) - 2;
        if (k < scene.objects.size()) {
          switch (scene.objects[k].kind) {
            case SynthObject::Kind::box: o.expected = grouping2d::ShapeClass::cuboid; break;
            case SynthObject::Kind::cylinder: o.expected = grouping2d::ShapeClass::cylinder; break;
            case SynthObject::Kind::sphere: o.expected = grouping2d::ShapeClass::sphere; break;
            case SynthObject::Kind::cone: o.expected = grouping2d::ShapeClass::cone; break;
            case SynthObject::Kind::cup: o.expected = grouping2d::ShapeClass::cylinder; break;
            case SynthObject::Kind::bowl: break;  // no shape class of the grouping is a bowl: any class
          }
        }
      }
    } else {
      F.category = mosd_category(files[it]);
      if (!cats.empty() && !cats.count(F.category)) {
        progress.step("skip");
        continue;
      }
      F.lf = read_pcd_frame(files[it]);
      if (F.lf.labels.empty()) throw IoError(files[it], "has no label field: evaluation needs ground truth");
      F.name = std::filesystem::path(files[it]).filename().string();
      F.truth = scored_labels(F.lf);
      F.objects = gt_objects(F.truth);
      for (auto& o : F.objects) o.expected = expected_class_for_category(F.category);
    }
    ++frames;
    const auto plane = grouping2d::estimate_support_plane(F.lf.frame, dp.plane_inlier_m, dp.plane_min_share);
    // Without ROI one run scores all objects; with ROI one run per object scores that object.
    std::vector<std::vector<std::size_t>> runs;
    if (roi)
      for (std::size_t o = 0; o < F.objects.size(); ++o) runs.push_back({o});
    else
      runs.push_back({});
    std::size_t detected_last = 0;
    for (const auto& run : runs) {
      grouping2d::RgbdShapeDetector det = detector;
      std::vector<GtObject> objs = F.objects;
      if (roi) {
        const GtObject& o = F.objects[run[0]];
        det.params.grouping.attention = grouping2d::Roi{double(o.u0), double(o.v0), double(o.u1 - o.u0 + 1), double(o.v1 - o.v0 + 1)};
        objs = {o};
      }
      // Detection with the frame's plane, or (none found) on colour alone.
      const grouping2d::ShapeDetection D = plane ? det.detect(F.lf.frame, *plane, budget) : det.detect(color_image(F.lf.frame), budget);
      const std::optional<grouping2d::AnytimeGrouper>& grouper = D.grouper;
      // What a perfect selection would reach at the last budget: objects that some candidate
      // (unranked and unmasked, before the support region and the depth check) matches.
      std::vector<grouping2d::Shape> cands;
      std::vector<bool> reached(objs.size(), false);
      if (grouper) {
        cands = grouper->candidate_shapes();
        for (auto& c : cands)
          for (auto& q : c.outline) q *= grouper->scale();
        reached = objects_reached(cands, objs, F.truth);
        const auto n = std::size_t(std::count(reached.begin(), reached.end(), true));
        reachable += n;
        reachable_per_cat[F.category] += n;
      }
      for (std::size_t b = 0; b < budgets.size(); ++b) {
        const grouping2d::GroupingResult& snap = D.polls[b].grouping;
        ShapeScore s = score_shapes(snap.shapes, objs, F.truth);
        if (roi) {
          // Precision with attention: the shapes that overlap the attended object's box count.
          std::vector<grouping2d::Shape> near;
          for (const auto& sh : snap.shapes) {
            double cu = 0, cv = 0;
            for (const auto& q : sh.outline) cu += q.x(), cv += q.y();
            cu /= double(sh.outline.size()), cv /= double(sh.outline.size());
            if (cu >= objs[0].u0 && cu <= objs[0].u1 && cv >= objs[0].v0 && cv <= objs[0].v1) near.push_back(sh);
          }
          const ShapeScore sn = score_shapes(near, objs, F.truth);
          s.shapes = sn.shapes, s.correct = sn.correct, s.correct_any_class = sn.correct_any_class;
        }
        acc[b].total += s;
        acc[b].per_cat[F.category] += s;
        if (b + 1 == budgets.size()) {
          detected_last += s.detected;
          if (report && grouper) report->add(F.name, F.category, color_image(F.lf.frame), *grouper, snap, objs, s);
          if (grouper && !roi) {
            const LostObjects l = why_lost(*grouper, cands, reached, s, objs, F, snap, plane ? &*plane : nullptr, D.depth_check, dp);
            lost += l;
            lost_per_cat[F.category] += l;
          }
        }
        const std::vector<std::optional<grouping2d::LiftedShape>>& lifted = D.polls[b].lifted;
        for (std::size_t o = 0; o < objs.size(); ++o) {
          const int si = s.object_shape[o];
          if (si < 0 || !plane) continue;
          const auto& sh = snap.shapes[std::size_t(si)];
          if (sh.cls != grouping2d::ShapeClass::cuboid && sh.cls != grouping2d::ShapeClass::cylinder) continue;
          ++acc[b].lift_tried;
          const auto& L = lifted[std::size_t(si)];
          const auto L0 = grouping2d::lift_shape(sh, F.lf.frame.intrinsics, *plane, grouping2d::LiftOptions{0});
          if (!L || !L0) continue;
          const auto e = lift_error(*L, *plane, F.lf.frame, F.truth, objs[o].id);
          const auto e0 = lift_error(*L0, *plane, F.lf.frame, F.truth, objs[o].id);
          if (!e || !e0) continue;
          if (F.scene) {  // synthetic: against the object's exact box, which the generator knows
            const std::size_t k = std::size_t(objs[o].id) - 2;
            if (k < F.scene->objects.size()) {
              const ExactLiftError x = lift_error_exact(*L, true_box(*F.scene, k));
              acc[b].exact_centroid_err.push_back(x.centroid_m);
              acc[b].exact_size_err.push_back(x.size_m);
              if (sh.cls == grouping2d::ShapeClass::cuboid) acc[b].exact_yaw_err.push_back(x.yaw_rad);
            }
          }
          acc[b].centroid_err.push_back(e->centroid_m);
          acc[b].centroid_err_per_class[to_string(sh.cls)].push_back(e->centroid_m);
          acc[b].size_err.push_back(e->size_m);
          acc[b].plain_centroid_err.push_back(e0->centroid_m);
          acc[b].plain_size_err.push_back(e0->size_m);
          acc[b].stacked += L->support >= 0 ? 1 : 0;
          acc[b].raised += L->support < 0 && L->support_height > 0 ? 1 : 0;
        }
      }
    }
    pf.begin_object()
        .field("file", F.name)
        .field("category", F.category)
        .field("objects", double(F.objects.size()))
        .field("detected_at_last_budget", double(detected_last))
        .field("support_plane", plane.has_value())
        .end_object();
    progress.step(F.name);
  }
  pf.end_array();
  auto put = [](Json& j, const ShapeScore& s) {
    j.field("objects", double(s.objects))
        .field("shapes", double(s.shapes))
        .field("detection_rate", s.detection_rate())
        .field("precision", s.precision())
        .field("detection_rate_any_class", s.detection_rate_any_class())
        .field("precision_any_class", s.precision_any_class());
  };
  auto put_budget = [&](Json& j, std::size_t b) {
    const Acc& A = acc[b];
    j.field("budget_ms", budgets[b]);
    put(j, A.total);
    if (synth)
      j.field("exact_centroid_error_m", median_of(A.exact_centroid_err))
          .field("exact_size_error_m", median_of(A.exact_size_err))
          .field("exact_yaw_error_rad", median_of(A.exact_yaw_err));
    j.field("centroid_error_m", median_of(A.centroid_err))
        .field("size_error_m", median_of(A.size_err))
        .field("centroid_error_plain_lift_m", median_of(A.plain_centroid_err))
        .field("stacked", double(A.stacked))
        .field("raised", double(A.raised))
        .field("size_error_plain_lift_m", median_of(A.plain_size_err))
        .field("lifted", double(A.centroid_err.size()))
        .field("lift_attempted", double(A.lift_tried));
    j.key("centroid_error_m_per_class").begin_object();
    for (const auto& [c, e] : A.centroid_err_per_class)
      j.key(c).begin_object().field("median", median_of(e)).field("lifted", double(e.size())).end_object();
    j.end_object();
    j.key("per_category").begin_object();
    for (const auto& [c, s] : A.per_cat) {
      j.key(c).begin_object();
      put(j, s);
      j.end_object();
    }
    j.end_object();
  };
  Json j;
  j.begin_object()
      .field("stage", "shapes")
      .field("roi_from_gt", roi)
      .field("upright", dp.upright)
      .field("support_region", dp.support_region)
      .field("frames", double(frames))
      .field("source", synth ? std::string("synthetic") : a.get("data"));
  if (synth) j.field("synth_first", double(synth_first)).field("synth_last", double(synth_first + synth - 1));
  j.field("seed", double(seed))
      .field("stacking", dp.lift.stacking)
      .field("depth_support", depth_support)
      .field("depth_height", depth_support && dp.depth_support.cuboid_height)
      .field("depth_placement", depth_support && dp.depth_support.cuboid_fit)
      .field("depth_check", dp.use_depth_check)
      .field("depth_lines", dp.use_depth_lines)
      .field("rim_depth", dp.use_depth_lines && dp.upright && dp.depth_lines.rim_depth);
  if (a.has("steps")) j.field("steps", double(*budget.steps));
  if (dp.use_depth_check)
    j.field("depth_contrast", dp.depth_check.min_contrast)
        .field("depth_relative_significance", dp.depth_check.min_relative_significance)
        .field("connected_share", dp.depth_check.min_connected_share)
        .field("contrast_weight", dp.depth_check.contrast_weight);
  put_budget(j, budgets.size() - 1);  // top level: the last (largest) budget
  // The share of objects that some candidate (before the support region, ranking, masking and the depth check)
  // matches class-aware at the last budget: the detection a perfect selection would reach.
  const auto rate = [](std::size_t n, std::size_t of) { return of ? double(n) / double(of) : 0.0; };
  j.field("candidate_detection_rate", rate(reachable, acc.back().total.objects));
  j.key("candidate_detection_rate_per_category").begin_object();
  for (const auto& [c, s] : acc.back().per_cat) j.field(c, rate(reachable_per_cat[c], s.objects));
  j.end_object();
  auto put_lost = [&](const LostObjects& l) {
    j.begin_object()
        .field("off_region", double(l.off_region))
        .field("depth_check", double(l.depth_check))
        .field("masked", double(l.masked))
        .field("ranked", double(l.ranked))
        .end_object();
  };
  if (!roi) {
    j.key("lost_candidates");
    put_lost(lost);
    j.key("lost_candidates_per_category").begin_object();
    for (const auto& [c, l] : lost_per_cat) {
      j.key(c);
      put_lost(l);
    }
    j.end_object();
  }
  j.key("budgets").begin_array();
  for (std::size_t b = 0; b < budgets.size(); ++b) {
    j.begin_object();
    put_budget(j, b);
    j.end_object();
  }
  j.end_array();
  j.key("per_frame");
  std::string out = j.str() + pf.str() + "}";
  // centroid_m: agreement with the object's visible points; exact_m (synthetic): against its exact box.
  std::printf("%9s %8s %9s %9s %9s %9s %10s%s\n", "budget_ms", "objects", "detect %", "prec %", "det-any %", "prec-any%", "centroid_m",
              synth ? "    exact_m" : "");
  for (std::size_t b = 0; b < budgets.size(); ++b) {
    const auto& s = acc[b].total;
    std::printf("%9.0f %8zu %9.1f %9.1f %9.1f %9.1f %10.4f", budgets[b], s.objects, 100 * s.detection_rate(), 100 * s.precision(),
                100 * s.detection_rate_any_class(), 100 * s.precision_any_class(), median_of(acc[b].centroid_err));
    if (synth) std::printf(" %10.4f", median_of(acc[b].exact_centroid_err));
    std::printf("\n");
  }
  for (const auto& [c, s] : acc.back().per_cat)
    std::printf("  %-10s objects %3zu  detect %5.1f %%  precision %5.1f %%  some candidate %5.1f %%\n", c.c_str(), s.objects,
                100 * s.detection_rate(), 100 * s.precision(), 100 * rate(reachable_per_cat[c], s.objects));
  std::printf("  some candidate matches %.1f %% of the objects at %g ms (a perfect selection's detection)\n",
              100 * rate(reachable, acc.back().total.objects), budgets.back());
  if (!roi)
    std::printf(
        "  of those not detected (%zu): every matching candidate off the support region %zu, rejected by the depth check %zu, masked by a "
        "reported shape %zu; ranked out or not weighed in time %zu\n",
        lost.total(), lost.off_region, lost.depth_check, lost.masked, lost.ranked);
  if (a.has("json")) {
    std::ofstream f(a.get("json"));
    if (!f) throw IoError(a.get("json"), "cannot open for writing");
    f << out << '\n';
  }
  if (report) {
    std::vector<ShapeScore> totals;
    for (const auto& A : acc) totals.push_back(A.total);
    const std::string title =
        "gestalt eval --stage shapes: " + std::to_string(frames) + " frames of " + (synth ? std::string("synthetic scenes") : a.get("data"));
    std::printf("report: %s\n", report->write(title, a.has("steps") ? std::vector<double>{0} : budgets, totals, acc.back().per_cat).c_str());
  }
  return 0;
}

}  // namespace gestalt::cli
