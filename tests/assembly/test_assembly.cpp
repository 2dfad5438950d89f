#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>

#include "gestalt/assembly/training_pairs.hpp"
#include "gestalt/io/pcd.hpp"
#include "gestalt/pipeline/model_folder.hpp"
#include "gestalt/pipeline/segmenter.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
constexpr int kW = 320, kH = 240;
constexpr double kF = 262.5, kCx = 159.5, kCy = 119.5;

/// A wall (z = 1 m, rows 40–199, columns 40–279) cut in two by a bar 0.3 m in front of it
/// (columns bar_u0 … bar_u0 + 19, rows 20–219, at depth bar_z: behind the wall with bar_z > 1,
/// seen through a slot in it); nothing else has depth. Labels: wall 20 (one
/// object, two visible parts), bar 30. With a second wall colour the right half is another
/// object (label 40).
LabeledFrame wall_and_bar(int bar_u0 = 150, Rgb8 right_color = {200, 60, 60}, std::uint32_t right_label = 20, double bar_z = 0.7) {
  LabeledFrame lf;
  lf.frame = RgbdFrame::allocate(kW, kH);
  lf.frame.intrinsics.fx = lf.frame.intrinsics.fy = kF;
  lf.frame.intrinsics.cx = kCx;
  lf.frame.intrinsics.cy = kCy;
  lf.labels.resize(kW, kH, 0);
  auto put = [&](int u, int v, double z, Rgb8 c, std::uint32_t label) {
    lf.frame.set_point(u, v, Eigen::Vector3f(float((u - kCx) * z / kF), float((v - kCy) * z / kF), float(z)));
    lf.frame.set_color(u, v, c);
    lf.labels(u, v) = label;
  };
  for (int v = 40; v < 200; ++v)
    for (int u = 40; u < 280; ++u) put(u, v, 1.0, u < bar_u0 ? Rgb8{200, 60, 60} : right_color, u < bar_u0 ? 20 : right_label);
  for (int v = 20; v < 220; ++v)
    for (int u = bar_u0; u < bar_u0 + 20; ++u) put(u, v, bar_z, Rgb8{40, 70, 200}, 30);
  lf.frame.update_validity();
  return lf;
}

using Seg = Segmenter<>;

struct Run {
  Seg seg;
  Seg::Workspace ws;
  int left = -1, right = -1, bar = -1;
  explicit Run(const LabeledFrame& lf, int bar_u0 = 150) {
    seg.compute_relations(lf.frame, ws);
    const auto& L = ws.result.surfaces.map.labels;
    left = L(60, 100);
    right = L(260, 100);
    bar = L(bar_u0 + 10, 100);
    const RelationContext ctx{lf.frame, ws.normal_map, ws.result.surfaces, ws.graph, ws.features};
    seg.assembly.compute_relations(ctx, {}, ws.assembly);
  }
  const AssemblyPair* pair(int a, int b) const {
    for (const auto& e : ws.assembly.candidates.pairs)
      if ((e.a == a && e.b == b) || (e.a == b && e.b == a)) return &e;
    return nullptr;
  }
};

template <class R>
double value(const Run& r, const AssemblyPair& e) {
  const auto& A = r.ws.assembly;
  const std::size_t k = std::size_t(&e - A.candidates.pairs.data());
  const auto names = AssemblyRelations::names();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == R::name) return A.pair_features[k][i];
  FAIL("no relation " << R::name);
  return 0;
}
}  // namespace

TEST_CASE("assembly contours: every surface pixel with an outside 4-neighbour, with a kd-tree over them", "[assembly]") {
  const LabeledFrame lf = wall_and_bar();
  Run r(lf);
  const auto& C = r.ws.assembly.contours;
  const auto& L = r.ws.result.surfaces.map.labels;
  REQUIRE(C.size() == r.ws.result.surfaces.size());
  for (std::size_t k = 0; k < C.size(); ++k)
    for (auto q = C.begin(k); q != C.end(k); ++q) {
      const int u = int(q->pixel % kW), v = int(q->pixel / kW);
      REQUIRE(L(u, v) == int(k));
      const bool border = u == 0 || v == 0 || u == kW - 1 || v == kH - 1 || L(u - 1, v) != int(k) || L(u + 1, v) != int(k) || L(u, v - 1) != int(k) ||
                          L(u, v + 1) != int(k);
      REQUIRE(border);
    }
  // The nearest contour point of the right half to a point left of the bar lies on its left edge.
  REQUIRE(r.right >= 0);
  const auto [j, d2] = C.nearest(std::size_t(r.right), lf.frame.point(149, 100));
  REQUIRE(j >= 0);
  CHECK(int(C.points[std::size_t(j)].pixel % kW) == 170);
  CHECK(std::sqrt(d2) == Approx(21.0 / kF).margin(0.002));
}

TEST_CASE("assembly candidates: the halves of a wall cut by a bar in front are a pair, the bar 0.3 m off is not", "[assembly]") {
  const LabeledFrame lf = wall_and_bar();
  Run r(lf);
  REQUIRE(r.left >= 0);
  REQUIRE(r.right >= 0);
  REQUIRE(r.left != r.right);
  const AssemblyPair* e = r.pair(r.left, r.right);
  REQUIRE(e != nullptr);
  CHECK_FALSE(e->touches_2d);
  CHECK(e->min_distance == Approx(21.0 / kF).margin(0.002));  // columns 149 and 170 at z = 1 m
  CHECK(e->count > 0);
  for (const auto& q : r.ws.assembly.candidates.pairs) {
    CHECK(q.a != r.bar);
    CHECK(q.b != r.bar);
  }
  // Groups: surfaces already in one structural group are no candidates.
  std::vector<int> groups(r.ws.result.surfaces.size(), 0);
  AssemblyCandidates c;
  c.find(r.ws.result.surfaces, r.ws.assembly.contours, groups, {});
  CHECK(c.pairs.empty());
  AssemblyCandidates::Params far;
  far.max_distance = 0.05;  // closer than the gap
  c.find(r.ws.result.surfaces, r.ws.assembly.contours, {}, far);
  for (const auto& q : c.pairs) CHECK(!((q.a == r.left && q.b == r.right) || (q.a == r.right && q.b == r.left)));
  AssemblyCandidates::Params bad;
  bad.max_distance = -1;
  CHECK_THROWS_AS(c.find(r.ws.result.surfaces, r.ws.assembly.contours, {}, bad), InvalidArgument);
}

TEST_CASE("assembly relations: the halves of an occluded wall look alike, continue each other and close one outline", "[assembly]") {
  const LabeledFrame lf = wall_and_bar();
  Run r(lf);
  const AssemblyPair* e = r.pair(r.left, r.right);
  REQUIRE(e != nullptr);
  namespace ar = assembly_relations;
  CHECK(value<ar::Similarity<relations::ColorSimilarity>>(r, *e) > 0.95);
  CHECK(value<ar::MinDistance>(r, *e) == Approx(e->min_distance));
  CHECK(value<ar::NormalMean>(r, *e) < 0.05);
  CHECK(value<ar::ContourNormalAngle>(r, *e) < 0.1);
  CHECK(value<ar::ContourNormalDistance>(r, *e) < 0.005);  // the gap lies in the wall's plane
  // The top and bottom edges of the halves are collinear across the gap, in 3D too, and the
  // bar stands 0.3 m in front of the gap.
  REQUIRE(!r.ws.assembly.grouping.collinearities_of(r.left, r.right).empty());
  CHECK(value<ar::CollinearityContinuity>(r, *e) < 0.1);
  CHECK(value<ar::CollinearityOcclusion>(r, *e) == Approx(0.3).margin(0.03));
  // Every gap pixel between the halves' nearest contour points shows the bar in front.
  CHECK(value<ar::GapOcclusion>(r, *e) > 0.9);
  // The wall's outline closes through both halves' lines.
  REQUIRE(!r.ws.assembly.grouping.closures_of(r.left, r.right).empty());
  CHECK(value<ar::ClosureLineSupport>(r, *e) > 0.6);
  CHECK(value<ar::ClosureAreaSupport>(r, *e) > 0.8);
  CHECK(value<ar::ClosureGaps>(r, *e) < 0.3);
}

TEST_CASE("assembly relations: a gap of empty space shows no occlusion", "[assembly]") {
  // The same wall with the bar's pixels removed: its halves are apart, nothing stands in front.
  LabeledFrame lf = wall_and_bar();
  for (int v = 0; v < kH; ++v)
    for (int u = 150; u < 170; ++u) lf.frame.set_point(u, v, Eigen::Vector3f::Constant(std::nanf("")));
  lf.frame.update_validity();
  Run r(lf);
  const AssemblyPair* e = r.pair(r.left, r.right);
  REQUIRE(e != nullptr);
  CHECK(std::abs(value<assembly_relations::CollinearityOcclusion>(r, *e)) < 0.01);
  CHECK(value<assembly_relations::GapOcclusion>(r, *e) == 0);  // no gap pixel with depth
}

TEST_CASE("assembly relations: a gap that shows what lies behind it cannot hide a continuation", "[assembly]") {
  // The bar 0.5 m behind the wall instead of in front: seen through the gap.
  const LabeledFrame lf = wall_and_bar(150, {200, 60, 60}, 20, 1.5);
  Run r(lf);
  const AssemblyPair* e = r.pair(r.left, r.right);
  REQUIRE(e != nullptr);
  CHECK(value<assembly_relations::GapOcclusion>(r, *e) < -0.9);
}

TEST_CASE("assembly training pairs: the two parts of one object are positive, parts of two objects negative", "[assembly]") {
  const auto dir = std::string(GESTALT_SOURCE_DIR) + "/models/structural";
  Seg seg;
  load_model_folder(seg, dir);
  Seg::Workspace ws;
  std::vector<AssemblyRelations::Vector> X;
  std::vector<int> y;
  append_assembly_pairs(seg, wall_and_bar().frame, wall_and_bar().labels, ws, X, y);
  REQUIRE(y.size() == 1);
  CHECK(y[0] == 1);
  X.clear();
  y.clear();
  const LabeledFrame two = wall_and_bar(150, Rgb8{40, 160, 60}, 40);
  append_assembly_pairs(seg, two.frame, two.labels, ws, X, y);
  REQUIRE(y.size() == 1);
  CHECK(y[0] == 0);
  // Only pairs with a surface of object 3 (the bar): none.
  X.clear();
  y.clear();
  append_assembly_pairs(seg, two.frame, two.labels, ws, X, y, 3);
  CHECK(y.empty());
  LabelImage small(10, 10, 0);
  CHECK_THROWS_AS(append_assembly_pairs(seg, two.frame, small, ws, X, y), InvalidArgument);
}

TEST_CASE("assembly level: untrained it refuses to run, off or compiled out it is the structural segmenter", "[assembly]") {
  const auto dir = std::string(GESTALT_SOURCE_DIR) + "/models/structural";
  Seg seg;
  load_model_folder(seg, dir);
  const LabeledFrame lf = wall_and_bar();
  Seg::Workspace ws;
  Seg untrained = seg;
  untrained.assembly = Seg{}.assembly;  // enabled, no classifier
  CHECK_THROWS_AS(untrained.segment(lf.frame, ws), InvalidArgument);
  Seg off = seg;
  off.assembly.params.enabled = false;
  const LabelImage labels_off = off.segment(lf.frame, ws).labels;
  CHECK(ws.timings.assembly == 0);
  using St = Segmenter<NormalsClusterer, PlaneSurfaceModel, StructuralRelations, SvmClassifier, GreedyContractionPartitioner, NoAssembly>;
  St st;
  st.classifier = seg.classifier;
  st.params.depth_step_same = seg.params.depth_step_same;
  st.partitioner = seg.partitioner;
  St::Workspace wst;
  CHECK(st.segment(lf.frame, wst).labels.storage() == labels_off.storage());
}

TEST_CASE("assembly level: a trained assembly SVM joins the halves of an occluded wall, the structural level alone does not", "[assembly]") {
  Seg seg;
  load_model_folder(seg, std::string(GESTALT_SOURCE_DIR) + "/models/structural");
  seg.params.support_min_share = 2;  // no table in these frames: the wall is no support plane
  // Training: walls cut by a bar at several places, the halves one object (same colour) or two.
  Seg::Workspace ws;
  std::vector<AssemblyRelations::Vector> rows;
  std::vector<int> y;
  for (int u0 : {100, 115, 130, 170, 185, 200}) {
    const LabeledFrame same = wall_and_bar(u0), two = wall_and_bar(u0, Rgb8{40, 160, 60}, 40);
    append_assembly_pairs(seg, same.frame, same.labels, ws, rows, y);
    append_assembly_pairs(seg, two.frame, two.labels, ws, rows, y);
  }
  REQUIRE(std::count(y.begin(), y.end(), 1) == 6);
  REQUIRE(std::count(y.begin(), y.end(), 0) == 6);
  FeatureMatrix X(Eigen::Index(rows.size()), Eigen::Index(AssemblyRelations::size));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t k = 0; k < AssemblyRelations::size; ++k) X(Eigen::Index(i), Eigen::Index(k)) = rows[i][k];
  seg.assembly.classifier.params.svm.probability_folds = 3;
  seg.assembly.classifier.train(X, y);
  seg.assembly.params.enabled = true;
  seg.assembly.params.neutral_p = 0.5;  // this classifier's own calibration, not the committed model's
  // Held out: the bar at column 150.
  const LabeledFrame lf = wall_and_bar();
  const auto& r = seg.segment(lf.frame, ws);
  REQUIRE(r.labels(60, 100) != 0);
  CHECK(r.labels(60, 100) == r.labels(260, 100));
  CHECK(r.labels(160, 100) != r.labels(60, 100));
  CHECK(ws.timings.assembly > 0);
  REQUIRE(ws.assembly.probability.size() == 1);
  CHECK(ws.assembly.probability[0] > seg.partitioner.params.prior);  // past the partition's neutral point
  const LabeledFrame other = wall_and_bar(150, Rgb8{40, 160, 60}, 40);
  const auto& r3 = seg.segment(other.frame, ws);
  CHECK(r3.labels(60, 100) != r3.labels(260, 100));
  Seg off = seg;
  off.assembly.params.enabled = false;
  const auto& r2 = off.segment(lf.frame, ws);
  CHECK(r2.labels(60, 100) != r2.labels(260, 100));
  CHECK(ws.timings.assembly == 0);
  // The same on an empty frame: nothing to join, nothing breaks.
  CHECK(seg.segment(RgbdFrame::allocate(64, 48), ws).empty());
}

TEST_CASE("model folder: the assembly SVM and its parameters round-trip, a folder without one turns the level off", "[assembly][pipeline]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "gestalt_test_assembly_folder";
  fs::remove_all(dir);
  Seg seg;
  load_model_folder(seg, std::string(GESTALT_SOURCE_DIR) + "/models/structural");
  // A toy assembly classifier: positive when the first relation is large.
  FeatureMatrix X(40, Eigen::Index(AssemblyRelations::size));
  std::vector<int> y(40);
  for (Eigen::Index i = 0; i < 40; ++i) {
    for (Eigen::Index k = 0; k < X.cols(); ++k) X(i, k) = std::sin(double(i * 7 + k));
    y[std::size_t(i)] = X(i, 0) > 0;
  }
  seg.assembly.classifier.train(X, y);
  seg.assembly.params.neutral_p = 0.3;
  seg.assembly.params.candidates.min_pixels = 250;
  seg.assembly.params.grouping.steps = 1234;
  save_model_folder(seg, dir.string());
  Seg back;
  load_model_folder(back, dir.string());
  CHECK(back.assembly.params.enabled);
  CHECK(back.assembly.params.neutral_p == 0.3);
  CHECK(back.assembly.params.candidates.min_pixels == 250);
  CHECK(back.assembly.params.grouping.steps == 1234);
  REQUIRE(back.assembly.classifier.dim() == AssemblyRelations::size);
  CHECK(back.assembly.classifier.probability(X.row(3).data(), AssemblyRelations::size) ==
        Approx(seg.assembly.classifier.probability(X.row(3).data(), AssemblyRelations::size)));
  // Without the assembly lines the level is off; with a wrong relation list the folder is refused.
  std::string text;
  {
    std::ifstream in(dir / "manifest.txt");
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto at = text.find("assembly_relations");
  REQUIRE(at != std::string::npos);
  {
    std::ofstream out(dir / "manifest.txt");
    out << text.substr(0, at);
  }
  load_model_folder(back, dir.string());
  CHECK_FALSE(back.assembly.params.enabled);
  {
    std::ofstream out(dir / "manifest.txt");
    out << text.substr(0, at) << "assembly_relations r_co r_md\n";
  }
  CHECK_THROWS_AS(load_model_folder(back, dir.string()), IoError);
  {
    std::ofstream out(dir / "manifest.txt");
    out << text << "assembly_neutral_p 1.5\n";
  }
  CHECK_THROWS_AS(load_model_folder(back, dir.string()), IoError);
  fs::remove_all(dir);
}

namespace {
/// A user's own assembly relation: the difference of the surfaces' mean depths.
struct DepthDifference {
  static constexpr const char* name = "r_dz";
  static constexpr unsigned needs = features::none;
  double operator()(const AssemblyContext& c, const AssemblyPair& e) const {
    const auto& P = c.base.surfaces.map.patches;
    return std::abs(double(P[std::size_t(e.a)].centroid.z() - P[std::size_t(e.b)].centroid.z()));
  }
};
}  // namespace

TEST_CASE("assembly relations: a user's relation joins the set like a structural one", "[assembly]") {
  using Extended = AssemblyRelations::with<DepthDifference>;
  static_assert(Extended::size == AssemblyRelations::size + 1);
  CHECK(Extended::names().back() == "r_dz");
  const LabeledFrame lf = wall_and_bar();
  Segmenter<NormalsClusterer, PlaneSurfaceModel, StructuralRelations, SvmClassifier, GreedyContractionPartitioner, AssemblyLevel<Extended>> seg;
  decltype(seg)::Workspace ws;
  seg.compute_relations(lf.frame, ws);
  const RelationContext ctx{lf.frame, ws.normal_map, ws.result.surfaces, ws.graph, ws.features};
  seg.assembly.compute_relations(ctx, {}, ws.assembly);
  REQUIRE(!ws.assembly.pair_features.empty());
  for (const auto& f : ws.assembly.pair_features) CHECK(f.back() < 0.01);  // both halves at 1 m
}

TEST_CASE("assembly level: on an mOSD occluded scene it only joins structural groups, and joins the occluded box's two parts",
          "[assembly][dataset]") {
  const auto path = test::data_file("mOSD/learn/learn30.pcd");
  if (!path) return;
  const LabeledFrame lf = read_pcd_frame(*path);
  Seg seg;
  load_model_folder(seg, std::string(GESTALT_SOURCE_DIR) + "/models/structural");
  seg.params.support_min_share = 2;  // no support plane: the final components are the partition's
  Seg::Workspace ws;
  seg.structural_groups(lf.frame, ws);
  const std::vector<int> groups = ws.components;
  seg.segment(lf.frame, ws);
  const std::vector<int>& comp = ws.components;
  REQUIRE(comp.size() == groups.size());
  std::size_t joined = 0;
  for (std::size_t k = 0; k < groups.size(); ++k)
    for (std::size_t l = k + 1; l < groups.size(); ++l) {
      if (groups[k] == groups[l]) CHECK(comp[k] == comp[l]);  // never split
      joined += groups[k] != groups[l] && comp[k] == comp[l];
    }
  CHECK(joined > 0);
  // The box behind (object 3, labels 30 and 31 for its two visible parts) ends in one object.
  const LabelImage& L = seg.segment(lf.frame, ws).labels;
  std::map<std::uint32_t, std::size_t> votes;
  for (std::size_t i = 0; i < L.size(); ++i)
    if (gt_object_id(lf.labels[i]) == 3 && L[i] != 0) ++votes[L[i]];
  std::size_t best = 0, total = 0;
  for (const auto& [label, n] : votes) {
    best = std::max(best, n);
    total += n;
  }
  CHECK(double(best) > 0.95 * double(total));
}

namespace {
/// Brute force: for each of a's contour points the distance to the nearest of b's.
std::vector<float> brute_nearest(const SurfaceContours& C, std::size_t a, std::size_t b) {
  std::vector<float> d;
  for (auto p = C.begin(a); p != C.end(a); ++p) {
    float best = std::numeric_limits<float>::infinity();
    for (auto q = C.begin(b); q != C.end(b); ++q) best = std::min(best, (p->p - q->p).norm());
    d.push_back(best);
  }
  return d;
}

/// The squared distance the candidates compute, ((dx² + dy²) + dz²), uncontracted.
float exact_d2(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const Eigen::Vector3f d = a - b;
  volatile float x2 = d.x() * d.x(), y2 = d.y() * d.y(), z2 = d.z() * d.z();
  volatile float s = x2 + y2;
  return s + z2;
}
}  // namespace

TEST_CASE(
    "assembly candidates: the nearest-point search keeps exactly the brute force's nearest share, in contour order, each with the first nearest "
    "point",
    "[assembly][dataset]") {
  const auto path = test::data_file("mOSD/learn/learn30.pcd");
  if (!path) return;
  const LabeledFrame lf = read_pcd_frame(*path);
  Seg seg;
  Seg::Workspace ws;
  seg.compute_relations(lf.frame, ws);
  const SurfaceSet& S = ws.result.surfaces;
  SurfaceContours C;
  C.compute(lf.frame, ws.normal_map, S);
  AssemblyCandidates cand;
  const AssemblyCandidates::Params p;
  cand.find(S, C, {}, p);
  REQUIRE(cand.pairs.size() >= 5);
  {
    // The three steps of find(), the pairs' nearest points found last pair first (as threads
    // may take them): the same pairs and points.
    AssemblyCandidates split;
    split.find_pairs(S, C, {}, p);
    REQUIRE(split.pairs.size() == cand.pairs.size());
    CHECK_THROWS_AS(split.find_near(C, split.pairs.size()), InvalidArgument);
    for (std::size_t k = split.pairs.size(); k-- > 1;) split.find_near(C, k);
    CHECK_THROWS_AS(split.join_near(), InvalidArgument);  // pair 0 not searched yet
    split.find_near(C, 0);
    CHECK_THROWS_AS(split.find_near(C, 0), InvalidArgument);  // once per pair
    split.join_near();
    for (std::size_t k = 0; k < cand.pairs.size(); ++k) {
      const AssemblyPair &x = cand.pairs[k], &y = split.pairs[k];
      CHECK((x.a == y.a && x.b == y.b && x.touches_2d == y.touches_2d && x.first == y.first && x.count == y.count));
      CHECK(x.min_distance == y.min_distance);
    }
    REQUIRE(split.near.size() == cand.near.size());
    for (std::size_t k = 0; k < cand.near.size(); ++k)
      CHECK((cand.near[k].p == split.near[k].p && cand.near[k].q == split.near[k].q && cand.near[k].distance == split.near[k].distance));
  }
  std::set<std::pair<int, int>> found;
  for (const auto& e : cand.pairs) found.insert({e.a, e.b});
  std::size_t checked = 0, large = 0, small = 0;
  for (std::size_t a = 0; a < S.size() && checked < 40; ++a)
    for (std::size_t b = a + 1; b < S.size() && checked < 40; ++b) {
      if (!cand.used()[a] || !cand.used()[b]) continue;
      const PatchAdjacency* adj = S.map.find_adjacency(int(a), int(b));
      if (adj && adj->neighbors_3d()) continue;
      ++checked;
      const std::vector<float> ab = brute_nearest(C, a, b), ba = brute_nearest(C, b, a);
      const float min_d = *std::min_element(ab.begin(), ab.end());
      const bool candidate = found.count({int(a), int(b)}) > 0;
      CHECK(candidate == (min_d <= float(p.max_distance)));
      if (!candidate) continue;
      const AssemblyPair& e =
          *std::find_if(cand.pairs.begin(), cand.pairs.end(), [&](const AssemblyPair& x) { return x.a == int(a) && x.b == int(b); });
      // AssemblyCandidates::kPruneFrom: pairs with this many distances are pruned first.
      (C.count(a) * C.count(b) >= 100000 ? large : small) += 1;
      CHECK(e.min_distance == Approx(min_d).epsilon(1e-6));
      // Split the pair's near points into a's (then b's), each in contour order; their distances
      // are the brute force's nearest share.
      std::vector<const AssemblyCandidates::NearPoint*> own[2];
      for (auto q = cand.begin(e); q != cand.end(e); ++q) {
        const bool of_b = q->p >= C.first[b] && q->p < C.first[b + 1];
        own[of_b].push_back(q);
        // Its nearest on the other surface: the first in contour order at the smallest distance.
        const std::size_t other = of_b ? a : b;
        float m = std::numeric_limits<float>::infinity();
        std::uint32_t first = 0;
        for (std::uint32_t j = C.first[other]; j < C.first[other + 1]; ++j) {
          const float d2 = exact_d2(C.points[q->p].p, C.points[j].p);
          if (d2 < m) {
            m = d2;
            first = j;
          }
        }
        CHECK(q->q == first);
        CHECK(q->distance == std::sqrt(m));
      }
      for (int side = 0; side < 2; ++side) {
        std::vector<float> all = side == 0 ? ab : ba;
        const std::size_t keep = std::max<std::size_t>(1, std::size_t(std::ceil(p.near_share * double(all.size()))));
        REQUIRE(own[side].size() == keep);
        std::sort(all.begin(), all.end());
        std::vector<float> kept;
        for (std::size_t k = 0; k < own[side].size(); ++k) {
          if (k > 0) CHECK(own[side][k - 1]->p < own[side][k]->p);
          kept.push_back(own[side][k]->distance);
        }
        std::sort(kept.begin(), kept.end());
        for (std::size_t k = 0; k < keep; ++k) CHECK(kept[k] == Approx(all[k]).epsilon(1e-6));
      }
    }
  CHECK(checked >= 5);
  CHECK(large >= 1);  // both ways of finding the distances are checked
  CHECK(small >= 1);
}

TEST_CASE("assembly relations: the shared collinearity and closure evidence belongs to the pair being evaluated", "[assembly][dataset]") {
  const auto path = test::data_file("mOSD/learn/learn30.pcd");
  if (!path) return;
  const LabeledFrame lf = read_pcd_frame(*path);
  Seg seg;
  Seg::Workspace ws;
  seg.compute_relations(lf.frame, ws);
  const RelationContext ctx{lf.frame, ws.normal_map, ws.result.surfaces, ws.graph, ws.features};
  seg.assembly.compute_relations(ctx, {}, ws.assembly);
  const auto& A = ws.assembly;
  REQUIRE(A.candidates.pairs.size() >= 2);
  // Each pair evaluated on its own, with a fresh memo, gives what the frame's run gave.
  std::size_t with_closure = 0;
  for (std::size_t k = 0; k < A.candidates.pairs.size(); ++k) {
    assembly_relations::detail::EvidenceMemo memo;
    const AssemblyContext c{ctx, A.contours, A.candidates, A.grouping, A.features, memo};
    AssemblyRelations::Vector v;
    AssemblyRelations{}.evaluate(c, A.candidates.pairs[k], v);
    for (std::size_t i = 0; i < v.size(); ++i) CHECK(v[i] == A.pair_features[k][i]);
    with_closure += !A.grouping.closures_of(A.candidates.pairs[k].a, A.candidates.pairs[k].b).empty();
  }
  CHECK(with_closure > 0);
}
