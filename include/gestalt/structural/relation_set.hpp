#pragma once
/// \file relation_set.hpp
/// RelationSet<R...>: compile-time composition of relation functors. One call evaluates every
/// relation for one patch-graph edge into a fixed-size feature vector; the shared per-frame data
/// is the union of what the relations declare they need, computed once. A user adds a relation
/// by writing one struct (see docs/custom_relations.md) and listing it in the set.
#include <array>
#include <cstddef>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>

#include "gestalt/structural/features.hpp"
#include "gestalt/structural/relations.hpp"

namespace gestalt {

/// R is a relation over pairs of type Pair seen through Context: it has a name, its needs and
/// `double operator()(const Context&, const Pair&) const`.
template <class Context, class Pair, class R, class = void>
struct is_relation_of : std::false_type {};
template <class Context, class Pair, class R>
struct is_relation_of<Context, Pair, R,
                      std::void_t<decltype(R::name), decltype(R::needs),
                                  decltype(double(std::declval<const R&>()(std::declval<const Context&>(), std::declval<const Pair&>())))>>
    : std::true_type {};
/// A structural relation: over patch-graph edges, seen through a RelationContext.
template <class R>
using is_relation = is_relation_of<RelationContext, PatchGraph::Edge, R>;

/// Static-asserts, with a message naming the members, that R is a structural relation.
template <class R>
constexpr bool check_relation() {
  static_assert(is_relation<R>::value,
                "Relation: needs `static constexpr const char* name`, `static constexpr unsigned needs` (features:: flags) and "
                "`double operator()(const RelationContext&, const PatchGraph::Edge&) const`");
  return true;
}

/// The relations R... over pairs of type Pair seen through Context, composed at compile time.
/// RelationSet (structural, below) and AssemblyRelationSet (assembly/relation_set.hpp) are its
/// two uses; each checks its members with its own message.
template <class Context, class Pair, class... R>
struct BasicRelationSet {
  static constexpr std::size_t size = sizeof...(R);  ///< relations in the set
  /// The shared per-frame features it reads (features:: flags), computed once per frame.
  static constexpr unsigned needs = (features::none | ... | R::needs);
  using Vector = std::array<double, size>;  ///< one value per relation, in feature order

  std::tuple<R...> relations;  ///< the relation functors (each may carry parameters)

  /// Names of the relations, in feature order.
  static std::array<std::string, size> names() { return {std::string(R::name)...}; }

  /// Evaluates all relations for pair e into out.
  void evaluate(const Context& c, const Pair& e, Vector& out) const { evaluate_impl(c, e, out, std::index_sequence_for<R...>{}); }

private:
  template <std::size_t... I>
  void evaluate_impl(const Context& c, const Pair& e, Vector& out, std::index_sequence<I...>) const {
    ((out[I] = std::get<I>(relations)(c, e)), ...);
  }
};

/// The structural relations R..., evaluated per patch-graph edge into a fixed-size vector.
template <class... R>
struct RelationSet : BasicRelationSet<RelationContext, PatchGraph::Edge, R...> {
  static_assert((check_relation<R>() && ...), "every member of a RelationSet must be a Relation");
  /// This set with more relations appended, e.g. `StructuralRelations::with<NormalAngle>`: the
  /// eleven structural ones keep their order and the new ones follow.
  template <class... More>
  using with = RelationSet<R..., More...>;
};

/// The eleven structural relations of §4.7.1 in the order of Eq. 4.11.
using StructuralRelations =
    RelationSet<relations::ColorSimilarity, relations::RelativeSize, relations::TextureRate, relations::GaborMatch,
                relations::FourierMatch, relations::BorderColor, relations::BorderCurvatureMean, relations::BorderCurvatureVariance,
                relations::BorderDepthMean, relations::BorderDepthVariance, relations::Border3dRatio>;

}  // namespace gestalt
