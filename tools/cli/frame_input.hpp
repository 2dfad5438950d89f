#pragma once
// The frames the commands read: a .pcd file, or a colour PNG with a 16-bit depth PNG beside it
// (the layout of TUM, OCID and RealSense recordings) and the camera's intrinsics and depth scale
// from a camera JSON file (gestalt/io/camera.hpp) and/or flags. Image pairs are read with OpenCV;
// a build without it says so.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>

#include "args.hpp"
#include "gestalt/io/camera.hpp"
#include "gestalt/io/pcd.hpp"
#ifdef GESTALT_HAVE_OPENCV
#include "gestalt/opencv/frame.hpp"
#endif

namespace gestalt::cli {

/// The options of an image-pair input; `labels` adds --labels (ground truth for eval).
inline void add_frame_input_options(Args& a, bool labels = false) {
  a.option("depth", "PNG", "16-bit depth PNG of a colour PNG input (depth[m] = value / depth scale; 0 = no return)")
      .option("camera", "JSON", "camera file of a PNG input: fx, fy, cx, cy, width, height, depth_scale (or Open3D's intrinsic_matrix)")
      .option("fx", "PX", "focal length x of a PNG input (overrides --camera)")
      .option("fy", "PX", "focal length y of a PNG input (overrides --camera)")
      .option("cx", "PX", "principal point x of a PNG input (overrides --camera)")
      .option("cy", "PX", "principal point y of a PNG input (overrides --camera)")
      .option("depth-scale", "N", "depth units per metre of a PNG input (TUM 5000, millimetres 1000; overrides --camera)");
  if (labels) a.option("labels", "PNG", "8- or 16-bit ground-truth label PNG of a PNG input (0 = unlabelled)");
}

inline std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

/// True when `path` is read as the colour image of an image pair: a file named as an image.
/// Anything else (a .pcd, a folder of them) is not.
inline bool is_image_input(const std::string& path) {
  const std::string ext = lower_extension(path);
  for (const char* e : {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm"})
    if (ext == e) return true;
  return false;
}

/// The camera of an image-pair input: --camera's file, then each flag over it. Every one of fx,
/// fy, cx, cy and the depth scale must be given one way or the other: a guessed focal length or
/// depth unit would give a frame of the wrong size without a word.
inline CameraInfo camera_from(const Args& a) {
  CameraInfo c;
  if (a.has("camera")) c = read_camera_json(a.get("camera"));
  int flags = 0;
  for (const char* k : {"fx", "fy", "cx", "cy"}) flags += a.has(k) ? 1 : 0;
  if (!a.has("camera") && flags != 4) throw UsageError("a PNG input needs the camera's intrinsics: --camera FILE, or all of --fx --fy --cx --cy");
  if (a.has("fx")) c.intrinsics.fx = a.get_double("fx");
  if (a.has("fy")) c.intrinsics.fy = a.get_double("fy");
  if (a.has("cx")) c.intrinsics.cx = a.get_double("cx");
  if (a.has("cy")) c.intrinsics.cy = a.get_double("cy");
  if (a.has("depth-scale")) c.depth_scale = a.get_double("depth-scale");
  if (c.depth_scale == 0)
    throw UsageError("a PNG input needs its depth scale: --depth-scale N or \"depth_scale\" in --camera (TUM 5000, millimetres 1000)");
  try {
    c.validate();
  } catch (const InvalidArgument& e) {
    throw UsageError(std::string(e.what()) + " (from --camera and the --fx --fy --cx --cy --depth-scale flags)");
  }
  return c;
}

/// Reads the frame `path` names (see the file comment); labels come from a .pcd's label field or
/// from --labels. Throws IoError naming the file or UsageError naming the missing option.
inline LabeledFrame read_frame_input(const Args& a, const std::string& path) {
  if (!is_image_input(path)) {
    for (const char* k : {"depth", "labels"})
      if (a.has(k)) throw UsageError(std::string("--") + k + " belongs to a PNG input, not to the .pcd file " + path);
    return read_pcd_frame(path);
  }
#ifdef GESTALT_HAVE_OPENCV
  if (!a.has("depth")) throw UsageError("the colour image " + path + " needs its depth image: --depth DEPTH.png");
  const CameraInfo cam = camera_from(a);
  LabeledFrame lf;
  lf.frame = cv_adapter::read_rgbd_png(path, a.get("depth"), cam.depth_scale, cam.intrinsics);
  if ((cam.width && cam.width != lf.frame.width()) || (cam.height && cam.height != lf.frame.height()))
    throw IoError(a.get("depth"), "is " + std::to_string(lf.frame.width()) + "x" + std::to_string(lf.frame.height()) +
                                      " but the camera file states " + std::to_string(cam.width) + "x" + std::to_string(cam.height));
  if (a.has("labels")) {
    const cv::Mat l = cv::imread(a.get("labels"), cv::IMREAD_ANYDEPTH);
    if (l.empty()) throw IoError(a.get("labels"), "cannot read label image");
    if (l.channels() != 1 || (l.depth() != CV_8U && l.depth() != CV_16U)) throw IoError(a.get("labels"), "label image must be 8- or 16-bit grey");
    if (l.cols != lf.frame.width() || l.rows != lf.frame.height()) throw IoError(a.get("labels"), "label and depth images differ in size");
    lf.labels = LabelImage(l.cols, l.rows);
    for (int v = 0; v < l.rows; ++v)
      for (int u = 0; u < l.cols; ++u) lf.labels(u, v) = l.depth() == CV_8U ? l.at<std::uint8_t>(v, u) : l.at<std::uint16_t>(v, u);
  }
  return lf;
#else
  throw UsageError("reading the image pair '" + path + "' needs the OpenCV adapters (this build has none); give a .pcd file");
#endif
}

}  // namespace gestalt::cli
