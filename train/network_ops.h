// The network side of the model on the tape: model/forward.h's heads, field head and token
// pooling as fused autodiff ops (autodiff/custom_op.h). Each forward calls the model/forward.h
// template in the tensors' dtype; each VJP calls the same template in ceres::Jet (forward-mode
// derivatives of the row's few numbers) or, for the linear pooling, its transpose. So the
// trainer and the runtime evaluate one definition, and a new head is one edit in model/.
#pragma once

#include "autodiff/tape.h"
#include "autodiff/tensor.h"
#include "model/lighting.h"
#include "model/model_config.h"

#include <cstdint>
#include <memory>
#include <vector>

namespace lsf::train {

// The material values [N, kMaterialValues] (model/forward.h material_heads) of the material
// net's raw outputs [N, material_outputs()]; with no material outputs `raw` is undefined and
// the result is the physical defaults, a constant [rows, kMaterialValues] of `dtype`.
ad::Tensor material_values(const ModelConfig& config, const ad::Tensor& raw, int64_t rows,
                           ad::DType dtype, ad::Tape& tape);

// The field SH [N, kFieldShCount] times E (model/forward.h field_head) of one field sample's raw
// outputs [N, field_outputs()], row r lit by lightings[row_lighting[r]] (kept alive by the tape).
ad::Tensor field_sh(const ModelTerms& terms, const ad::Tensor& raw,
                    std::vector<std::shared_ptr<const PreparedLighting>> lightings,
                    std::vector<int32_t> row_lighting);

// The lighting code [1, D] = sum_t weights[t] emb[t] (model/forward.h pool_tokens) of token
// embeddings emb [T, D].
ad::Tensor pool_tokens(const ad::Tensor& emb, std::vector<float> weights);

}  // namespace lsf::train
