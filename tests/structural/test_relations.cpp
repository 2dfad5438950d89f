#include <array>

#include "gestalt/primitive/plane_model.hpp"
#include "gestalt/signal/normals.hpp"
#include "gestalt/signal/normals_clustering.hpp"
#include "gestalt/structural/patch_graph.hpp"
#include "gestalt/structural/relation_set.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
struct Fixture {
  LabeledFrame lf;
  SynthScene scene;
  NormalMap nm;
  PatchMap pm;
  SurfaceSet ss;
  PatchGraph graph;
  FrameFeatures feats;
  explicit Fixture(const SynthScene& s, std::uint64_t seed) : scene(s) {
    SynthParams p;
    lf = render_synth_scene(s, seed, p);
    DepthAdaptiveNormals ne;
    NormalsClusterer cl;
    ne.compute(lf.frame, nm);
    cl.cluster(lf.frame, nm, pm);
    PlaneSurfaceModel().fit(lf.frame, nm, pm, ss);
    graph.build(lf.frame, ss);
    feats.compute(StructuralRelations::needs, lf.frame, ss);
  }
  RelationContext ctx() const { return {lf.frame, nm, ss, graph, feats}; }
  std::uint32_t owner(int k) const {
    std::array<std::size_t, 64> c{};
    for (auto it = ss.map.begin(std::size_t(k)); it != ss.map.end(std::size_t(k)); ++it) ++c[std::min<std::size_t>(63, lf.labels[*it] / 10)];
    std::uint32_t best = 0;
    for (std::uint32_t q = 1; q < 64; ++q)
      if (c[q] > c[best]) best = q;
    return best;
  }
};

SynthScene one_box(double yaw) {
  SynthParams p;
  p.min_objects = p.max_objects = 1;
  p.textured_share = 0;
  SynthScene s = make_synth_scene(21, p);
  s.objects[0].kind = SynthObject::Kind::box;
  s.objects[0].size = {0.08, 0.07, 0.07};
  s.objects[0].center = {0, 0.03, 0.07};
  s.objects[0].yaw = yaw;
  s.objects[0].color = {200, 40, 40};
  return s;
}
}  // namespace

TEST_CASE("patch graph: border pairs are 4-neighbours on the two surfaces", "[structural][graph]") {
  Fixture fx(one_box(0.6), 21);
  REQUIRE(!fx.graph.edges.empty());
  const int W = fx.lf.frame.width();
  for (const auto& e : fx.graph.edges) {
    CHECK(e.count == e.border_2d);
    CHECK(e.neighbors_3d == (e.border_3d > 0));
    for (auto it = fx.graph.begin(e); it != fx.graph.end(e); ++it) {
      REQUIRE(fx.ss.map.labels[it->first] == e.a);
      REQUIRE(fx.ss.map.labels[it->second] == e.b);
      const long d = long(it->first) - long(it->second);
      REQUIRE((d == 1 || d == -1 || d == W || d == -W));
    }
  }
}

TEST_CASE("structural relations: documented ranges and known values", "[structural][relations]") {
  Fixture fx(one_box(0.6), 21);
  const auto ctx = fx.ctx();
  StructuralRelations rs;
  bool saw_convex = false, saw_concave = false;
  for (const auto& e : fx.graph.edges) {
    if (!e.neighbors_3d) continue;
    StructuralRelations::Vector v;
    rs.evaluate(ctx, e, v);
    for (double x : v) REQUIRE(std::isfinite(x));
    CHECK(v[0] >= 0);  CHECK(v[0] <= 1);   // r_co
    CHECK(v[1] > 0);   CHECK(v[1] <= 1);   // r_rs
    CHECK(v[2] >= 0);  CHECK(v[2] <= 1);   // r_tr
    CHECK(v[3] >= 0);                      // r_ga
    CHECK(v[4] >= 0);  CHECK(v[4] <= 1 + 1e-9);  // r_fo
    CHECK(v[5] >= 0);  CHECK(v[5] <= 1);   // r_co3
    CHECK(std::abs(v[6]) <= 3.1416);       // r_cu3
    CHECK(v[7] >= 0);                      // r_cv3
    CHECK(v[8] >= 0);  CHECK(v[9] >= 0);   // r_di2, r_vd2
    CHECK(v[10] >= 0); CHECK(v[10] <= 1);  // r_3d2
    const double a = fx.ss.map.patches[std::size_t(e.a)].count, b = fx.ss.map.patches[std::size_t(e.b)].count;
    CHECK(v[1] == Approx(std::min(a, b) / std::max(a, b)));
    CHECK(v[10] == Approx(double(e.border_3d) / double(e.border_2d)));
    const std::uint32_t oa = fx.owner(e.a), ob = fx.owner(e.b);
    const bool big = a > 500 && b > 500;
    if (big && v[10] > 0.5 && oa == 2 && ob == 2) {
      // Two faces of the red box: convex fold, identical colour.
      CHECK(v[6] > 0.5);
      saw_convex = true;
    }
    if (big && v[10] > 0.5 && ((oa == 2 && ob == 0) || (oa == 0 && ob == 2))) {
      // A box face standing on the table: concave fold, different colour.
      CHECK(v[6] < -0.3);
      CHECK(v[0] < 0.5);
      saw_concave = true;
    }
  }
  CHECK(saw_convex);
  CHECK(saw_concave);
}

namespace {
/// A user relation: difference of mean depth of the two surfaces (metres).
struct MeanDepthDifference {
  static constexpr const char* name = "r_user_depth";
  static constexpr unsigned needs = features::none;
  double operator()(const RelationContext& c, const PatchGraph::Edge& e) const {
    return std::abs(double(c.surfaces.map.patches[std::size_t(e.a)].centroid.z()) - c.surfaces.map.patches[std::size_t(e.b)].centroid.z());
  }
};
}  // namespace

TEST_CASE("relation set: a user relation composes with the built-in ones", "[structural][relations]") {
  using Set = RelationSet<relations::RelativeSize, MeanDepthDifference, relations::ColorSimilarity>;
  static_assert(Set::size == 3);
  static_assert(Set::needs == features::yuv_hist);
  CHECK(Set::names()[1] == "r_user_depth");
  Fixture fx(one_box(0.3), 22);
  Set set;
  for (const auto& e : fx.graph.edges) {
    Set::Vector v;
    set.evaluate(fx.ctx(), e, v);
    CHECK(v[1] == Approx(std::abs(fx.ss.map.patches[std::size_t(e.a)].centroid.z() - fx.ss.map.patches[std::size_t(e.b)].centroid.z())));
  }
}
