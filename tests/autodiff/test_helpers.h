// Helpers shared by the autodiff tests (random tensors, gradcheck assertions).
#pragma once

#include "autodiff/gradcheck.h"
#include "autodiff/rng.h"
#include "autodiff/tensor.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lsf::ad::test {

// Uniform in [lo, hi), float64 unless told otherwise.
inline Tensor uniform(const Shape& shape, double lo, double hi, uint64_t seed,
                      DType dtype = DType::F64) {
    Rng rng(seed);
    std::vector<double> v(static_cast<size_t>(shape.numel()));
    for (double& x : v) x = rng.uniform(lo, hi);
    return Tensor::from_values(shape, v, dtype);
}

// Uniform in +-[lo, hi): magnitudes at least lo, so kinks at 0 stay out of reach of the
// finite-difference step.
inline Tensor signed_away_from_zero(const Shape& shape, double lo, double hi, uint64_t seed) {
    Rng rng(seed);
    std::vector<double> v(static_cast<size_t>(shape.numel()));
    for (double& x : v) x = (rng.uniform() < 0.5 ? -1.0 : 1.0) * rng.uniform(lo, hi);
    return Tensor::from_values(shape, v, DType::F64);
}

// The spec's gradient tolerance: relative 1e-6 in float64 (central differences with h = 1e-6
// leave ~1e-10 truncation and ~1e-9 rounding error on gradients of order 1), plus an absolute
// floor for gradients that are exactly zero analytically and ~1e-10 numerically.
inline constexpr double kGradRtol = 1e-6;
inline constexpr double kGradAtol = 1e-8;

inline GradcheckOptions grad_options() {
    GradcheckOptions o;
    o.rtol = kGradRtol;
    o.atol = kGradAtol;
    return o;
}

#define EXPECT_GRADCHECK(fn, ...)                                                     \
    do {                                                                              \
        const ::lsf::ad::GradcheckResult r_ =                                         \
            ::lsf::ad::gradcheck(fn, {__VA_ARGS__}, ::lsf::ad::test::grad_options()); \
        EXPECT_TRUE(r_.ok) << r_.message;                                             \
        EXPECT_GT(r_.checked, 0);                                                     \
    } while (0)

}  // namespace lsf::ad::test
