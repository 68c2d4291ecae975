// lsf runtime: the frozen neural shader (DESIGN.md section 8). Links lsf_core and lsf_model
// only: no autodiff, no trainer, no Ceres.
//
//   lsf::Shader shader = lsf::Shader::load("face.lsfw");        // validated weights file
//   lsf::PreparedAsset asset = shader.prepare(lsf::load_asset("face.glb"));   // once per asset
//   lsf::PreparedEnvironment env = shader.prepare(lsf::EnvMap::load("studio.exr"));  // per HDRI
//   lsf::RenderResult r = shader.render(asset, env, camera);    // const, thread-safe
//   lsf::write_exr("out.exr", r.image);                         // linear RGBA, alpha = coverage
//
// What render computes is exactly the trainer's forward (train/model.h, the function defined by
// model/model_config.h and model/shading_model.h) on every masked pixel, with u = 0.5 shell
// placement; the runtime tests hold it to 1e-4 relative of Model::forward. With
// RenderOptions::antialias > 1 (the default) the edge pixels average that function over
// sub-pixel points instead.
//
// Prepared state. prepare(asset) builds the Embree scene, the per-vertex visibility cache (N =
// the model's SkyDome candidates) and the per-vertex features; prepare(environment) builds the
// SkyDome LightSet, the lighting codes z / z_d through the frozen encoder, and the field's
// first-layer bias with the codes folded in (lsf/frozen_network.h). Both are immutable and
// shared (cheap to copy); a new camera reuses them. prepare(asset, environment) builds what
// depends on both: the per-vertex lighting of the transmission and diffusion terms (B, Delta;
// exact), and with RenderOptions::vertex_cache the approximate per-vertex cache of the
// view-independent terms (field SH, direct subsurface irradiance). Pass it to every frame of
// that pair; a frame without it computes B and Delta itself (RenderStats::vertex_lighting_ms).
// Nothing is cached behind the caller's back: prepared state is immutable.
//
// Skips (reported in RenderStats::skipped), each exact unless marked:
//   - only pixels a primary ray hits are shaded; the rest stay (0, 0, 0, 0), or show
//     RenderOptions::background (alpha 0);
//   - per sample, lights below the horizon (surface and subsurface terms both 0) or with zero
//     visibility are culled: the SIMD light-sum kernel (model/shading_light_sums.h) skips every
//     block of eight lights that has no survivor, bit-identical to summing every light
//     (`cull_lights = false` is the reference);
//   - a model exported without a term (model/model_config.h ModelTerms) never evaluates it: no
//     encoder / field without the field, no material net without learned outputs;
//   - opaque materials (Material::has_subsurface() false: lambert, ggx) take sigma = 0 (the
//     Lambert cosine; exact when the model's scattering is 0 or off) and skip the shell field
//     samples below the surface (S = 1; exact for S = 1 models);
//   - samples facing away from the viewer (n . wo <= 0, Lo = 0 by the equation) skip the light
//     loop.
//
// Errors: every bad input (weights file, environment, asset, camera) throws lsf::Error naming it;
// render never returns a NaN or Inf pixel (a non-finite sample is written as 0 and counted).
#pragma once

#include "core/asset.h"
#include "core/camera.h"
#include "core/envmap.h"
#include "core/image.h"
#include "model/lighting.h"
#include "model/model_config.h"
#include "model/weights_file.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace lsf {

// DESIGN.md's sketch calls the HDRI an Environment.
using Environment = EnvMap;

struct RenderOptions {
    // Per-sample shadow rays toward every light that survives the horizon test, instead of the
    // barycentric interpolation of the per-vertex visibility cache the model was trained with.
    bool exact_visibility = false;
    // Drop lights with zero contribution before the light loop (exact; off = the reference).
    bool cull_lights = true;
    // sigma = 0 and no shell samples for opaque materials (see the header comment).
    bool opaque_skips_subsurface = true;
    // Opaque materials (lambert, ggx) are shaded by the physical terms alone: diffuse gain,
    // specular strength and roughness factor 1, and no light sampling field. No dataset preset
    // holds an opaque material, so a model's learned gain and field are skin's and jade's, and on a
    // Lambert head they add 10-18% of red light that is not there (bench/RESULTS.md, "Opaque
    // materials"). Off: the model's learned terms (for a model trained on opaque materials).
    bool opaque_physical = true;
    // Build (prepare) and use (render) the approximate vertex cache of the PreparedVertexTerms
    // passed (ignored when none is passed; their B and Delta are used either way): the terms
    // that do not depend on the viewer are read from a per-vertex cache and interpolated
    // barycentrically instead of being evaluated per sample:
    //   - the light sampling field's SH (the field is evaluated at the vertices, their textures
    //     filtered over the one-ring, at six viewing angles cos_o in [0.05, 1], and
    //     interpolated linearly in the sample's cos_o);
    //   - the direct subsurface irradiance sum_k V_k L_k g_sigma(n . w_k) (vertex visibility bits,
    //     vertex shading normal, sigma from the material net seen along the normal), so the
    //     per-sample light loop evaluates only the surface term for lights above the horizon.
    // An approximation (texture detail, normals and visibility vary inside a triangle): on the
    // bench head with the general model it is >= 44 dB against the per-sample image on every
    // frame of a turntable (`lsf bench runtime` reports it; tests/runtime/shader_test.cpp holds
    // it >= 40 dB).
    bool vertex_cache = true;
    // The vertex cache's cos_o nodes (>= 1; 1 = the field seen along the normal). On the bench
    // head's turntable the worst frame against per-sample rendering is 37.9 / 28.8 / 36.5 /
    // 42.2 / 44.3 / 44.4 dB with 1 / 2 / 3 / 4 / 6 / 8 nodes (bench/RESULTS.md, "The vertex
    // cache"; `lsf -v bench runtime --view-nodes N`).
    int vertex_cache_view_nodes = 6;
    int tile_rows = 512;  // samples per inference tile (GEMM rows), >= 1
    // Antialiasing: silhouette and depth-edge pixels are shaded at antialias x antialias
    // stratified sub-pixel points and averaged, as the path tracer averages a pixel's area
    // (core/gbuffer.h cast_primary_antialiased); every other pixel is shaded at its centre.
    // 1 = centre only, which is exactly the trainer's forward on every masked pixel.
    int antialias = 3;
    // Split every masked pixel into antialias x antialias rays, not only the edges: full
    // supersampling, which also averages the shading variation inside a pixel as the path
    // tracer does (slower; bench/RESULTS.md, the ablations row).
    bool antialias_all_pixels = false;
    // What the rays that hit nothing see: null = nothing (RGB 0; alpha is the pixel's coverage),
    // or this map (the HDRI the frame is lit by, as the path tracer shows it): unmasked pixels
    // show it, and it fills the uncovered part of silhouette pixels. Not owned.
    const EnvMap* background = nullptr;
    // Which part of the light to show (model/shading_model.h ShadeLayers): all of it, only the
    // specular (reflected at the interface; the path tracer's albedo-0 image is its ground
    // truth, plus the light that crosses thin parts unscattered, which no albedo stops) or only
    // the diffuse (what entered the surface). Each layer is clamped >= 0, so
    // with a signed field the two may sum to slightly more than the whole.
    enum class Layer { All, Specular, Diffuse };
    Layer layer = Layer::All;
};

// Wall-clock figures are milliseconds of the frame; the per-phase figures inside the tile loop
// are CPU milliseconds summed over the worker threads (their ratio is the phase's share).
struct RenderStats {
    int width = 0, height = 0;
    int64_t pixels = 0;              // width x height
    int64_t samples_shaded = 0;      // surface samples: one per masked pixel, plus sub-pixel ones
    int64_t pixels_skipped = 0;      // pixels with no surface sample: not shaded
    int64_t masked_pixels = 0;       // pixels whose centre ray hits the asset
    int64_t edge_pixels = 0;         // pixels shaded at antialias^2 sub-pixel points
    int64_t samples_backfacing = 0;  // n . wo <= 0: Lo = 0, light loop skipped
    int64_t nonfinite_samples = 0;   // written as 0
    int lights = 0;                  // explicit SkyDome lights of the environment
    // (sample, light) pairs that contribute (V > 0, above the horizon); every pair when
    // cull_lights is off. light_lanes: the SIMD lanes the kernel computed (blocks of 8 lights,
    // culled lanes of a block that has a survivor included): the work done.
    int64_t light_evaluations = 0;
    int64_t light_lanes = 0;
    int64_t lights_below_horizon = 0;
    int64_t lights_occluded = 0;  // zero visibility (cache or shadow ray)
    int64_t shadow_rays = 0;      // exact_visibility only
    int field_samples = 0;        // S used (0: no field)
    bool material_network = false;
    bool field_network = false;  // evaluated per sample (false: absent, or the vertex cache)
    bool vertex_cache = false;   // view-independent terms read from the PreparedVertexTerms cache
    std::vector<std::string> skipped;
    int64_t network_flops = 0;  // GEMM flops of the frame's material + field inference
    int threads = 0;            // worker threads available
    std::string simd;           // ISA of the light sums and the GEMM ("avx512", "avx2+fma", "sse2")

    double primary_ms = 0.0;     // wall: primary rays (G-buffer)
    double light_bits_ms = 0.0;  // wall: the visible vertices' cache bits in the lights' order
    // wall: the per-vertex lighting of the transmission and diffusion terms (B, Delta) for this
    // environment; ~0 when read from the PreparedVertexTerms passed (vertex_lighting_prepared).
    double vertex_lighting_ms = 0.0;
    bool vertex_lighting_prepared = false;
    double tiles_ms = 0.0;  // wall: the parallel tile loop (features, networks, shading)
    double total_ms = 0.0;  // wall: the whole render call
    double features_cpu_ms = 0.0;
    double material_cpu_ms = 0.0;
    double field_cpu_ms = 0.0;
    double shading_cpu_ms = 0.0;  // visibility, culling, the shading kernel, writes

    double mean_lights_per_sample() const {
        return samples_shaded ? double(light_evaluations) / double(samples_shaded) : 0.0;
    }
    double mean_lanes_per_sample() const {
        return samples_shaded ? double(light_lanes) / double(samples_shaded) : 0.0;
    }
    double network_cpu_ms() const { return material_cpu_ms + field_cpu_ms; }
    nlohmann::json to_json() const;
};

struct RenderResult {
    Image image;  // RGBA linear float, channels R, G, B, A; A = 1 on masked pixels, else 0
    RenderStats stats;
};

class Shader;

// An asset prepared for one shader (its feature settings and SkyDome candidate count).
class PreparedAsset {
public:
    PreparedAsset() = default;
    bool empty() const { return !state_; }
    const Asset& asset() const;
    int vertex_count() const;
    nlohmann::json stats() const;  // vertices, triangles, visibility / feature prepare times
    struct State;
    const State& state() const;

private:
    friend class Shader;
    std::shared_ptr<const State> state_;
};

// An environment prepared for one shader: LightSet, codes, folded field bias.
class PreparedEnvironment {
public:
    PreparedEnvironment() = default;
    bool empty() const { return !state_; }
    const PreparedLighting& lighting() const;
    std::span<const float> lighting_code() const;  // z (empty without the field)
    std::span<const float> direct_code() const;    // z_d (empty without direct_code)
    nlohmann::json stats() const;
    struct State;
    const State& state() const;

private:
    friend class Shader;
    std::shared_ptr<const State> state_;
};

// The per-vertex terms of one (asset, environment) pair, reused across cameras: B and Delta
// (exact), and the approximate cache of RenderOptions::vertex_cache when it was on.
class PreparedVertexTerms {
public:
    PreparedVertexTerms() = default;
    bool empty() const { return !state_; }
    nlohmann::json stats() const;
    struct State;
    const State& state() const;

private:
    friend class Shader;
    std::shared_ptr<const State> state_;
};

class Shader {
public:
    // Reads and validates a .lsfw file (model/weights_file.h); throws lsf::Error naming the file
    // and what is wrong (magic, version, truncation, shapes, checksum).
    static Shader load(const std::filesystem::path& path);
    static Shader from_bytes(std::span<const uint8_t> bytes, const std::string& source = "weights");
    static Shader from_weights(const WeightsFile& file);
    // The built-in general model: models/general.lsfw of the source tree, compiled into the
    // runtime (trained on the `general` dataset preset, models/general.json; README "The general
    // model"). What `lsf render` uses without --model.
    static Shader general();

    Shader(Shader&&) noexcept;
    Shader& operator=(Shader&&) noexcept;
    Shader(const Shader&) = delete;
    Shader& operator=(const Shader&) = delete;
    ~Shader();

    const ModelConfig& config() const;
    uint64_t checksum() const;        // of the weights file; prepared state carries it
    nlohmann::json describe() const;  // describe_weights_file + the runtime's network plan

    PreparedAsset prepare(const Asset& asset) const;
    PreparedAsset prepare(std::shared_ptr<const Asset> asset) const;
    // The same, reading and writing the traced part (visibility and back caches, per-vertex
    // features, diffusion kernel) in a folder of prepared-asset files keyed by the asset's
    // content and this model's settings (model/prepare.h): a second prepare of the same asset
    // skips the ray tracing. stats() says whether it came from the file.
    PreparedAsset prepare(std::shared_ptr<const Asset> asset,
                          const std::filesystem::path& cache_dir) const;
    PreparedEnvironment prepare(const EnvMap& environment) const;
    // The same with other SkyDome settings than the model's (ablations: K_max, thresholds,
    // intensity mode). The candidates N must stay the model's: the visibility cache has one bit
    // per candidate. Throws lsf::Error for invalid settings or another N.
    PreparedEnvironment prepare(const EnvMap& environment, const SkyDomeSettings& skydome) const;
    // The per-vertex terms of (asset, environment) for the given options' vertex_cache and
    // opaque_skips_subsurface (render checks the latter matches).
    PreparedVertexTerms prepare(const PreparedAsset& asset, const PreparedEnvironment& environment,
                                const RenderOptions& options = {}) const;

    // The full version. Throws lsf::Error for an invalid camera or prepared state from another
    // shader. `vertex_terms` may be null (per-sample field).
    RenderResult render(const PreparedAsset& asset, const PreparedEnvironment& environment,
                        const Camera& camera, const RenderOptions& options,
                        const PreparedVertexTerms* vertex_terms) const;
    RenderResult render(const PreparedAsset& asset, const PreparedEnvironment& environment,
                        const Camera& camera, const RenderOptions& options = {}) const {
        return render(asset, environment, camera, options, nullptr);
    }
    RenderResult render(const PreparedAsset& asset, const PreparedEnvironment& environment,
                        const Camera& camera, const RenderOptions& options,
                        const PreparedVertexTerms& vertex_terms) const {
        return render(asset, environment, camera, options, &vertex_terms);
    }

    struct Impl;

private:
    explicit Shader(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace lsf
