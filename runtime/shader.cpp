#include "lsf/shader.h"

#include "model/diffusion.h"
#include "core/error.h"
#include "model/features.h"
#include "core/gbuffer.h"
#include "core/parallel.h"
#include "core/raycast.h"
#include "model/shading_light_sums.h"
#include "model/shading_model.h"
#include "model/transmission.h"
#include "model/visibility.h"
#include "lsf/frozen_network.h"

#include <spdlog/spdlog.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>

namespace lsf {

using json = nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
int64_t ns_since(Clock::time_point t0) {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
}

// Encoder tokens per inference tile in prepare(environment).
constexpr int kTokenTile = 1024;

}  // namespace

// ---- state --------------------------------------------------------------------------------------

struct Shader::Impl {
    WeightsFile file;  // header + tensors as read (for describe)
    ModelConfig config;
    FeatureLayout layout;
    FrozenMlp encoder, material, field;
    int folded_code_inputs = 0;  // z (+ z_d) columns moved out of the field's first GEMM
};

struct PreparedAsset::State {
    uint64_t shader_checksum = 0;
    std::shared_ptr<const Asset> asset;
    std::unique_ptr<RayScene> scene;
    VisibilityCache cache;
    AssetFeatures features;  // features.visibility points at `cache` (State never moves)
    bool opaque = false;
    VisibilityCache back;  // back-visibility cache of the transmission term (with the term only)
    DiffusionKernel diffusion;  // the diffusion term's blur (with the term and subsurface only)
    double scene_ms = 0, visibility_ms = 0, features_ms = 0, back_ms = 0, diffusion_ms = 0;

    // The per-vertex terms that depend on the lighting but not on the camera (B, Delta), for the
    // environments this asset was last rendered in, so that the next frame reuses them. render
    // is const and may run concurrently: the list is guarded; entries are immutable.
    struct Lit {
        std::weak_ptr<const PreparedEnvironment::State> environment;
        bool transmission = false, diffusion = false;
        VertexLighting terms;
    };
    static constexpr size_t kLitCached = 4;
    mutable std::mutex lit_mutex;
    mutable std::vector<std::shared_ptr<const Lit>> lit;  // most recent last
};

struct PreparedEnvironment::State {
    uint64_t shader_checksum = 0;
    PreparedLighting lighting;
    std::vector<float> z, z_d;
    std::vector<float> field_bias0;  // b0 + W_code [z; z_d]
    // The lights as the SIMD light-sum kernel reads them (with each light's visibility-cache bit),
    // in spatial blocks of eight so the horizon culls whole blocks.
    LightsSoA soa;
    double lighting_ms = 0, encode_ms = 0;
};

struct PreparedVertexTerms::State {
    uint64_t shader_checksum = 0;
    std::shared_ptr<const PreparedAsset::State> asset;
    std::shared_ptr<const PreparedEnvironment::State> environment;
    int samples = 0;            // S field samples per vertex (0: no field)
    std::vector<float> sh;      // [vertex][j][12], already times E
    bool opaque_skip = false;   // built with sigma = 0 / S = 1 (opaque material, option on)
    std::vector<Vec3f> direct;  // per vertex sum_k V_k L_k g_sigma(n . w_k), or empty
    double ms = 0;
};

const Asset& PreparedAsset::asset() const { return *state().asset; }
int PreparedAsset::vertex_count() const { return int(state().asset->mesh.vertex_count()); }
const PreparedAsset::State& PreparedAsset::state() const {
    if (!state_) fail("PreparedAsset", "empty (not prepared by Shader::prepare)");
    return *state_;
}
json PreparedAsset::stats() const {
    const State& s = state();
    return {{"vertices", s.asset->mesh.vertex_count()},
            {"triangles", s.asset->mesh.triangle_count()},
            {"material", s.asset->material.type},
            {"opaque", s.opaque},
            {"visibility_candidates", s.cache.candidates()},
            {"scene_ms", s.scene_ms},
            {"visibility_ms", s.visibility_ms},
            {"back_visibility_ms", s.back_ms},
            {"diffusion_kernel_ms", s.diffusion_ms},
            {"diffusion_kernel_entries", s.diffusion.neighbours.size()},
            {"features_ms", s.features_ms}};
}

const PreparedLighting& PreparedEnvironment::lighting() const { return state().lighting; }
std::span<const float> PreparedEnvironment::lighting_code() const { return state().z; }
std::span<const float> PreparedEnvironment::direct_code() const { return state().z_d; }
const PreparedEnvironment::State& PreparedEnvironment::state() const {
    if (!state_) fail("PreparedEnvironment", "empty (not prepared by Shader::prepare)");
    return *state_;
}
json PreparedEnvironment::stats() const {
    const State& s = state();
    return {{"lights", s.lighting.lights.size()},
            {"energy", s.lighting.energy},
            {"skydome", s.lighting.lights.stats.to_json()},
            {"env_tokens", s.lighting.env_token_count()},
            {"lighting_ms", s.lighting_ms},
            {"encode_ms", s.encode_ms}};
}

const PreparedVertexTerms::State& PreparedVertexTerms::state() const {
    if (!state_) fail("PreparedVertexTerms", "empty (not prepared by Shader::prepare)");
    return *state_;
}
json PreparedVertexTerms::stats() const {
    const State& s = state();
    return {{"vertices", s.asset->asset->mesh.vertex_count()},
            {"field_samples", s.samples},
            {"ms", s.ms}};
}

json RenderStats::to_json() const {
    return {{"width", width},
            {"height", height},
            {"pixels", pixels},
            {"samples_shaded", samples_shaded},
            {"pixels_skipped", pixels_skipped},
            {"masked_pixels", masked_pixels},
            {"edge_pixels", edge_pixels},
            {"samples_backfacing", samples_backfacing},
            {"nonfinite_samples", nonfinite_samples},
            {"lights", lights},
            {"light_evaluations", light_evaluations},
            {"mean_lights_per_sample", mean_lights_per_sample()},
            {"light_lanes", light_lanes},
            {"mean_lanes_per_sample", mean_lanes_per_sample()},
            {"simd", simd},
            {"lights_below_horizon", lights_below_horizon},
            {"lights_occluded", lights_occluded},
            {"shadow_rays", shadow_rays},
            {"field_samples", field_samples},
            {"material_network", material_network},
            {"field_network", field_network},
            {"vertex_cache", vertex_cache},
            {"vertex_lighting_cached", vertex_lighting_cached},
            {"skipped", skipped},
            {"network_flops", network_flops},
            {"threads", threads},
            {"ms",
             {{"primary", primary_ms},
              {"light_bits", light_bits_ms},
              {"vertex_lighting", vertex_lighting_ms},
              {"tiles", tiles_ms},
              {"total", total_ms},
              {"features_cpu", features_cpu_ms},
              {"material_cpu", material_cpu_ms},
              {"field_cpu", field_cpu_ms},
              {"shading_cpu", shading_cpu_ms}}}};
}

// ---- loading ------------------------------------------------------------------------------------

Shader::Shader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Shader::Shader(Shader&&) noexcept = default;
Shader& Shader::operator=(Shader&&) noexcept = default;
Shader::~Shader() = default;

Shader Shader::load(const std::filesystem::path& path) {
    return from_weights(read_weights_file(path));
}

Shader Shader::from_bytes(std::span<const uint8_t> bytes, const std::string& source) {
    return from_weights(decode_weights_file(bytes, source));
}

Shader Shader::from_weights(const WeightsFile& file) {
    auto impl = std::make_unique<Impl>();
    impl->file = file;
    impl->config = file.config;
    impl->config.validate("weights file:model");
    impl->layout = FeatureLayout::make(impl->config.features);
    for (const NetSpec& spec : impl->config.networks()) {
        FrozenMlp net(spec, file);
        if (spec.name == "encoder")
            impl->encoder = std::move(net);
        else if (spec.name == "material")
            impl->material = std::move(net);
        else
            impl->field = std::move(net);
    }
    if (!impl->field.empty() && !impl->config.terms.transfer_field) {
        // The field input ends with z (+ z_d): fold them into a per-lighting bias.
        impl->folded_code_inputs =
            impl->config.code_width * (impl->config.terms.direct_code ? 2 : 1);
        impl->field.split_trailing_inputs(impl->folded_code_inputs);
    }
    return Shader(std::move(impl));
}

const ModelConfig& Shader::config() const { return impl_->config; }
uint64_t Shader::checksum() const { return impl_->file.checksum; }

json Shader::describe() const {
    json d = describe_weights_file(impl_->file);
    json nets = json::array();
    for (const FrozenMlp* n : {&impl_->encoder, &impl_->material, &impl_->field}) {
        if (n->empty()) continue;
        json widths = json::array({n->in()});
        for (int l = 0; l < n->layers(); ++l) widths.push_back(n->layer(l).W.rows());
        nets.push_back(
            {{"name", n->spec().name}, {"gemm_widths", widths}, {"flops_per_row", n->flops(1)}});
    }
    d["runtime"] = {{"networks", nets}, {"folded_code_inputs", impl_->folded_code_inputs}};
    return d;
}

// ---- prepare ------------------------------------------------------------------------------------

PreparedAsset Shader::prepare(const Asset& asset) const {
    return prepare(std::make_shared<const Asset>(asset));
}

PreparedAsset Shader::prepare(std::shared_ptr<const Asset> asset) const {
    if (!asset) fail("Shader::prepare", "null asset");
    const std::string where = asset->source.empty() ? "asset" : asset->source.string();
    if (asset->mesh.triangle_count() == 0) fail(where, "the asset has no triangles");
    auto s = std::make_shared<PreparedAsset::State>();
    s->shader_checksum = checksum();
    s->asset = std::move(asset);
    s->opaque = !s->asset->material.has_subsurface();
    auto t = Clock::now();
    s->scene = std::make_unique<RayScene>(s->asset->mesh);
    s->scene_ms = ms_since(t);
    t = Clock::now();
    s->cache = build_visibility_cache(*s->scene, s->asset->mesh, impl_->config.skydome.candidates);
    s->visibility_ms = ms_since(t);
    t = Clock::now();
    s->features = prepare_asset_features(*s->asset, *s->scene, s->cache, impl_->config.features);
    s->features_ms = ms_since(t);
    if (impl_->config.terms.transmission) {
        t = Clock::now();
        s->back = build_back_visibility_cache(*s->scene, s->asset->mesh,
                                              impl_->config.skydome.candidates);
        s->back_ms = ms_since(t);
    }
    if (impl_->config.terms.diffusion) {
        t = Clock::now();
        const DiffusionConfig& dc = impl_->config.diffusion;
        s->diffusion = build_diffusion_kernel(
            s->asset->mesh, asset_diffusion_widths_m(*s->asset, dc.width_scale, dc.albedo_width));
        s->diffusion_ms = ms_since(t);
    }
    PreparedAsset out;
    out.state_ = std::move(s);
    return out;
}

namespace {

// z = sum_t w_t encoder(token_t) (model/model_config.h), tokens embedded in parallel tiles.
std::vector<float> encode_tokens(const FrozenMlp& encoder, const std::vector<float>& tokens,
                                 const std::vector<float>& weights, int D) {
    const int T = int(weights.size());
    std::vector<float> z(size_t(D), 0.0f);
    if (T == 0) return z;
    std::vector<float> emb(size_t(T) * size_t(D));
    parallel_chunks(T, kTokenTile, [&](int64_t, int64_t b, int64_t e) {
        std::vector<float> scratch;
        encoder.forward(tokens.data() + b * kTokenWidth, int(e - b), kTokenWidth,
                        emb.data() + b * D, scratch);
    });
    pool_tokens(emb.data(), weights.data(), T, D, z.data());
    return z;
}

}  // namespace

PreparedEnvironment Shader::prepare(const EnvMap& environment) const {
    return prepare(environment, impl_->config.skydome);
}

PreparedEnvironment Shader::prepare(const EnvMap& environment,
                                    const SkyDomeSettings& skydome) const {
    skydome.validate("Shader::prepare: SkyDome settings");
    if (skydome.candidates != impl_->config.skydome.candidates)
        fail("Shader::prepare: SkyDome settings",
             "candidates is {}, but the model's visibility cache has {} (one bit per candidate)",
             skydome.candidates, impl_->config.skydome.candidates);
    auto s = std::make_shared<PreparedEnvironment::State>();
    s->shader_checksum = checksum();
    auto t = Clock::now();
    s->lighting = prepare_lighting(environment, skydome, impl_->config.lighting);
    s->lighting_ms = ms_since(t);
    t = Clock::now();
    if (!impl_->field.empty() && !impl_->encoder.empty()) {  // a transfer field has no codes
        const int D = impl_->config.code_width;
        const PreparedLighting& P = s->lighting;
        s->z = encode_tokens(impl_->encoder, P.env_tokens, P.env_weights, D);
        std::vector<float> codes = s->z;
        if (impl_->config.terms.direct_code) {
            s->z_d = encode_tokens(impl_->encoder, P.light_tokens, P.light_weights, D);
            codes.insert(codes.end(), s->z_d.begin(), s->z_d.end());
        }
        s->field_bias0 = impl_->field.folded_bias(codes.data());
    }
    s->encode_ms = ms_since(t);
    s->soa = LightsSoA(s->lighting.lights, LightOrder::Spatial);
    PreparedEnvironment out;
    out.state_ = std::move(s);
    return out;
}

namespace {

void check_same_shader(uint64_t expected, uint64_t got, const char* what) {
    if (expected != got)
        fail("Shader::render",
             "the {} was prepared by another shader (weights checksum {:016x}, this shader "
             "{:016x})",
             what, got, expected);
}

// Field inputs of one tile: features[0, Fn) | PE(p_hat_j) | depth_j, for field sample j. Writes
// rows x width floats; width = Fn + PE + depth columns (the codes are folded into the bias).
void field_inputs(const ModelConfig& cfg, const FeatureLayout& L, const float* feat, int rows,
                  int j, int width, float* out) {
    const PositionEncodingConfig& pe = cfg.position_encoding;
    const bool need_pe = pe.field && pe.frequencies > 0;
    const float d = shell_depth_m(cfg.shell, j);
    for (int r = 0; r < rows; ++r) {
        const float* row = feat + int64_t(r) * L.count;
        float* o = out + int64_t(r) * width;
        std::copy(row, row + L.network_count, o);
        o += L.network_count;
        if (need_pe) {
            Vec3f p;
            for (int c = 0; c < 3; ++c)
                p[c] = row[L.position + c] - d * row[L.inv_half_extent] * row[L.n_geometric + c];
            position_encode(pe, p, o);
            o += pe.width();
        }
        if (cfg.shell.samples > 1) *o++ = d / (cfg.shell.depth_mm * 1e-3f);
    }
}

// Runs the material net over a tile (raw outputs [rows][material_outputs()]); no-op without it.
void eval_material_tile(const Shader::Impl& I, const float* feat, int rows,
                        std::vector<float>& in_buf, std::vector<float>& scratch,
                        std::vector<float>& raw) {
    if (I.material.empty()) return;
    const ModelConfig& cfg = I.config;
    const FeatureLayout& L = I.layout;
    const int mo = cfg.material_outputs();
    raw.resize(size_t(rows) * size_t(mo));
    const PositionEncodingConfig& pe = cfg.position_encoding;
    if (pe.material && pe.frequencies > 0) {
        const int w = L.network_count + pe.width();
        in_buf.resize(size_t(rows) * size_t(w));
        for (int i = 0; i < rows; ++i) {
            const float* row = feat + size_t(i) * L.count;
            float* o = in_buf.data() + size_t(i) * w;
            std::copy(row, row + L.network_count, o);
            position_encode(pe, Vec3f(row[L.position], row[L.position + 1], row[L.position + 2]),
                            o + L.network_count);
        }
        I.material.forward(in_buf.data(), rows, w, raw.data(), scratch);
    } else {
        I.material.forward(feat, rows, L.count, raw.data(), scratch);
    }
}

int field_gemm_input_width(const ModelConfig& cfg) {
    const PositionEncodingConfig& pe = cfg.position_encoding;
    return cfg.network_feature_width() + (pe.field && pe.frequencies > 0 ? pe.width() : 0) +
           (cfg.shell.samples > 1 ? 1 : 0);
}

// Runs the field over a tile for samples j < S, writing field_sh [rows][S][12] times E (a
// transfer field's 36 outputs first through apply_field_transfer with the environment's SH).
void eval_field_tile(const Shader::Impl& I, const PreparedEnvironment::State& E, const float* feat,
                     int rows, int S, std::vector<float>& in_buf, std::vector<float>& out_buf,
                     std::vector<float>& scratch, float* field_sh) {
    const FeatureLayout& L = I.layout;
    const int width = field_gemm_input_width(I.config);
    const float scale = E.lighting.field_scale();
    const bool transfer = I.config.terms.transfer_field;
    const int outs = I.config.field_outputs();
    out_buf.resize(size_t(rows) * size_t(outs));
    for (int j = 0; j < S; ++j) {
        const float* X;
        int stride;
        if (width == L.network_count) {  // no PE, no shell: the feature rows are the input
            X = feat;
            stride = L.count;
        } else {
            in_buf.resize(size_t(rows) * size_t(width));
            field_inputs(I.config, L, feat, rows, j, width, in_buf.data());
            X = in_buf.data();
            stride = width;
        }
        I.field.forward(X, rows, stride, out_buf.data(), scratch,
                        E.field_bias0.empty() ? nullptr : E.field_bias0.data());
        for (int r = 0; r < rows; ++r) {
            float* o = field_sh + (int64_t(r) * S + j) * kFieldShCount;
            const float* raw = out_buf.data() + size_t(r) * size_t(outs);
            float t[kFieldShCount];
            if (transfer) {
                apply_field_transfer(raw, transfer_source(I.config.terms, E.lighting).data(), t);
                raw = t;
            }
            for (int k = 0; k < kFieldShCount; ++k) o[k] = raw[k] * scale;
        }
    }
}

}  // namespace

PreparedVertexTerms Shader::prepare(const PreparedAsset& asset,
                                    const PreparedEnvironment& environment,
                                    const RenderOptions& options) const {
    const PreparedAsset::State& A = asset.state();
    const PreparedEnvironment::State& E = environment.state();
    check_same_shader(checksum(), A.shader_checksum, "asset");
    check_same_shader(checksum(), E.shader_checksum, "environment");
    const Impl& I = *impl_;
    const ModelConfig& cfg = I.config;
    auto s = std::make_shared<PreparedVertexTerms::State>();
    s->shader_checksum = checksum();
    s->asset = asset.state_;
    s->environment = environment.state_;
    s->opaque_skip = A.opaque && options.opaque_skips_subsurface;
    const auto t = Clock::now();
    const Mesh& mesh = A.asset->mesh;
    const int V = int(mesh.vertex_count());
    const bool has_field = !I.field.empty();
    const int S = has_field ? (s->opaque_skip ? 1 : cfg.shell.samples) : 0;
    s->samples = S;
    s->sh.assign(size_t(V) * size_t(S) * kFieldShCount, 0.0f);
    const bool direct = cfg.terms.subsurface;
    if (direct) s->direct.assign(size_t(V), Vec3f::Zero());
    // One (triangle, corner) per vertex; the vertex is seen along its normal (cos_o = 1).
    std::vector<int> tri_of(size_t(V), -1), corner_of(size_t(V), 0);
    for (int tr = 0; tr < int(mesh.triangle_count()); ++tr)
        for (int c = 0; c < 3; ++c) {
            const int v = mesh.triangles[size_t(tr)][c];
            if (tri_of[size_t(v)] < 0) tri_of[size_t(v)] = tr, corner_of[size_t(v)] = c;
        }
    const FeatureLayout& L = I.layout;
    const LightSet& lights = E.lighting.lights;
    const int mo = cfg.material_outputs();
    parallel_chunks(V, 512, [&](int64_t, int64_t b0, int64_t e) {
        const int n = int(e - b0);
        std::vector<float> feat(size_t(n) * size_t(L.count), 0.0f), in_buf, out_buf, scratch, raw;
        for (int i = 0; i < n; ++i) {
            const int v = int(b0) + i;
            if (tri_of[size_t(v)] < 0) continue;  // unreferenced vertex: zero row, terms unused
            Vec3f bary = Vec3f::Zero();
            bary[corner_of[size_t(v)]] = 1.0f;
            const Vec3f wo = mesh.normals.empty() ? Vec3f(0, 0, 1) : mesh.normals[size_t(v)];
            sample_features(A.features, *A.asset, tri_of[size_t(v)], bary, wo,
                            feat.data() + size_t(i) * L.count);
        }
        if (has_field) {
            std::vector<float> sh(size_t(n) * size_t(S) * kFieldShCount);
            eval_field_tile(I, E, feat.data(), n, S, in_buf, out_buf, scratch, sh.data());
            for (int i = 0; i < n; ++i)
                if (tri_of[size_t(b0 + i)] >= 0)
                    std::copy(sh.begin() + int64_t(i) * S * kFieldShCount,
                              sh.begin() + int64_t(i + 1) * S * kFieldShCount,
                              s->sh.begin() + (b0 + i) * S * kFieldShCount);
        }
        if (!direct) return;
        // Direct subsurface irradiance at the vertex: its own visibility bits, its shading normal,
        // its scattering widths (the material net seen along the normal).
        eval_material_tile(I, feat.data(), n, in_buf, scratch, raw);
        for (int i = 0; i < n; ++i) {
            const int v = int(b0) + i;
            if (tri_of[size_t(v)] < 0) continue;
            const float* row = feat.data() + size_t(i) * L.count;
            const Vec3f nv(row[L.n_shading], row[L.n_shading + 1], row[L.n_shading + 2]);
            const MaterialValues<float> mv =
                material_heads(cfg, raw.empty() ? nullptr : raw.data() + size_t(i) * mo);
            const Vec3f sigma = s->opaque_skip ? Vec3f::Zero() : mv.sigma;
            Vec3f D = Vec3f::Zero();
            for (size_t k = 0; k < lights.size(); ++k) {
                if (!A.cache.visible(v, lights.candidate_index[k])) continue;
                const float ci = nv.dot(lights.directions[k]);
                for (int c = 0; c < 3; ++c)
                    D[c] += lights.L_Omega[k][c] * shading::scatter_cosine(ci, sigma[c]);
            }
            s->direct[size_t(v)] = D;
        }
    });
    s->ms = ms_since(t);
    PreparedVertexTerms out;
    out.state_ = std::move(s);
    return out;
}

// ---- render -------------------------------------------------------------------------------------

namespace {

const std::vector<Vec3f> kNoVertexTerms;

// B and Delta of (asset, environment) from the asset's small cache, computed for every vertex on
// a miss (so any later camera finds them). Computed outside the lock: two concurrent first frames
// may both compute, and the results are identical.
std::shared_ptr<const PreparedAsset::State::Lit> lit_vertex_terms(
    const PreparedAsset::State& A, const std::shared_ptr<const PreparedEnvironment::State>& E,
    bool transmission, bool diffusion, bool* cached) {
    using Lit = PreparedAsset::State::Lit;
    {
        std::lock_guard<std::mutex> lock(A.lit_mutex);
        for (const auto& l : A.lit)
            if (l->environment.lock() == E && l->transmission == transmission &&
                l->diffusion == diffusion) {
                *cached = true;
                return l;
            }
    }
    auto l = std::make_shared<Lit>();
    l->environment = E;
    l->transmission = transmission;
    l->diffusion = diffusion;
    l->terms = vertex_lighting(A.cache, transmission ? &A.back : nullptr,
                               diffusion ? &A.diffusion : nullptr, E->lighting.lights);
    std::lock_guard<std::mutex> lock(A.lit_mutex);
    std::erase_if(A.lit, [](const auto& x) { return x->environment.expired(); });
    if (A.lit.size() >= PreparedAsset::State::kLitCached) A.lit.erase(A.lit.begin());
    A.lit.push_back(l);
    *cached = false;
    return l;
}

}  // namespace

RenderResult Shader::render(const PreparedAsset& asset, const PreparedEnvironment& environment,
                            const Camera& camera, const RenderOptions& options,
                            const PreparedVertexTerms* vertex_terms) const {
    const auto t_start = Clock::now();
    validate_camera(camera, "Shader::render", "camera");
    if (options.tile_rows < 1)
        fail("Shader::render", "options.tile_rows: expected >= 1, got {}", options.tile_rows);
    if (options.antialias < 1 || options.antialias > 16)
        fail("Shader::render",
             "options.antialias: expected 1 to 16 sub-pixel rays per axis, got {}",
             options.antialias);
    const Impl& I = *impl_;
    const ModelConfig& cfg = I.config;
    const FeatureLayout& L = I.layout;
    const PreparedAsset::State& A = asset.state();
    const PreparedEnvironment::State& E = environment.state();
    check_same_shader(checksum(), A.shader_checksum, "asset");
    check_same_shader(checksum(), E.shader_checksum, "environment");
    const PreparedVertexTerms::State* VT = nullptr;
    if (vertex_terms && options.vertex_cache) {
        VT = &vertex_terms->state();
        if (VT->asset.get() != &A || VT->environment.get() != &E)
            fail("Shader::render",
                 "the vertex terms were prepared for another asset or environment");
        if (VT->opaque_skip != (A.opaque && options.opaque_skips_subsurface))
            fail("Shader::render",
                 "the vertex terms were prepared with another "
                 "opaque_skips_subsurface option");
    }

    RenderStats st;
    st.width = camera.width;
    st.height = camera.height;
    st.pixels = int64_t(camera.width) * camera.height;
    st.lights = int(E.lighting.lights.size());
    st.threads = tbb::this_task_arena::max_concurrency();
    st.simd = simd_isa_name(SimdIsa::Best);

    // Primary visibility: only pixels a ray hits are shaded; edge pixels at sub-pixel points.
    auto t = Clock::now();
    const PrimarySamples primary =
        cast_primary_antialiased(camera, *A.scene, options.antialias, options.antialias_all_pixels);
    const std::vector<GBufferSample>& px = primary.hits;
    st.primary_ms = ms_since(t);
    const int64_t N = int64_t(px.size());
    st.samples_shaded = N;
    st.masked_pixels = primary.masked_pixels;
    st.edge_pixels = primary.edge_pixels;
    int64_t covered = 0;
    for (int64_t i = 0; i < N; ++i)
        if (i == 0 || px[size_t(i)].pixel != px[size_t(i - 1)].pixel) ++covered;
    st.pixels_skipped = st.pixels - covered;
    std::vector<Vec3f> shaded(size_t(N), Vec3f::Zero());

    // The visible vertices' visibility-cache bits in the lights' order (a byte per block of
    // eight lights), so the light-sum kernel interpolates V without gathering cache bits.
    t = Clock::now();
    const bool cache_bits = options.cull_lights && !options.exact_visibility;
    const int bit_bytes = light_bit_bytes(E.soa);
    std::vector<int32_t> vertex_slot;
    std::vector<uint8_t> light_bits;
    if (cache_bits) {
        vertex_slot.assign(A.asset->mesh.vertex_count(), -1);
        std::vector<int32_t> verts;
        for (const GBufferSample& g : px)
            for (int c = 0; c < 3; ++c) {
                const int v = A.asset->mesh.triangles[size_t(g.tri)][c];
                if (vertex_slot[size_t(v)] < 0) {
                    vertex_slot[size_t(v)] = int32_t(verts.size());
                    verts.push_back(v);
                }
            }
        light_bits.resize(verts.size() * size_t(bit_bytes));
        parallel_chunks(int64_t(verts.size()), 2048, [&](int64_t, int64_t b, int64_t e) {
            for (int64_t i = b; i < e; ++i)
                light_visibility_bits(E.soa, A.cache.vertex_words(verts[size_t(i)]).data(),
                                      light_bits.data() + i * bit_bytes);
        });
    }
    st.light_bits_ms = ms_since(t);

    const bool opaque_skip = A.opaque && options.opaque_skips_subsurface;
    // The transmission term's per-vertex back irradiance for this environment (thin vertices
    // only; model/transmission.h). Opaque materials transmit nothing.
    const bool transmission = cfg.terms.transmission && !opaque_skip;
    // The diffusion term's per-vertex Delta (model/diffusion.h); opaque materials have no kernel.
    const bool diffusion = cfg.terms.diffusion && !opaque_skip && !A.diffusion.empty();
    t = Clock::now();
    const std::shared_ptr<const PreparedAsset::State::Lit> lit =
        transmission || diffusion ? lit_vertex_terms(A, environment.state_, transmission, diffusion,
                                                     &st.vertex_lighting_cached)
                                  : nullptr;
    st.vertex_lighting_ms = ms_since(t);
    const std::vector<Vec3f>& back = lit ? lit->terms.back : kNoVertexTerms;
    const std::vector<Vec3f>& delta = lit ? lit->terms.delta : kNoVertexTerms;
    const bool has_field = !I.field.empty();
    const int S = has_field ? (opaque_skip ? 1 : cfg.shell.samples) : 0;
    const int mo = cfg.material_outputs();
    st.field_samples = S;
    st.material_network = !I.material.empty();
    const bool vt_field = VT && VT->samples > 0;
    const bool vt_direct = VT && !VT->direct.empty();
    st.field_network = has_field && !vt_field;
    st.vertex_cache = VT != nullptr;
    if (st.pixels_skipped > 0) st.skipped.push_back("unmasked pixels");
    const ModelTerms& terms = cfg.terms;
    if (!terms.surface) st.skipped.push_back("surface term (not in the model)");
    if (!terms.subsurface) st.skipped.push_back("direct subsurface term (not in the model)");
    if (!terms.residual) st.skipped.push_back("residual SH (not in the model)");
    if (!terms.field) st.skipped.push_back("light sampling field and encoder (not in the model)");
    if (mo == 0) st.skipped.push_back("material network (not in the model)");
    if (!terms.transmission) st.skipped.push_back("transmission term (not in the model)");
    if (!terms.diffusion) st.skipped.push_back("diffusion term (not in the model)");
    if (opaque_skip) {
        st.skipped.push_back("subsurface scattering width (opaque material: sigma = 0)");
        if (terms.transmission) st.skipped.push_back("transmission (opaque material)");
        if (terms.diffusion) st.skipped.push_back("diffusion (opaque material)");
        if (cfg.shell.samples > 1 && has_field)
            st.skipped.push_back("shell field samples (opaque material)");
    }
    if (vt_field) st.skipped.push_back("per-sample field network (per-vertex cache)");
    if (vt_direct)
        st.skipped.push_back("per-sample direct subsurface light sum (per-vertex cache)");
    if (options.cull_lights) st.skipped.push_back("lights below the horizon or occluded");

    Image img(camera.width, camera.height, 4, 0.0f);
    img.channel_names = {"R", "G", "B", "A"};

    const LightSet& lights = E.lighting.lights;
    const int K = int(lights.size());
    const ShadeTerms shade_terms = terms.shade_terms();
    const Mesh& mesh = A.asset->mesh;

    std::atomic<int64_t> n_backfacing{0}, n_nonfinite{0}, n_eval{0}, n_lanes{0}, n_below{0},
        n_occluded{0}, n_rays{0}, n_flops{0};
    std::atomic<int64_t> ns_features{0}, ns_material{0}, ns_field{0}, ns_shading{0};

    t = Clock::now();
    parallel_chunks(N, options.tile_rows, [&](int64_t, int64_t b, int64_t e) {
        const int n = int(e - b);
        int64_t backfacing = 0, nonfinite = 0, evals = 0, lanes = 0, below = 0, occluded = 0,
                rays = 0, flops = 0;
        // 1. Feature rows.
        auto tp = Clock::now();
        std::vector<float> feat(size_t(n) * size_t(L.count));
        for (int i = 0; i < n; ++i) {
            const GBufferSample& g = px[size_t(b + i)];
            sample_features(A.features, *A.asset, g.tri, g.bary, g.wo,
                            feat.data() + size_t(i) * L.count, g.footprint_m);
        }
        ns_features += ns_since(tp);

        // 2. Material network.
        tp = Clock::now();
        std::vector<float> raw, in_buf, out_buf, scratch;
        eval_material_tile(I, feat.data(), n, in_buf, scratch, raw);
        if (!I.material.empty()) flops += I.material.flops(n);
        ns_material += ns_since(tp);

        // 3. Field: per sample through the network, or interpolated from the vertex cache.
        tp = Clock::now();
        std::vector<float> field_sh;
        if (has_field) {
            field_sh.resize(size_t(n) * size_t(S) * kFieldShCount);
            if (VT && VT->samples > 0) {
                const int VS = VT->samples;
                for (int i = 0; i < n; ++i) {
                    const GBufferSample& g = px[size_t(b + i)];
                    const Vec3i tri = mesh.triangles[size_t(g.tri)];
                    float* o = field_sh.data() + size_t(i) * S * kFieldShCount;
                    for (int k = 0; k < S * kFieldShCount; ++k) {
                        float a = 0.0f;
                        for (int c = 0; c < 3; ++c)
                            a += g.bary[c] * VT->sh[size_t(tri[c]) * VS * kFieldShCount + k];
                        o[k] = a;
                    }
                }
            } else {
                eval_field_tile(I, E, feat.data(), n, S, in_buf, out_buf, scratch, field_sh.data());
                flops += int64_t(S) * I.field.flops(n);
            }
        }
        ns_field += ns_since(tp);

        // 4. Shading: the SIMD light sums (model/shading_light_sums.h), which cull whole blocks
        // of lights below the horizon or occluded, then the light-independent terms.
        tp = Clock::now();
        std::vector<float> all_V(static_cast<size_t>(K));
        std::vector<int> cand(static_cast<size_t>(K));
        std::vector<Ray> shadow(static_cast<size_t>(K));
        std::vector<uint8_t> blocked(static_cast<size_t>(K));
        for (int i = 0; i < n; ++i) {
            const GBufferSample& g = px[size_t(b + i)];
            const float* row = feat.data() + size_t(i) * L.count;
            const ShadeGeometry<float> geo =
                shade_geometry_from_row(L, row, terms.effective_albedo);
            ShadeInputs<float> si;
            si.n = geo.n;
            si.wo = geo.wo;
            si.albedo = geo.albedo;
            si.roughness = geo.roughness;
            si.eta = geo.ior;
            const MaterialValues<float> mv =
                material_heads(cfg, raw.empty() ? nullptr : raw.data() + size_t(i) * mo);
            set_material(si, mv);
            if (opaque_skip) si.sigma = Vec3f::Zero();
            const Vec3i tri = mesh.triangles[size_t(g.tri)];
            if (transmission) si.back = interpolate_vertex(back, tri, g.bary);
            if (diffusion) si.diffusion = interpolate_vertex(delta, tri, g.bary);
            si.field_sh = has_field ? field_sh.data() + size_t(i) * S * kFieldShCount : nullptr;
            si.field_samples = std::max(S, 1);
            si.residual = &lights.residual;
            si.terms = shade_terms;
            si.terms.transmission = transmission;
            si.terms.diffusion = diffusion;
            Vec3f D = Vec3f::Zero();  // the vertex-cached direct subsurface irradiance
            if (vt_direct) {
                si.terms.subsurface = false;  // the kernel sums the surface term only
                for (int k = 0; k < 3; ++k) D += g.bary[k] * VT->direct[size_t(tri[k])];
            }
            LightSums<float> sums;
            const detail::ShadeCommon<float> c = detail::shade_common(si);
            Vec3f Lo = Vec3f::Zero();
            const Vec3f ng(row[L.n_geometric], row[L.n_geometric + 1], row[L.n_geometric + 2]);
            LightVisibility vis;
            LightSumCounts counts;
            if (!(c.cos_o > 0.0f)) {
                ++backfacing;  // Lo = 0 by the equation
            } else if (options.exact_visibility) {
                // A shadow ray per light above the horizon (every light without culling); the
                // others keep V = 0, which the kernel culls anyway.
                int m = K;
                if (options.cull_lights) {
                    m = lights_above_horizon(si, c, E.soa, cand.data());
                } else {
                    for (int k = 0; k < K; ++k) cand[size_t(k)] = k;
                }
                for (int q = 0; q < m; ++q) {
                    const size_t k = size_t(cand[size_t(q)]);  // SoA order
                    const Vec3f w(E.soa.dx[k], E.soa.dy[k], E.soa.dz[k]);
                    shadow[size_t(q)] = Ray{offset_ray_origin(g.position, ng, w), w};
                }
                A.scene->occluded_serial(std::span<const Ray>(shadow.data(), size_t(m)),
                                         std::span<uint8_t>(blocked.data(), size_t(m)));
                rays += m;
                std::fill(all_V.begin(), all_V.end(), 0.0f);
                for (int q = 0; q < m; ++q)
                    all_V[size_t(cand[size_t(q)])] = blocked[size_t(q)] ? 0.0f : 1.0f;
                vis.dense = all_V.data();
                sums = shade_light_sums_simd(si, c, E.soa, vis, options.cull_lights, &counts);
            } else if (options.cull_lights) {
                // VisibilityCache::interpolated inside the kernel, for the blocks it evaluates.
                for (int v = 0; v < 3; ++v) {
                    vis.light_bits[v] =
                        light_bits.data() + size_t(vertex_slot[size_t(tri[v])]) * bit_bytes;
                    vis.bary[v] = g.bary[v];
                }
                sums = shade_light_sums_simd(si, c, E.soa, vis, true, &counts);
            } else {
                // Reference: every light's visibility, every light evaluated.
                sample_light_visibility(A.cache, tri, g.bary,
                                        std::span<const int>(E.soa.candidate.data(), size_t(K)),
                                        all_V.data());
                vis.dense = all_V.data();
                sums = shade_light_sums_simd(si, c, E.soa, vis, false, &counts);
            }
            if (c.cos_o > 0.0f) {
                lanes += counts.lanes;
                if (options.cull_lights) {
                    evals += counts.contributing;
                    below += counts.below_horizon;
                    occluded += counts.occluded;
                } else {
                    evals += K;
                }
            }
            if (vt_direct) {
                sums.subsurface = D;
                si.terms.subsurface = shade_terms.subsurface;
            }
            Lo = shade_compose(si, c, sums);
            if (!std::isfinite(Lo[0]) || !std::isfinite(Lo[1]) || !std::isfinite(Lo[2])) {
                ++nonfinite;
                Lo = Vec3f::Zero();
            }
            shaded[size_t(b + i)] = Lo;
        }
        ns_shading += ns_since(tp);
        n_backfacing += backfacing;
        n_nonfinite += nonfinite;
        n_eval += evals;
        n_lanes += lanes;
        n_below += below;
        n_occluded += occluded;
        n_rays += rays;
        n_flops += flops;
    });
    st.tiles_ms = ms_since(t);

    // Resolve: each pixel is the weighted sum of its samples (one, or the sub-pixel ones) and of
    // its rays' background; alpha is the covered share.
    if (options.background) {
        // A pixel with samples or sub-pixel misses gets its background from those misses; every
        // other pixel shows the map through its centre.
        std::vector<uint8_t> sampled(size_t(st.pixels), 0);
        for (const GBufferSample& g : px) sampled[size_t(g.pixel)] = 1;
        for (const PrimarySamples::Miss& m : primary.misses) sampled[size_t(m.pixel)] = 1;
        const CameraBasis basis = camera.basis();
        parallel_chunks(st.pixels, 4096, [&](int64_t, int64_t b, int64_t e) {
            for (int64_t q = b; q < e; ++q) {
                if (sampled[size_t(q)]) continue;
                const Ray r = camera.generate_ray(basis, float(q % camera.width) + 0.5f,
                                                  float(q / camera.width) + 0.5f);
                const Vec3f Le = options.background->eval(r.d);
                float* p = img.pixels.data() + q * 4;
                for (int c = 0; c < 3; ++c) p[c] = Le[c];
            }
        });
        for (const PrimarySamples::Miss& m : primary.misses) {
            const Vec3f Le = options.background->eval(m.direction);
            float* p = img.pixels.data() + int64_t(m.pixel) * 4;
            for (int c = 0; c < 3; ++c) p[c] += m.weight * Le[c];
        }
    }
    for (int64_t i = 0; i < N; ++i) {
        const float w = primary.weight[size_t(i)];
        float* p = img.pixels.data() + int64_t(px[size_t(i)].pixel) * 4;
        for (int c = 0; c < 3; ++c) p[c] += w * shaded[size_t(i)][c];
        p[3] += w;
    }
    for (int64_t q = 0; q < st.pixels; ++q) {
        float& a = img.pixels[size_t(q) * 4 + 3];
        a = std::min(a, 1.0f);  // the sub-pixel weights sum to 1 up to rounding
    }
    st.samples_backfacing = n_backfacing;
    st.nonfinite_samples = n_nonfinite;
    st.light_evaluations = n_eval;
    st.light_lanes = n_lanes;
    st.lights_below_horizon = n_below;
    st.lights_occluded = n_occluded;
    st.shadow_rays = n_rays;
    st.network_flops = n_flops;
    st.features_cpu_ms = double(ns_features.load()) * 1e-6;
    st.material_cpu_ms = double(ns_material.load()) * 1e-6;
    st.field_cpu_ms = double(ns_field.load()) * 1e-6;
    st.shading_cpu_ms = double(ns_shading.load()) * 1e-6;
    if (st.nonfinite_samples > 0)
        spdlog::warn("render: {} non-finite samples written as 0", st.nonfinite_samples);
    st.total_ms = ms_since(t_start);
    return {std::move(img), std::move(st)};
}

}  // namespace lsf
