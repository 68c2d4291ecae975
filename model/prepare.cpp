#include "model/prepare.h"

#include "core/clock.h"
#include "core/error.h"
#include "model/transmission.h"

#include <chrono>

namespace lsf {

AssetPrepareSettings AssetPrepareSettings::for_model(const ModelConfig& config) {
    AssetPrepareSettings s;
    s.candidates = config.skydome.candidates;
    s.features = config.features;
    s.back_visibility = config.terms.transmission;
    if (config.terms.diffusion) s.diffusion = config.diffusion;
    return s;
}

VertexLighting ModelAsset::lighting(const LightSet& lights, bool transmission,
                                    bool diffusion) const {
    return vertex_lighting(cache, transmission && back.vertex_count() > 0 ? &back : nullptr,
                           diffusion && !this->diffusion.empty() ? &this->diffusion : nullptr,
                           lights);
}

std::shared_ptr<const ModelAsset> prepare_model_asset(std::shared_ptr<const Asset> asset,
                                                      const AssetPrepareSettings& settings) {
    if (!asset) fail("prepare_model_asset", "null asset");
    const std::string where = asset->source.empty() ? "asset" : asset->source.string();
    if (asset->mesh.triangle_count() == 0) fail(where, "the asset has no triangles");
    if (settings.candidates < 1)
        fail(where, "visibility candidates: expected >= 1, got {}", settings.candidates);
    auto a = std::make_shared<ModelAsset>();
    a->asset = std::move(asset);
    a->opaque = !a->asset->material.has_subsurface();
    const Mesh& mesh = a->asset->mesh;
    auto t = Clock::now();
    a->scene = std::make_unique<RayScene>(mesh);
    a->ms.scene = ms_since(t);
    t = Clock::now();
    a->cache = build_visibility_cache(*a->scene, mesh, settings.candidates);
    a->ms.visibility = ms_since(t);
    t = Clock::now();
    a->features = prepare_asset_features(*a->asset, *a->scene, a->cache, settings.features);
    a->ms.features = ms_since(t);
    if (settings.back_visibility) {
        t = Clock::now();
        a->back = build_back_visibility_cache(*a->scene, mesh, settings.candidates);
        a->ms.back = ms_since(t);
    }
    if (settings.diffusion) {
        t = Clock::now();
        a->diffusion = build_diffusion_kernel(
            mesh, asset_diffusion_widths_m(*a->asset, settings.diffusion->width_scale,
                                           settings.diffusion->albedo_width,
                                           settings.diffusion->max_width_mm));
        a->ms.diffusion = ms_since(t);
    }
    return a;
}

}  // namespace lsf
