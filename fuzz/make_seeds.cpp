// Writes the fuzzers' seed corpora into DIR/<target>/ (DIR/pcd for fuzz_pcd, ...): small valid
// inputs of every kind each parser reads, made by the library's own writers.
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "gestalt/core/text.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/learn/svm_io.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/synth/scene.hpp"
#ifdef GESTALT_HAVE_OPENCV
#include "gestalt/opencv/frame.hpp"
#endif

namespace {
std::string dir;
void put(const std::string& target, const std::string& name, const std::string& bytes) {
  std::filesystem::create_directories(dir + "/" + target);
  gestalt::detail::write_text_file(dir + "/" + target + "/" + name, bytes);
}

void pcd_seeds() {
  gestalt::SynthParams p;
  p.width = 16;
  p.height = 12;
  p.intrinsics = {13.1, 13.1, 7.5, 5.5};
  int k = 0;
  auto write = [&](const gestalt::PcdCloud& c, gestalt::PcdEncoding e) {
    const auto bytes = gestalt::serialize_pcd(c, e);
    put("pcd", "seed_" + std::to_string(k++), std::string(bytes.begin(), bytes.end()));
  };
  for (std::uint64_t seed : {1u, 2u}) {
    const auto lf = gestalt::synth_frame(seed, p);
    const auto c = gestalt::to_pcd_cloud(lf.frame, &lf.labels);
    for (auto e : {gestalt::PcdEncoding::ascii, gestalt::PcdEncoding::binary, gestalt::PcdEncoding::binary_compressed}) write(c, e);
  }
  gestalt::PcdCloud u;
  u.add_field("x", 4, 'F');
  u.add_field("y", 4, 'F');
  u.add_field("z", 4, 'F');
  u.add_field("rgb", 4, 'F');
  u.add_field("normal_x", 8, 'F', 2);
  u.add_field("i", 2, 'I');
  u.resize(5, 1);
  write(u, gestalt::PcdEncoding::ascii);
  write(u, gestalt::PcdEncoding::binary_compressed);
}

// A small trained classifier of `dim` features on random points, labelled by their first one.
gestalt::SvmClassifier tiny_classifier(std::size_t dim) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  gestalt::FeatureMatrix X(12, Eigen::Index(dim));
  std::vector<int> y(12);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    for (Eigen::Index j = 0; j < X.cols(); ++j) X(i, j) = u(rng);
    y[std::size_t(i)] = X(i, 0) > 0.5 ? 1 : 0;
  }
  y[0] = 0;
  y[1] = 1;
  gestalt::SvmClassifier c;
  c.params.svm.probability_folds = 2;
  c.train(X, y);
  return c;
}

void svm_and_folder_seeds() {
  auto c = tiny_classifier(2);
  const std::string tmp = dir + "/.folder";
  std::filesystem::create_directories(dir);
  c.save(dir + "/.svm");
  put("svm_model", "model", gestalt::detail::read_text_file(dir + "/.svm.model"));
  put("svm_model", "scale", gestalt::detail::read_text_file(dir + "/.svm.scale"));
  std::remove((dir + "/.svm.model").c_str());
  std::remove((dir + "/.svm.scale").c_str());

  gestalt::Segmenter<> seg;
  seg.classifier = tiny_classifier(gestalt::StructuralRelations::size);
  for (bool assembly : {false, true}) {
    seg.assembly.classifier = assembly ? tiny_classifier(gestalt::AssemblyRelations::size) : gestalt::SvmClassifier{};
    std::filesystem::remove_all(tmp);
    gestalt::save_model_folder(seg, tmp);
    std::string joined;
    for (const char* name : {"manifest.txt", "structural.model", "structural.scale", "assembly.model", "assembly.scale"}) {
      if (!std::filesystem::exists(tmp + "/" + name)) break;
      if (!joined.empty()) joined += "\n--8<--\n";
      joined += gestalt::detail::read_text_file(tmp + "/" + name);
    }
    put("model_folder", assembly ? "with_assembly" : "structural_only", joined);
  }
  std::filesystem::remove_all(tmp);
}

void camera_seeds() {
  put("camera", "flat", R"({"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480, "depth_scale": 5000})");
  put("camera", "open3d", R"({"width": 640, "height": 480, "intrinsic_matrix": [525, 0, 0, 0, 525, 0, 319.5, 239.5, 1], "x": [true, null]})");
}

// fuzz_pointcloud2's input: width, height (u16), point_step (u8), row_step (u16), is_bigendian,
// the number of fields, each as (name index, offset, datatype, count), then the data.
void pointcloud2_seeds() {
  auto seed = [](const std::string& name, int w, int h, bool color) {
    const int step = color ? 16 : 12;
    std::string s;
    auto u16 = [&](int v) { s += char(v & 255), s += char(v >> 8); };
    u16(w), u16(h), s += char(step), u16(step * w), s += char(0), s += char(color ? 4 : 3);
    for (int k = 0; k < (color ? 4 : 3); ++k) s += char(k), s += char(4 * k), s += char(7), s += char(1);
    std::mt19937 rng(unsigned(w * h));
    std::uniform_real_distribution<float> u(-0.5f, 0.5f);
    for (int i = 0; i < w * h; ++i) {
      const float p[4] = {u(rng), u(rng), 1.5f + u(rng), 0.f};
      s.append(reinterpret_cast<const char*>(p), std::size_t(step));
    }
    put("pointcloud2", name, s);
  };
  seed("organized", 8, 6, true);
  seed("unorganized", 20, 1, false);
}

void rgbd_seeds() {
#ifdef GESTALT_HAVE_OPENCV
  cv::Mat depth(6, 8, CV_16UC1, cv::Scalar(1500));
  depth.at<std::uint16_t>(2, 3) = 0;
  cv::Mat bgr(6, 8, CV_8UC3, cv::Scalar(10, 20, 30));
  for (const char* ext : {".png", ".jpg", ""}) {
    std::vector<std::uint8_t> c, d;
    if (*ext) cv::imencode(ext, bgr, c);
    cv::imencode(".png", depth, d);
    std::string s(4, '\0');
    for (int b = 0; b < 4; ++b) s[std::size_t(b)] = char((c.size() >> (8 * b)) & 255);
    s.append(c.begin(), c.end());
    s.append(d.begin(), d.end());
    put("rgbd_png", std::string("pair_") + (*ext ? ext + 1 : "depth_only"), s);
  }
#endif
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_seeds DIR   (writes DIR/pcd, DIR/svm_model, DIR/camera, DIR/model_folder, DIR/pointcloud2, DIR/rgbd_png)\n");
    return 2;
  }
  dir = argv[1];
  pcd_seeds();
  svm_and_folder_seeds();
  camera_seeds();
  pointcloud2_seeds();
  rgbd_seeds();
  return 0;
}
