// The network side of the model's forward pass, defined once as row-wise templates over a scalar
// type: the networks' inputs, the output heads, the field's transfer and E scale, and the token
// pooling (model/model_config.h documents each formula). The runtime calls them in floats; the
// trainer's ops (train/network_ops.h) call them for values in f32 / f64 and, through ceres::Jet,
// for their VJPs. A new input, head or term is one edit here, plus its parameters.
//
// Row layouts:
//   material input = features[0, network_count) | PE(p_hat)                 (material_input_row)
//   field input    = features[0, network_count) | PE(p_hat_j) | depth_j     (field_input_row)
//                    | z | z_d         (the codes, appended by the caller: the runtime folds them
//                                       into the first layer's bias, the trainer concatenates
//                                       its tracked codes; ModelConfig::field_columns)
//   material values [kMaterialValues] = s, sigma RGB, rf, gamma RGB, tau RGB, beta RGB
//   field SH [S][kFieldShCount]        = field_head_coefficient over the S samples' coefficients
#pragma once

#include "model/features.h"
#include "model/lighting.h"
#include "model/model_config.h"
#include "model/shading_model.h"
#include "core/math.h"

#include <array>
#include <cmath>

namespace lsf {

// ---- Inputs -------------------------------------------------------------------------------------

// PE(p) into out[0 .. cfg.width()): [p (if include_input)] then for k < F, for d = x, y, z:
// sin(2^k pi p_d), cos(2^k pi p_d) adjacent (the layout of lsf::ad::fourier_features), in double.
template <typename T>
void position_encode(const PositionEncodingConfig& cfg, const Vec3<T>& p, T* out) {
    if (cfg.frequencies <= 0) return;
    int i = 0;
    if (cfg.include_input)
        for (int d = 0; d < 3; ++d) out[i++] = p[d];
    for (int k = 0; k < cfg.frequencies; ++k) {
        const double w = std::ldexp(kPi, k);  // 2^k pi
        for (int d = 0; d < 3; ++d) {
            out[i++] = T(std::sin(w * double(p[d])));
            out[i++] = T(std::cos(w * double(p[d])));
        }
    }
}

// Depth (m) below the surface of field sample j < S, with jitter u in [0, 1) (0.5 at evaluation).
inline float shell_depth_m(const ShellConfig& shell, int j, float u = 0.5f) {
    if (j <= 0 || shell.samples <= 1) return 0.0f;
    const float t = (float(j - 1) + u) / float(shell.samples - 1);
    return shell.depth_mm * 1e-3f * t * t;
}

// The material net's input for one feature row: material_input_width() numbers.
template <typename T>
void material_input_row(const ModelConfig& cfg, const FeatureLayout& L, const T* row, T* out) {
    for (int i = 0; i < L.network_count; ++i) out[i] = row[i];
    const PositionEncodingConfig& pe = cfg.position_encoding;
    if (pe.material && pe.frequencies > 0)
        position_encode(pe, Vec3<T>(row[L.position], row[L.position + 1], row[L.position + 2]),
                        out + L.network_count);
}

// The field's input for one feature row and field sample j with jitter u, without the codes:
// cols.constant() numbers, cols = cfg.field_columns() (computed once by the caller, not per
// row). Sample j sits shell_depth_m below the surface point along -n_geometric, in p_hat units
// (inv_half_extent per metre).
template <typename T>
void field_input_row(const ModelConfig& cfg, const ModelConfig::FieldColumns& cols,
                     const FeatureLayout& L, const T* row, int j, float u, T* out) {
    for (int i = 0; i < L.network_count; ++i) out[i] = row[i];
    out += L.network_count;
    const T d = T(shell_depth_m(cfg.shell, j, u));
    if (cols.encoding > 0) {
        Vec3<T> p;
        for (int c = 0; c < 3; ++c)
            p[c] = row[L.position + c] - d * row[L.inv_half_extent] * row[L.n_geometric + c];
        position_encode(cfg.position_encoding, p, out);
        out += cols.encoding;
    }
    if (cols.depth > 0) *out = d / T(cfg.shell.depth_mm * 1e-3f);
}

// ---- Heads (model/model_config.h's table) -------------------------------------------------------

inline constexpr int kMaterialValues = 14;  // s, sigma RGB, rf, gamma RGB, tau RGB, beta RGB

template <typename T>
struct MaterialValues {
    T specular = T(1);
    Vec3<T> sigma = Vec3<T>(T(0), T(0), T(0));
    T roughness_factor = T(1);
    Vec3<T> diffuse_gain = Vec3<T>(T(1), T(1), T(1));
    Vec3<T> transmittance = Vec3<T>(T(0), T(0), T(0));
    Vec3<T> diffusion_weight = Vec3<T>(T(0), T(0), T(0));

    // The kMaterialValues layout above (the trainer's [N, 14] tensor).
    void write(T* out) const {
        out[0] = specular;
        for (int c = 0; c < 3; ++c) out[1 + c] = sigma[c];
        out[4] = roughness_factor;
        for (int c = 0; c < 3; ++c) out[5 + c] = diffuse_gain[c];
        for (int c = 0; c < 3; ++c) out[8 + c] = transmittance[c];
        for (int c = 0; c < 3; ++c) out[11 + c] = diffusion_weight[c];
    }
    static MaterialValues read(const T* m) {
        MaterialValues v;
        v.specular = m[0];
        v.sigma = Vec3<T>(m[1], m[2], m[3]);
        v.roughness_factor = m[4];
        v.diffuse_gain = Vec3<T>(m[5], m[6], m[7]);
        v.transmittance = Vec3<T>(m[8], m[9], m[10]);
        v.diffusion_weight = Vec3<T>(m[11], m[12], m[13]);
        return v;
    }
};

// The material net's output columns in order (model/model_config.h's table), each with the
// MaterialValues entry it sets (write()'s index) and its function; material_heads and
// material_heads_rows both read it, so their heads cannot drift apart.
struct MaterialHead {
    enum class Fn {
        ScaledSigmoid,  // scale sigmoid(x)
        Softplus,       // softplus(x)
        ExpTanh,        // exp(scale tanh(x))
    };
    int value = 0;  // index in MaterialValues::write's layout
    Fn fn = Fn::Softplus;
    float scale = 1.0f;
};
struct MaterialHeadList {
    std::array<MaterialHead, kMaterialValues> heads{};
    int count = 0;  // = cfg.material_outputs()
};
inline MaterialHeadList material_head_list(const ModelConfig& cfg) {
    using Fn = MaterialHead::Fn;
    MaterialHeadList list;
    auto add = [&](bool on, int value, int n, Fn fn, float scale) {
        if (on)
            for (int c = 0; c < n; ++c) list.heads[size_t(list.count++)] = {value + c, fn, scale};
    };
    add(cfg.terms.learned_specular, 0, 1, Fn::ScaledSigmoid, cfg.heads.specular_max);
    add(cfg.terms.learned_scattering, 1, 3, Fn::Softplus, 1.0f);
    add(cfg.terms.roughness_correction, 4, 1, Fn::ExpTanh, cfg.heads.roughness_log_range);
    add(cfg.terms.learned_gain, 5, 3, Fn::ExpTanh, cfg.heads.gain_log_range);
    add(cfg.terms.transmission, 8, 3, Fn::ScaledSigmoid, 1.0f);
    add(cfg.terms.diffusion, 11, 3, Fn::ScaledSigmoid, 1.0f);
    return list;
}

// raw: the material net's material_outputs() numbers (may be null when there are none).
// Disabled heads keep MaterialValues' physical defaults.
template <typename T>
MaterialValues<T> material_heads(const ModelConfig& cfg, const T* raw) {
    using std::exp;
    using std::tanh;
    const MaterialHeadList list = material_head_list(cfg);
    T v[kMaterialValues];
    MaterialValues<T>{}.write(v);
    for (int i = 0; i < list.count; ++i) {
        const MaterialHead& h = list.heads[size_t(i)];
        const T& x = raw[i];
        switch (h.fn) {
            case MaterialHead::Fn::ScaledSigmoid:
                v[h.value] = h.scale == 1.0f
                                 ? apply_activation(Activation::Sigmoid, x)
                                 : T(h.scale) * apply_activation(Activation::Sigmoid, x);
                break;
            case MaterialHead::Fn::Softplus:
                v[h.value] = apply_activation(Activation::Softplus, x);
                break;
            case MaterialHead::Fn::ExpTanh: v[h.value] = exp(T(h.scale) * tanh(x)); break;
        }
    }
    return MaterialValues<T>::read(v);
}

// material_heads of `rows` rows at once: raw [rows][material_outputs()] into
// [rows][kMaterialValues] (MaterialValues::write's layout), the same heads in the same order,
// one head column at a time through Eigen's vectorised exp, log and tanh (the runtime's
// float path; they differ from std's by a few ulp, tests/model/forward_test.cpp). raw may be
// null (no material net): every row gets the defaults.
void material_heads_rows(const ModelConfig& cfg, const float* raw, int rows, float* out);

// The heads' values into the equation's inputs (every learned input of model/shading_model.h), so
// a new head cannot be forgotten by one caller.
template <typename T>
void set_material(ShadeInputs<T>& in, const MaterialValues<T>& m) {
    in.specular = m.specular;
    in.sigma = m.sigma;
    in.roughness_factor = m.roughness_factor;
    in.diffuse_gain = m.diffuse_gain;
    in.transmittance = m.transmittance;
    in.diffusion_weight = m.diffusion_weight;
}

// ---- The field's output ----------------------------------------------------------------------

// The SH the transfer reads (model/model_config.h, "Transfer field").
inline const std::array<float, 27>& transfer_source(const ModelTerms& terms,
                                                    const PreparedLighting& P) {
    return terms.transfer_residual ? P.residual_sh : P.env_sh;
}

// The field net's numbers per SH coefficient kk of a field sample: 9 (a transfer row per
// channel) or 3 (the coefficient's RGB).
inline int field_coefficient_inputs(const ModelTerms& terms) {
    return terms.transfer_field ? 9 : 3;
}

// Coefficient kk's three channels of one field sample, as the equation reads them (times E):
//   transfer field: E sum_i t[i] env_sh[i * 3 + ch]  (t = the sample's numbers kk * 9 .. + 9)
//   code field:     E x[ch]                          (x = the sample's numbers kk * 3 .. + 3)
// raw points at the coefficient's field_coefficient_inputs numbers.
template <typename T>
void field_head_coefficient(const ModelTerms& terms, const T* raw, const float* env_sh, float E,
                            T* out) {
    for (int ch = 0; ch < 3; ++ch) {
        T acc = T(0);
        if (terms.transfer_field) {
            for (int i = 0; i < 9; ++i) acc += raw[i] * T(env_sh[i * 3 + ch]);
        } else {
            acc = raw[ch];
        }
        out[ch] = acc * T(E);
    }
}

// A whole field sample: field_outputs() raw numbers -> kFieldShCount SH numbers times E.
template <typename T>
void field_head(const ModelTerms& terms, const T* raw, const PreparedLighting& P, T* out) {
    const int w = field_coefficient_inputs(terms);
    const float* env = transfer_source(terms, P).data();
    for (int kk = 0; kk < kFieldShCoeffs; ++kk)
        field_head_coefficient(terms, raw + kk * w, env, P.field_scale(), out + kk * 3);
}

// ---- Pooling ------------------------------------------------------------------------------------

// The lighting code z[d] = sum_t weights[t] emb[t * width + d], accumulated in double in token
// order; count = 0 gives z = 0. Linear in emb: its VJP is d emb[t * width + d] = weights[t] dz[d].
template <typename T>
void pool_tokens(const T* emb, const float* weights, int count, int width, T* z) {
    for (int d = 0; d < width; ++d) {
        double acc = 0.0;
        for (int t = 0; t < count; ++t)
            acc += double(weights[t]) * double(emb[size_t(t) * width + d]);
        z[d] = T(acc);
    }
}

}  // namespace lsf
