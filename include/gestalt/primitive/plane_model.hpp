#pragma once
/// \file plane_model.hpp
/// The plane-only SurfaceModel: every patch becomes a total-least-squares plane. Also the
/// SurfaceModel policy check shared by all surface models.
#include <type_traits>

#include "gestalt/core/policies.hpp"
#include "gestalt/core/frame.hpp"
#include "gestalt/core/normal_map.hpp"
#include "gestalt/core/patch_map.hpp"
#include "gestalt/core/surface_set.hpp"

namespace gestalt {

/// Every patch is modelled by its least-squares plane; nothing is merged.
struct PlaneSurfaceModel {
  struct Params {};
  /// Its parameters, checked at each call that uses them.
  Params params;
  /// One plane surface per patch of `patches`, written to out.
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
