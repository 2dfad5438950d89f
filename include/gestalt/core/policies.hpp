#pragma once
/// \file policies.hpp
/// The contracts of the Segmenter's policy stages, in one place: what a Clusterer, SurfaceModel,
/// Classifier and Partitioner must provide. `check_*<T>()` static_asserts each requirement with a
/// plain message naming the missing member (tests/compile_fail/ shows each one firing). Every
/// stage has a nested `struct Params` and a member `Params params;` holding its own defaults.
/// Relations have their contract beside RelationSet (structural/relation_set.hpp).
#include <cstddef>
#include <type_traits>
#include <utility>
#include <vector>

#include "gestalt/core/feature_matrix.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/core/patch_map.hpp"
#include "gestalt/core/surface_set.hpp"
#include "gestalt/core/weighted_edge.hpp"

namespace gestalt {

namespace detail {
template <class T, class = void>
struct has_params_member : std::false_type {};
template <class T>
struct has_params_member<T, std::void_t<typename T::Params, decltype(std::declval<T&>().params)>> : std::true_type {};

template <class C, class = void>
struct has_cluster_member : std::false_type {};
template <class C>
struct has_cluster_member<C, std::void_t<decltype(std::declval<const C&>().cluster(std::declval<const RgbdFrame&>(), std::declval<const NormalMap&>(),
                                                                                   std::declval<PatchMap&>()))>> : std::true_type {};

template <class M, class = void>
struct has_fit_member : std::false_type {};
template <class M>
struct has_fit_member<M, std::void_t<decltype(std::declval<const M&>().fit(std::declval<const RgbdFrame&>(), std::declval<const NormalMap&>(),
                                                                           std::declval<const PatchMap&>(), std::declval<SurfaceSet&>()))>>
    : std::true_type {};

template <class C, class = void>
struct has_train_member : std::false_type {};
template <class C>
struct has_train_member<
    C, std::void_t<decltype(std::declval<C&>().train(std::declval<const FeatureMatrix&>(), std::declval<const std::vector<int>&>()))>>
    : std::true_type {};
template <class C, class = void>
struct has_probability_member : std::false_type {};
template <class C>
struct has_probability_member<C, std::void_t<decltype(double(std::declval<const C&>().probability(std::declval<const double*>(), std::size_t{})))>>
    : std::true_type {};
template <class C, class = void>
struct has_dim_member : std::false_type {};
template <class C>
struct has_dim_member<C, std::void_t<decltype(std::size_t(std::declval<const C&>().dim()))>> : std::true_type {};

template <class P, class = void>
struct has_partition_member : std::false_type {};
template <class P>
struct has_partition_member<
    P, std::void_t<decltype(std::declval<const P&>().partition(std::size_t{}, std::declval<const std::vector<WeightedEdge>&>(),
                                                               std::declval<const std::vector<double>&>(), std::declval<std::vector<int>&>()))>>
    : std::true_type {};
/// A policy's own per-thread buffers: its nested Workspace when it declares one (and then the
/// overload taking it), nothing otherwise.
struct NoWorkspace {};
template <class P, class = void>
struct workspace_of {
  using type = NoWorkspace;
};
template <class P>
struct workspace_of<P, std::void_t<typename P::Workspace>> {
  using type = typename P::Workspace;
};
template <class P>
using workspace_of_t = typename workspace_of<P>::type;

/// c.cluster(f, nm, pm[, ws]): with the clusterer's Workspace when it has one.
template <class C>
void run_cluster(const C& c, const RgbdFrame& f, const NormalMap& nm, PatchMap& pm, workspace_of_t<C>& ws) {
  if constexpr (std::is_same_v<workspace_of_t<C>, NoWorkspace>) {
    (void)ws;
    c.cluster(f, nm, pm);
  } else {
    c.cluster(f, nm, pm, ws);
  }
}

/// m.fit(f, nm, patches, out[, ws]): with the surface model's Workspace when it has one.
template <class M>
void run_fit(const M& m, const RgbdFrame& f, const NormalMap& nm, const PatchMap& patches, SurfaceSet& out, workspace_of_t<M>& ws) {
  if constexpr (std::is_same_v<workspace_of_t<M>, NoWorkspace>) {
    (void)ws;
    m.fit(f, nm, patches, out);
  } else {
    m.fit(f, nm, patches, out, ws);
  }
}
}  // namespace detail

/// The Clusterer policy:
///   void cluster(const RgbdFrame&, const NormalMap&, PatchMap& out) const;
/// labels every valid pixel of the frame with a patch and fills out completely (use
/// finalize_patch_map). It must be const. A clusterer that keeps buffers across frames declares
/// them as a nested `struct Workspace` and an overload cluster(f, nm, out, Workspace&); the
/// Segmenter keeps one per Segmenter::Workspace and passes it.
template <class C>
constexpr bool check_clusterer() {
  static_assert(detail::has_params_member<C>::value, "Clusterer: needs a nested `struct Params` and a member `Params params;`");
  static_assert(detail::has_cluster_member<C>::value, "Clusterer: needs `void cluster(const RgbdFrame&, const NormalMap&, PatchMap&) const`");
  return true;
}

/// The SurfaceModel policy:
///   void fit(const RgbdFrame&, const NormalMap&, const PatchMap& patches, SurfaceSet& out) const;
/// turns patches into surfaces (it may merge patches; out.map then differs from patches). Like a
/// clusterer it may declare a `struct Workspace` and fit(f, nm, patches, out, Workspace&).
template <class M>
constexpr bool check_surface_model() {
  static_assert(detail::has_params_member<M>::value, "SurfaceModel: needs a nested `struct Params` and a member `Params params;`");
  static_assert(detail::has_fit_member<M>::value,
                "SurfaceModel: needs `void fit(const RgbdFrame&, const NormalMap&, const PatchMap&, SurfaceSet&) const`");
  return true;
}

/// The Classifier policy:
///   void train(const FeatureMatrix& X, const std::vector<int>& y);   // y ∈ {0, 1}
///   double probability(const double* x, std::size_t n) const;       // P(y = 1 | x)
///   std::size_t dim() const;                                        // features it expects
template <class C>
constexpr bool check_classifier() {
  static_assert(detail::has_params_member<C>::value, "Classifier: needs a nested `struct Params` and a member `Params params;`");
  static_assert(detail::has_train_member<C>::value, "Classifier: needs `void train(const FeatureMatrix&, const std::vector<int>&)`");
  static_assert(detail::has_probability_member<C>::value, "Classifier: needs `double probability(const double*, std::size_t) const`");
  static_assert(detail::has_dim_member<C>::value, "Classifier: needs `std::size_t dim() const` (features it expects)");
  return true;
}

/// The Partitioner policy:
///   void partition(std::size_t nodes, const std::vector<WeightedEdge>& edges,
///                  const std::vector<double>& node_pixels, std::vector<int>& component) const;
/// assigns each node a component id 0 … k−1 (edges' w = 1 − P(same)).
template <class P>
constexpr bool check_partitioner() {
  static_assert(detail::has_params_member<P>::value, "Partitioner: needs a nested `struct Params` and a member `Params params;`");
  static_assert(detail::has_partition_member<P>::value,
                "Partitioner: needs `void partition(std::size_t, const std::vector<WeightedEdge>&, const std::vector<double>&, "
                "std::vector<int>&) const`");
  return true;
}

}  // namespace gestalt
