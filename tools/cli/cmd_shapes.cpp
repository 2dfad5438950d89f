// gestalt shapes: the RGB-D shape pipeline (grouping2d::RgbdShapeDetector) on one image.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>

#include "args.hpp"
#include "commands.hpp"
#include "frame_input.hpp"
#include "gestalt/grouping2d/draw.hpp"
#include "gestalt/grouping2d/rgbd_shape_detector.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/io/png.hpp"
#include "gestalt/synth/scene.hpp"
#include "json.hpp"
#include "shape_options.hpp"
#ifdef GESTALT_HAVE_OPENCV
#include <opencv2/imgcodecs.hpp>
#endif

namespace gestalt::cli {
namespace {

void json_points(Json& j, const std::string& key, const std::vector<grouping2d::Vec2>& p) {
  j.key(key).begin_array();
  for (const auto& q : p) j.begin_array().value(q.x()).value(q.y()).end_array();
  j.end_array();
}

void json_vec3(Json& j, const std::string& key, const Eigen::Vector3d& v) {
  j.key(key).begin_array().value(v.x()).value(v.y()).value(v.z()).end_array();
}

Image<Rgb8> read_image(const std::string& in) {
#ifdef GESTALT_HAVE_OPENCV
  const cv::Mat bgr = cv::imread(in, cv::IMREAD_COLOR);
  if (bgr.empty()) throw IoError(in, "cannot read image");
  Image<Rgb8> color(bgr.cols, bgr.rows);
  for (int v = 0; v < bgr.rows; ++v)
    for (int u = 0; u < bgr.cols; ++u) {
      const cv::Vec3b c = bgr.at<cv::Vec3b>(v, u);
      color(u, v) = Rgb8{c[2], c[1], c[0]};
    }
  return color;
#else
  throw UsageError("reading '" + in + "' needs the OpenCV adapters (this build has none); give a .pcd file");
#endif
}

std::optional<grouping2d::SupportPlane> parse_plane(const Args& a) {
  if (!a.has("plane")) return std::nullopt;
  const auto p = parse_number_list(a.get("plane"), "--plane");
  if (p.size() != 4) throw UsageError("--plane needs NX,NY,NZ,D");
  Eigen::Vector3d n(p[0], p[1], p[2]);
  if (!(n.norm() > 0)) throw UsageError("--plane normal must be non-zero");
  double d = p[3] / n.norm();
  n.normalize();
  if (d < 0) n = -n, d = -d;
  return grouping2d::SupportPlane{n, d};
}

}  // namespace

int cmd_shapes(int argc, char** argv) {
  Args a("shapes",
         "Detect cuboids, cylinders, cones and spheres in a colour image by anytime perceptual grouping\n"
         "(grouping2d::RgbdShapeDetector, the pipeline gestalt eval --stage shapes measures).\n"
         "INPUT is a .pcd (colour + depth: the support plane is estimated for 3D lifting)"
#ifdef GESTALT_HAVE_OPENCV
         " or an image file (PNG, JPEG; with --depth an RGB-D pair like a .pcd, else lifted only with --plane)"
#endif
         "; without INPUT the embedded synthetic scene is used.\n"
         "Writes DIR/<name>_shapes.png (search lines grey, closures yellow, rectangles blue, cuboids red,\n"
         "cylinders green, cones orange, spheres magenta) and DIR/<name>_shapes.json.");
  a.positional("INPUT", "image or .pcd file", false)
      .option("budget-ms", "MS", "time budget of the whole grouping (milliseconds)", "300")
      .option("steps", "N", "step budget instead of a time budget (reproducible)")
      .option("roi", "X,Y,W,H", "attention region (pixels)")
      .option("plane", "NX,NY,NZ,D", "support plane n.X + d = 0 in camera coordinates (instead of estimating it from depth)");
  add_shape_options(a, "");
  add_frame_input_options(a);
  a.option("out", "DIR", "output folder (created)", ".");
  if (!a.parse(argc, argv)) return 0;
  grouping2d::RgbdShapeDetector det = shape_detector_from(a);
  if (a.has("roi")) {
    const auto r = parse_number_list(a.get("roi"), "--roi");
    if (r.size() != 4 || r[2] < 0 || r[3] < 0) throw UsageError("--roi needs X,Y,W,H with W, H >= 0");
    det.params.grouping.attention = grouping2d::Roi{r[0], r[1], r[2], r[3]};
  }
  grouping2d::Budget budget;
  if (a.has("steps")) {
    const long n = a.get_int("steps");
    if (n < 0) throw UsageError("--steps must be >= 0");
    budget = grouping2d::Budget::step_count(std::size_t(n));
  } else {
    const double ms = a.get_double("budget-ms");
    if (!(ms >= 0)) throw UsageError("--budget-ms must be >= 0");
    budget = grouping2d::Budget::milliseconds(ms);
  }
  const std::optional<grouping2d::SupportPlane> given = parse_plane(a);
  std::optional<RgbdFrame> frame;
  Image<Rgb8> color;
  std::string name;
  if (a.has("INPUT")) {
    const std::string in = a.get("INPUT");
    name = std::filesystem::path(in).stem().string();
    if (!is_image_input(in) || a.has("depth"))
      frame = read_frame_input(a, in).frame;
    else
      color = read_image(in);
  } else {
    frame = synth_frame(det.params.grouping.seed).frame;
    name = "synth_" + std::to_string(det.params.grouping.seed);
  }
  if (frame) color = color_image(*frame);
  const grouping2d::ShapeDetection d =
      frame ? (given ? det.detect(*frame, *given, budget) : det.detect(*frame, budget)) : det.detect(color, budget, given, Intrinsics::kinect());
  const grouping2d::GroupingResult& r = d.last().grouping;
  const std::string dir = a.get("out");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir, "cannot create output folder: " + ec.message());
  Image<Rgb8> overlay = color;
  grouping2d::draw_grouping(overlay, *d.grouper, r);
  write_png_rgb(dir + "/" + name + "_shapes.png", overlay);
  Json j;
  j.begin_object()
      .field("input", a.has("INPUT") ? a.get("INPUT") : name)
      .field("width", double(color.width()))
      .field("height", double(color.height()))
      .field("ms", d.ms)
      .field("steps", double(r.steps))
      .field("exhausted", r.exhausted)
      .field("lines", double(r.lines))
      .field("arcs", double(r.arcs))
      .field("ellipses", double(r.ellipses))
      .field("junctions", double(r.junctions))
      .field("closures", double(r.closures.size()))
      .field("rectangles", double(r.rectangles.size()))
      .field("support_plane_found", d.plane.has_value())
      .field("upright", d.upright)
      .field("support_region", d.support_region)
      .field("depth_check", d.depth_check)
      .field("depth_lines", d.depth_lines)
      .field("rim_depth", d.rim_depth);
  j.key("shapes").begin_array();
  std::printf("%s: %zu shapes in %.1f ms (%zu steps; %zu lines, %zu arcs, %zu ellipses, %zu junctions, %zu closures, %zu rectangles)\n", name.c_str(),
              r.shapes.size(), d.ms, r.steps, r.lines, r.arcs, r.ellipses, r.junctions, r.closures.size(), r.rectangles.size());
  for (std::size_t si = 0; si < r.shapes.size(); ++si) {
    const grouping2d::Shape& s = r.shapes[si];
    j.begin_object().field("class", grouping2d::to_string(s.cls)).field("significance", s.significance);
    json_points(j, "outline", s.outline);
    json_points(j, "corners", s.corners);
    if (s.cls != grouping2d::ShapeClass::cuboid)
      j.key("ellipse")
          .begin_object()
          .field("u", s.ellipse.centre.x())
          .field("v", s.ellipse.centre.y())
          .field("a", s.ellipse.a)
          .field("b", s.ellipse.b)
          .field("angle", s.ellipse.angle)
          .end_object();
    const std::optional<grouping2d::LiftedShape>& L = d.lifted()[si];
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
    std::printf("  %-8s significance %7.1f", grouping2d::to_string(s.cls), s.significance);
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

}  // namespace gestalt::cli
