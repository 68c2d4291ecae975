// The lsf model for training: lighting encoder, material network and light sampling field as
// lsf::ad MLPs; the input rows, heads, field head and pooling of model/forward.h as fused ops
// (train/network_ops.h); and the fused shading op (train/shading_op.h). Built from a ModelConfig
// (model/model_config.h, which documents the function precisely; the runtime rebuilds it from the
// same config + state_dict and the same model/ templates, without any train/ code).
//
// Data flow of forward(batch):
//   per lighting l of the batch:  z_l = sum_t w_t encoder(env token t),  z_d,l = same over lights
//   per row r:   m_r = heads(material(features_r [| PE]))                       [N, 5]
//                for j < S:  f_rj = field(features_r [| PE(p_hat_rj)] [| depth_rj] | z | z_d)
//                rgb_r = shade(m_r, f_r * E_l, row geometry, visibility_r, lights_l)   [N, 3]
//
// How a trainer uses it (one image = one (asset, view); HDRIs are mixed per batch):
//   once per asset:  auto A = prepare_model_asset(asset, AssetPrepareSettings::for_model(cfg));
//                    (model/prepare.h: scene, visibility cache, features, back cache, kernel)
//   once per HDRI:   auto L = std::make_shared<PreparedLighting>(
//                        prepare_lighting(env, cfg.skydome, cfg.lighting));
//   once per view:   auto px = cast_primary(camera, *A->scene);        // masked pixels
//                    rows[i] = sample_features(A->features, *A->asset, px[i].tri, ..)
//                    (cache these rows; F = cfg.feature_width() floats each)
//   per step:        pick random (image, pixel) pairs -> SampleRow {row pointer, &cache,
//                    mesh.triangles[tri], bary, lighting index}; make_batch(..);
//                    fill_shell_jitter(batch, cfg, rng) when cfg.shell.samples > 1;
//                    tape.reset(); Tensor rgb = model.forward(batch, tape);
//                    loss(rgb, reference pixels); tape.backward(loss); optimizer step.
//
// Lightings per batch: a batch holds several prepared lightings and a per-row index into them,
// so one batch can mix HDRIs; each lighting present is encoded once per forward.
//
// Shell samples: positions are NOT jittered by the trainer's sampler in world space; the model
// places the S field samples itself at the depths of model/model_config.h (shell_depth_m) along
// -n_geometric below each row's surface point. The only randomness is the per-stratum jitter
// u in [0, 1), which the trainer supplies in Batch::shell_jitter (fill_shell_jitter, from its
// own checkpointed RNG, so resumed runs are bit-exact); without it (evaluation, runtime) u = 0.5.
//
// Thread-safety: forward is const and may run on several tapes at once (one tape per thread).
#pragma once

#include "autodiff/nn.h"
#include "autodiff/parameter.h"
#include "autodiff/rng.h"
#include "autodiff/tape.h"
#include "autodiff/tensor.h"
#include "model/features.h"
#include "model/lighting.h"
#include "model/model_config.h"
#include "model/visibility.h"

#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace lsf::train {

struct Batch {
    ad::Tensor features;            // [N, F] heap, the model's dtype: sample_features rows
    ad::Tensor visibility;          // [N, K] heap, f32: row r's visibility of its lighting's lights
                                    // (K = the largest light count among `lightings`, zero padded)
    std::vector<int32_t> lighting;  // [N] index into `lightings`
    std::vector<std::shared_ptr<const PreparedLighting>> lightings;
    ad::Tensor shell_jitter;  // [N, S - 1] heap f64 in [0, 1), or undefined (u = 0.5)
    std::vector<Vec3f> back;  // [N] back-side irradiance B (model/transmission.h), or empty (0)
    std::vector<Vec3f> diffusion;  // [N] Delta (model/diffusion.h), or empty (0)
    // [N] visibility toward the mirror direction (terms.env_specular), or empty (1).
    std::vector<float> mirror_visibility;

    int64_t rows() const { return features.defined() ? features.dim(0) : 0; }
};

// One row of a batch.
struct SampleRow {
    const float* features = nullptr;              // one sample_features row (F floats)
    const VisibilityCache* visibility = nullptr;  // the asset's cache
    Vec3i tri = Vec3i::Zero();                    // the triangle's vertex indices
    Vec3f bary = Vec3f(1.0f, 0.0f, 0.0f);
    int lighting = 0;  // index into the lightings passed to make_batch
    // The asset's per-vertex back-side irradiance for this row's lighting (model/transmission.h
    // back_irradiance), or null: B = 0.
    const std::vector<Vec3f>* back = nullptr;
    // The asset's per-vertex Delta for this row's lighting (model/diffusion.h), or null: 0.
    const std::vector<Vec3f>* diffusion = nullptr;
};

// Gathers rows into a Batch (features converted to `dtype`, visibility interpolated for the
// row's lighting's lights). Throws lsf::Error for an out-of-range lighting index or a null row.
Batch make_batch(const ModelConfig& config, std::span<const SampleRow> rows,
                 std::vector<std::shared_ptr<const PreparedLighting>> lightings,
                 ad::DType dtype = ad::DType::F32);

// Fills batch.shell_jitter with uniforms from `rng` (no-op when config.shell.samples == 1).
void fill_shell_jitter(Batch& batch, const ModelConfig& config, ad::Rng& rng);
// The jitter fill_shell_jitter draws for a batch of `rows` rows: [rows, S - 1] heap f64, or
// undefined (and nothing drawn) when config.shell.samples == 1.
ad::Tensor shell_jitter(const ModelConfig& config, ad::Rng& rng, int64_t rows);

// Everything forward computes, for tests, AOVs and debugging (tape tensors of the step).
struct ModelOutputs {
    ad::Tensor rgb;       // [N, 3]
    ad::Tensor material;  // [N, 14] s, sigma RGB, rf, gamma RGB, tau RGB, beta RGB
                          // (constants where disabled)
    ad::Tensor field;     // [N, S * 12] field SH (times E, as the equation reads it); zeros if off
    ad::Tensor transfer;  // [N, S * 36] a transfer field's outputs t; undefined otherwise
    ad::Tensor lighting_code;  // [L, code_width] or undefined without the field
    ad::Tensor direct_code;    // [L, code_width] or undefined
};

class Model {
public:
    // Validates the config (throws lsf::Error) and initialises the networks from config.seed.
    explicit Model(const ModelConfig& config, ad::DType dtype = ad::DType::F32);
    Model(const Model&) = delete;
    Model& operator=(const Model&) = delete;

    const ModelConfig& config() const { return config_; }
    ad::DType dtype() const { return dtype_; }

    // rgb [N, 3] (linear radiance), recorded on `tape`.
    ad::Tensor forward(const Batch& batch, ad::Tape& tape) const;
    ModelOutputs forward_all(const Batch& batch, ad::Tape& tape) const;

    // Parameters by name ("encoder.0.weight", ...), for the optimizer and checkpoints.
    ad::ParameterSet& parameters() { return params_; }
    const ad::ParameterSet& parameters() const { return params_; }
    // name -> value (shared handles, not copies) for export: exactly the tensors of
    // config().networks(), weights [out, in] and biases [out].
    std::map<std::string, ad::Tensor> state_dict() const;
    // Copies values in; every parameter must be present with its shape (converted to the
    // model's dtype); extra names are an error. Throws lsf::Error naming `where` and the tensor.
    void load_state_dict(const std::map<std::string, ad::Tensor>& tensors,
                         const std::string& where = "state_dict");

    // The graph pieces by name (nullptr when the config has no such net).
    const ad::MLP* encoder() const { return encoder_ ? &*encoder_ : nullptr; }
    const ad::MLP* material() const { return material_ ? &*material_ : nullptr; }
    const ad::MLP* field() const { return field_ ? &*field_ : nullptr; }

private:
    ModelConfig config_;
    ad::DType dtype_;
    FeatureLayout layout_;
    ad::ParameterSet params_;
    std::optional<ad::MLP> encoder_, material_, field_;
};

}  // namespace lsf::train
