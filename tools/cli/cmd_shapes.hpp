#pragma once
// gestalt shapes (2D anytime grouping of one image) and gestalt eval --stage shapes.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "args.hpp"
#include "gestalt/eval/mosd.hpp"
#include "gestalt/eval/shapes.hpp"
#include "gestalt/grouping2d/draw.hpp"
#include "gestalt/grouping2d/grouper.hpp"
#include "gestalt/grouping2d/lift.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/io/png.hpp"
#include "gestalt/learn/svm_io.hpp"
#include "gestalt/signal/image_filters.hpp"
#include "gestalt/synth/scene.hpp"
#include "json.hpp"
#include "progress.hpp"
#ifdef GESTALT_HAVE_OPENCV
#include <opencv2/imgcodecs.hpp>
#endif

namespace gestalt::cli {

inline std::vector<double> parse_number_list(const std::string& s, const std::string& what) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || end == item.c_str() || *end != '\0' || !std::isfinite(x)) throw UsageError(what + ": '" + item + "' is not a number");
    v.push_back(x);
  }
  if (v.empty()) throw UsageError(what + ": empty list");
  return v;
}

inline const char* shape_name(grouping2d::ShapeClass c) { return grouping2d::to_string(c); }

inline void json_points(Json& j, const std::string& key, const std::vector<grouping2d::Vec2>& p) {
  j.key(key).begin_array();
  for (const auto& q : p) j.begin_array().value(q.x()).value(q.y()).end_array();
  j.end_array();
}

inline void json_vec3(Json& j, const std::string& key, const Eigen::Vector3d& v) {
  j.key(key).begin_array().value(v.x()).value(v.y()).value(v.z()).end_array();
}

inline int cmd_shapes(int argc, char** argv) {
  Args a("shapes", "Detect cuboids, cylinders, cones and spheres in a colour image by anytime perceptual grouping.\n"
                   "INPUT is a .pcd (colour + depth: the support plane is estimated for 3D lifting)"
#ifdef GESTALT_HAVE_OPENCV
                   " or an image file (PNG, JPEG; lifted only with --plane)"
#endif
                   "; without INPUT the embedded synthetic scene is used.\n"
                   "Writes DIR/<name>_shapes.png (search lines grey, closures yellow, rectangles blue, cuboids red,\n"
                   "cylinders green, cones orange, spheres magenta) and DIR/<name>_shapes.json.");
  a.positional("INPUT", "image or .pcd file", false)
      .option("budget-ms", "MS", "time budget of the whole grouping (milliseconds)", "300")
      .option("steps", "N", "step budget instead of a time budget (reproducible)")
      .option("roi", "X,Y,W,H", "attention region (pixels)")
      .option("plane", "NX,NY,NZ,D", "support plane n.X + d = 0 in camera coordinates (instead of estimating it from depth)")
      .flag("no-upright", "do not require cylinder and cone rims to fit the support plane (used by default when it is known)")
      .flag("no-support-region", "report shapes off the support plane's region too (by default, with depth, shapes must stand on it)")
      .flag("no-lift-refine", "lift cuboids by the ray-plane intersections alone, without refining them against their outline")
      .flag("stacking", "let a shape stand on the top of a lifted box below it instead of the support plane (LiftOptions::stacking)")
      .flag("no-depth-support", "with depth, lift every shape onto the support plane itself, not onto the surface depth shows under it (support_height)")
      .flag("no-depth-height", "with depth, lift cuboids with the height their outline gives, not the one depth shows inside it (DepthSupportOptions::cuboid_height)")
      .flag("no-depth-placement", "with depth, place cuboids by their outline alone, not by the depth of their faces (DepthSupportOptions::cuboid_ground, cuboid_fit, cuboid_extent)")
      .flag("no-depth-check", "report shapes whose outline shows no depth boundary too (by default, with depth, they are dropped: grouping2d::DepthCheck)")
      .flag("no-depth-lines", "group the colour edges' lines alone (by default, with depth, the straight object outlines depth shows are added: grouping2d::depth_lines)")
      .flag("no-rim-depth", "do not measure rim cylinders' heights in depth (by default, with depth and upright, GroupingParams::rim_depth)")
      .option("seed", "N", "random seed of the grouping (and of the synthetic scene)", "1")
      .option("out", "DIR", "output folder (created)", ".");
  if (!a.parse(argc, argv)) return 0;
  Image<Rgb8> color;
  std::optional<RgbdFrame> frame;
  std::string name;
  const long seed = a.get_int("seed");
  if (seed < 0) throw UsageError("--seed must be >= 0");
  if (a.has("INPUT")) {
    const std::string in = a.get("INPUT");
    name = std::filesystem::path(in).stem().string();
    std::string ext = std::filesystem::path(in).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".pcd") {
      frame = read_pcd_frame(in).frame;
    } else {
#ifdef GESTALT_HAVE_OPENCV
      const cv::Mat bgr = cv::imread(in, cv::IMREAD_COLOR);
      if (bgr.empty()) throw IoError(in, "cannot read image");
      color.resize(bgr.cols, bgr.rows);
      for (int v = 0; v < bgr.rows; ++v)
        for (int u = 0; u < bgr.cols; ++u) {
          const cv::Vec3b c = bgr.at<cv::Vec3b>(v, u);
          color(u, v) = Rgb8{c[2], c[1], c[0]};
        }
#else
      throw UsageError("reading '" + in + "' needs the OpenCV adapters (this build has none); give a .pcd file");
#endif
    }
  } else {
    frame = synth_frame(std::uint64_t(seed)).frame;
    name = "synth_" + std::to_string(seed);
  }
  if (frame) color = color_image(*frame);
  grouping2d::GroupingParams gp;
  gp.seed = std::uint64_t(seed);
  if (a.has("roi")) {
    const auto r = parse_number_list(a.get("roi"), "--roi");
    if (r.size() != 4 || r[2] < 0 || r[3] < 0) throw UsageError("--roi needs X,Y,W,H with W, H >= 0");
    gp.attention = grouping2d::Roi{r[0], r[1], r[2], r[3]};
  }
  std::optional<grouping2d::SupportPlane> plane;
  if (a.has("plane")) {
    const auto p = parse_number_list(a.get("plane"), "--plane");
    if (p.size() != 4) throw UsageError("--plane needs NX,NY,NZ,D");
    Eigen::Vector3d n(p[0], p[1], p[2]);
    if (!(n.norm() > 0)) throw UsageError("--plane normal must be non-zero");
    double d = p[3] / n.norm();
    n.normalize();
    if (d < 0) n = -n, d = -d;
    plane = grouping2d::SupportPlane{n, d};
  } else if (frame) {
    plane = grouping2d::estimate_support_plane(*frame);
  }
  const Intrinsics K = frame ? frame->intrinsics : Intrinsics::kinect();
  if (plane && !a.has("no-upright")) gp.upright = grouping2d::GroupingParams::Upright{K, plane->n};
  if (plane && frame && !a.has("no-support-region")) gp.support_region = grouping2d::support_region(*frame, *plane);
  const auto t0 = std::chrono::steady_clock::now();
  const bool use_depth_lines = plane && frame && !a.has("no-depth-lines");
  if (gp.upright && frame && !a.has("no-rim-depth")) gp.rim_depth = std::make_shared<const grouping2d::GroupingParams::RimDepth>(grouping2d::rim_depth(*frame, *plane));
  grouping2d::AnytimeGrouper g = use_depth_lines ? grouping2d::AnytimeGrouper(color, gp.rim_depth ? grouping2d::depth_lines(gp.rim_depth->outline) : grouping2d::depth_lines(*frame, *plane), gp)
                                                 : grouping2d::AnytimeGrouper(color, gp);
  if (a.has("steps")) {
    const long n = a.get_int("steps");
    if (n < 0) throw UsageError("--steps must be >= 0");
    g.run_steps(std::size_t(n));
  } else {
    const double budget = a.get_double("budget-ms");
    if (!(budget >= 0)) throw UsageError("--budget-ms must be >= 0");
    const double used = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    g.run_for(budget - used);
  }
  const bool depth_check = plane && frame && !a.has("no-depth-check");
  const grouping2d::GroupingResult r = depth_check ? g.results(grouping2d::DepthCheck(*frame, *plane)) : g.results();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();  // the poll included
  const std::string dir = a.get("out");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir, "cannot create output folder: " + ec.message());
  Image<Rgb8> overlay = color;
  grouping2d::draw_grouping(overlay, g, r);
  write_png_rgb(dir + "/" + name + "_shapes.png", overlay);
  Json j;
  j.begin_object().field("input", a.has("INPUT") ? a.get("INPUT") : name).field("width", double(color.width())).field("height", double(color.height()))
      .field("ms", ms).field("steps", double(r.steps)).field("exhausted", r.exhausted).field("lines", double(r.lines)).field("arcs", double(r.arcs))
      .field("ellipses", double(r.ellipses)).field("junctions", double(r.junctions)).field("closures", double(r.closures.size()))
      .field("rectangles", double(r.rectangles.size())).field("support_plane_found", plane.has_value())
      .field("upright", gp.upright.has_value()).field("support_region", !gp.support_region.empty())
      .field("depth_check", depth_check).field("depth_lines", use_depth_lines).field("rim_depth", gp.rim_depth != nullptr);
  grouping2d::LiftOptions lift_opt;
  if (a.has("no-lift-refine")) lift_opt.refine_iterations = 0;
  lift_opt.stacking = a.has("stacking");
  std::vector<std::optional<grouping2d::LiftedShape>> lifted(r.shapes.size());
  const bool depth_support = plane && frame && !lift_opt.stacking && !a.has("no-depth-support");
  grouping2d::DepthSupportOptions ds_opt;
  ds_opt.cuboid_height = !a.has("no-depth-height");
  ds_opt.cuboid_ground = ds_opt.cuboid_fit = ds_opt.cuboid_extent = !a.has("no-depth-placement");
  if (depth_support)
    lifted = grouping2d::lift_shapes(r.shapes, *frame, *plane, lift_opt, ds_opt);
  else if (plane)
    lifted = grouping2d::lift_shapes(r.shapes, K, *plane, lift_opt);
  j.key("shapes").begin_array();
  std::printf("%s: %zu shapes in %.1f ms (%zu steps; %zu lines, %zu arcs, %zu ellipses, %zu junctions, %zu closures, %zu rectangles)\n", name.c_str(),
              r.shapes.size(), ms, r.steps, r.lines, r.arcs, r.ellipses, r.junctions, r.closures.size(), r.rectangles.size());
  for (std::size_t si = 0; si < r.shapes.size(); ++si) {
    const grouping2d::Shape& s = r.shapes[si];
    j.begin_object().field("class", shape_name(s.cls)).field("significance", s.significance);
    json_points(j, "outline", s.outline);
    json_points(j, "corners", s.corners);
    if (s.cls != grouping2d::ShapeClass::cuboid)
      j.key("ellipse").begin_object().field("u", s.ellipse.centre.x()).field("v", s.ellipse.centre.y()).field("a", s.ellipse.a).field("b", s.ellipse.b)
          .field("angle", s.ellipse.angle).end_object();
    const std::optional<grouping2d::LiftedShape>& L = lifted[si];
    if (L) {
      j.key("lifted").begin_object();
      j.field("support", double(L->support)).field("support_height_m", L->support_height);
      json_vec3(j, "centroid_m", L->centroid);
      json_vec3(j, "size_m", L->size);
      json_vec3(j, "up", L->axes.col(2));
      json_vec3(j, "axis_1", L->axes.col(0));
      j.end_object();
    }
    j.end_object();
    std::printf("  %-8s significance %7.1f", shape_name(s.cls), s.significance);
    if (L)
      std::printf("  centroid (%.3f, %.3f, %.3f) m  size %.3f x %.3f x %.3f m", L->centroid.x(), L->centroid.y(), L->centroid.z(), L->size.x(),
                  L->size.y(), L->size.z());
    if (L && L->support >= 0) std::printf("  on shape %d", L->support);
    if (L && L->support < 0 && L->support_height > 0) std::printf("  on a surface %.3f m above the plane", L->support_height);
    std::printf("\n");
  }
  j.end_array().end_object();
  gestalt::detail::write_text_file(dir + "/" + name + "_shapes.json", j.str() + "\n");
  return 0;
}

/// One evaluated frame: image, ground truth, category, expected classes.
struct ShapeEvalFrame {
  std::string name, category;
  LabeledFrame lf;
  std::vector<GtObject> objects;
};

inline std::optional<grouping2d::ShapeClass> expected_class_for_category(const std::string& cat) {
  if (cat == "boxes" || cat == "stacked") return grouping2d::ShapeClass::cuboid;
  if (cat == "cylindric") return grouping2d::ShapeClass::cylinder;
  return std::nullopt;
}

inline double median_of(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

inline int eval_shapes(const Args& a) {
  const std::vector<double> budgets = parse_number_list(a.get("budget-ms"), "--budget-ms");
  for (std::size_t k = 0; k < budgets.size(); ++k)
    if (budgets[k] < 0 || (k && budgets[k] < budgets[k - 1])) throw UsageError("--budget-ms: budgets must be >= 0 and ascending");
  const bool roi = a.has("roi-from-gt");
  const bool upright = !a.has("no-upright");
  const bool on_support = !a.has("no-support-region");
  grouping2d::LiftOptions lift_opt;
  lift_opt.stacking = a.has("stacking");
  const bool depth_support = !lift_opt.stacking && !a.has("no-depth-support");
  grouping2d::DepthSupportOptions ds_opt;
  ds_opt.cuboid_height = !a.has("no-depth-height");
  ds_opt.cuboid_ground = ds_opt.cuboid_fit = ds_opt.cuboid_extent = !a.has("no-depth-placement");
  const bool depth_check = !a.has("no-depth-check");
  const bool use_depth_lines = !a.has("no-depth-lines");
  grouping2d::DepthLineOptions dl_opt;
  dl_opt.rim_depth = !a.has("no-rim-depth");
  grouping2d::DepthCheckOptions dc_opt;
  dc_opt.min_contrast = a.get_double("depth-contrast");
  if (!(dc_opt.min_contrast >= 0 && dc_opt.min_contrast <= 1)) throw UsageError("--depth-contrast must be in [0, 1]");
  dc_opt.min_connected_share = a.get_double("connected-share");
  if (!(dc_opt.min_connected_share >= 0 && dc_opt.min_connected_share <= 1)) throw UsageError("--connected-share must be in [0, 1]");
  dc_opt.contrast_weight = a.get_double("contrast-weight");
  if (!(dc_opt.contrast_weight >= 0 && std::isfinite(dc_opt.contrast_weight))) throw UsageError("--contrast-weight must be finite and >= 0");
  std::vector<std::string> files;
  long synth = 0;
  if (a.has("synth")) {
    synth = a.get_int("synth");
    if (synth <= 0) throw UsageError("--synth must be > 0");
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
  grouping2d::GroupingParams gp;
  const long seed = a.get_int("seed");
  if (seed < 0) throw UsageError("--seed must be >= 0");
  gp.seed = std::uint64_t(seed);
  if (a.has("min-relative-significance")) {
    gp.min_relative_significance = a.get_double("min-relative-significance");
    if (!(gp.min_relative_significance >= 0 && gp.min_relative_significance <= 1)) throw UsageError("--min-relative-significance must be in [0, 1]");
    dc_opt.min_relative_significance = gp.min_relative_significance;  // the depth check's cut too
  }
  struct Acc {
    ShapeScore total;
    std::map<std::string, ShapeScore> per_cat;
    std::vector<double> centroid_err, size_err;
    std::vector<double> plain_centroid_err, plain_size_err;  // the same shapes lifted alone onto the plane, without refinement
    std::size_t lift_tried = 0, stacked = 0, raised = 0;  // raised: lifted onto the surface depth shows under it
    std::map<std::string, std::vector<double>> centroid_err_per_class;  // cuboid, cylinder
  };
  std::vector<Acc> acc(budgets.size());
  std::size_t reachable = 0;  // objects some candidate matches at the last budget
  std::map<std::string, std::size_t> reachable_per_cat;
  std::size_t frames = 0;
  const std::size_t n_items = synth ? std::size_t(synth) : files.size();
  Progress progress(n_items);
  Json pf;
  pf.begin_array();
  for (std::size_t it = 0; it < n_items; ++it) {
    ShapeEvalFrame F;
    if (synth) {
      const auto scene = make_synth_scene(std::uint64_t(it + 1));
      F.lf = render_synth_scene(scene, std::uint64_t(it + 1));
      F.name = "synth_" + std::to_string(it + 1);
      F.category = "synthetic";
      F.objects = gt_objects(F.lf.labels);
      for (auto& o : F.objects) {
        const std::size_t k = std::size_t(o.id) - 2;
        if (k < scene.objects.size()) {
          switch (scene.objects[k].kind) {
            case SynthObject::Kind::box: o.expected = grouping2d::ShapeClass::cuboid; break;
            case SynthObject::Kind::cylinder: o.expected = grouping2d::ShapeClass::cylinder; break;
            case SynthObject::Kind::sphere: o.expected = grouping2d::ShapeClass::sphere; break;
            case SynthObject::Kind::cone: o.expected = grouping2d::ShapeClass::cone; break;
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
      F.objects = gt_objects(F.lf.labels);
      for (auto& o : F.objects) o.expected = expected_class_for_category(F.category);
    }
    ++frames;
    const Image<Rgb8> color = color_image(F.lf.frame);
    const auto plane = grouping2d::estimate_support_plane(F.lf.frame);
    const std::vector<grouping2d::Vec2> region = plane ? grouping2d::support_region(F.lf.frame, *plane) : std::vector<grouping2d::Vec2>{};
    // Without ROI one run scores all objects; with ROI one run per object scores that object.
    std::vector<std::vector<std::size_t>> runs;
    if (roi)
      for (std::size_t o = 0; o < F.objects.size(); ++o) runs.push_back({o});
    else
      runs.push_back({});
    std::size_t detected_last = 0;
    for (const auto& run : runs) {
      grouping2d::GroupingParams p = gp;
      if (plane && upright) p.upright = grouping2d::GroupingParams::Upright{F.lf.frame.intrinsics, plane->n};
      if (plane && on_support) p.support_region = region;
      std::vector<GtObject> objs = F.objects;
      if (roi) {
        const GtObject& o = F.objects[run[0]];
        p.attention = grouping2d::Roi{double(o.u0), double(o.v0), double(o.u1 - o.u0 + 1), double(o.v1 - o.v0 + 1)};
        objs = {o};
      }
      std::vector<grouping2d::GroupingResult> snaps;
      std::optional<grouping2d::AnytimeGrouper> grouper;
      const auto accept_all = [](std::size_t, const grouping2d::Shape&) { return true; };
      if (depth_check && plane && use_depth_lines)
        snaps = grouping2d::detect_shapes_anytime(color, F.lf.frame, *plane, budgets, p, &grouper, grouping2d::DepthCheck(F.lf.frame, *plane, dc_opt), dl_opt);
      else if (depth_check && plane)
        snaps = grouping2d::detect_shapes_anytime(color, budgets, p, &grouper, grouping2d::DepthCheck(F.lf.frame, *plane, dc_opt));
      else if (plane && use_depth_lines)
        snaps = grouping2d::detect_shapes_anytime(color, F.lf.frame, *plane, budgets, p, &grouper, accept_all, dl_opt);
      else
        snaps = grouping2d::detect_shapes_anytime(color, budgets, p, &grouper);
      // What a perfect selection would reach at the last budget: objects that some candidate
      // (unranked and unmasked, before the support region and the depth check) matches.
      if (grouper) {
        std::vector<grouping2d::Shape> cands = grouper->candidate_shapes();
        for (auto& c : cands)
          for (auto& q : c.outline) q *= grouper->scale();
        const std::vector<bool> reached = objects_reached(cands, objs, F.lf.labels);
        const auto n = std::size_t(std::count(reached.begin(), reached.end(), true));
        reachable += n;
        reachable_per_cat[F.category] += n;
      }
      for (std::size_t b = 0; b < budgets.size(); ++b) {
        ShapeScore s = score_shapes(snaps[b].shapes, objs, F.lf.labels);
        if (roi) {
          // Precision with attention: the shapes that overlap the attended object's box count.
          std::vector<grouping2d::Shape> near;
          for (const auto& sh : snaps[b].shapes) {
            double cu = 0, cv = 0;
            for (const auto& q : sh.outline) cu += q.x(), cv += q.y();
            cu /= double(sh.outline.size()), cv /= double(sh.outline.size());
            if (cu >= objs[0].u0 && cu <= objs[0].u1 && cv >= objs[0].v0 && cv <= objs[0].v1) near.push_back(sh);
          }
          const ShapeScore sn = score_shapes(near, objs, F.lf.labels);
          s.shapes = sn.shapes, s.correct = sn.correct, s.correct_any_class = sn.correct_any_class;
        }
        acc[b].total += s;
        acc[b].per_cat[F.category] += s;
        if (b + 1 == budgets.size()) detected_last += s.detected;
        std::vector<std::optional<grouping2d::LiftedShape>> lifted;
        if (plane && depth_support)
          lifted = grouping2d::lift_shapes(snaps[b].shapes, F.lf.frame, *plane, lift_opt, ds_opt);
        else if (plane)
          lifted = grouping2d::lift_shapes(snaps[b].shapes, F.lf.frame.intrinsics, *plane, lift_opt);
        for (std::size_t o = 0; o < objs.size(); ++o) {
          const int si = s.object_shape[o];
          if (si < 0 || !plane) continue;
          const auto& sh = snaps[b].shapes[std::size_t(si)];
          if (sh.cls != grouping2d::ShapeClass::cuboid && sh.cls != grouping2d::ShapeClass::cylinder) continue;
          ++acc[b].lift_tried;
          const auto& L = lifted[std::size_t(si)];
          const auto L0 = grouping2d::lift_shape(sh, F.lf.frame.intrinsics, *plane, grouping2d::LiftOptions{0});
          if (!L || !L0) continue;
          const auto e = lift_error(*L, *plane, F.lf.frame, F.lf.labels, objs[o].id);
          const auto e0 = lift_error(*L0, *plane, F.lf.frame, F.lf.labels, objs[o].id);
          if (!e || !e0) continue;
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
    pf.begin_object().field("file", F.name).field("category", F.category).field("objects", double(F.objects.size()))
        .field("detected_at_last_budget", double(detected_last)).field("support_plane", plane.has_value()).end_object();
    progress.step(F.name);
  }
  pf.end_array();
  auto put = [](Json& j, const ShapeScore& s) {
    j.field("objects", double(s.objects)).field("shapes", double(s.shapes)).field("detection_rate", s.detection_rate()).field("precision", s.precision())
        .field("detection_rate_any_class", s.detection_rate_any_class()).field("precision_any_class", s.precision_any_class());
  };
  auto put_budget = [&](Json& j, std::size_t b) {
    const Acc& A = acc[b];
    j.field("budget_ms", budgets[b]);
    put(j, A.total);
    j.field("centroid_error_m", median_of(A.centroid_err)).field("size_error_m", median_of(A.size_err))
        .field("centroid_error_plain_lift_m", median_of(A.plain_centroid_err)).field("stacked", double(A.stacked)).field("raised", double(A.raised)).field("size_error_plain_lift_m", median_of(A.plain_size_err))
        .field("lifted", double(A.centroid_err.size())).field("lift_attempted", double(A.lift_tried));
    j.key("centroid_error_m_per_class").begin_object();
    for (const auto& [c, e] : A.centroid_err_per_class) j.key(c).begin_object().field("median", median_of(e)).field("lifted", double(e.size())).end_object();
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
  j.begin_object().field("stage", "shapes").field("roi_from_gt", roi).field("upright", upright).field("support_region", on_support).field("frames", double(frames))
      .field("source", synth ? std::string("synthetic") : a.get("data")).field("seed", double(seed)).field("stacking", lift_opt.stacking).field("depth_support", depth_support).field("depth_height", depth_support && ds_opt.cuboid_height).field("depth_placement", depth_support && ds_opt.cuboid_fit)
      .field("depth_check", depth_check).field("depth_lines", use_depth_lines).field("rim_depth", use_depth_lines && upright && dl_opt.rim_depth);
  if (depth_check) j.field("depth_contrast", dc_opt.min_contrast).field("depth_relative_significance", dc_opt.min_relative_significance).field("connected_share", dc_opt.min_connected_share).field("contrast_weight", dc_opt.contrast_weight);
  put_budget(j, budgets.size() - 1);  // top level: the last (largest) budget
  // The share of objects that some candidate (before the support region, ranking, masking and the depth check)
  // matches class-aware at the last budget: the detection a perfect selection would reach.
  const auto rate = [](std::size_t n, std::size_t of) { return of ? double(n) / double(of) : 0.0; };
  j.field("candidate_detection_rate", rate(reachable, acc.back().total.objects));
  j.key("candidate_detection_rate_per_category").begin_object();
  for (const auto& [c, s] : acc.back().per_cat) j.field(c, rate(reachable_per_cat[c], s.objects));
  j.end_object();
  j.key("budgets").begin_array();
  for (std::size_t b = 0; b < budgets.size(); ++b) {
    j.begin_object();
    put_budget(j, b);
    j.end_object();
  }
  j.end_array();
  j.key("per_frame");
  std::string out = j.str() + pf.str() + "}";
  std::printf("%9s %8s %9s %9s %9s %9s %10s\n", "budget_ms", "objects", "detect %", "prec %", "det-any %", "prec-any%", "centroid_m");
  for (std::size_t b = 0; b < budgets.size(); ++b) {
    const auto& s = acc[b].total;
    std::printf("%9.0f %8zu %9.1f %9.1f %9.1f %9.1f %10.4f\n", budgets[b], s.objects, 100 * s.detection_rate(), 100 * s.precision(),
                100 * s.detection_rate_any_class(), 100 * s.precision_any_class(), median_of(acc[b].centroid_err));
  }
  for (const auto& [c, s] : acc.back().per_cat)
    std::printf("  %-10s objects %3zu  detect %5.1f %%  precision %5.1f %%  some candidate %5.1f %%\n", c.c_str(), s.objects, 100 * s.detection_rate(), 100 * s.precision(),
                100 * rate(reachable_per_cat[c], s.objects));
  std::printf("  some candidate matches %.1f %% of the objects at %g ms (a perfect selection's detection)\n", 100 * rate(reachable, acc.back().total.objects), budgets.back());
  if (a.has("json")) {
    std::ofstream f(a.get("json"));
    if (!f) throw IoError(a.get("json"), "cannot open for writing");
    f << out << '\n';
  }
  return 0;
}

}  // namespace gestalt::cli
