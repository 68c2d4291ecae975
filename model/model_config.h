// The lsf model's configuration, and the definition of the function it configures: the formulas
// of its forward pass that are not networks (input assembly, output heads, token pooling,
// position encoding, shell depths) are written below and implemented once, as templates, in
// model/forward.h, so the trainer (train/model.h, autodiff) and the frozen runtime (core +
// model) build the same function from a weights file's JSON header.
//
// Networks. Three MLPs, each a chain of Linear layers y = act(x W^T + b) with named tensors
//   "<net>.<i>.weight" [out, in] row-major, "<net>.<i>.bias" [out], i = 0 .. layers - 1,
// hidden layers using `activation`, the last `output_activation`, from the fixed set
// none | relu | leaky_relu (slope 0.01) | softplus | sigmoid | tanh:
//   "encoder"   token (kTokenWidth = 7, model/lighting.h) -> code_width. Lighting code
//               z = sum_t w_t encoder(token_t) with w_t = Omega_t / 4 pi over the environment
//               tokens; direct code z_d = the same sum over the light tokens (0 if no lights).
//   "material"  material input -> [s_raw if learned_specular][sigma_raw x 3 if learned_scattering]
//               [rf_raw if roughness_correction][gamma_raw x 3 if learned_gain] (in that order).
//   "field"     field input -> 12 raw SH numbers (model/shading_model.h layout) per field sample,
//               or with terms.transfer_field 36 numbers t per sample, a transfer (below).
// A net that no enabled term needs is absent (no encoder / field without terms.field, no
// material net when none of its three outputs is enabled).
//
// Inputs, concatenated in this order:
//   material input = features[0, network_count) | PE(p_hat)          if position_encoding.material
//   field input    = features[0, network_count) | PE(p_hat_j)        if position_encoding.field
//                    | depth_j / depth_max       if shell.samples > 1
//                    | z (code_width) | z_d (code_width) if terms.direct_code
//                    (no codes with terms.transfer_field)
// with features the row of model/features.h and PE the Fourier encoding below.
//
// Transfer field (terms.transfer_field): the field sees no lighting code and predicts, per
// sample, a 4 x 9 matrix t[kk * 9 + i] that maps the environment's order-2 SH (normalised by E,
// PreparedLighting::env_sh[i * 3 + ch]) to the field's degree-1 SH:
//   field_raw[kk * 3 + ch] = sum_i t[kk * 9 + i] env_sh[i * 3 + ch]  (field_head_coefficient)
// then field = field_raw * E as above. Light transport (occlusion of the residual, bounces,
// subsurface transport) is linear in the environment, and so is this field: the network learns
// only how the local geometry and material transfer light, never a function of the lighting,
// so it cannot overfit to the few HDRIs it was trained on (a code field sees each training HDRI
// as one point of its code space and must extrapolate to a new one). No encoder. With
// terms.transfer_residual the source is the residual SH (PreparedLighting::residual_sh: the
// light the explicit SkyDome lights do not carry, which the equation applies unshadowed)
// instead of the whole map's.
//
// Heads (raw network output x -> value the equation uses, model/shading_model.h):
//   s     = specular_max * sigmoid(x)          in (0, specular_max); s(0) = 1 with the default 2
//   sigma = softplus(x) = log(1 + e^x)         width >= 0 of the scattering cosine
//   rf    = exp(roughness_log_range * tanh(x)) roughness factor in e^[-r, r]; rf(0) = 1
//   gamma = exp(gain_log_range * tanh(x))      diffuse gain in e^[-g, g]; gamma(0) = 1
//   tau   = sigmoid(x)                         transmittance in (0, 1) of thin parts (RGB)
//   beta  = sigmoid(x)                         share in (0, 1) of the blurred irradiance (RGB)
//   field = x * E                              E: the lighting's energy normaliser
// Disabled outputs take the physical defaults s = 1, sigma = 0 (Lambert cosine), rf = 1,
// gamma = 1, tau = 0, beta = 0.
//
// Shell samples (DESIGN.md section 5, "composite several samples ... in a thin shell below the
// surface"): S = shell.samples field samples per shading sample. Sample 0 is the surface point;
// sample j >= 1 sits at depth d_j = depth_max ((j - 1 + u_j) / (S - 1))^2 along -n_geometric,
// denser near the surface, u_j in [0, 1): the stratum's jitter during training, 0.5 at
// evaluation and in the runtime. E_field is the mean of the S samples' clamped irradiances.
// Only the field sees the shell (through PE(p_hat_j) and the depth input); S = 1 is the fast
// path and the default.
//
// Position encoding PE(p) of the asset-normalised position p_hat in [-1, 1]^3 (off by default:
// it ties a model to one asset): [p (if include_input)] then for k = 0 .. F-1, for d = x, y, z:
// sin(2^k pi p_d), cos(2^k pi p_d) adjacent (the layout of lsf::ad::fourier_features).
#pragma once

#include "model/features.h"
#include "model/lighting.h"
#include "core/math.h"
#include "model/shading_model.h"
#include "core/skydome.h"

#include <nlohmann/json_fwd.hpp>

#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace lsf {

// The activation set of the networks (names as in lsf::ad::activation_name).
enum class Activation { None, ReLU, LeakyReLU, Softplus, Sigmoid, Tanh };
inline constexpr float kLeakyReluSlope = 0.01f;
const char* activation_name(Activation a);
// Throws lsf::Error(where, ...) on an unknown name.
Activation parse_activation(std::string_view name, const std::string& where);

template <typename T>
inline T apply_activation(Activation a, const T& x) {
    using std::exp;
    using std::log1p;
    using std::tanh;
    switch (a) {
        case Activation::None: return x;
        case Activation::ReLU: return x > T(0) ? x : T(0);
        case Activation::LeakyReLU: return x > T(0) ? x : T(kLeakyReluSlope) * x;
        case Activation::Softplus:  // max(x, 0) + log1p(e^-|x|): no overflow
            return (x > T(0) ? x : T(0)) + log1p(exp(x > T(0) ? -x : x));
        case Activation::Sigmoid:
            return x >= T(0) ? T(1) / (T(1) + exp(-x)) : exp(x) / (T(1) + exp(x));
        case Activation::Tanh: return tanh(x);
    }
    return x;
}

// One MLP's shape; the input and output widths follow from the rest of the config.
struct NetConfig {
    std::vector<int> hidden;  // widths of the hidden layers (may be empty: one Linear)
    Activation activation = Activation::ReLU;
    Activation output_activation = Activation::None;
    bool operator==(const NetConfig&) const = default;
};

// A fully resolved network, as the runtime builds it.
struct NetSpec {
    std::string name;         // "encoder" | "material" | "field"
    std::vector<int> widths;  // {in, hidden..., out}
    Activation activation = Activation::ReLU;
    Activation output_activation = Activation::None;
    int layers() const { return int(widths.size()) - 1; }
    std::string weight_name(int layer) const;  // "<name>.<layer>.weight"
    std::string bias_name(int layer) const;    // "<name>.<layer>.bias"
};

// Component switches (ablations). Every one changes the graph; see the header comment.
struct ModelTerms {
    bool surface = true;  // direct specular term
    // The specular also reflects the residual SH (model/shading_model.h; version 8 on).
    bool residual_specular = true;
    // A smooth surface's specular reflects the environment prefiltered by the GGX lobe at the
    // mirror direction (core/specular_map.h), shadowed by the visibility cache toward it,
    // instead of the explicit lights and the residual SH: it then mirrors the HDRI rather than
    // 256 points (model/shading_model.h env_specular_weight; version 9 on).
    bool env_specular = true;
    bool subsurface = true;            // direct diffuse / subsurface term
    bool residual = true;              // residual SH irradiance
    bool field = true;                 // light sampling field (needs the encoder)
    bool direct_code = true;           // the field also sees the direct illumination code z_d
    bool learned_specular = true;      // material net predicts s (else s = 1)
    bool learned_scattering = true;    // material net predicts sigma (else sigma = 0)
    bool roughness_correction = true;  // material net predicts rf (else rf = 1)
    bool learned_gain = true;          // material net predicts the diffuse gain (else 1)
    bool signed_field = true;          // E_field may be negative (model/shading_model.h)
    // The kind of field (ignored without `field`): a linear transfer of the HDRI's SH (above),
    // of the residual SH only (ignored without transfer_field); false: the code field.
    bool transfer_field = true;
    bool transfer_residual = true;
    // Light through thin parts (model/transmission.h): T_o albedo tau B with a learned
    // per-channel transmittance tau (material net head); needs the back-visibility cache.
    bool transmission = true;
    // Light carried sideways under the skin (model/diffusion.h): T_o albedo beta Delta with a
    // learned per-channel share beta (material net head); needs the diffusion kernel.
    bool diffusion = true;
    // Version 6 only: a subsurface material shaded a(A) of core/shading/effective_albedo.h, the
    // albedo its boundary let out of a medium inverted for an index-matched one, instead of the
    // map's A. Since version 7 the ground truth shows the map's albedo (slab_albedo.h), so the
    // term is off; version-6 files keep it and render as they did.
    bool effective_albedo = false;
    bool operator==(const ModelTerms&) const = default;

    ShadeTerms shade_terms() const {
        return {surface,      subsurface, residual,          field,       signed_field,
                transmission, diffusion,  residual_specular, env_specular};
    }
};

struct PositionEncodingConfig {
    int frequencies = 0;        // F; 0 = off
    bool include_input = true;  // also feed p_hat itself
    bool material = false;      // the material net sees PE(p_hat)
    bool field = true;          // the field sees PE(p_hat_j)
    bool operator==(const PositionEncodingConfig&) const = default;
    int width() const { return frequencies > 0 ? (include_input ? 3 : 0) + 6 * frequencies : 0; }
};

struct ShellConfig {
    int samples = 1;        // S >= 1 (1: surface sample only)
    float depth_mm = 2.0f;  // depth_max of the deepest shell sample
    bool operator==(const ShellConfig&) const = default;
};

// The diffusion term's kernel (model/diffusion.h): widths width_scale x min(mfp, max_width_mm)
// per channel. The default 2 measured best of 1, 1.5 and 2 (the random walk carries light further
// than one mean free path; bench/RESULTS.md, "The diffusion term").
struct DiffusionConfig {
    float width_scale = 2.0f;
    // The cap on the mean free path that sets a width (kDiffusionMaxWidthMm, 4 mm, unless a
    // config says otherwise: jade's mean free paths are 5-15 mm; bench/RESULTS.md,
    // "Generalization").
    float max_width_mm = 4.0f;
    // The widths also follow the asset's mean albedo (burley_width_factor, model/diffusion.h).
    // Off by default: it lost a little on the demo's held-out images, whose skin tones the model
    // trained on, and gained on darker ones (bench/RESULTS.md, "The effective albedo").
    bool albedo_width = false;
    bool operator==(const DiffusionConfig&) const = default;
};

struct HeadConfig {
    float specular_max = 2.0f;         // s = specular_max sigmoid(x)
    float roughness_log_range = 0.5f;  // rf = exp(range tanh(x))
    float gain_log_range = 0.5f;       // gamma = exp(range tanh(x))
    bool operator==(const HeadConfig&) const = default;
};

// A transfer field's numbers per field sample: for each of its kFieldShCoeffs SH coefficients, a
// row over the environment's 9 order-2 coefficients (model/forward.h field_head_coefficient).
inline constexpr int kFieldTransferCount = kFieldShCoeffs * 9;

struct ModelConfig {
    // 2: diffuse gain head, signed field, outer clamp; 3: the transfer field of the residual SH
    // is the default (a version-2 file reads as the code field it was); 4: the transmission
    // term (a version-3 file reads without it); 5: the diffusion term (a version-4 file reads
    // without it); 6: the effective albedo of subsurface materials (a version-5 file shades the
    // map's albedo); 7: the map's albedo again, which the ground truth now shows (a version-6
    // file keeps its effective albedo); 8: the specular reflects the residual SH too (a
    // version-7 file reflects the lights only); 9: smooth surfaces reflect the prefiltered
    // environment (terms.env_specular; a version-8 file reflects the lights and the residual).
    static constexpr int kVersion = 9;
    uint64_t seed = 1;  // weight initialisation
    FeatureSettings features;
    LightingSettings lighting;
    SkyDomeSettings skydome;
    ModelTerms terms;
    NetConfig encoder{{32, 32}, Activation::ReLU, Activation::None};
    int code_width = 16;
    NetConfig material{{32, 32}, Activation::ReLU, Activation::None};
    NetConfig field{{64, 64, 64}, Activation::ReLU, Activation::None};
    PositionEncodingConfig position_encoding;
    ShellConfig shell;
    HeadConfig heads;
    DiffusionConfig diffusion;

    // Throws lsf::Error(where, "<field>: ...") for out-of-range values or an inconsistent set.
    void validate(const std::string& where = "ModelConfig") const;
    nlohmann::json to_json() const;
    // Missing fields keep their defaults; unknown fields, wrong types and bad values throw
    // lsf::Error naming `where` and the field (e.g. "w.lsfw:model.field.hidden[1]: ...").
    static ModelConfig from_json(const nlohmann::json& j, const std::string& where = "ModelConfig");

    // Derived shapes.
    bool has_encoder() const { return terms.field && !terms.transfer_field; }
    bool has_field() const { return terms.field; }
    int material_outputs() const {
        return (terms.learned_specular ? 1 : 0) + (terms.learned_scattering ? 3 : 0) +
               (terms.roughness_correction ? 1 : 0) + (terms.learned_gain ? 3 : 0) +
               (terms.transmission ? 3 : 0) + (terms.diffusion ? 3 : 0);
    }
    bool has_material() const { return material_outputs() > 0; }
    int feature_width() const { return feature_count(features); }
    int network_feature_width() const { return feature_network_count(features); }
    int material_input_width() const;
    // The field input's columns in order (model/forward.h field_input_row): the network features,
    // PE(p_hat_j), the shell depth, then the codes z (+ z_d).
    struct FieldColumns {
        int features = 0, encoding = 0, depth = 0, codes = 0;
        int constant() const { return features + encoding + depth; }  // all but the codes
        int total() const { return constant() + codes; }
    };
    FieldColumns field_columns() const;
    int field_input_width() const { return field_columns().total(); }
    int field_outputs() const;  // per field sample: kFieldShCount, or kFieldTransferCount
    // The networks present, in the order encoder, material, field.
    std::vector<NetSpec> networks() const;

    bool operator==(const ModelConfig& o) const;
};

}  // namespace lsf
