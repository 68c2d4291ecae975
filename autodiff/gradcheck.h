// gradcheck: the tape's gradients against central finite differences.
//
// For a function f(inputs) -> y (any shape), a fixed random cotangent u (seeded) reduces the
// output to s = sum(u * y). The analytic gradient ds/dx comes from one backward pass
// (Tape::backward(y, u)); the numeric one from
//     (s(x + h e_j) - s(x - h e_j)) / (2 h),   h = step * max(1, |x_j|)
// for each checked element j (all of them, or a seeded random subset of max_elements per input).
// An element passes when |analytic - numeric| <= atol + rtol * max(|analytic|, |numeric|).
//
// Use float64 inputs: in double, truncation (~h^2 f''') and rounding (~1e-16 |s| / h) errors are
// both far below 1e-6 relative at the default step. f must be deterministic and must build its
// graph from the tensors it is given (they are tape tensors of a fresh step each call). Inputs are
// not modified. The checker's tape fills every fresh buffer with NaN, so an op that leaves part
// of an output unwritten, or adds into a gradient it was told to overwrite, fails loudly.
// Reusable for custom ops (train/ checks its shading op with it).
#pragma once

#include "autodiff/tensor.h"

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace lsf::ad {

struct GradcheckOptions {
    double step = 1e-6;
    double rtol = 1e-6;
    double atol = 1e-9;
    int64_t max_elements = 512;  // per input; more are subsampled
    uint64_t seed = 0x6a09e667f3bcc908ull;
    std::vector<bool> check_input;  // empty: every input; else one flag per input
};

struct GradcheckResult {
    bool ok = true;
    int64_t checked = 0;         // elements compared
    double max_rel_error = 0.0;  // |a - n| / max(|a|, |n|) over elements failing or not
    // The worst element (largest |a - n| / (atol + rtol max(|a|, |n|))):
    int worst_input = -1;
    int64_t worst_index = -1;
    double worst_analytic = 0.0, worst_numeric = 0.0;
    std::string message;  // "input 1 [7]: analytic 0.123 vs numeric 0.1231 ..." when !ok
};

using GradcheckFn = std::function<Tensor(std::span<const Tensor> inputs)>;

GradcheckResult gradcheck(const GradcheckFn& f, std::span<const Tensor> inputs,
                          const GradcheckOptions& options = {});
GradcheckResult gradcheck(const GradcheckFn& f, std::initializer_list<Tensor> inputs,
                          const GradcheckOptions& options = {});

}  // namespace lsf::ad
