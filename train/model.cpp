#include "train/model.h"

#include "autodiff/ops.h"
#include "core/error.h"
#include "model/forward.h"
#include "model/transmission.h"
#include "train/network_ops.h"
#include "train/shading_op.h"

#include <algorithm>

namespace lsf::train {

namespace {

ad::Activation to_ad(lsf::Activation a) { return ad::parse_activation(lsf::activation_name(a)); }

// Seeds of the three nets: distinct streams from one config seed.
uint64_t net_seed(uint64_t seed, const std::string& name) {
    uint64_t h = seed * 0x9e3779b97f4a7c15ull;
    for (char c : name) h = (h ^ uint64_t(uint8_t(c))) * 0x100000001b3ull;
    return h;
}

// A heap [rows, cols] tensor of `dtype` from float data.
ad::Tensor heap_from_floats(const float* data, int64_t rows, int64_t cols, ad::DType dtype) {
    ad::Tensor t = ad::Tensor::empty(ad::Shape{rows, cols}, dtype);
    ad::dispatch(dtype, [&](auto tag) {
        using T = decltype(tag);
        T* p = t.data<T>();
        for (int64_t i = 0; i < rows * cols; ++i) p[i] = T(data[i]);
    });
    return t;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Batches

Batch make_batch(const ModelConfig& config, std::span<const SampleRow> rows,
                 std::vector<std::shared_ptr<const PreparedLighting>> lightings, ad::DType dtype) {
    const int F = config.feature_width();
    const int64_t N = int64_t(rows.size());
    for (size_t l = 0; l < lightings.size(); ++l)
        if (!lightings[l]) fail("make_batch", "lighting {} is null", l);
    size_t K = 0;
    for (const auto& P : lightings) K = std::max(K, P->lights.size());
    Batch b;
    b.features = ad::Tensor::empty(ad::Shape{N, F}, dtype);
    b.visibility = ad::Tensor::zeros(ad::Shape{N, int64_t(K)}, ad::DType::F32);
    b.lighting.resize(size_t(N));
    float* vis = b.visibility.data<float>();
    const FeatureLayout layout = FeatureLayout::make(config.features);
    const bool mirror = config.terms.surface && config.terms.env_specular;
    ad::dispatch(dtype, [&](auto tag) {
        using T = decltype(tag);
        T* feat = b.features.data<T>();
        for (int64_t r = 0; r < N; ++r) {
            const SampleRow& s = rows[size_t(r)];
            if (!s.features) fail("make_batch", "row {} has no feature row", r);
            if (s.lighting < 0 || size_t(s.lighting) >= lightings.size())
                fail("make_batch", "row {} has lighting index {}; expected 0 .. {}", r, s.lighting,
                     int64_t(lightings.size()) - 1);
            for (int i = 0; i < F; ++i) feat[r * F + i] = T(s.features[i]);
            b.lighting[size_t(r)] = s.lighting;
            // Per-vertex constant inputs of the op, interpolated at the row's sample.
            auto interpolate = [&](const std::vector<Vec3f>* per_vertex, std::vector<Vec3f>& out,
                                   const char* what) {
                if (!per_vertex) return;
                if (out.empty()) out.assign(size_t(N), Vec3f::Zero());
                for (int c = 0; c < 3; ++c)
                    if (s.tri[c] < 0 || size_t(s.tri[c]) >= per_vertex->size())
                        fail("make_batch", "row {}: vertex {} is outside the {}'s {}", r, s.tri[c],
                             what, per_vertex->size());
                out[size_t(r)] = interpolate_vertex(*per_vertex, s.tri, s.bary);
            };
            interpolate(s.back, b.back, "back irradiance");
            interpolate(s.diffusion, b.diffusion, "diffusion delta");
            const LightSet& ls = lightings[size_t(s.lighting)]->lights;
            if (ls.size() > 0) {
                if (!s.visibility) fail("make_batch", "row {} has no visibility cache", r);
                for (int c : ls.candidate_index)
                    if (c < 0 || c >= s.visibility->candidates())
                        fail("make_batch",
                             "row {}: light candidate {} is outside the visibility cache's {} "
                             "candidates (SkyDome and cache must use the same N)",
                             r, c, s.visibility->candidates());
                sample_light_visibility(*s.visibility, s.tri, s.bary, ls.candidate_index,
                                        vis + r * int64_t(K));
            }
            // Only a smooth row reads it (a rough one's map share is 0), as in the runtime.
            const float* f = s.features;
            if (mirror && detail::env_specular_share(f[layout.roughness]) > 0.0 && s.visibility &&
                s.visibility->candidates() >= MirrorLookup::kNearest) {
                if (b.mirror_visibility.empty()) b.mirror_visibility.assign(size_t(N), 1.0f);
                const Vec3f n(f[layout.n_shading], f[layout.n_shading + 1],
                              f[layout.n_shading + 2]);
                const Vec3f wo(f[layout.wo], f[layout.wo + 1], f[layout.wo + 2]);
                b.mirror_visibility[size_t(r)] =
                    mirror_visibility(*s.visibility, mirror_lookup(s.visibility->candidates()),
                                      s.tri, s.bary, mirror_direction(n, wo));
            }
        }
    });
    b.lightings = std::move(lightings);
    return b;
}

ad::Tensor shell_jitter(const ModelConfig& config, ad::Rng& rng, int64_t rows) {
    const int S = config.shell.samples;
    if (S <= 1) return ad::Tensor();
    ad::Tensor jitter = ad::Tensor::empty(ad::Shape{rows, S - 1}, ad::DType::F64);
    double* u = jitter.data<double>();
    for (int64_t i = 0; i < rows * (S - 1); ++i) u[i] = rng.uniform();
    return jitter;
}

void fill_shell_jitter(Batch& batch, const ModelConfig& config, ad::Rng& rng) {
    batch.shell_jitter = shell_jitter(config, rng, batch.rows());
}

// ---------------------------------------------------------------------------------------------
// Model

Model::Model(const ModelConfig& config, ad::DType dtype)
    : config_(config), dtype_(dtype), layout_(FeatureLayout::make(config.features)) {
    config_.validate();
    for (const NetSpec& spec : config_.networks()) {
        ad::MLPConfig mc;
        mc.widths.assign(spec.widths.begin(), spec.widths.end());
        mc.hidden = to_ad(spec.activation);
        mc.output = to_ad(spec.output_activation);
        mc.leaky_slope = kLeakyReluSlope;
        mc.dtype = dtype;
        std::optional<ad::MLP>& slot = spec.name == "encoder"    ? encoder_
                                       : spec.name == "material" ? material_
                                                                 : field_;
        slot.emplace(params_, spec.name, mc, net_seed(config_.seed, spec.name));
    }
}

std::map<std::string, ad::Tensor> Model::state_dict() const {
    std::map<std::string, ad::Tensor> out;
    for (const ad::Parameter& p : params_) out[p.name] = p.value;
    return out;
}

void Model::load_state_dict(const std::map<std::string, ad::Tensor>& tensors,
                            const std::string& where) {
    for (const auto& [name, t] : tensors)
        if (!params_.find(name))
            fail(where, "tensor \"{}\" is not a parameter of this model config", name);
    for (ad::Parameter& p : params_) {
        auto it = tensors.find(p.name);
        if (it == tensors.end()) fail(where, "tensor \"{}\" is missing", p.name);
        const ad::Tensor& t = it->second;
        if (!t.defined() || t.shape() != p.value.shape())
            fail(where, "tensor \"{}\" has shape {}; expected {}", p.name,
                 t.defined() ? t.shape().str() : "undefined", p.value.shape().str());
        p.value.copy_from(t.dtype() == dtype_ ? t : ad::cast(t, dtype_));
    }
}

ad::Tensor Model::forward(const Batch& batch, ad::Tape& tape) const {
    return forward_all(batch, tape).rgb;
}

ModelOutputs Model::forward_all(const Batch& batch, ad::Tape& tape) const {
    const int64_t N = batch.rows();
    const FeatureLayout& L = layout_;
    const int S = config_.shell.samples;
    const ModelTerms& terms = config_.terms;
    if (!batch.features.defined() || batch.features.rank() != 2 || batch.features.dim(1) != L.count)
        fail("Model::forward", "batch features are {}; expected [N, {}]",
             batch.features.defined() ? batch.features.shape().str() : "undefined", L.count);
    if (batch.features.dtype() != dtype_)
        fail("Model::forward", "batch features are {}; the model is {}",
             ad::dtype_name(batch.features.dtype()), ad::dtype_name(dtype_));
    if (int64_t(batch.lighting.size()) != N)
        fail("Model::forward", "batch has {} lighting indices for {} rows", batch.lighting.size(),
             N);
    if (batch.shell_jitter.defined() && (batch.shell_jitter.shape() != ad::Shape{N, S - 1} ||
                                         batch.shell_jitter.dtype() != ad::DType::F64))
        fail("Model::forward", "shell_jitter is {}; expected f64 [{}, {}]",
             batch.shell_jitter.shape().str(), N, S - 1);

    ModelOutputs out;
    const ad::Tensor X = tape.constant(batch.features);
    const ad::Tensor X_net = ad::slice(X, 1, 0, L.network_count);
    // A constant input [N, width] of model/forward.h rows (fill(feature row, out row)), or the
    // network features themselves when the row adds nothing to them.
    auto input_rows = [&](int width, auto fill) {
        if (width == L.network_count) return X_net;
        ad::Tensor t = ad::Tensor::empty(ad::Shape{N, width}, dtype_);
        ad::dispatch(dtype_, [&](auto tag) {
            using T = decltype(tag);
            const T* x = batch.features.data<T>();
            T* o = t.data<T>();
            for (int64_t r = 0; r < N; ++r) fill(r, x + r * L.count, o + r * width);
        });
        return tape.constant(t);
    };

    // Material network and its heads -> [N, 14] (s, sigma RGB, rf, gamma RGB, tau RGB, beta RGB).
    ad::Tensor raw_material;
    if (material_)
        raw_material = material_->forward(
            tape,
            input_rows(config_.material_input_width(), [&](int64_t, const auto* row, auto* o) {
                material_input_row(config_, L, row, o);
            }));
    out.material = material_values(config_, raw_material, N, dtype_, tape);

    // Lighting codes, one row per lighting, gathered per batch row.
    const int field_samples = field_ ? S : 1;
    if (field_) {
        const int D = config_.code_width;
        const bool transfer = terms.transfer_field;
        const std::vector<int64_t> index(batch.lighting.begin(), batch.lighting.end());
        ad::Tensor z_rows, zd_rows;
        if (!transfer) {  // a transfer field sees no code: no encoder
            auto encode = [&](const std::vector<float>& tokens, const std::vector<float>& weights) {
                const int64_t T = int64_t(weights.size());
                if (T == 0) return tape.zeros(ad::Shape{1, D}, dtype_);
                const ad::Tensor tok = heap_from_floats(tokens.data(), T, kTokenWidth, dtype_);
                return pool_tokens(encoder_->forward(tape, tape.constant(tok)), weights);
            };
            std::vector<ad::Tensor> z, zd;
            for (const auto& P : batch.lightings) {
                z.push_back(encode(P->env_tokens, P->env_weights));
                if (terms.direct_code) zd.push_back(encode(P->light_tokens, P->light_weights));
            }
            out.lighting_code = ad::concat(std::span<const ad::Tensor>(z), 0);
            if (terms.direct_code) out.direct_code = ad::concat(std::span<const ad::Tensor>(zd), 0);
            z_rows = ad::gather(out.lighting_code, 0, index);
            if (terms.direct_code) zd_rows = ad::gather(out.direct_code, 0, index);
        }

        // Field samples: j = 0 the surface, j >= 1 the shell below it along -n_geometric.
        const double* jitter =
            batch.shell_jitter.defined() ? batch.shell_jitter.data<double>() : nullptr;
        const ModelConfig::FieldColumns cols = config_.field_columns();
        std::vector<ad::Tensor> field_out, transfer_out;
        for (int j = 0; j < S; ++j) {
            std::vector<ad::Tensor> parts{
                input_rows(cols.constant(), [&](int64_t r, const auto* row, auto* o) {
                    const float u = (jitter && j > 0) ? float(jitter[r * (S - 1) + (j - 1)]) : 0.5f;
                    field_input_row(config_, cols, L, row, j, u, o);
                })};
            if (z_rows.defined()) parts.push_back(z_rows);  // the codes close the field input
            if (zd_rows.defined()) parts.push_back(zd_rows);
            const ad::Tensor raw = field_->forward(
                tape,
                parts.size() == 1 ? parts[0] : ad::concat(std::span<const ad::Tensor>(parts), 1));
            field_out.push_back(field_sh(terms, raw, batch.lightings, batch.lighting));
            if (transfer) transfer_out.push_back(raw);
        }
        out.field = field_out.size() == 1 ? field_out[0]
                                          : ad::concat(std::span<const ad::Tensor>(field_out), 1);
        if (transfer)
            out.transfer = transfer_out.size() == 1
                               ? transfer_out[0]
                               : ad::concat(std::span<const ad::Tensor>(transfer_out), 1);
    } else {
        out.field = tape.zeros(ad::Shape{N, kFieldShCount}, dtype_);
    }

    ShadingOpConfig op;
    op.layout = L;
    op.terms = terms.shade_terms();
    op.effective_albedo = terms.effective_albedo;
    op.field_samples = field_samples;
    for (const auto& P : batch.lightings) {
        op.lightings.push_back(P.get());
        tape.retain(P);  // the op reads them in backward, after the batch may be gone
    }
    op.row_lighting = batch.lighting;
    if (terms.transmission) op.row_back = batch.back;
    if (terms.diffusion) op.row_diffusion = batch.diffusion;
    if (terms.env_specular) op.row_mirror_visibility = batch.mirror_visibility;
    out.rgb = shade(std::move(op), out.material, out.field, X, tape.constant(batch.visibility));
    return out;
}

}  // namespace lsf::train
