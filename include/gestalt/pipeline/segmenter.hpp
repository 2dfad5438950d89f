#pragma once
/// \file segmenter.hpp
/// The segmenter: frame → normals → patches → surfaces → patch graph + relations → P(same) →
/// partition → object hypotheses, composed at compile time from policy stages.
///
///   gestalt::Segmenter<> seg;                       // defaults of every level
///   seg.clusterer.params.angle_offset = 0.58;       // every stage's Params is a public member
///   gestalt::load_model_folder(seg, "models/structural");  // both SVMs (pipeline/model_folder.hpp)
///   gestalt::Segmenter<>::Workspace ws;             // per thread; reused across frames
///   const gestalt::ObjectHypotheses& objects = seg.segment(frame, ws);
///
/// The last stage, the assembly level (assembly/level.hpp), joins surfaces that are not 3D
/// neighbours — the parts of an occluded object — with its own classifier; NoAssembly compiles
/// it out.
///
/// segment() is const: one Segmenter may serve several threads, each with its own Workspace.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include "gestalt/assembly/level.hpp"
#include "gestalt/core/error.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/objects.hpp"
#include "gestalt/core/thread_pool.hpp"
#include "gestalt/learn/classifier.hpp"
#include "gestalt/partition/partition.hpp"
#include "gestalt/pipeline/object_boxes.hpp"
#include "gestalt/pipeline/support.hpp"
#include "gestalt/primitive/plane_model.hpp"
#include "gestalt/signal/normals.hpp"
#include "gestalt/signal/normals_clustering.hpp"
#include "gestalt/structural/features.hpp"
#include "gestalt/structural/patch_graph.hpp"
#include "gestalt/structural/relation_set.hpp"

namespace gestalt {

namespace detail {
/// A stage's Workspace that has `ThreadPool* pool` gets the segmenter's pool there (null: one
/// thread) before the stage runs.
template <class W, class = void>
struct has_pool : std::false_type {};
template <class W>
struct has_pool<W, std::void_t<decltype(std::declval<W&>().pool = static_cast<ThreadPool*>(nullptr))>> : std::true_type {};
}  // namespace detail

/// Wall-clock milliseconds of each stage of the last segment() call.
struct StageTimings {
  double normals = 0;         ///< depth-adaptive normals (level 1)
  /// Normals clustering into planar patches (level 1); on more than one thread this includes
  /// the relations' images (grey, Canny edges, YUV bins, Gabor's half-resolution grey), computed beside it.
  double clustering = 0;
  double surfaces = 0;        ///< surface models and their MDL merges (level 2)
  double relations = 0;       ///< patch graph, per-frame features and the structural relations (level 3)
  double classification = 0;  ///< the structural classifier's P(same) per edge
  double partition = 0;       ///< the graph partition and the object hypotheses
  double total = 0;           ///< the whole segment() call
  /// The assembly level, all of it (its parts: Workspace::assembly.timings); 0 when it is off.
  double assembly = 0;
};

/// The RGB-D segmenter, one policy per level (see the file comment): each template argument is
/// checked against its concept (core/policies.hpp) when the class is instantiated. segment()
/// turns a frame into object hypotheses; the stages are public members whose Params a user
/// sets directly.
template <class Clusterer = NormalsClusterer, class SurfaceModel = PlaneSurfaceModel, class Relations = StructuralRelations,
          class Classifier = SvmClassifier, class Partitioner = GreedyContractionPartitioner, class Assembly = AssemblyLevel<>>
class Segmenter {
  static_assert(check_clusterer<Clusterer>());
  static_assert(check_surface_model<SurfaceModel>());
  static_assert(check_classifier<Classifier>());
  static_assert(check_partitioner<Partitioner>());

public:
  /// The structural relations' values for one pair of neighbouring surfaces.
  using RelationVector = typename Relations::Vector;

  /// The segmenter's own parameters: what counts as an object, the support-plane rule and the
  /// depth-step edges.
  struct Params {
    /// Threads inside one segment() call, the caller's included: 1 runs every stage on the
    /// caller, 0 takes std::thread::hardware_concurrency(). The output is bit-identical for any
    /// value (each parallel stage splits independent items and combines them in a fixed order);
    /// the workers belong to the Workspace and are started once.
    int threads = 1;
    std::size_t min_object_pixels = 100;  ///< smaller segments are not reported as objects
    // The support plane and further supports (pipeline/support.hpp, SupportRule).
    double support_min_share = 0.10;               ///< the support plane: the largest surface covering this share of valid pixels...
    double support_max_rms = 0.01;                 ///< ...whose plane RMS is within this (metres)...
    double support_rms_sigmas = 3.0;               ///< ...or within this many kinect_depth_sigma at its mean depth (0: off)
    Eigen::Vector3f up = Eigen::Vector3f::Zero();  ///< camera-frame up when known (an IMU, the robot's pose); zero: unknown
    double support_max_tilt = 0.5;                 ///< with `up`: the support plane's normal within this angle of it (radians)
    double support_max_angle = 0.26;               ///< surfaces within this angle (radians)...
    double support_max_distance = 0.02;            ///< ...and distance (metres) of a support plane belong to it
    double support_min_area = 0.25;                ///< flat surfaces parallel to the support plane and this large (m²) are supports too (0: off)
    /// 2D neighbours that are not 3D neighbours (a depth step all along their border) enter the
    /// partition as edges of this P(same), evidence against joining them (0: left out). The
    /// default is the share of such pairs on one object in mOSD learn alone, (31 + 1) / (148 + 2)
    /// (count_depth_step_pairs, depth_step_estimate); a model folder records the share in its
    /// own training frames.
    double depth_step_same = 0.2133;
  };

  DepthAdaptiveNormals normals;  ///< level 1: per-pixel normals
  Clusterer clusterer;           ///< level 1: normals into planar patches
  SurfaceModel surface_model;    ///< level 2: surface models and MDL merges
  Relations relations;           ///< level 3: the structural relations of neighbouring surfaces
  Classifier classifier;         ///< level 3: P(same object) from the relation vector
  Partitioner partitioner;  ///< starts with its own Params defaults
  Assembly assembly;        ///< the assembly level (or NoAssembly)
  /// Its parameters, checked at each call that uses them.
  Params params;

  /// Per-thread buffers, reused across frames: the stages' results and each stage's own
  /// workspace (a policy declares one as its nested Workspace).
  struct Workspace {
    DepthAdaptiveNormals::Workspace normals;             ///< the normal estimator's buffers
    detail::workspace_of_t<Clusterer> clusterer;         ///< the clusterer's buffers (if it declares any)
    detail::workspace_of_t<SurfaceModel> surface_model;  ///< the surface model's buffers (if it declares any)
    NormalMap normal_map;                                ///< the last frame's normals
    PatchMap patches;                                    ///< the last frame's surfaces, as a label per pixel
    PatchGraph graph;                                    ///< the last frame's neighbouring surfaces
    FrameFeatures features;                              ///< the per-frame features the relations share
    std::vector<RelationVector> edge_features;  ///< relation vectors of graph.edges (3D neighbours only are valid)
    std::vector<int> edge_index;                ///< edge of graph.edges behind each weighted edge
    std::vector<WeightedEdge> weighted;         ///< the partition's edges with their P(same)
    std::vector<double> node_pixels;            ///< pixels per surface, for the partition's size terms
    std::vector<int> components;                ///< the partition's component per surface
    ObjectHypotheses result;                    ///< what segment() returned last
    StageTimings timings;                       ///< the last call's stage times
    detail::workspace_of_t<Assembly> assembly;  ///< candidates, their relations and P(same)
    std::vector<WeightedEdge> group_edges;      ///< with the assembly level: the edges between structural groups...
    std::vector<double> group_pixels;           ///< ...the groups' pixels...
    std::vector<int> group_labels;              ///< ...and their partition (join_groups)
    std::vector<double> edge_probability;       ///< the structural classifier's P(same) per edge of graph.edges
    ObjectBoxes boxes;                          ///< the objects' centroids and boxes
    /// The threads of Params::threads beyond the caller's, started at the first segment() that
    /// asks for them and kept for the next frames.
    ThreadPool pool;
  };

  /// Runs the levels up to the relation features (used by training and by segment()).
  void compute_relations(const RgbdFrame& f, Workspace& ws) const {
    using clock = std::chrono::steady_clock;
    auto ms = [](clock::time_point a, clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    check_threads();
    ws.pool.resize(params.threads);
    ThreadPool* const pool = ws.pool.size() > 1 ? &ws.pool : nullptr;
    auto t0 = clock::now();
    normals.compute(f, ws.normal_map, ws.normals, pool);
    auto t1 = clock::now();
    // On more than one thread the relations' images (grey, Canny edges, YUV bins, Gabor's
    // half-resolution grey, every pixel's Fourier bins where that is cheap), which need no
    // surfaces, are computed beside the clustering (the caller's run of two items), whose region
    // growing is serial; the clustering then runs without the pool.
    if constexpr (detail::has_pool<detail::workspace_of_t<Clusterer>>::value) ws.clusterer.pool = nullptr;
    if (pool) {
      pool->parallel_for_rows(2, [&](std::size_t item) {
        if (item == 0)
          detail::run_cluster(clusterer, f, ws.normal_map, ws.patches, ws.clusterer);
        else
          ws.features.compute_images(Relations::needs, f, nullptr, detail::fourier_codes_cheap());
      });
    } else {
      detail::run_cluster(clusterer, f, ws.normal_map, ws.patches, ws.clusterer);
    }
    auto t2 = clock::now();
    detail::run_fit(surface_model, f, ws.normal_map, ws.patches, ws.result.surfaces, ws.surface_model);
    auto t3 = clock::now();
    ws.graph.build(f, ws.result.surfaces);
    if (pool)
      ws.features.compute_surfaces(Relations::needs, f, ws.result.surfaces, pool);
    else
      ws.features.compute(Relations::needs, f, ws.result.surfaces);
    const RelationContext ctx{f, ws.normal_map, ws.result.surfaces, ws.graph, ws.features};
    if constexpr ((Relations::needs & features::border_curvature) != 0)
      relations::detail::fill_border_curvature(ctx, ws.features.border_curvature, pool);
    ws.edge_features.resize(ws.graph.edges.size());
    for_edge_blocks(pool, ws.graph.edges.size(), [&](std::size_t k) {
      if (ws.graph.edges[k].neighbors_3d) relations.evaluate(ctx, ws.graph.edges[k], ws.edge_features[k]);
    });
    auto t4 = clock::now();
    ws.timings.normals = ms(t0, t1);
    ws.timings.clustering = ms(t1, t2);
    ws.timings.surfaces = ms(t2, t3);
    ws.timings.relations = ms(t3, t4);
  }

  /// Segments a frame into object hypotheses (the reference returned lives in ws).
  const ObjectHypotheses& segment(const RgbdFrame& f, Workspace& ws) const {
    using clock = std::chrono::steady_clock;
    auto ms = [](clock::time_point a, clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    check_params();
    auto t0 = clock::now();
    compute_relations(f, ws);
    auto t1 = clock::now();
    const SurfaceSet& S = ws.result.surfaces;
    structural_edges(ws);
    ws.timings.assembly = 0;
    bool joined = false;
    if constexpr (Assembly::compiled)
      if (assembly.active()) {
        add_assembly_edges(f, ws);
        joined = true;
      }
    auto t2 = clock::now();
    if constexpr (Assembly::compiled)
      if (joined) join_groups(ws);
    if (!joined) partitioner.partition(S.size(), ws.weighted, ws.node_pixels, ws.components);
    build_objects(f, ws);
    auto t3 = clock::now();
    ws.timings.classification = ms(t1, t2) - ws.timings.assembly;
    ws.timings.partition = ms(t2, t3);
    ws.timings.total = ms(t0, t3);
    return ws.result;
  }

  /// The structural groups of a frame: ws.components after the partition of the structural
  /// edges alone (3D neighbours and depth steps), before the assembly level and the support
  /// plane. The assembly level's candidates lie between them; its trainer takes them from here.
  void structural_groups(const RgbdFrame& f, Workspace& ws) const {
    check_params();
    compute_relations(f, ws);
    structural_edges(ws);
    partitioner.partition(ws.result.surfaces.size(), ws.weighted, ws.node_pixels, ws.components);
  }

  /// Convenience overload with a temporary workspace (allocates; prefer the one above per frame).
  ObjectHypotheses segment(const RgbdFrame& f) const {
    Workspace ws;
    return segment(f, ws);
  }

private:
  /// fn(k) for every edge k < n: blocks of edges are the items on pool's threads when one is
  /// given. Each edge writes only its own outputs, so the result is the serial one.
  template <class Fn>
  static void for_edge_blocks(ThreadPool* pool, std::size_t n, Fn&& fn) {
    parallel_for_blocks(pool, n, 8, fn);
  }
  void check_threads() const {
    if (!(params.threads >= 0 && params.threads <= 256))
      throw InvalidArgument("Segmenter::Params::threads must be in [0, 256] (0: hardware concurrency), got " + std::to_string(params.threads));
  }
  void check_params() const {
    check_threads();
    if (classifier.dim() != Relations::size)
      throw InvalidArgument("Segmenter: classifier expects " + std::to_string(classifier.dim()) + " features but the RelationSet has " +
                            std::to_string(Relations::size) + " (model trained for another set of relations?)");
    if (!(params.depth_step_same >= 0 && params.depth_step_same < 1))
      throw InvalidArgument("Segmenter::Params::depth_step_same must be in [0, 1), got " + std::to_string(params.depth_step_same));
    auto at_least_zero = [](double v, const char* name) {
      if (!(v >= 0 && std::isfinite(v)))
        throw InvalidArgument(std::string("Segmenter::Params::") + name + " must be finite and >= 0, got " + std::to_string(v));
    };
    at_least_zero(params.support_min_share, "support_min_share");  // above 1: no support plane
    at_least_zero(params.support_max_rms, "support_max_rms");
    at_least_zero(params.support_rms_sigmas, "support_rms_sigmas");
    at_least_zero(params.support_max_angle, "support_max_angle");
    at_least_zero(params.support_max_distance, "support_max_distance");
    at_least_zero(params.support_min_area, "support_min_area");
    at_least_zero(params.support_max_tilt, "support_max_tilt");
    if (!params.up.allFinite()) throw InvalidArgument("Segmenter::Params::up must be finite (zero: unknown)");
  }

  /// The weighted edges of the structural level: P(same) of every 3D-neighbour pair, and the
  /// depth-step prior of the other 2D neighbours; and the pixels of every node.
  void structural_edges(Workspace& ws) const {
    const SurfaceSet& S = ws.result.surfaces;
    ws.weighted.clear();
    ws.edge_index.clear();
    ws.edge_probability.resize(ws.graph.edges.size());
    for_edge_blocks(ws.pool.size() > 1 ? &ws.pool : nullptr, ws.graph.edges.size(), [&](std::size_t k) {
      if (ws.graph.edges[k].neighbors_3d) ws.edge_probability[k] = classifier.probability(ws.edge_features[k].data(), Relations::size);
    });
    for (std::size_t k = 0; k < ws.graph.edges.size(); ++k) {
      const auto& e = ws.graph.edges[k];
      if (!e.neighbors_3d) continue;
      const double p = ws.edge_probability[k];
      ws.weighted.push_back({e.a, e.b, std::clamp(1.0 - p, 0.0, 1.0), double(e.border_3d)});
      ws.edge_index.push_back(int(k));
    }
    if (params.depth_step_same > 0)
      for (std::size_t k = 0; k < ws.graph.edges.size(); ++k) {
        const auto& e = ws.graph.edges[k];
        if (e.neighbors_3d) continue;
        ws.weighted.push_back({e.a, e.b, 1.0 - params.depth_step_same, 0.0});  // in (0, 1]: checked above
        ws.edge_index.push_back(int(k));
      }
    ws.node_pixels.resize(S.size());
    for (std::size_t k = 0; k < S.size(); ++k) ws.node_pixels[k] = S.map.patches[k].count;
  }

  /// The assembly level: the structural edges' partition gives the groups; the candidate pairs
  /// between groups get the assembly classifier's P(same) and join the weighted edges, in place
  /// of the depth-step prior on the pairs that are both.
  void add_assembly_edges(const RgbdFrame& f, Workspace& ws) const {
    const auto t0 = std::chrono::steady_clock::now();
    const SurfaceSet& S = ws.result.surfaces;
    partitioner.partition(S.size(), ws.weighted, ws.node_pixels, ws.components);
    const RelationContext ctx{f, ws.normal_map, S, ws.graph, ws.features};
    auto& A = ws.assembly;
    ThreadPool* const pool = ws.pool.size() > 1 ? &ws.pool : nullptr;
    assembly.compute_relations(ctx, ws.components, A, pool);
    const GreedyContractionPartitioner* g = detail::greedy_of(partitioner);
    assembly.classify(g ? g->params.prior : 0.5, A, pool);
    if (!A.candidates.pairs.empty()) {
      std::size_t out = 0;
      for (std::size_t q = 0; q < ws.weighted.size(); ++q) {
        const bool step = !ws.graph.edges[std::size_t(ws.edge_index[q])].neighbors_3d;
        if (step && is_candidate(A.candidates, ws.weighted[q].a, ws.weighted[q].b)) continue;
        ws.weighted[out] = ws.weighted[q];
        ws.edge_index[out++] = ws.edge_index[q];
      }
      ws.weighted.resize(out);
      ws.edge_index.resize(out);
    }
    for (std::size_t k = 0; k < A.candidates.pairs.size(); ++k) {
      const auto& e = A.candidates.pairs[k];
      ws.weighted.push_back({e.a, e.b, std::clamp(1.0 - A.probability[k], 0.0, 1.0), 0.0});
      ws.edge_index.push_back(-1);
    }
    ws.timings.assembly = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  /// The global decision over both levels: the structural groups (ws.components, from
  /// add_assembly_edges) are the nodes; every edge between two of them, structural or assembly,
  /// joins the partition of the group graph, whose parts are the objects. The assembly level
  /// thus only joins what the structural level grouped, never splits a group or moves one of
  /// its surfaces elsewhere.
  void join_groups(Workspace& ws) const {
    std::vector<int>& groups = ws.components;
    const std::size_t ng = groups.empty() ? 0 : std::size_t(*std::max_element(groups.begin(), groups.end())) + 1;
    auto& G = ws.group_edges;
    G.clear();
    using Join = typename Assembly::Params::Join;
    const Join join = assembly.params.join;
    std::map<std::pair<int, int>, std::pair<double, double>> between;  // assembly pairs per group pair: (sum or max, count)
    for (std::size_t q = 0; q < ws.weighted.size(); ++q) {
      const auto& e = ws.weighted[q];
      int ga = groups[std::size_t(e.a)], gb = groups[std::size_t(e.b)];
      if (ga == gb) continue;
      if (ws.edge_index[q] >= 0 || join == Join::sum) {
        G.push_back({ga, gb, e.w, e.length});
        continue;
      }
      if (ga > gb) std::swap(ga, gb);
      const double p = std::clamp(1.0 - e.w, 1e-6, 1 - 1e-6);
      const auto it = between.try_emplace({ga, gb}, join == Join::max ? p : 0.0, 0.0).first;
      if (join == Join::max)
        it->second.first = std::max(it->second.first, p);
      else
        it->second.first += std::log(p / (1 - p));
      it->second.second += 1;
    }
    for (const auto& [k, v] : between) {
      const double p = join == Join::max ? v.first : 1.0 / (1.0 + std::exp(-v.first / v.second));
      G.push_back({k.first, k.second, 1.0 - p, 0.0});
    }
    ws.group_pixels.assign(ng, 0.0);
    for (std::size_t k = 0; k < groups.size(); ++k) ws.group_pixels[std::size_t(groups[k])] += ws.node_pixels[k];
    partitioner.partition(ng, G, ws.group_pixels, ws.group_labels);
    for (auto& g : groups) g = ws.group_labels[std::size_t(g)];
  }
  static bool is_candidate(const AssemblyCandidates& C, int a, int b) {
    if (a > b) std::swap(a, b);
    // pairs are sorted by (a, b)
    const auto it = std::lower_bound(C.pairs.begin(), C.pairs.end(), std::make_pair(a, b),
                                     [](const AssemblyPair& e, const std::pair<int, int>& k) { return std::make_pair(int(e.a), int(e.b)) < k; });
    return it != C.pairs.end() && it->a == a && it->b == b;
  }

  /// Surface k lies on the support plane: normals within support_max_angle, centroid within
  /// support_max_distance of it.
  bool on_support_plane(const SurfaceSet& S, std::size_t k, const Eigen::Vector4f& plane) const {
    const Eigen::Vector3f n0 = plane.head<3>();
    const float dist = std::abs(n0.dot(S.map.patches[k].centroid) + plane.w());
    return std::abs(S.surfaces[k].plane.head<3>().dot(n0)) >= float(std::cos(params.support_max_angle)) &&
           dist <= float(params.support_max_distance);
  }
  bool on_a_support_plane(const SurfaceSet& S, std::size_t k, const std::vector<Eigen::Vector4f>& planes) const {
    for (const auto& p : planes)
      if (on_support_plane(S, k, p)) return true;
    return false;
  }

  /// The support rule of params (pipeline/support.hpp).
  SupportRule support_rule() const {
    SupportRule r;
    r.min_share = params.support_min_share;
    r.max_rms = params.support_max_rms;
    r.rms_sigmas = params.support_rms_sigmas;
    r.up = params.up;
    r.max_tilt = params.support_max_tilt;
    r.parallel_angle = params.support_max_angle;
    r.min_distance = params.support_max_distance;
    r.min_area = params.support_min_area;
    return r;
  }

  void build_objects(const RgbdFrame& f, Workspace& ws) const {
    ObjectHypotheses& R = ws.result;
    const SurfaceSet& S = R.surfaces;
    const std::size_t nseg = ws.components.empty() ? 0 : std::size_t(*std::max_element(ws.components.begin(), ws.components.end())) + 1;
    std::vector<double> seg_pixels(nseg, 0.0);
    for (std::size_t k = 0; k < S.size(); ++k) seg_pixels[std::size_t(ws.components[k])] += S.map.patches[k].count;
    // Supports (pipeline/support.hpp): the segments of the support plane and of any further
    // support. Flatness is judged on each surface's least-squares plane, whatever model the
    // surface model chose (a table seen by a Kinect is often a slightly bent B-spline under MDL).
    const SupportChoice support = choose_support(f, S, support_rule(), ws.pool.size() > 1 ? &ws.pool : nullptr);
    R.has_support = support.found();
    R.support_plane = R.has_support ? support.planes.front() : Eigen::Vector4f::Zero();
    R.support_planes = support.planes;
    R.support_pixels = 0;
    std::vector<char> support_seg(nseg, 0);
    for (int k : support.surfaces) support_seg[std::size_t(ws.components[std::size_t(k)])] = 1;
    // Surfaces of a support's segment that lie on no support plane are not table: the partition
    // merged them with it, but a robot wants them as objects. They regroup into connected
    // components over the edges within that segment that the classifier deems same-object
    // (P > 0.5).
    std::size_t nseg_all = nseg;
    if (R.has_support) {
      std::vector<int> off;  // surfaces of the support segments off the support planes
      for (std::size_t k = 0; k < S.size(); ++k)
        if (support_seg[std::size_t(ws.components[k])] && !on_a_support_plane(S, k, R.support_planes)) off.push_back(int(k));
      if (!off.empty()) {
        std::vector<int> local(S.size(), -1);
        for (std::size_t q = 0; q < off.size(); ++q) local[std::size_t(off[q])] = int(q);
        detail::DisjointSets ds(off.size(), std::vector<double>(off.size(), 1.0));
        for (const auto& e : ws.weighted) {
          const int a = local[std::size_t(e.a)], b = local[std::size_t(e.b)];
          if (a < 0 || b < 0 || e.w >= 0.5 || ws.components[std::size_t(e.a)] != ws.components[std::size_t(e.b)]) continue;
          const int ra = ds.find(a), rb = ds.find(b);
          if (ra != rb) ds.unite(ra, rb, e.w);
        }
        std::vector<int> comp;
        ds.dense_labels(comp);
        const int ncomp = comp.empty() ? 0 : *std::max_element(comp.begin(), comp.end()) + 1;
        seg_pixels.resize(nseg + std::size_t(ncomp), 0.0);
        for (std::size_t q = 0; q < off.size(); ++q) {
          const std::size_t k = std::size_t(off[q]);
          seg_pixels[std::size_t(ws.components[k])] -= S.map.patches[k].count;
          ws.components[k] = int(nseg) + comp[q];
          seg_pixels[nseg + std::size_t(comp[q])] += S.map.patches[k].count;
        }
        nseg_all = nseg + std::size_t(ncomp);
      }
    }
    // Segments whose every surface lies on a support plane are pieces of the table (small patches
    // the partition left apart: the classifier never sees table–table pairs in training).
    std::vector<char> on_support(nseg_all, 0);
    if (R.has_support) {
      std::vector<char> off(nseg_all, 0);
      for (std::size_t k = 0; k < S.size(); ++k)
        if (!on_a_support_plane(S, k, R.support_planes)) off[std::size_t(ws.components[k])] = 1;
      for (std::size_t s = 0; s < nseg_all; ++s) on_support[s] = !off[s] || (s < nseg && support_seg[s]);
    }
    std::vector<int> seg_to_obj(nseg_all, -1);
    R.objects.clear();
    for (std::size_t s = 0; s < nseg_all; ++s) {
      if (on_support[s]) {
        R.support_pixels += std::size_t(seg_pixels[s]);
        continue;
      }
      if (seg_pixels[s] < double(params.min_object_pixels)) continue;
      seg_to_obj[s] = int(R.objects.size());
      R.objects.emplace_back();
    }
    for (std::size_t k = 0; k < S.size(); ++k) {
      const int o = seg_to_obj[std::size_t(ws.components[k])];
      if (o >= 0) R.objects[std::size_t(o)].surfaces.push_back(int(k));
    }
    // Each surface's object label (0: none), so that a pixel needs one look-up.
    std::vector<std::uint32_t> surface_label(S.size(), 0u);
    for (std::size_t k = 0; k < S.size(); ++k) {
      const int o = seg_to_obj[std::size_t(ws.components[k])];
      surface_label[k] = o >= 0 ? std::uint32_t(o + 1) : 0u;
    }
    R.labels.resize_no_fill(f.width(), f.height());
    const std::int32_t* const L = S.map.labels.data();
    std::uint32_t* const out = R.labels.data();
    for (std::size_t i = 0; i < R.labels.size(); ++i) out[i] = L[i] < 0 ? 0u : surface_label[std::size_t(L[i])];
    // Centroid and PCA-oriented bounding box per object (chunks of their points are the items
    // on the pool).
    ws.boxes.compute(f, S, R, ws.pool.size() > 1 ? &ws.pool : nullptr);
  }
};

}  // namespace gestalt
