// Every stage refuses a bad Params value at the call that uses it with a gestalt::Error naming
// the field: one table of bad values (negative, NaN, zero sizes, out-of-range shares, a budget
// of 0 ms) over the normals, the clusterers, the surface models, the Segmenter's own Params, the
// assembly level, the partitioners, the classifiers and the 2D grouping.
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "gestalt/grouping2d/rgbd_shape_detector.hpp"
#include "gestalt/learn/classifier.hpp"
#include "gestalt/partition/partition.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "gestalt/primitive/mdl_surface_model.hpp"
#include "gestalt/signal/depth_edge_clusterer.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

struct Bad {
  std::string field;           // what the message must name
  std::function<void()> call;  // sets the bad value and makes the call that uses it
};

// Runs each entry; returns the fields whose call did not throw a gestalt::Error naming them.
std::vector<std::string> not_refused(const std::vector<Bad>& table) {
  std::vector<std::string> missed;
  for (const auto& b : table) {
    try {
      b.call();
      missed.push_back(b.field + ": no error");
    } catch (const Error& e) {
      if (std::string(e.what()).find(b.field) == std::string::npos) missed.push_back(b.field + ": message '" + e.what() + "'");
    } catch (const std::exception& e) {
      missed.push_back(b.field + ": not a gestalt::Error: " + e.what());
    }
  }
  return missed;
}

const LabeledFrame& frame() {
  static const LabeledFrame lf = synth_frame(3);
  return lf;
}
}  // namespace

TEST_CASE("params: signal and primitive stages refuse bad values by field name", "[params][signal]") {
  const RgbdFrame& f = frame().frame;
  NormalMap nm;
  DepthAdaptiveNormals{}.compute(f, nm);
  PatchMap pm;
  NormalsClusterer{}.cluster(f, nm, pm);
  auto normals = [&](auto set) {
    return [&f, set] {
      DepthAdaptiveNormals n;
      set(n.params);
      NormalMap out;
      n.compute(f, out);
    };
  };
  auto clusterer = [&](auto set) {
    return [&f, &nm, set] {
      NormalsClusterer c;
      set(c.params);
      PatchMap out;
      c.cluster(f, nm, out);
    };
  };
  auto edge_clusterer = [&](auto set) {
    return [&f, &nm, set] {
      DepthEdgeClusterer c;
      set(c.params);
      PatchMap out;
      c.cluster(f, nm, out);
    };
  };
  auto mdl = [&](auto set) {
    return [&f, &nm, &pm, set] {
      MdlSurfaceModel m;
      set(m.params);
      SurfaceSet out;
      m.fit(f, nm, pm, out);
    };
  };
  using NP = DepthAdaptiveNormals::Params;
  using CP = NormalsClusterer::Params;
  using EP = DepthEdgeClusterer::Params;
  using MP = MdlSurfaceModel::Params;
  const std::vector<Bad> table = {
      {"kappa", normals([](NP& p) { p.kappa = nan_v; })},
      {"kappa", normals([](NP& p) { p.kappa = -1; })},
      {"base_radius", normals([](NP& p) { p.base_radius = 0; })},
      {"min_inliers", normals([](NP& p) { p.min_inliers = 2; })},
      {"threads", normals([](NP& p) { p.threads = -1; })},
      {"radius_steps", normals([](NP& p) { p.radius_steps[2] = float(nan_v); })},
      {"radius_steps", normals([](NP& p) { p.radius_steps[0] = 0; })},
      {"angle_offset", clusterer([](CP& p) { p.angle_offset = nan_v; })},
      {"angle_gain", clusterer([](CP& p) { p.angle_gain = -1; })},
      {"dist_offset", clusterer([](CP& p) { p.dist_offset = nan_v; })},
      {"dist_gain", clusterer([](CP& p) { p.dist_gain = -0.1; })},
      {"dist_floor", clusterer([](CP& p) { p.dist_floor = 0; })},
      {"min_patch_size", clusterer([](CP& p) { p.min_patch_size = 0; })},
      {"min_unknown_size", clusterer([](CP& p) { p.min_unknown_size = 0; })},
      {"cleanup_passes", clusterer([](CP& p) { p.cleanup_passes = -1; })},
      {"neighbor_3d_factor", clusterer([](CP& p) { p.neighbor_3d_factor = nan_v; })},
      {"close_factor", edge_clusterer([](EP& p) { p.close_factor = 0; })},
      {"max_angle", edge_clusterer([](EP& p) { p.max_angle = -1; })},
      {"min_patch_size", edge_clusterer([](EP& p) { p.min_patch_size = -1; })},
      {"neighbor_3d_factor", edge_clusterer([](EP& p) { p.neighbor_3d_factor = -1; })},
      {"kappa1", mdl([](MP& p) { p.kappa1 = -1; })},
      {"kappa2", mdl([](MP& p) { p.kappa2 = nan_v; })},
      {"normalizer", mdl([](MP& p) { p.normalizer = 0; })},
      {"sigma_scale", mdl([](MP& p) { p.sigma_scale = 0; })},
      {"max_fit_points", mdl([](MP& p) { p.max_fit_points = 0; })},
      {"absorb_ratio", mdl([](MP& p) { p.absorb_ratio = 2; })},
      {"merge_max_angle", mdl([](MP& p) { p.merge_max_angle = nan_v; })},
      {"merge_max_fold", mdl([](MP& p) { p.merge_max_fold = -1; })},
      {"fold_reach", mdl([](MP& p) { p.fold_reach = -1; })},
      {"refine_factor", mdl([](MP& p) { p.refine_factor = -1; })},
  };
  const auto missed = not_refused(table);
  for (const auto& m : missed) WARN(m);
  CHECK(missed.empty());
}

TEST_CASE("params: the Segmenter, the assembly level, partitioners and classifiers refuse bad values by field name", "[params][pipeline]") {
  const RgbdFrame& f = frame().frame;
  Segmenter<> loaded;
  load_model_folder(loaded, GESTALT_SOURCE_DIR "/models/structural");
  auto seg = [&](auto set) {
    return [&f, &loaded, set] {
      Segmenter<> s = loaded;
      set(s);
      Segmenter<>::Workspace ws;
      s.segment(f, ws);
    };
  };
  const std::vector<WeightedEdge> edges = {{0, 1, 0.2, 10}, {1, 2, 0.7, 5}};
  const std::vector<double> pixels = {100, 200, 300};
  auto part = [&](auto p) {
    return [&edges, &pixels, p] {
      std::vector<int> out;
      p.partition(3, edges, pixels, out);
    };
  };
  FeatureMatrix X(6, 2);
  X << 0, 0, 0, 1, 1, 0, 5, 5, 5, 6, 6, 5;
  const std::vector<int> y = {0, 0, 0, 1, 1, 1};
  auto train = [&](auto c) { return [&X, &y, c]() mutable { c.train(X, y); }; };
  auto greedy = [](auto set) {
    GreedyContractionPartitioner p;
    set(p.params);
    return p;
  };
  auto svm = [](auto set) {
    SvmClassifier c;
    set(c.params.svm);
    return c;
  };
  using S = Segmenter<>;
  using GP = GreedyContractionPartitioner::Params;
  const std::vector<Bad> table = {
      {"support_min_share", seg([](S& s) { s.params.support_min_share = nan_v; })},
      {"support_max_rms", seg([](S& s) { s.params.support_max_rms = -1; })},
      {"support_rms_sigmas", seg([](S& s) { s.params.support_rms_sigmas = nan_v; })},
      {"up", seg([](S& s) { s.params.up = Eigen::Vector3f(0, float(nan_v), 1); })},
      {"support_max_tilt", seg([](S& s) { s.params.support_max_tilt = -0.1; })},
      {"support_max_angle", seg([](S& s) { s.params.support_max_angle = nan_v; })},
      {"support_max_distance", seg([](S& s) { s.params.support_max_distance = -1; })},
      {"support_min_area", seg([](S& s) { s.params.support_min_area = nan_v; })},
      {"depth_step_same", seg([](S& s) { s.params.depth_step_same = 1.5; })},
      {"neutral_p", seg([](S& s) { s.assembly.params.neutral_p = nan_v; })},
      {"kappa", seg([](S& s) { s.normals.params.kappa = 0; })},
      {"angle_offset", seg([](S& s) { s.clusterer.params.angle_offset = -1; })},
      {"prior", seg([](S& s) { s.partitioner.params.prior = 1; })},
      {"prior", part(greedy([](GP& p) { p.prior = 0; }))},
      {"clamp", part(greedy([](GP& p) { p.clamp = 0.7; }))},
      {"border_exponent", part(greedy([](GP& p) { p.border_exponent = -1; }))},
      {"min_pixels", part(greedy([](GP& p) { p.min_pixels = nan_v; }))},
      {"k", part([] {
         FelzenszwalbPartitioner p;
         p.params.k = -1;
         return p;
       }())},
      {"threshold", part([] {
         ThresholdPartitioner p;
         p.params.threshold = nan_v;
         return p;
       }())},
      {"C", train(svm([](SvmParams& p) { p.C = 0; }))},
      {"gamma", train(svm([](SvmParams& p) { p.gamma = -1; }))},
      {"eps", train(svm([](SvmParams& p) { p.eps = 0; }))},
      {"cache_mb", train(svm([](SvmParams& p) { p.cache_mb = 0; }))},
      {"weights", train(svm([](SvmParams& p) { p.weight_positive = 0; }))},
      {"probability_folds", train(svm([](SvmParams& p) { p.probability_folds = 1; }))},
      {"l2", train([] {
         LogisticClassifier c;
         c.params.l2 = -1;
         return c;
       }())},
      {"max_iter", train([] {
         LogisticClassifier c;
         c.params.max_iter = 0;
         return c;
       }())},
      {"tol", train([] {
         LogisticClassifier c;
         c.params.tol = nan_v;
         return c;
       }())},
  };
  const auto missed = not_refused(table);
  for (const auto& m : missed) WARN(m);
  CHECK(missed.empty());
}

TEST_CASE("params: the shape detector and the 2D grouping refuse bad values by field name", "[params][grouping2d]") {
  const RgbdFrame& f = frame().frame;
  using grouping2d::Budget;
  using grouping2d::RgbdShapeDetector;
  auto detect = [&](auto set, Budget b = Budget::step_count(50)) {
    return [&f, set, b] {
      RgbdShapeDetector d;
      set(d.params);
      d.detect(f, b);
    };
  };
  using DP = RgbdShapeDetector::Params;
  std::vector<Bad> table = {
      {"Budget::ms", detect([](DP&) {}, Budget::milliseconds(0))},
      {"Budget::ms", detect([](DP&) {}, Budget::milliseconds(nan_v))},
      {"Budget::ms", detect([](DP&) {}, Budget::polls({100, 50}))},
      {"plane_inlier_m", detect([](DP& p) { p.plane_inlier_m = 0; })},
      {"plane_min_share", detect([](DP& p) { p.plane_min_share = 2; })},
      {"min_relative_significance", detect([](DP& p) { p.grouping.min_relative_significance = nan_v; })},
      {"rank_share", detect([](DP& p) { p.grouping.rank_share = 0; })},
      {"max_closure_lines", detect([](DP& p) { p.grouping.max_closure_lines = 2; })},
      {"attention", detect([](DP& p) {
         p.grouping.attention = grouping2d::Roi{0, 0, -5, 10};
       })},
  };
  // Every numeric GroupingParams field checked by range: NaN is refused for each.
  using GP = grouping2d::GroupingParams;
  const std::vector<std::pair<const char*, double GP::*>> doubles = {
      {"touch_distance", &GP::touch_distance},
      {"pixels_per_ms", &GP::pixels_per_ms},
      {"collinear_angle", &GP::collinear_angle},
      {"collinear_offset", &GP::collinear_offset},
      {"l_min_angle", &GP::l_min_angle},
      {"max_gap_share", &GP::max_gap_share},
      {"agreement_weight", &GP::agreement_weight},
      {"area_weight", &GP::area_weight},
      {"max_shape_overlap", &GP::max_shape_overlap},
      {"max_shape_containment", &GP::max_shape_containment},
      {"shared_border_overlap", &GP::shared_border_overlap},
      {"min_sphere_share", &GP::min_sphere_share},
      {"parallel_angle", &GP::parallel_angle},
      {"min_closure_area", &GP::min_closure_area},
      {"min_closure_coverage", &GP::min_closure_coverage},
      {"corner_tolerance", &GP::corner_tolerance},
      {"two_face_weight", &GP::two_face_weight},
      {"third_face_tolerance", &GP::third_face_tolerance},
      {"arc_junction_angle", &GP::arc_junction_angle},
      {"min_ellipse_support", &GP::min_ellipse_support},
      {"min_ellipse_axis", &GP::min_ellipse_axis},
      {"min_rim_support", &GP::min_rim_support},
      {"min_rim_edge_support", &GP::min_rim_edge_support},
      {"min_rim_contrast", &GP::min_rim_contrast},
      {"cut_corner_share", &GP::cut_corner_share},
      {"min_run_turn", &GP::min_run_turn},
      {"vertex_line_angle", &GP::vertex_line_angle},
      {"sphere_min_axis_ratio", &GP::sphere_min_axis_ratio},
      {"sphere_min_support", &GP::sphere_min_support},
      {"attention_sigma_share", &GP::attention_sigma_share},
  };
  for (const auto& [name, member] : doubles)
    table.push_back({std::string("GroupingParams::") + name, detect([member = member](DP& p) { p.grouping.*member = nan_v; })});
  table.push_back({"GroupingParams::min_chain_pixels", detect([](DP& p) { p.grouping.min_chain_pixels = 0; })});
  table.push_back({"GroupingParams::search_band", detect([](DP& p) { p.grouping.search_band = -1; })});
  const auto missed = not_refused(table);
  for (const auto& m : missed) WARN(m);
  CHECK(missed.empty());
}
