// A tiny but complete scene for the model tests: an icosphere asset with its visibility cache
// and features, a small HDRI with a sky gradient and a hot spot, the masked pixels of an 8 x 8
// camera, and a small ModelConfig whose SkyDome uses the cache's candidate count.
#pragma once

#include "core/envmap.h"
#include "model/features.h"
#include "core/gbuffer.h"
#include "model/lighting.h"
#include "model/model_config.h"
#include "core/procedural_mesh.h"
#include "core/raycast.h"
#include "model/visibility.h"

#include <memory>
#include <vector>

namespace lsf::test {

inline constexpr int kFixtureCandidates = 64;

inline ModelConfig tiny_config() {
    ModelConfig c;
    c.seed = 7;
    c.skydome.candidates = kFixtureCandidates;
    c.skydome.K_max = 12;
    c.lighting.token_height = 4;
    c.lighting.token_width = 6;
    c.encoder.hidden = {6};
    c.code_width = 3;
    c.material.hidden = {5};
    c.field.hidden = {6};
    return c;
}

// Sky gradient plus a hot spot (a sun-like cell) and a coloured side: direct lights, a residual
// and non-trivial tokens.
inline EnvMap fixture_env(float scale = 1.0f, float rotation_deg = 0.0f) {
    Image img = Image::rgb(32, 16);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 32; ++x) {
            const float up = 1.0f - float(y) / 16.0f;
            img.set_rgb(x, y,
                        Vec3f(0.2f + 0.6f * up, 0.3f + 0.5f * up, 0.5f + 0.7f * up) +
                            (x < 8 ? Vec3f(0.4f, 0.1f, 0.0f) : Vec3f::Zero()));
        }
    img.set_rgb(20, 4, Vec3f(300.0f, 280.0f, 250.0f));
    return EnvMap(img, rotation_deg, scale);
}

struct FixtureScene {
    Asset asset;
    std::unique_ptr<RayScene> scene;
    VisibilityCache cache;
    AssetFeatures features;
    std::vector<GBufferSample> pixels;
    std::vector<float> rows;  // pixels.size() x feature_count
};

// The sphere, or with `thin` a 4 mm slab with a checker albedo facing the camera (the
// transmission term's and the texture filter's case).
// `roughness` >= 0 replaces the default material's (the specular's smooth and rough paths).
inline std::unique_ptr<FixtureScene> fixture_scene(const ModelConfig& cfg, int image_size = 8,
                                                   bool thin = false, float roughness = -1.0f) {
    auto f = std::make_unique<FixtureScene>();
    f->asset.mesh = thin ? make_slab(Vec3f(0.16f, 0.16f, 0.004f)) : make_icosphere(0.1f, 2);
    if (roughness >= 0.0f) f->asset.material.roughness = roughness;
    if (thin) {  // a fine checker albedo: the texture filter reads it at the pixel footprint
        Image checker = Image::rgb(64, 64);
        for (int y = 0; y < 64; ++y)
            for (int x = 0; x < 64; ++x)
                checker.set_rgb(x, y,
                                (x + y) % 2 ? Vec3f(0.9f, 0.7f, 0.6f) : Vec3f(0.3f, 0.2f, 0.2f));
        f->asset.albedo_map = checker;
    }
    finalize_mesh(f->asset.mesh, f->asset.report, "fixture");
    f->scene = std::make_unique<RayScene>(f->asset.mesh);
    f->cache = build_visibility_cache(*f->scene, f->asset.mesh, cfg.skydome.candidates);
    f->features = prepare_asset_features(f->asset, *f->scene, f->cache, cfg.features);
    Camera cam;
    cam.position = Vec3f(0.1f, 0.15f, 0.5f);
    cam.fov_y_deg = 28.0f;
    cam.width = cam.height = image_size;
    f->pixels = cast_primary(cam, *f->scene);
    const int F = f->features.layout.count;
    f->rows.resize(f->pixels.size() * size_t(F));
    for (size_t i = 0; i < f->pixels.size(); ++i)
        sample_features(f->features, f->asset, f->pixels[i].tri, f->pixels[i].bary, f->pixels[i].wo,
                        f->rows.data() + i * size_t(F), f->pixels[i].footprint_m);
    return f;
}

}  // namespace lsf::test
