// The differentiable shading op: the section 5 equation (model/shading_model.h shade_sample) over
// a batch of rows as one fused autodiff op (autodiff/custom_op.h). Its forward calls the same
// model/ code the runtime calls; its VJP calls shade_sample_vjp. Rows run in parallel over fixed
// chunks (lsf::ad::parallel_chunks), so results are bit-identical for any thread count.
//
// Inputs (N rows; F = layout.count; S = field_samples; K >= the largest light count):
//   0 material    [N, 14]     the material values (model/forward.h MaterialValues, after the
//                             heads); tracked or constant, f32 or f64
//   1 field       [N, S * 12] field SH as the equation reads them (model/forward.h field_head:
//                             after the transfer, times E); same dtype as 0
//   2 features    [N, F]      feature rows (model/features.h); n, wo, albedo, roughness, ior are
//                             read by the layout; constant (no gradient); same dtype as 0
//   3 visibility  [N, K]      f32, per-light visibility of row r for its lighting's lights
//                             (columns >= that lighting's K are ignored); constant
// Output: rgb [N, 3], the dtype of input 0. Gradients flow to inputs 0 and 1 only.
//
// The lightings and the row -> lighting map are part of the op object (per call); they must
// outlive the step's backward, which apply() guarantees by handing the tape a shared_ptr.
#pragma once

#include "autodiff/custom_op.h"
#include "autodiff/tensor.h"
#include "model/features.h"
#include "model/forward.h"
#include "model/lighting.h"
#include "model/shading_model.h"

#include <cstdint>
#include <memory>
#include <vector>

namespace lsf::train {

struct ShadingOpConfig {
    FeatureLayout layout;
    ShadeTerms terms;
    bool effective_albedo = false;  // ModelTerms::effective_albedo (shade_geometry_from_row)
    int field_samples = 1;
    // Lightings of the batch (not owned: keep them alive for the step) and each row's index.
    std::vector<const PreparedLighting*> lightings;
    std::vector<int32_t> row_lighting;
    // Per row, the back-side irradiance B of the transmission term (model/transmission.h); empty:
    // 0 for every row.
    std::vector<Vec3f> row_back;
    // Per row, Delta of the diffusion term (model/diffusion.h); empty: 0 for every row.
    std::vector<Vec3f> row_diffusion;
    // Per row, the visibility toward the mirror direction (env_specular), or empty: 1.
    std::vector<float> row_mirror_visibility;
};

class ShadingOp final : public ad::CustomOp {
public:
    explicit ShadingOp(ShadingOpConfig config);
    const char* name() const override { return "lsf_shade"; }
    std::vector<ad::OutputSpec> output_specs(std::span<const ad::TensorView> in) const override;
    void forward(ad::ForwardContext& ctx) const override;
    void vjp(ad::BackwardContext& ctx) const override;
    const ShadingOpConfig& config() const { return config_; }

private:
    ShadingOpConfig config_;
};

// Records the op on the inputs' tape (or runs it eagerly) and returns rgb [N, 3].
ad::Tensor shade(ShadingOpConfig config, const ad::Tensor& material, const ad::Tensor& field,
                 const ad::Tensor& features, const ad::Tensor& visibility);

}  // namespace lsf::train
