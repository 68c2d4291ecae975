// An asset prepared for a model, once: the one sequence the trainer, the runtime and the
// baselines run. It builds the Embree scene, the per-vertex visibility cache (the model's
// SkyDome candidates), the per-vertex features, and what the enabled terms read: the back cache
// of the transmission term (model/transmission.h) and the kernel of the diffusion term
// (model/diffusion.h). The result is immutable; the per-lighting vertex terms (B, Delta) are
// computed from it by vertex_lighting (model/diffusion.h) and held by whoever renders with them
// (the trainer per (asset, HDRI), the runtime in PreparedVertexTerms), never cached inside it.
#pragma once

#include "core/asset.h"
#include "core/raycast.h"
#include "model/diffusion.h"
#include "model/features.h"
#include "model/model_config.h"
#include "model/visibility.h"

#include <memory>
#include <optional>

namespace lsf {

// What to build for an asset.
struct AssetPrepareSettings {
    int candidates = 0;            // visibility-cache bits per vertex (the SkyDome's N), >= 1
    FeatureSettings features;      // the feature columns
    bool back_visibility = false;  // the transmission term's back cache
    std::optional<DiffusionConfig> diffusion;  // the diffusion term's kernel, with its widths

    // What `config`'s terms read.
    static AssetPrepareSettings for_model(const ModelConfig& config);
};

struct ModelAsset {
    std::shared_ptr<const Asset> asset;
    std::unique_ptr<RayScene> scene;
    VisibilityCache cache;
    // Points at `cache`: a ModelAsset is built in place and never moved (prepare_model_asset
    // returns it behind a pointer).
    AssetFeatures features;
    VisibilityCache back;       // empty unless settings.back_visibility
    DiffusionKernel diffusion;  // empty without settings.diffusion or for an opaque material
    bool opaque = false;        // !material.has_subsurface()
    struct Timings {
        double scene = 0, visibility = 0, features = 0, back = 0, diffusion = 0;  // ms
    } ms;

    ModelAsset() = default;
    ModelAsset(const ModelAsset&) = delete;
    ModelAsset& operator=(const ModelAsset&) = delete;

    // B and Delta for one light set (model/diffusion.h vertex_lighting), each only when
    // wanted and built.
    VertexLighting lighting(const LightSet& lights, bool transmission, bool diffusion) const;
};

// Throws lsf::Error naming the asset's source for a null asset, no triangles or bad settings.
std::shared_ptr<const ModelAsset> prepare_model_asset(std::shared_ptr<const Asset> asset,
                                                      const AssetPrepareSettings& settings);

}  // namespace lsf
