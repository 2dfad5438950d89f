#pragma once
/// \file plane_model.hpp
/// The plane-only SurfaceModel: every patch becomes a total-least-squares plane. Also the
/// SurfaceModel policy check shared by all surface models.
#include <type_traits>

#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/core/patch_map.hpp"
#include "gestalt/core/surface_set.hpp"

namespace gestalt {

/// The SurfaceModel policy: a type with a nested Params, a member `params`, and
///   void fit(const RgbdFrame&, const NormalMap&, const PatchMap& patches, SurfaceSet& out) const;
/// that turns patches into surfaces (it may merge patches; out.map then differs from patches).
template <class M, class = void>
struct has_fit_member : std::false_type {};
template <class M>
struct has_fit_member<M, std::void_t<decltype(std::declval<const M&>().fit(std::declval<const RgbdFrame&>(), std::declval<const NormalMap&>(),
                                                                            std::declval<const PatchMap&>(), std::declval<SurfaceSet&>()))>>
    : std::true_type {};

template <class M>
constexpr bool check_surface_model() {
  static_assert(has_fit_member<M>::value,
                "SurfaceModel: needs `void fit(const RgbdFrame&, const NormalMap&, const PatchMap&, SurfaceSet&) const`");
  return true;
}

/// Every patch is modelled by its least-squares plane; nothing is merged.
struct PlaneSurfaceModel {
  struct Params {};
  Params params;
  void fit(const RgbdFrame&, const NormalMap&, const PatchMap& patches, SurfaceSet& out) const {
    out.map.labels = patches.labels;
    out.map.patches = patches.patches;
    out.map.pixels = patches.pixels;
    out.map.adjacency = patches.adjacency;
    out.surfaces.resize(patches.size());
    for (std::size_t k = 0; k < patches.size(); ++k) {
      Surface& s = out.surfaces[k];
      s = Surface{};
      s.kind = Surface::Kind::plane;
      s.plane = patches.patches[k].plane;
      s.rms = patches.patches[k].plane_rms;
    }
  }
};

}  // namespace gestalt
