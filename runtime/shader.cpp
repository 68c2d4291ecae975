#include "lsf/shader.h"

#include "core/clock.h"
#include "model/diffusion.h"
#include "core/error.h"
#include "model/features.h"
#include "model/forward.h"
#include "model/prepare.h"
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
#include <optional>

// The embedded models/general.lsfw (cmake/embed_file.cmake).
extern const unsigned char lsf_general_model[];
extern const std::size_t lsf_general_model_size;

namespace lsf {

using json = nlohmann::json;

namespace {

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
    // The field head (a linear map per lighting) composed into the field's last layer per
    // environment (PreparedEnvironment::State::field_out): the last layer has no activation and
    // is not layer 0 (whose bias the codes replace).
    bool fold_field_head = false;
};

struct PreparedAsset::State {
    uint64_t shader_checksum = 0;
    std::shared_ptr<const ModelAsset> model;  // model/prepare.h, for this shader's config
};

struct PreparedEnvironment::State {
    uint64_t shader_checksum = 0;
    PreparedLighting lighting;
    std::vector<float> z, z_d;
    std::vector<float> field_bias0;  // b0 + W_code [z; z_d]
    // The field's last layer through field_head (when Impl::fold_field_head): it writes the
    // kFieldShCount SH numbers of a sample itself.
    std::optional<FrozenMlp::Layer> field_out;
    // The lights as the SIMD light-sum kernel reads them (with each light's visibility-cache bit),
    // in spatial blocks of eight so the horizon culls whole blocks.
    LightsSoA soa;
    double lighting_ms = 0, encode_ms = 0;
};

struct PreparedVertexTerms::State {
    uint64_t shader_checksum = 0;
    std::shared_ptr<const PreparedAsset::State> asset;
    std::shared_ptr<const PreparedEnvironment::State> environment;
    bool opaque_skip = false;  // built with sigma = 0 / S = 1 (opaque material, option on)
    // B and Delta of the transmission and diffusion terms (model/diffusion.h vertex_lighting),
    // for the terms this (asset, environment, option) pair shades; exact, always built.
    VertexLighting lighting;
    double lighting_ms = 0;
    // Every vertex's visibility-cache bits in the lights' order (the light-sum kernel's culling
    // input; what a frame without these terms builds for its visible vertices): exact, always.
    std::vector<uint8_t> light_bits;
    // The approximate vertex cache (RenderOptions::vertex_cache; built only when it was on):
    int samples = 0;              // S field samples per vertex (0: no field, or not built)
    std::vector<float> view_cos;  // the cos_o nodes the field is evaluated at, ascending
    std::vector<float> sh;        // [vertex][node][j][12], already times E
    std::vector<Vec3f> direct;    // per vertex sum_k V_k L_k g_sigma(n . w_k), or empty
    double ms = 0;
};

const Asset& PreparedAsset::asset() const { return *state().model->asset; }
int PreparedAsset::vertex_count() const { return int(state().model->asset->mesh.vertex_count()); }
const PreparedAsset::State& PreparedAsset::state() const {
    if (!state_) fail("PreparedAsset", "empty (not prepared by Shader::prepare)");
    return *state_;
}
json PreparedAsset::stats() const {
    const ModelAsset& a = *state().model;
    return {{"vertices", a.asset->mesh.vertex_count()},
            {"triangles", a.asset->mesh.triangle_count()},
            {"material", a.asset->material.type},
            {"opaque", a.opaque},
            {"visibility_candidates", a.cache.candidates()},
            {"scene_ms", a.ms.scene},
            {"visibility_ms", a.ms.visibility},
            {"back_visibility_ms", a.ms.back},
            {"diffusion_kernel_ms", a.ms.diffusion},
            {"diffusion_kernel_entries", a.diffusion.neighbours.size()},
            {"features_ms", a.ms.features},
            {"from_cache", a.from_cache},
            {"cache_file", a.cache_file.string()},
            {"cache_read_ms", a.ms.cache_read},
            {"cache_write_ms", a.ms.cache_write}};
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
    return {{"vertices", s.asset->model->asset->mesh.vertex_count()},
            {"field_samples", s.samples},
            {"vertex_lighting_ms", s.lighting_ms},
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
            {"vertex_lighting_prepared", vertex_lighting_prepared},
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

Shader Shader::general() {
    return from_bytes(std::span<const uint8_t>(lsf_general_model, lsf_general_model_size),
                      "built-in general model (models/general.lsfw)");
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
    impl->fold_field_head = !impl->field.empty() && impl->field.layers() >= 2 &&
                            impl->field.layer(impl->field.layers() - 1).act == Activation::None;
    return Shader(std::move(impl));
}

const ModelConfig& Shader::config() const { return impl_->config; }
uint64_t Shader::checksum() const { return impl_->file.checksum; }

json Shader::describe() const {
    json d = describe_weights_file(impl_->file);
    json nets = json::array();
    for (const FrozenMlp* n : {&impl_->encoder, &impl_->material, &impl_->field}) {
        if (n->empty()) continue;
        const bool folded_head = n == &impl_->field && impl_->fold_field_head;
        json widths = json::array({n->in()});
        for (int l = 0; l < n->layers(); ++l) widths.push_back(n->layer(l).W.rows());
        int64_t flops = n->flops(1);
        if (folded_head) {  // the last GEMM writes the SH (see PreparedEnvironment::State)
            const FrozenMlp::Layer& last = n->layer(n->layers() - 1);
            flops -= 2 * (last.W.rows() - kFieldShCount) * last.W.cols();
            widths.back() = kFieldShCount;
        }
        nets.push_back(
            {{"name", n->spec().name}, {"gemm_widths", widths}, {"flops_per_row", flops}});
    }
    d["runtime"] = {{"networks", nets},
                    {"folded_code_inputs", impl_->folded_code_inputs},
                    {"folded_field_head", impl_->fold_field_head}};
    return d;
}

// ---- prepare ------------------------------------------------------------------------------------

PreparedAsset Shader::prepare(const Asset& asset) const {
    return prepare(std::make_shared<const Asset>(asset));
}

PreparedAsset Shader::prepare(std::shared_ptr<const Asset> asset) const {
    return prepare(std::move(asset), {});
}

PreparedAsset Shader::prepare(std::shared_ptr<const Asset> asset,
                              const std::filesystem::path& cache_dir) const {
    auto s = std::make_shared<PreparedAsset::State>();
    s->shader_checksum = checksum();
    s->model = prepare_model_asset(std::move(asset), AssetPrepareSettings::for_model(impl_->config),
                                   cache_dir);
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
    s->lighting = prepare_lighting(environment, skydome, impl_->config.lighting,
                                   impl_->config.terms.surface && impl_->config.terms.env_specular);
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
    if (impl_->fold_field_head) {
        // field_head is linear in the net's outputs: its map's column i is the head of e_i.
        const int outs = impl_->config.field_outputs();
        FrozenMlp::RowMatrix M(kFieldShCount, outs);
        std::vector<float> e(size_t(outs), 0.0f), col(size_t(kFieldShCount), 0.0f);
        for (int i = 0; i < outs; ++i) {
            e[size_t(i)] = 1.0f;
            field_head(impl_->config.terms, e.data(), s->lighting, col.data());
            e[size_t(i)] = 0.0f;
            for (int k = 0; k < kFieldShCount; ++k) M(k, i) = col[size_t(k)];
        }
        s->field_out = impl_->field.compose_output(M);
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

// Runs the material net over a tile (raw outputs [rows][material_outputs()]); no-op without it.
void eval_material_tile(const Shader::Impl& I, const float* feat, int rows,
                        std::vector<float>& in_buf, std::vector<float>& scratch,
                        std::vector<float>& raw) {
    if (I.material.empty()) return;
    const ModelConfig& cfg = I.config;
    const FeatureLayout& L = I.layout;
    raw.resize(size_t(rows) * size_t(cfg.material_outputs()));
    const int w = cfg.material_input_width();
    if (w == L.network_count) {  // no PE: the feature rows are the input
        I.material.forward(feat, rows, L.count, raw.data(), scratch);
        return;
    }
    in_buf.resize(size_t(rows) * size_t(w));
    for (int i = 0; i < rows; ++i)
        material_input_row(cfg, L, feat + size_t(i) * L.count, in_buf.data() + size_t(i) * w);
    I.material.forward(in_buf.data(), rows, w, raw.data(), scratch);
}

// Runs the field over a tile for samples j < S, writing field_sh [rows][S][12] (field_head: a
// transfer field's numbers through the environment's SH, times E). The codes are folded into
// the first layer's bias (E.field_bias0), so the GEMM reads the constant columns only.
void eval_field_tile(const Shader::Impl& I, const PreparedEnvironment::State& E, const float* feat,
                     int rows, int S, std::vector<float>& in_buf, std::vector<float>& out_buf,
                     std::vector<float>& scratch, float* field_sh) {
    const FeatureLayout& L = I.layout;
    const ModelConfig::FieldColumns cols = I.config.field_columns();
    const int width = cols.constant();
    // With the head folded into the last layer (E.field_out) the net writes the SH numbers.
    const FrozenMlp::Layer* head = E.field_out ? &*E.field_out : nullptr;
    const int outs = head ? kFieldShCount : I.config.field_outputs();
    if (!head || S > 1) out_buf.resize(size_t(rows) * size_t(outs));
    for (int j = 0; j < S; ++j) {
        const float* X = feat;  // no PE, no shell: the feature rows are the input
        int stride = L.count;
        if (width != L.network_count) {
            in_buf.resize(size_t(rows) * size_t(width));
            for (int r = 0; r < rows; ++r)
                field_input_row(I.config, cols, L, feat + int64_t(r) * L.count, j, 0.5f,
                                in_buf.data() + int64_t(r) * width);
            X = in_buf.data();
            stride = width;
        }
        float* const Y = head && S == 1 ? field_sh : out_buf.data();
        I.field.forward(X, rows, stride, Y, scratch,
                        E.field_bias0.empty() ? nullptr : E.field_bias0.data(), SimdIsa::Best,
                        head);
        if (head) {
            if (S > 1)
                for (int r = 0; r < rows; ++r)
                    std::copy_n(out_buf.data() + size_t(r) * kFieldShCount, kFieldShCount,
                                field_sh + (int64_t(r) * S + j) * kFieldShCount);
            continue;
        }
        for (int r = 0; r < rows; ++r)
            field_head(I.config.terms, out_buf.data() + size_t(r) * size_t(outs), E.lighting,
                       field_sh + (int64_t(r) * S + j) * kFieldShCount);
    }
}

}  // namespace

namespace {

// The lighting terms a frame of this asset shades (model/transmission.h, model/diffusion.h):
// opaque materials transmit nothing and have no diffusion kernel.
struct LitTerms {
    bool transmission = false, diffusion = false;
};
LitTerms lit_terms(const ModelConfig& cfg, const ModelAsset& A, bool opaque_skip) {
    return {.transmission = cfg.terms.transmission && !opaque_skip,
            .diffusion = cfg.terms.diffusion && !opaque_skip && !A.diffusion.empty()};
}

// The most grazing of the vertex cache's cos_o nodes.
constexpr float kMinViewCos = 0.05f;

// The approximate per-vertex cache of RenderOptions::vertex_cache into s: the field SH of every
// vertex at `view_nodes` viewing angles, and its direct subsurface irradiance seen along its
// normal.
void build_vertex_cache(const Shader::Impl& I, const ModelAsset& A,
                        const PreparedEnvironment::State& E, int view_nodes,
                        PreparedVertexTerms::State* s) {
    const ModelConfig& cfg = I.config;
    const Mesh& mesh = A.asset->mesh;
    const int V = int(mesh.vertex_count());
    const bool has_field = !I.field.empty();
    const int S = has_field ? (s->opaque_skip ? 1 : cfg.shell.samples) : 0;
    s->samples = S;
    const FeatureLayout& L = I.layout;
    // The field sees cos_o: it is evaluated at view_nodes values of it and interpolated
    // linearly in between (a model without the column needs one).
    const int T = L.cos_o >= 0 ? view_nodes : 1;
    s->view_cos.clear();
    for (int t = 0; t < T; ++t)
        s->view_cos.push_back(
            T == 1 ? 1.0f : kMinViewCos + (1.0f - kMinViewCos) * float(t) / float(T - 1));
    s->sh.assign(size_t(V) * size_t(T) * size_t(S) * kFieldShCount, 0.0f);
    const bool direct = cfg.terms.subsurface;
    if (direct) s->direct.assign(size_t(V), Vec3f::Zero());
    // One (triangle, corner) per vertex.
    std::vector<int> tri_of(size_t(V), -1), corner_of(size_t(V), 0);
    for (int tr = 0; tr < int(mesh.triangle_count()); ++tr)
        for (int c = 0; c < 3; ++c) {
            const int v = mesh.triangles[size_t(tr)][c];
            if (tri_of[size_t(v)] < 0) tri_of[size_t(v)] = tr, corner_of[size_t(v)] = c;
        }
    // A vertex stands for its one-ring: its textures are read filtered over its mean incident
    // edge length (as a sample's are over its pixel), not as a point.
    std::vector<float> footprint(size_t(V), 0.0f), edges(size_t(V), 0.0f);
    for (const Vec3i& t : mesh.triangles)
        for (int c = 0; c < 3; ++c) {
            const int a = t[c], b = t[(c + 1) % 3];
            const float l = (mesh.positions[size_t(a)] - mesh.positions[size_t(b)]).norm();
            footprint[size_t(a)] += l, footprint[size_t(b)] += l;
            edges[size_t(a)] += 1, edges[size_t(b)] += 1;
        }
    for (int v = 0; v < V; ++v)
        if (edges[size_t(v)] > 0) footprint[size_t(v)] /= edges[size_t(v)];
    const LightSet& lights = E.lighting.lights;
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
                            feat.data() + size_t(i) * L.count, footprint[size_t(v)]);
        }
        if (has_field) {
            const int64_t per_node = int64_t(S) * kFieldShCount;
            std::vector<float> sh(size_t(n) * size_t(per_node)), vfeat;
            for (int t = 0; t < T; ++t) {
                const float* X = feat.data();
                if (L.cos_o >= 0) {
                    vfeat = feat;
                    for (int i = 0; i < n; ++i)
                        vfeat[size_t(i) * L.count + size_t(L.cos_o)] = s->view_cos[size_t(t)];
                    X = vfeat.data();
                }
                eval_field_tile(I, E, X, n, S, in_buf, out_buf, scratch, sh.data());
                for (int i = 0; i < n; ++i)
                    if (tri_of[size_t(b0 + i)] >= 0)
                        std::copy(sh.begin() + i * per_node, sh.begin() + (i + 1) * per_node,
                                  s->sh.begin() + ((b0 + i) * T + t) * per_node);
            }
        }
        if (!direct) return;
        // Direct subsurface irradiance at the vertex: its own visibility bits, its shading normal,
        // its scattering widths (the material net seen along the normal).
        eval_material_tile(I, feat.data(), n, in_buf, scratch, raw);
        std::vector<float> heads(size_t(n) * kMaterialValues);
        material_heads_rows(cfg, raw.empty() ? nullptr : raw.data(), n, heads.data());
        for (int i = 0; i < n; ++i) {
            const int v = int(b0) + i;
            if (tri_of[size_t(v)] < 0) continue;
            const float* row = feat.data() + size_t(i) * L.count;
            const Vec3f nv(row[L.n_shading], row[L.n_shading + 1], row[L.n_shading + 2]);
            const MaterialValues<float> mv =
                MaterialValues<float>::read(heads.data() + size_t(i) * kMaterialValues);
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
}

}  // namespace

namespace {

// The visibility-cache bits of each vertex in `vertices` (every vertex when empty) in the
// lights' order, light_bit_bytes(soa) per vertex, in that order: the light-sum kernel's culling
// input (a byte per block of eight lights).
std::vector<uint8_t> vertex_light_bits(const LightsSoA& soa, const VisibilityCache& cache,
                                       const std::vector<int32_t>& vertices = {}) {
    const int64_t n = vertices.empty() ? cache.vertex_count() : int64_t(vertices.size());
    const int bytes = light_bit_bytes(soa);
    std::vector<uint8_t> bits(size_t(n) * size_t(bytes));
    parallel_chunks(n, 2048, [&](int64_t, int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) {
            const int v = vertices.empty() ? int(i) : vertices[size_t(i)];
            light_visibility_bits(soa, cache.vertex_words(v).data(), bits.data() + i * bytes);
        }
    });
    return bits;
}

void validate_render_options(const RenderOptions& options, const char* where) {
    if (options.vertex_cache_view_nodes < 1)
        fail(where, "options.vertex_cache_view_nodes: expected >= 1, got {}",
             options.vertex_cache_view_nodes);
    if (options.tile_rows < 1)
        fail(where, "options.tile_rows: expected >= 1, got {}", options.tile_rows);
    if (options.antialias < 1 || options.antialias > 16)
        fail(where, "options.antialias: expected 1 to 16 sub-pixel rays per axis, got {}",
             options.antialias);
}

}  // namespace

PreparedVertexTerms Shader::prepare(const PreparedAsset& asset,
                                    const PreparedEnvironment& environment,
                                    const RenderOptions& options) const {
    const PreparedAsset::State& AS = asset.state();
    const PreparedEnvironment::State& E = environment.state();
    check_same_shader(checksum(), AS.shader_checksum, "asset");
    check_same_shader(checksum(), E.shader_checksum, "environment");
    validate_render_options(options, "Shader::prepare");
    const ModelAsset& A = *AS.model;
    auto s = std::make_shared<PreparedVertexTerms::State>();
    s->shader_checksum = checksum();
    s->asset = asset.state_;
    s->environment = environment.state_;
    s->opaque_skip = A.opaque && options.opaque_skips_subsurface;
    auto t = Clock::now();
    const LitTerms lit = lit_terms(impl_->config, A, s->opaque_skip);
    if (lit.transmission || lit.diffusion)
        s->lighting = A.lighting(E.lighting.lights, lit.transmission, lit.diffusion);
    s->light_bits = vertex_light_bits(E.soa, A.cache);
    s->lighting_ms = ms_since(t);
    if (options.vertex_cache) {
        t = Clock::now();
        build_vertex_cache(*impl_, A, E, options.vertex_cache_view_nodes, s.get());
        s->ms = ms_since(t);
    }
    PreparedVertexTerms out;
    out.state_ = std::move(s);
    return out;
}

// ---- render -------------------------------------------------------------------------------------
//
// Shader::render runs five phases: primary rays, light bits, the skip list, shade_tile over the
// parallel tiles (features, networks, light sums), and resolve into the image.

namespace {

// What every tile of one frame reads.
struct Frame {
    const Shader::Impl& I;
    const ModelAsset& A;
    const PreparedEnvironment::State& E;
    const RenderOptions& options;
    const PrimarySamples& primary;
    const PreparedVertexTerms::State* cache = nullptr;  // the vertex cache, when used
    bool opaque_skip = false;
    bool opaque_physical = false;  // RenderOptions::opaque_physical on an opaque material
    LitTerms lit{};
    const VertexLighting* lighting = nullptr;  // B, Delta; null when neither term is shaded
    int S = 0;                                 // field samples (0: no field)
    bool cached_field = false, cached_direct = false;
    // Light bits: per vertex its cache bits in the lights' order, bit_bytes each, at
    // bits + slot * bit_bytes; slot = vertex_slot[v] for the frame's own (its visible vertices),
    // slot = v for the PreparedVertexTerms' (every vertex).
    std::vector<int32_t> vertex_slot{};
    std::vector<uint8_t> frame_bits{};
    const std::vector<uint8_t>* prepared_bits = nullptr;  // PreparedVertexTerms' (or null)
    const uint8_t* bits = nullptr;
    int bit_bytes = 0;
    const uint8_t* vertex_bits(int v) const {
        return bits + size_t(vertex_slot.empty() ? v : vertex_slot[size_t(v)]) * size_t(bit_bytes);
    }
    const MirrorLookup* mirror = nullptr;  // env_specular: the cache's visibility toward r
    // The samples in shading order (shading_order): sample(i) is the i-th to shade, and its
    // radiance goes to shaded[order[i]].
    std::vector<int32_t> order{};
    const GBufferSample& sample(int64_t i) const { return primary.hits[size_t(order[size_t(i)])]; }
};

// Per tile, summed once after the tile loop.
struct TileCounters {
    int64_t backfacing = 0, nonfinite = 0, evaluations = 0, lanes = 0, below = 0, occluded = 0,
            rays = 0, flops = 0;
    int64_t features_ns = 0, material_ns = 0, field_ns = 0, shading_ns = 0;
    TileCounters& operator+=(const TileCounters& o) {
        backfacing += o.backfacing, nonfinite += o.nonfinite, evaluations += o.evaluations;
        lanes += o.lanes, below += o.below, occluded += o.occluded, rays += o.rays;
        flops += o.flops, features_ns += o.features_ns, material_ns += o.material_ns;
        field_ns += o.field_ns, shading_ns += o.shading_ns;
        return *this;
    }
    void write(RenderStats& st) const {
        st.samples_backfacing = backfacing;
        st.nonfinite_samples = nonfinite;
        st.light_evaluations = evaluations;
        st.light_lanes = lanes;
        st.lights_below_horizon = below;
        st.lights_occluded = occluded;
        st.shadow_rays = rays;
        st.network_flops = flops;
        st.features_cpu_ms = double(features_ns) * 1e-6;
        st.material_cpu_ms = double(material_ns) * 1e-6;
        st.field_cpu_ms = double(field_ns) * 1e-6;
        st.shading_cpu_ms = double(shading_ns) * 1e-6;
    }
};

// Phase 2: the visible vertices' visibility-cache bits in the lights' order (a byte per block of
// eight lights), so the light-sum kernel interpolates V without gathering cache bits.
void build_light_bits(Frame& f) {
    const Mesh& mesh = f.A.asset->mesh;
    f.bit_bytes = light_bit_bytes(f.E.soa);
    if (f.prepared_bits) {  // every vertex's, once per (asset, lighting)
        f.bits = f.prepared_bits->data();
        return;
    }
    f.vertex_slot.assign(mesh.vertex_count(), -1);
    std::vector<int32_t> verts;
    for (const GBufferSample& g : f.primary.hits)
        for (int c = 0; c < 3; ++c) {
            const int v = mesh.triangles[size_t(g.tri)][c];
            if (f.vertex_slot[size_t(v)] < 0) {
                f.vertex_slot[size_t(v)] = int32_t(verts.size());
                verts.push_back(v);
            }
        }
    f.frame_bits =
        verts.empty() ? std::vector<uint8_t>{} : vertex_light_bits(f.E.soa, f.A.cache, verts);
    f.bits = f.frame_bits.data();
}

// Phase 3: what this frame does not evaluate, in words (RenderStats::skipped).
std::vector<std::string> skip_list(const Frame& f, const RenderStats& st) {
    std::vector<std::string> out;
    const ModelConfig& cfg = f.I.config;
    const ModelTerms& terms = cfg.terms;
    if (st.pixels_skipped > 0) out.push_back("unmasked pixels");
    if (!terms.surface) out.push_back("surface term (not in the model)");
    if (!terms.subsurface) out.push_back("direct subsurface term (not in the model)");
    if (!terms.residual) out.push_back("residual SH (not in the model)");
    if (!terms.field) out.push_back("light sampling field and encoder (not in the model)");
    if (cfg.material_outputs() == 0) out.push_back("material network (not in the model)");
    if (!terms.transmission) out.push_back("transmission term (not in the model)");
    if (!terms.diffusion) out.push_back("diffusion term (not in the model)");
    if (f.opaque_skip) {
        out.push_back("subsurface scattering width (opaque material: sigma = 0)");
        if (terms.transmission) out.push_back("transmission (opaque material)");
        if (terms.diffusion) out.push_back("diffusion (opaque material)");
        if (cfg.shell.samples > 1 && !f.I.field.empty())
            out.push_back("shell field samples (opaque material)");
    }
    if (f.opaque_physical) {
        if (!f.I.field.empty())
            out.push_back("light sampling field (opaque material: physical terms)");
        if (cfg.material_outputs() > 0)
            out.push_back("learned gain, specular and roughness (opaque material: physical)");
    }
    if (f.cached_field) out.push_back("per-sample field network (per-vertex cache)");
    if (f.cached_direct) out.push_back("per-sample direct subsurface light sum (per-vertex cache)");
    if (f.options.cull_lights) out.push_back("lights below the horizon or occluded");
    return out;
}

// The field SH of a tile's samples: per sample through the network, or interpolated from the
// vertex cache.
// The network buffers of one tile, reused by its material and field passes.
struct TileBuffers {
    std::vector<float> in, out, scratch;
};

void tile_field(const Frame& f, int64_t b, int n, const std::vector<float>& feat, TileBuffers& buf,
                std::vector<float>& field_sh, TileCounters& tc) {
    const int S = f.S;
    field_sh.resize(size_t(n) * size_t(S) * kFieldShCount);
    if (!f.cached_field) {
        eval_field_tile(f.I, f.E, feat.data(), n, S, buf.in, buf.out, buf.scratch, field_sh.data());
        tc.flops += int64_t(S) * f.I.field.flops(n, f.E.field_out ? &*f.E.field_out : nullptr);
        return;
    }
    const int VS = f.cache->samples;
    const std::vector<float>& nodes = f.cache->view_cos;
    const int T = int(nodes.size());
    const int64_t per_node = int64_t(VS) * kFieldShCount;
    const FeatureLayout& L = f.I.layout;
    const Mesh& mesh = f.A.asset->mesh;
    for (int i = 0; i < n; ++i) {
        const GBufferSample& g = f.sample(b + i);
        const Vec3i tri = mesh.triangles[size_t(g.tri)];
        // The sample's cos_o between two nodes (clamped to the first and last).
        int t = 0;
        float w = 0.0f;
        if (T > 1) {
            const float c = std::clamp(feat[size_t(i) * L.count + size_t(L.cos_o)], nodes.front(),
                                       nodes.back());
            while (t + 2 < T && c > nodes[size_t(t + 1)]) ++t;
            w = (c - nodes[size_t(t)]) / (nodes[size_t(t + 1)] - nodes[size_t(t)]);
        }
        float* o = field_sh.data() + size_t(i) * S * kFieldShCount;
        for (int k = 0; k < S * kFieldShCount; ++k) {
            float a = 0.0f;
            for (int c = 0; c < 3; ++c) {
                const float* v = f.cache->sh.data() + (int64_t(tri[c]) * T + t) * per_node + k;
                a += g.bary[c] * (T > 1 ? (1.0f - w) * v[0] + w * v[per_node] : v[0]);
            }
            o[k] = a;
        }
    }
}

// Scratch of the per-sample light sums, per tile.
struct LightScratch {
    std::vector<float> V;
    std::vector<int> candidates;
    std::vector<Ray> shadow;
    std::vector<uint8_t> blocked;
    explicit LightScratch(int K)
        : V(size_t(K)), candidates(size_t(K)), shadow(size_t(K)), blocked(size_t(K)) {}
};

// The SIMD light sums (model/shading_light_sums.h) of one sample, which cull whole blocks of
// lights below the horizon or occluded; the visibility from shadow rays (exact_visibility), the
// light bits (the default) or every light's cache visibility (no culling: the reference).
LightSums<float> sample_light_sums(const Frame& f, const ShadeInputs<float>& si,
                                   const detail::ShadeCommon<float>& c, const GBufferSample& g,
                                   const Vec3i& tri, const Vec3f& ng, LightScratch& ls,
                                   LightSumCounts* counts, TileCounters& tc) {
    const LightsSoA& soa = f.E.soa;
    const int K = int(f.E.lighting.lights.size());
    LightVisibility vis;
    if (f.options.exact_visibility) {
        // A shadow ray per light above the horizon (every light without culling); the others
        // keep V = 0, which the kernel culls anyway.
        int m = K;
        if (f.options.cull_lights) {
            m = lights_above_horizon(si, c, soa, ls.candidates.data());
        } else {
            for (int k = 0; k < K; ++k) ls.candidates[size_t(k)] = k;
        }
        for (int q = 0; q < m; ++q) {
            const size_t k = size_t(ls.candidates[size_t(q)]);  // SoA order
            const Vec3f w(soa.dx[k], soa.dy[k], soa.dz[k]);
            ls.shadow[size_t(q)] = Ray{offset_ray_origin(g.position, ng, w), w};
        }
        f.A.scene->occluded_serial(std::span<const Ray>(ls.shadow.data(), size_t(m)),
                                   std::span<uint8_t>(ls.blocked.data(), size_t(m)));
        tc.rays += m;
        std::fill(ls.V.begin(), ls.V.end(), 0.0f);
        for (int q = 0; q < m; ++q)
            ls.V[size_t(ls.candidates[size_t(q)])] = ls.blocked[size_t(q)] ? 0.0f : 1.0f;
        vis.dense = ls.V.data();
        return shade_light_sums_simd(si, c, soa, vis, f.options.cull_lights, counts);
    }
    if (f.options.cull_lights) {
        // VisibilityCache::interpolated inside the kernel, for the blocks it evaluates.
        for (int v = 0; v < 3; ++v) {
            vis.light_bits[v] = f.vertex_bits(tri[v]);
            vis.bary[v] = g.bary[v];
        }
        return shade_light_sums_simd(si, c, soa, vis, true, counts);
    }
    sample_light_visibility(f.A.cache, tri, g.bary,
                            std::span<const int>(soa.candidate.data(), size_t(K)), ls.V.data());
    vis.dense = ls.V.data();
    return shade_light_sums_simd(si, c, soa, vis, false, counts);
}

// One sample's radiance: the equation's inputs from its feature row, the heads and the field,
// then the light sums and the light-independent terms.
Vec3f shade_one(const Frame& f, const GBufferSample& g, const float* row, const float* heads,
                const float* field_sh, LightScratch& ls, TileCounters& tc) {
    const ModelConfig& cfg = f.I.config;
    const FeatureLayout& L = f.I.layout;
    const ShadeGeometry<float> geo = shade_geometry_from_row(L, row, cfg.terms.effective_albedo);
    ShadeInputs<float> si;
    si.n = geo.n;
    si.wo = geo.wo;
    si.albedo = geo.albedo;
    si.roughness = geo.roughness;
    si.eta = geo.ior;
    // No heads (no material net, or physical opaque shading): ShadeInputs' physical defaults.
    if (heads) set_material(si, MaterialValues<float>::read(heads));
    if (f.opaque_skip) si.sigma = Vec3f::Zero();
    const Vec3i tri = f.A.asset->mesh.triangles[size_t(g.tri)];
    if (f.lit.transmission) si.back = interpolate_vertex(f.lighting->back, tri, g.bary);
    if (f.lit.diffusion) si.diffusion = interpolate_vertex(f.lighting->delta, tri, g.bary);
    si.field_sh = field_sh;
    si.field_samples = std::max(f.S, 1);
    si.residual = &f.E.lighting.lights.residual;
    si.specular_map = &f.E.lighting.specular;
    si.terms = cfg.terms.shade_terms();
    si.terms.transmission = f.lit.transmission;
    si.terms.diffusion = f.lit.diffusion;
    if (f.cached_direct) si.terms.subsurface = false;  // the kernel sums the surface term only
    if (f.opaque_physical) si.terms.field = false;
    const detail::ShadeCommon<float> c = detail::shade_common(si);
    if (!(c.cos_o > 0.0f)) {
        ++tc.backfacing;  // Lo = 0 by the equation
        return Vec3f::Zero();
    }
    if (f.mirror && detail::env_specular_on(c))
        si.specular_visibility =
            mirror_visibility(f.A.cache, *f.mirror, tri, g.bary, mirror_direction(si.n, si.wo));
    const Vec3f ng(row[L.n_geometric], row[L.n_geometric + 1], row[L.n_geometric + 2]);
    LightSumCounts counts;
    LightSums<float> sums = sample_light_sums(f, si, c, g, tri, ng, ls, &counts, tc);
    tc.lanes += counts.lanes;
    if (f.options.cull_lights) {
        tc.evaluations += counts.contributing;
        tc.below += counts.below_horizon;
        tc.occluded += counts.occluded;
    } else {
        tc.evaluations += int64_t(f.E.lighting.lights.size());
    }
    if (f.cached_direct) {  // the vertex-cached direct subsurface irradiance
        sums.subsurface = Vec3f::Zero();
        for (int k = 0; k < 3; ++k) sums.subsurface += g.bary[k] * f.cache->direct[size_t(tri[k])];
        si.terms.subsurface = cfg.terms.subsurface;
    }
    Vec3f Lo;
    if (f.options.layer == RenderOptions::Layer::All) {
        Lo = shade_compose(si, c, sums);
    } else {
        const ShadeLayers<float> l = shade_layers(si, c, sums);
        Lo = (f.options.layer == RenderOptions::Layer::Specular ? l.specular : l.diffuse)
                 .cwiseMax(0.0f);
    }
    if (!std::isfinite(Lo[0]) || !std::isfinite(Lo[1]) || !std::isfinite(Lo[2])) {
        ++tc.nonfinite;
        return Vec3f::Zero();
    }
    return Lo;
}

// The samples by blocks of kOrderBlock x kOrderBlock pixels (row-major blocks, pixel order inside
// one; a counting sort): neighbouring samples share triangles, vertices and texels, and a tile of
// them stays in one core's cache, where the rows of pixel order would alternate between cores.
// Every sample's shading is independent of the others', so the image is the same bits.
constexpr int kOrderBlock = 32;

std::vector<int32_t> shading_order(const PrimarySamples& primary, int width, int height) {
    const int bw = (width + kOrderBlock - 1) / kOrderBlock;
    const int bh = (height + kOrderBlock - 1) / kOrderBlock;
    const auto block_of = [&](const GBufferSample& g) {
        return size_t(g.pixel / width / kOrderBlock) * size_t(bw) +
               size_t(g.pixel % width / kOrderBlock);
    };
    std::vector<int32_t> start(size_t(bw) * size_t(bh) + 1, 0);
    for (const GBufferSample& g : primary.hits) ++start[block_of(g) + 1];
    for (size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
    std::vector<int32_t> order(primary.hits.size());
    for (size_t i = 0; i < primary.hits.size(); ++i)
        order[size_t(start[block_of(primary.hits[i])]++)] = int32_t(i);
    return order;
}

// Phase 4: the samples [b, e) of the shading order into shaded.
TileCounters shade_tile(const Frame& f, int64_t b, int64_t e, Vec3f* shaded) {
    TileCounters tc;
    const int n = int(e - b);
    const FeatureLayout& L = f.I.layout;
    auto t = Clock::now();
    std::vector<float> feat(size_t(n) * size_t(L.count));
    for (int i = 0; i < n; ++i) {
        const GBufferSample& g = f.sample(b + i);
        sample_features(f.A.features, *f.A.asset, g.tri, g.bary, g.wo,
                        feat.data() + size_t(i) * L.count, g.footprint_m);
    }
    tc.features_ns = ns_since(t);

    t = Clock::now();
    TileBuffers buf;
    std::vector<float> raw, heads;
    if (!f.opaque_physical) {  // physical opaque shading uses none of the heads
        eval_material_tile(f.I, feat.data(), n, buf.in, buf.scratch, raw);
        if (!f.I.material.empty()) tc.flops += f.I.material.flops(n);
        if (!raw.empty()) {
            heads.resize(size_t(n) * kMaterialValues);
            material_heads_rows(f.I.config, raw.data(), n, heads.data());
        }
    }
    tc.material_ns = ns_since(t);

    t = Clock::now();
    std::vector<float> field_sh;
    if (f.S > 0) tile_field(f, b, n, feat, buf, field_sh, tc);
    tc.field_ns = ns_since(t);

    t = Clock::now();
    LightScratch ls(int(f.E.lighting.lights.size()));
    for (int i = 0; i < n; ++i)
        shaded[f.order[size_t(b + i)]] = shade_one(
            f, f.sample(b + i), feat.data() + size_t(i) * L.count,
            heads.empty() ? nullptr : heads.data() + size_t(i) * kMaterialValues,
            f.S > 0 ? field_sh.data() + size_t(i) * f.S * kFieldShCount : nullptr, ls, tc);
    tc.shading_ns = ns_since(t);
    return tc;
}

// Phase 5: each pixel is the weighted sum of its samples (one, or the sub-pixel ones) and of its
// rays' background; alpha is the covered share.
Image resolve(const Camera& camera, const PrimarySamples& primary, const std::vector<Vec3f>& shaded,
              const EnvMap* background) {
    Image img(camera.width, camera.height, 4, 0.0f);
    img.channel_names = {"R", "G", "B", "A"};
    const int64_t pixels = int64_t(camera.width) * camera.height;
    if (background) {
        // A pixel with samples or sub-pixel misses gets its background from those misses; every
        // other pixel shows the map through its centre.
        std::vector<uint8_t> sampled(size_t(pixels), 0);
        for (const GBufferSample& g : primary.hits) sampled[size_t(g.pixel)] = 1;
        for (const PrimarySamples::Miss& m : primary.misses) sampled[size_t(m.pixel)] = 1;
        const CameraBasis basis = camera.basis();
        parallel_chunks(pixels, 4096, [&](int64_t, int64_t b, int64_t e) {
            for (int64_t q = b; q < e; ++q) {
                if (sampled[size_t(q)]) continue;
                const Ray r = camera.generate_ray(basis, float(q % camera.width) + 0.5f,
                                                  float(q / camera.width) + 0.5f);
                const Vec3f Le = background->eval(r.d);
                float* p = img.pixels.data() + q * 4;
                for (int c = 0; c < 3; ++c) p[c] = Le[c];
            }
        });
        for (const PrimarySamples::Miss& m : primary.misses) {
            const Vec3f Le = background->eval(m.direction);
            float* p = img.pixels.data() + int64_t(m.pixel) * 4;
            for (int c = 0; c < 3; ++c) p[c] += m.weight * Le[c];
        }
    }
    for (size_t i = 0; i < primary.hits.size(); ++i) {
        const float w = primary.weight[i];
        float* p = img.pixels.data() + int64_t(primary.hits[i].pixel) * 4;
        for (int c = 0; c < 3; ++c) p[c] += w * shaded[i][c];
        p[3] += w;
    }
    for (int64_t q = 0; q < pixels; ++q) {
        float& a = img.pixels[size_t(q) * 4 + 3];
        a = std::min(a, 1.0f);  // the sub-pixel weights sum to 1 up to rounding
    }
    return img;
}

}  // namespace

RenderResult Shader::render(const PreparedAsset& asset, const PreparedEnvironment& environment,
                            const Camera& camera, const RenderOptions& options,
                            const PreparedVertexTerms* vertex_terms) const {
    const auto t_start = Clock::now();
    validate_camera(camera, "Shader::render", "camera");
    validate_render_options(options, "Shader::render");
    const PreparedAsset::State& AS = asset.state();
    const PreparedEnvironment::State& E = environment.state();
    check_same_shader(checksum(), AS.shader_checksum, "asset");
    check_same_shader(checksum(), E.shader_checksum, "environment");
    const ModelAsset& A = *AS.model;
    const bool opaque_skip = A.opaque && options.opaque_skips_subsurface;
    const PreparedVertexTerms::State* VT = vertex_terms ? &vertex_terms->state() : nullptr;
    if (VT && (VT->asset.get() != &AS || VT->environment.get() != &E))
        fail("Shader::render", "the vertex terms were prepared for another asset or environment");
    if (VT && VT->opaque_skip != opaque_skip)
        fail("Shader::render",
             "the vertex terms were prepared with another opaque_skips_subsurface option");

    RenderStats st;
    st.width = camera.width;
    st.height = camera.height;
    st.pixels = int64_t(camera.width) * camera.height;
    st.lights = int(E.lighting.lights.size());
    st.threads = tbb::this_task_arena::max_concurrency();
    st.simd = simd_isa_name(SimdIsa::Best);

    // Phase 1: primary visibility; only pixels a ray hits are shaded, edge pixels at sub-pixel
    // points.
    auto t = Clock::now();
    const PrimarySamples primary =
        cast_primary_antialiased(camera, *A.scene, options.antialias, options.antialias_all_pixels);
    st.primary_ms = ms_since(t);
    const int64_t N = int64_t(primary.hits.size());
    st.samples_shaded = N;
    st.masked_pixels = primary.masked_pixels;
    st.edge_pixels = primary.edge_pixels;
    int64_t covered = 0;
    for (int64_t i = 0; i < N; ++i)
        if (i == 0 || primary.hits[size_t(i)].pixel != primary.hits[size_t(i - 1)].pixel) ++covered;
    st.pixels_skipped = st.pixels - covered;

    Frame f{.I = *impl_, .A = A, .E = E, .options = options, .primary = primary};
    if (impl_->config.terms.env_specular && A.cache.candidates() >= MirrorLookup::kNearest)
        f.mirror = &mirror_lookup(A.cache.candidates());
    f.opaque_skip = opaque_skip;
    f.opaque_physical = A.opaque && options.opaque_physical;
    f.lit = lit_terms(impl_->config, A, opaque_skip || f.opaque_physical);
    f.S = impl_->field.empty() || f.opaque_physical ? 0
          : opaque_skip                             ? 1
                                                    : impl_->config.shell.samples;
    if (VT) f.prepared_bits = &VT->light_bits;
    if (VT && options.vertex_cache) {
        f.cache = VT;
        f.cached_field = VT->samples > 0 && !f.opaque_physical;
        // Physical opaque shading takes sigma = 0, which a cache built without the skip lacks.
        f.cached_direct = !VT->direct.empty() && (opaque_skip || !f.opaque_physical);
    }
    // B and Delta: the prepared vertex terms', or this frame's own.
    t = Clock::now();
    VertexLighting frame_lighting;
    if (f.lit.transmission || f.lit.diffusion) {
        if (VT) {
            f.lighting = &VT->lighting;
            st.vertex_lighting_prepared = true;
        } else {
            frame_lighting = A.lighting(E.lighting.lights, f.lit.transmission, f.lit.diffusion);
            f.lighting = &frame_lighting;
        }
    }
    st.vertex_lighting_ms = ms_since(t);

    // Phase 2.
    t = Clock::now();
    if (options.cull_lights && !options.exact_visibility) build_light_bits(f);
    st.light_bits_ms = ms_since(t);

    // Phase 3.
    st.field_samples = f.S;
    st.material_network = !impl_->material.empty() && !f.opaque_physical;
    st.field_network = f.S > 0 && !f.cached_field;
    st.vertex_cache = f.cache != nullptr;
    st.skipped = skip_list(f, st);

    // Phase 4: the tiles, each counting into its own TileCounters, summed once in tile order.
    t = Clock::now();
    f.order = shading_order(primary, camera.width, camera.height);
    std::vector<Vec3f> shaded(size_t(N), Vec3f::Zero());
    const int64_t tiles = (N + options.tile_rows - 1) / options.tile_rows;
    std::vector<TileCounters> counters(static_cast<size_t>(tiles));
    parallel_chunks(N, options.tile_rows, [&](int64_t tile, int64_t b, int64_t e) {
        counters[size_t(tile)] = shade_tile(f, b, e, shaded.data());
    });
    st.tiles_ms = ms_since(t);
    TileCounters total;
    for (const TileCounters& c : counters) total += c;
    total.write(st);

    // Phase 5.
    Image img = resolve(camera, primary, shaded, options.background);
    if (st.nonfinite_samples > 0)
        spdlog::warn("render: {} non-finite samples written as 0", st.nonfinite_samples);
    st.total_ms = ms_since(t_start);
    return {std::move(img), std::move(st)};
}

}  // namespace lsf
