// gestalt's Python module (gestalt._gestalt; `import gestalt` re-exports it): frames from numpy
// arrays without copying where the layout allows, the default segmenter loaded from a model
// folder, its objects as Python objects, the evaluation metrics of `gestalt eval`, and the 2D
// shape detector with a budget. segment() and detect_shapes() release the GIL, so Python threads
// segment in parallel (each call takes a Workspace from the Segmenter's pool).
#include <array>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <mutex>
#include <string>
#include <vector>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "../keep_freed_memory.hpp"
#include "gestalt/eval/ground_truth.hpp"
#include "gestalt/eval/objects.hpp"
#include "gestalt/grouping2d/rgbd_shape_detector.hpp"
#include "gestalt/io/camera.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/io/png.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/primitive/bspline_surface.hpp"
#include "gestalt/synth/scene.hpp"

namespace py = pybind11;
using namespace gestalt;

namespace {

using Seg = Segmenter<>;

/// An RgbdFrame with what it views kept alive: the numpy arrays it was made from (a view), or
/// nothing (an owning frame, from read_pcd or synth).
struct PyFrame {
  RgbdFrame frame;
  py::object points_owner, colors_owner;
  LabelImage labels;  ///< ground truth, when the source had it
};

/// A float32 H x W x 3 (or x C, C >= 3) array whose last axis is contiguous can be viewed; any
/// other array is copied into one that can. Returns the array the frame will view.
py::array_t<float> viewable_points(const py::array& a) {
  if (a.ndim() != 3 || a.shape(2) < 3)
    throw InvalidArgument("Frame: points must be an H x W x 3 array of x, y, z in metres, got " + std::to_string(a.ndim()) + " dimensions");
  const bool ok = py::isinstance<py::array_t<float>>(a) && a.strides(2) == sizeof(float) && a.strides(1) >= std::ptrdiff_t(3 * sizeof(float)) &&
                  a.strides(0) >= a.strides(1) * a.shape(1) && reinterpret_cast<std::uintptr_t>(a.data()) % alignof(float) == 0 &&
                  a.strides(1) % alignof(float) == 0 && a.strides(0) % alignof(float) == 0;
  if (ok) return py::reinterpret_borrow<py::array_t<float>>(a);
  return py::array_t<float, py::array::c_style | py::array::forcecast>(a);
}

py::array_t<std::uint8_t> viewable_colors(const py::array& a, py::ssize_t h, py::ssize_t w) {
  if (a.ndim() != 3 || a.shape(0) != h || a.shape(1) != w || a.shape(2) < 3)
    throw InvalidArgument("Frame: colors must be an H x W x 3 uint8 array of the points' size (" + std::to_string(h) + " x " + std::to_string(w) +
                          ")");
  if (!py::isinstance<py::array_t<std::uint8_t>>(a)) throw InvalidArgument("Frame: colors must be uint8 (0..255 per channel)");
  if (a.strides(2) == 1 && a.strides(1) >= 3 && a.strides(0) >= a.strides(1) * a.shape(1))
    return py::reinterpret_borrow<py::array_t<std::uint8_t>>(a);
  return py::array_t<std::uint8_t, py::array::c_style>(a);
}

std::shared_ptr<PyFrame> make_frame(const py::array& points, const std::optional<py::array>& colors, const std::optional<Intrinsics>& K, bool bgr) {
  auto f = std::make_shared<PyFrame>();
  const py::array_t<float> p = viewable_points(points);
  const int h = int(p.shape(0)), w = int(p.shape(1));
  const std::uint8_t* rgb = nullptr;
  std::ptrdiff_t cs = 3, crs = 0;
  if (colors && !colors->is_none()) {
    const py::array_t<std::uint8_t> c = viewable_colors(*colors, p.shape(0), p.shape(1));
    rgb = c.data();
    cs = c.strides(1);
    crs = c.strides(0);
    f->colors_owner = c;
  }
  f->frame = RgbdFrame::view(w, h, p.data(), p.strides(1), p.strides(0), rgb, cs, crs, bgr ? ColorOrder::bgr : ColorOrder::rgb);
  if (K) {
    K->validate();
    f->frame.intrinsics = *K;
  }
  f->points_owner = p;
  return f;
}

std::shared_ptr<PyFrame> owning(LabeledFrame&& lf) {
  auto f = std::make_shared<PyFrame>();
  f->frame = std::move(lf.frame);
  f->labels = std::move(lf.labels);
  return f;
}

/// A copy of an image as an H x W numpy array.
template <class T>
py::array_t<T> to_numpy(const Image<T>& img) {
  py::array_t<T> a({py::ssize_t(img.height()), py::ssize_t(img.width())});
  std::copy(img.data(), img.data() + img.size(), a.mutable_data());
  return a;
}

LabelImage from_numpy_labels(const py::array& a, const char* what) {
  if (a.ndim() != 2) throw InvalidArgument(std::string(what) + " must be an H x W array of integer labels");
  const auto l = py::array_t<std::uint32_t, py::array::c_style | py::array::forcecast>(a);
  LabelImage out(int(l.shape(1)), int(l.shape(0)));
  std::copy(l.data(), l.data() + out.size(), out.data());
  return out;
}

/// The default segmenter with a pool of Workspaces: a call takes one (or makes one), segments
/// without the GIL, and gives it back, so buffers are reused across frames and threads never
/// share one.
class PySegmenter {
public:
  Seg seg;

  std::unique_ptr<Seg::Workspace> take() {
    std::lock_guard<std::mutex> lock(m_);
    if (pool_.empty()) return std::make_unique<Seg::Workspace>();
    auto ws = std::move(pool_.back());
    pool_.pop_back();
    return ws;
  }
  void give(std::unique_ptr<Seg::Workspace> ws) {
    std::lock_guard<std::mutex> lock(m_);
    pool_.push_back(std::move(ws));
  }

private:
  std::mutex m_;
  std::vector<std::unique_ptr<Seg::Workspace>> pool_;
};

/// GESTALT_MODEL_DIR; else the model installed beside the module (PREFIX/share/gestalt/models/
/// structural for a module in PREFIX/lib/pythonX.Y/*-packages/gestalt, so a moved install still
/// finds its own); else the install prefix CMake was given; else the source tree's.
std::string default_model_dir() {
  namespace fs = std::filesystem;
  if (const char* e = std::getenv("GESTALT_MODEL_DIR"); e && *e) return e;
  std::error_code ec;
  try {
    const fs::path here = py::module_::import("gestalt._gestalt").attr("__file__").cast<std::string>();
    const fs::path beside = here.parent_path().parent_path().parent_path().parent_path().parent_path() / "share/gestalt/models/structural";
    if (fs::is_directory(beside, ec)) return beside.string();
  } catch (const py::error_already_set&) {}
  if (fs::is_directory(GESTALT_INSTALLED_MODEL_DIR, ec)) return GESTALT_INSTALLED_MODEL_DIR;
  return GESTALT_SOURCE_MODEL_DIR;
}

py::dict surface_dict(const Surface& s) {
  py::dict d;
  d["kind"] = s.kind == Surface::Kind::plane ? "plane" : "bspline";
  d["plane"] = Eigen::Vector4f(s.plane);
  d["rms"] = s.rms;
  if (s.bspline) {
    d["degree"] = s.bspline->degree;
    d["knots_u"] = s.bspline->knots_u;
    d["knots_v"] = s.bspline->knots_v;
    d["control_points"] = Eigen::MatrixXd(s.bspline->ctrl);
    d["grid"] = py::make_tuple(s.bspline->nu, s.bspline->nv);
  }
  return d;
}

py::dict scores_dict(const ObjectScores& s) {
  py::dict d;
  d["precision"] = s.precision();
  d["recall"] = s.recall();
  d["precision_with_spurious"] = s.precision_with_spurious();
  d["overlap_p"] = s.mean(s.overlap_p);
  d["overlap_r"] = s.mean(s.overlap_r);
  d["overlap_f"] = s.mean(s.overlap_f);
  d["boundary_p"] = s.mean(s.boundary_p);
  d["boundary_r"] = s.mean(s.boundary_r);
  d["boundary_f"] = s.mean(s.boundary_f);
  d["share_f75"] = s.share_f75();
  d["objects_gt"] = s.objects;
  d["predicted"] = s.predicted;
  d["spurious"] = s.spurious;
  d["frames"] = s.frames;
  // The sums behind precision and recall, so that frames add up as gestalt eval adds them.
  d["tp"] = s.tp;
  d["fp"] = s.fp;
  d["fn"] = s.fn;
  return d;
}

/// Intrinsics and Frame.
void bind_frames(py::module_& m) {
  py::class_<Intrinsics>(m, "Intrinsics", "Pinhole intrinsics in pixels")
      .def(py::init([](double fx, double fy, double cx, double cy) {
             Intrinsics k{fx, fy, cx, cy};
             k.validate();
             return k;
           }),
           py::arg("fx") = 525.0, py::arg("fy") = 525.0, py::arg("cx") = 319.5, py::arg("cy") = 239.5)
      .def_readonly("fx", &Intrinsics::fx)
      .def_readonly("fy", &Intrinsics::fy)
      .def_readonly("cx", &Intrinsics::cx)
      .def_readonly("cy", &Intrinsics::cy)
      .def_static("kinect", &Intrinsics::kinect)
      .def("__repr__", [](const Intrinsics& k) {
        return "Intrinsics(fx=" + std::to_string(k.fx) + ", fy=" + std::to_string(k.fy) + ", cx=" + std::to_string(k.cx) +
               ", cy=" + std::to_string(k.cy) + ")";
      });

  py::class_<PyFrame, std::shared_ptr<PyFrame>>(m, "Frame",
                                                "An organized RGB-D frame. Made from numpy arrays it views them (no copy when points are "
                                                "float32 with each point's x, y, z contiguous; colours uint8): do not change them while it lives.")
      .def(py::init(&make_frame), py::arg("points"), py::arg("colors") = py::none(), py::arg("intrinsics") = py::none(), py::arg("bgr") = false,
           "points: H x W x 3 float32 (metres, NaN or z <= 0 = no return); colors: H x W x 3 uint8 (RGB, or BGR with bgr=True)")
      .def_property_readonly("width", [](const PyFrame& f) { return f.frame.width(); })
      .def_property_readonly("height", [](const PyFrame& f) { return f.frame.height(); })
      .def_property_readonly("valid_count", [](const PyFrame& f) { return f.frame.valid_count(); })
      .def_property_readonly("intrinsics", [](const PyFrame& f) { return f.frame.intrinsics; })
      .def_property_readonly(
          "is_view", [](const PyFrame& f) { return static_cast<bool>(f.points_owner); },
          "True when the frame views numpy arrays (made by Frame(...)), False when it owns its data")
      .def(
          "points",
          [](const PyFrame& f) {
            py::array_t<float> a({py::ssize_t(f.frame.height()), py::ssize_t(f.frame.width()), py::ssize_t(3)});
            float* o = a.mutable_data();
            const float nan = std::numeric_limits<float>::quiet_NaN();
            for (int v = 0; v < f.frame.height(); ++v)
              for (int u = 0; u < f.frame.width(); ++u, o += 3) {
                const bool ok = f.frame.valid(u, v);
                const auto p = f.frame.point(u, v);
                o[0] = ok ? p.x() : nan, o[1] = ok ? p.y() : nan, o[2] = ok ? p.z() : nan;
              }
            return a;
          },
          "a copy of the points as H x W x 3 float32 (NaN where there is no return)")
      .def_property_readonly(
          "points_address", [](const PyFrame& f) { return reinterpret_cast<std::uintptr_t>(f.frame.point(0, 0).data()); },
          "address of pixel (0, 0)'s point: equals the numpy array's when the frame views it")
      .def_property_readonly(
          "labels",
          [](const PyFrame& f) -> py::object {
            if (f.labels.empty()) return py::none();
            return to_numpy(f.labels);
          },
          "ground-truth labels (H x W uint32) when the file had them, else None")
      .def("color_image", [](const PyFrame& f) {
        const Image<Rgb8> c = color_image(f.frame);
        py::array_t<std::uint8_t> a({py::ssize_t(c.height()), py::ssize_t(c.width()), py::ssize_t(3)});
        std::memcpy(a.mutable_data(), c.data(), c.size() * 3);
        return a;
      });
}

/// Files in and out, the synthetic scene, the model folder.
void bind_io(py::module_& m) {
  m.def(
      "read_pcd", [](const std::string& path) { return owning(read_pcd_frame(path)); }, py::arg("path"),
      "Reads a .pcd file (organized, or projected with Kinect intrinsics); labels from its label field");
  m.def(
      "synth", [](std::uint64_t seed) { return owning(synth_frame(seed)); }, py::arg("seed") = 1,
      "The synthetic scene of a seed (ground-truth labels included)");
  m.def(
      "read_camera",
      [](const std::string& path) {
        const CameraInfo c = read_camera_json(path);
        return py::make_tuple(c.intrinsics, c.width, c.height, c.depth_scale);
      },
      py::arg("path"), "A camera JSON file: (intrinsics, width, height, depth_scale)");
  m.def(
      "write_labels_png",
      [](const std::string& path, const py::array& labels) {
        const LabelImage l = from_numpy_labels(labels, "write_labels_png: labels");
        Image<std::uint16_t> l16(l.width(), l.height());
        for (std::size_t i = 0; i < l.size(); ++i) {
          if (l[i] > 65535) throw InvalidArgument("write_labels_png: a label is above 65535 (a 16-bit PNG cannot hold it)");
          l16[i] = std::uint16_t(l[i]);
        }
        write_png_gray16(path, l16);
      },
      py::arg("path"), py::arg("labels"), "Writes labels (H x W, each <= 65535) as a 16-bit grey PNG");
  m.def(
      "write_overlay_png",
      [](const std::string& path, const PyFrame& f, const py::array& labels) {
        const LabelImage l = from_numpy_labels(labels, "write_overlay_png: labels");
        if (l.width() != f.frame.width() || l.height() != f.frame.height())
          throw InvalidArgument("write_overlay_png: labels and frame differ in size");
        write_png_rgb(path, label_overlay(f.frame, l, 0.6));
      },
      py::arg("path"), py::arg("frame"), py::arg("labels"), "Writes the frame's colours with each object tinted (as gestalt segment does)");
  m.def("keep_freed_memory", &gestalt::tools::keep_freed_memory,
        "Keeps memory freed by large blocks in the process (glibc: trim threshold 1 GiB, mmap threshold 32 MiB) so that a loop "
        "reading and scoring frames gets its buffers back from the heap instead of page faults; process-wide, memory stays at the "
        "peak. gestalt.batch calls it in its workers. Returns False where the C library is not glibc.");
  m.def("default_model_dir", &default_model_dir, "GESTALT_MODEL_DIR, else the model installed beside the module, else the source tree's");
}

/// OrientedBox and the Segmenter.
void bind_segmenter(py::module_& m) {
  py::class_<OrientedBox>(m, "OrientedBox")
      .def_readonly("center", &OrientedBox::center)
      .def_readonly("axes", &OrientedBox::axes, "3 x 3, unit axes as columns")
      .def_readonly("half_extents", &OrientedBox::half_extents);

  py::class_<PySegmenter>(m, "Segmenter", "The default segmenter (structural and assembly levels) of a model folder")
      .def_static(
          "from_model",
          [](const std::optional<std::string>& dir) {
            auto s = std::make_unique<PySegmenter>();
            load_model_folder(s->seg, dir ? *dir : default_model_dir());
            return s;
          },
          py::arg("dir") = py::none())
      .def_property(
          "assembly", [](const PySegmenter& s) { return s.seg.assembly.active(); },
          [](PySegmenter& s, bool on) {
            if (on && s.seg.assembly.classifier.dim() != AssemblyRelations::size)
              throw InvalidArgument("Segmenter.assembly: this model folder has no trained assembly level");
            s.seg.assembly.params.enabled = on;
          },
          "whether the assembly level runs (SVM_st+as); False gives the structural level alone (SVM_st)")
      .def_property(
          "threads", [](const PySegmenter& s) { return s.seg.params.threads; },
          [](PySegmenter& s, int n) {
            if (n < 0 || n > 256) throw InvalidArgument("Segmenter.threads must be in [0, 256] (0: hardware concurrency), got " + std::to_string(n));
            s.seg.params.threads = n;
          },
          "threads inside one segment() call, the caller's included (0: all cores); the result is the same for any value")
      .def(
          "segment",
          [](PySegmenter& s, const PyFrame& f) {
            auto ws = s.take();
            ObjectHypotheses r;
            StageTimings t;
            {
              py::gil_scoped_release nogil;
              try {
                r = s.seg.segment(f.frame, *ws);
                t = ws->timings;
              } catch (...) {
                s.give(std::move(ws));
                throw;
              }
              s.give(std::move(ws));
            }
            py::list objects;
            for (const auto& o : r.objects) {
              py::dict d;
              d["pixels"] = o.pixels;
              d["centroid"] = o.centroid;
              d["box"] = o.box;
              py::list surfaces;
              for (int i : o.surfaces) surfaces.append(surface_dict(r.surfaces.surfaces[std::size_t(i)]));
              d["surfaces"] = surfaces;
              objects.append(d);
            }
            py::dict res;
            res["labels"] = to_numpy(r.labels);
            res["objects"] = objects;
            res["has_support"] = r.has_support;
            res["support_plane"] = r.support_plane;
            res["support_planes"] = r.support_planes;
            py::dict times;
            times["normals"] = t.normals;
            times["clustering"] = t.clustering;
            times["surfaces"] = t.surfaces;
            times["relations"] = t.relations;
            times["classification"] = t.classification;
            times["partition"] = t.partition;
            times["assembly"] = t.assembly;
            times["total"] = t.total;
            res["timings_ms"] = times;
            return res;
          },
          py::arg("frame"),
          "Segments a frame (the GIL is released meanwhile). Returns a dict: labels (H x W uint32, 0 = no object, k = objects[k-1]), "
          "objects (pixels, centroid, box, surfaces with their plane or B-spline), has_support, support_plane, support_planes (the support plane, "
          "then further supports at other heights), timings_ms")
      .def("_segment_repeat", [](PySegmenter& s, const PyFrame& f, int n) {
        // The same call n times from C++ with one workspace: the peer of segment() in the
        // overhead benchmark (benchmarks/python_overhead.py). Returns each call's seconds.
        std::vector<double> secs;
        auto ws = s.take();
        py::gil_scoped_release nogil;
        for (int i = 0; i < n; ++i) {
          const auto t0 = std::chrono::steady_clock::now();
          s.seg.segment(f.frame, *ws);
          secs.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        s.give(std::move(ws));
        return secs;
      });
}

/// evaluate() and detect_shapes().
void bind_evaluation(py::module_& m) {
  m.def(
      "evaluate",
      [](const py::array& predicted, const PyFrame& truth) {
        if (truth.labels.empty()) throw InvalidArgument("evaluate: the frame has no ground-truth labels");
        const LabelImage pred = from_numpy_labels(predicted, "evaluate: predicted");
        if (pred.width() != truth.frame.width() || pred.height() != truth.frame.height())
          throw InvalidArgument("evaluate: predicted labels and the frame differ in size");
        return scores_dict(score_objects(pred, scored_labels(LabeledFrame{RgbdFrame(truth.frame), truth.labels})));
      },
      py::arg("predicted"), py::arg("truth"),
      "The metrics of `gestalt eval --stage objects` for one frame: predicted labels against the frame's ground truth");

  m.def(
      "detect_shapes",
      [](const PyFrame& f, double budget_ms, std::optional<std::size_t> steps) {
        if (!(budget_ms >= 0)) throw InvalidArgument("detect_shapes: budget_ms must be >= 0");
        grouping2d::RgbdShapeDetector det;
        const grouping2d::Budget b = steps ? grouping2d::Budget::step_count(*steps) : grouping2d::Budget::milliseconds(budget_ms);
        std::optional<grouping2d::ShapeDetection> d;
        {
          py::gil_scoped_release nogil;
          d = det.detect(f.frame, b);
        }
        py::list out;
        const auto& shapes = d->shapes();
        const auto& lifted = d->lifted();
        for (std::size_t i = 0; i < shapes.size(); ++i) {
          py::dict s;
          s["kind"] = grouping2d::to_string(shapes[i].cls);
          std::vector<std::array<double, 2>> outline;
          for (const auto& p : shapes[i].outline) outline.push_back({p.x(), p.y()});
          s["outline"] = outline;
          s["significance"] = shapes[i].significance;
          if (i < lifted.size() && lifted[i]) {
            s["centroid"] = Eigen::Vector3d(lifted[i]->centroid);
            s["axes"] = Eigen::Matrix3d(lifted[i]->axes);
            s["size"] = Eigen::Vector3d(lifted[i]->size);
          }
          out.append(s);
        }
        return out;
      },
      py::arg("frame"), py::arg("budget_ms") = 300.0, py::arg("steps") = py::none(),
      "2D anytime shapes (cuboid, cylinder, cone, sphere) in a frame within a time budget (or a step count, reproducible); "
      "lifted to 3D (centroid, axes, size) where the support plane allows");
}

}  // namespace

PYBIND11_MODULE(_gestalt, m) {
  m.doc() = "gestalt: unknown objects in RGB-D frames by perceptual grouping (Richtsfeld 2013)";
  py::register_exception<Error>(m, "Error", PyExc_ValueError);
  py::register_exception<IoError>(m, "IoError", m.attr("Error").ptr());

  bind_frames(m);
  bind_io(m);
  bind_segmenter(m);
  bind_evaluation(m);
}
