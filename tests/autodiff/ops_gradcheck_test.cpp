// Every op's VJP against central differences in float64 (autodiff/gradcheck.h), on random
// inputs away from kinks, including broadcasting and tensors used twice in one graph.
#include "autodiff/custom_op.h"
#include "autodiff/ops.h"
#include "autodiff/tape.h"
#include "test_helpers.h"

#include <gtest/gtest.h>

namespace lsf::ad {
namespace {

using test::signed_away_from_zero;
using test::uniform;
using Args = std::span<const Tensor>;

TEST(GradcheckBinary, SameShape) {
    const Tensor a = uniform({3, 4}, -2, 2, 1), b = uniform({3, 4}, 0.5, 2, 2);
    EXPECT_GRADCHECK([](Args x) { return add(x[0], x[1]); }, a, b);
    EXPECT_GRADCHECK([](Args x) { return sub(x[0], x[1]); }, a, b);
    EXPECT_GRADCHECK([](Args x) { return mul(x[0], x[1]); }, a, b);
    EXPECT_GRADCHECK([](Args x) { return div(x[0], x[1]); }, a, b);
}

TEST(GradcheckBinary, BroadcastRowVector) {
    const Tensor a = uniform({5, 4}, -2, 2, 3), b = uniform({4}, 0.5, 2, 4);
    EXPECT_GRADCHECK([](Args x) { return add(x[0], x[1]); }, a, b);
    EXPECT_GRADCHECK([](Args x) { return mul(x[0], x[1]); }, a, b);
    EXPECT_GRADCHECK([](Args x) { return div(x[0], x[1]); }, a, b);
    EXPECT_GRADCHECK([](Args x) { return sub(x[1], x[0]); }, a, b);
}

TEST(GradcheckBinary, BroadcastBothSides) {
    // [3, 1] with [1, 4] -> [3, 4]: each operand is stretched along a different dim.
    const Tensor a = uniform({3, 1}, -2, 2, 5), b = uniform({1, 4}, 0.5, 2, 6);
    EXPECT_GRADCHECK([](Args x) { return mul(x[0], x[1]); }, a, b);
    EXPECT_GRADCHECK([](Args x) { return div(x[0], x[1]); }, a, b);
}

TEST(GradcheckBinary, BroadcastRank3AndScalar) {
    const Tensor a = uniform({2, 3, 4}, -2, 2, 7), b = uniform({3, 1}, 0.5, 2, 8);
    const Tensor s = uniform({}, 0.5, 2, 9);
    EXPECT_GRADCHECK([](Args x) { return mul(x[0], x[1]); }, a, b);
    EXPECT_GRADCHECK([](Args x) { return sub(x[0], x[1]); }, a, s);
    EXPECT_GRADCHECK([](Args x) { return div(x[1], x[0]); }, uniform({2, 1, 4}, 0.5, 2, 10), s);
}

TEST(GradcheckBinary, PowMaximumMinimum) {
    const Tensor a = uniform({3, 4}, 0.5, 2, 11), b = uniform({4}, -1.5, 1.5, 12);
    EXPECT_GRADCHECK([](Args x) { return pow(x[0], x[1]); }, a, b);
    // maximum / minimum: operands at least 0.1 apart, away from the tie.
    const Tensor c = add(a, signed_away_from_zero({3, 4}, 0.1, 1.0, 13));
    EXPECT_GRADCHECK([](Args x) { return maximum(x[0], x[1]); }, a, c);
    EXPECT_GRADCHECK([](Args x) { return minimum(x[0], x[1]); }, a, c);
}

TEST(GradcheckScalar, ScalarForms) {
    const Tensor a = uniform({2, 5}, 0.5, 2, 14);
    EXPECT_GRADCHECK([](Args x) { return add(x[0], 1.5); }, a);
    EXPECT_GRADCHECK([](Args x) { return mul(x[0], -2.5); }, a);
    EXPECT_GRADCHECK([](Args x) { return rsub(x[0], 3.0); }, a);
    EXPECT_GRADCHECK([](Args x) { return rdiv(x[0], 3.0); }, a);
    EXPECT_GRADCHECK([](Args x) { return pow(x[0], 2.5); }, a);
    EXPECT_GRADCHECK([](Args x) { return pow(x[0], -1.5); }, a);
    EXPECT_GRADCHECK([](Args x) { return pow(x[0], 3.0); }, uniform({7}, -2, 2, 15));
}

TEST(GradcheckUnary, Smooth) {
    const Tensor a = uniform({3, 5}, -3, 3, 16);
    const Tensor pos = uniform({3, 5}, 0.2, 4, 17);
    EXPECT_GRADCHECK([](Args x) { return neg(x[0]); }, a);
    EXPECT_GRADCHECK([](Args x) { return exp(x[0]); }, a);
    EXPECT_GRADCHECK([](Args x) { return log(x[0]); }, pos);
    EXPECT_GRADCHECK([](Args x) { return sqrt(x[0]); }, pos);
    EXPECT_GRADCHECK([](Args x) { return sin(x[0]); }, a);
    EXPECT_GRADCHECK([](Args x) { return cos(x[0]); }, a);
    EXPECT_GRADCHECK([](Args x) { return square(x[0]); }, a);
    EXPECT_GRADCHECK([](Args x) { return softplus(x[0]); }, a);
    EXPECT_GRADCHECK([](Args x) { return sigmoid(x[0]); }, a);
    EXPECT_GRADCHECK([](Args x) { return tanh(x[0]); }, a);
}

TEST(GradcheckUnary, SoftplusAndSigmoidAtLargeMagnitudes) {
    // The stable forms must keep the right gradient where the naive ones overflow.
    const Tensor big = Tensor::from_values({4}, {-30.0, -12.0, 12.0, 30.0});
    EXPECT_GRADCHECK([](Args x) { return softplus(x[0]); }, big);
    EXPECT_GRADCHECK([](Args x) { return sigmoid(x[0]); }, big);
}

TEST(GradcheckUnary, Kinked) {
    const Tensor a = signed_away_from_zero({4, 5}, 0.1, 2, 18);
    EXPECT_GRADCHECK([](Args x) { return relu(x[0]); }, a);
    EXPECT_GRADCHECK([](Args x) { return leaky_relu(x[0], 0.1); }, a);
    EXPECT_GRADCHECK([](Args x) { return abs(x[0]); }, a);
    // clamp to [-0.5, 0.5]: values at least 0.05 from either bound, inside and outside.
    const Tensor away = Tensor::from_values({6}, {-1.2, -0.55, -0.3, 0.2, 0.45, 0.9});
    EXPECT_GRADCHECK([](Args x) { return clamp(x[0], -0.5, 0.5); }, away);
}

TEST(GradcheckShape, ReshapeExpandSumToShape) {
    const Tensor a = uniform({2, 6}, -1, 1, 20);
    EXPECT_GRADCHECK([](Args x) { return reshape(x[0], {3, 4}); }, a);
    EXPECT_GRADCHECK([](Args x) { return expand(x[0], {3, 2, 6}); }, a);
    EXPECT_GRADCHECK([](Args x) { return expand(x[0], {2, 6}); }, uniform({2, 1}, -1, 1, 21));
    EXPECT_GRADCHECK([](Args x) { return sum_to_shape(x[0], {6}); }, a);
    EXPECT_GRADCHECK([](Args x) { return sum_to_shape(x[0], {2, 1}); }, a);
    EXPECT_GRADCHECK(
        [](Args x) {
            return sum_to_shape(x[0], {1, 3, 1});
        },
        uniform({2, 3, 4}, -1, 1, 22));
}

TEST(GradcheckShape, ConcatSliceGather) {
    const Tensor a = uniform({3, 2}, -1, 1, 23), b = uniform({3, 4}, -1, 1, 24);
    EXPECT_GRADCHECK([](Args x) { return concat({x[0], x[1]}, 1); }, a, b);
    EXPECT_GRADCHECK([](Args x) { return concat({x[0], x[1], x[0]}, -1); }, a, b);  // a twice
    EXPECT_GRADCHECK([](Args x) { return concat({x[0], x[0]}, 0); }, b);
    EXPECT_GRADCHECK([](Args x) { return slice(x[0], 1, 1, 3); }, b);
    EXPECT_GRADCHECK([](Args x) { return slice(x[0], 0, 2, 3); }, b);
    const std::vector<int64_t> idx = {2, 0, 2, 1, 2};  // repeats: gradients must add up
    EXPECT_GRADCHECK([&](Args x) { return gather(x[0], 0, idx); }, b);
    const std::vector<int64_t> cols = {3, 3, 0};
    EXPECT_GRADCHECK([&](Args x) { return gather(x[0], 1, cols); }, b);
    EXPECT_GRADCHECK([&](Args x) { return gather(x[0], 1, cols); }, uniform({2, 4, 3}, -1, 1, 25));
}

TEST(GradcheckShape, CastRoundTrip) {
    // f64 -> f64 through f32 would lose precision in the forward; check the VJP on f64 -> f64
    // casts and that the f32 hop passes gradients at f32 accuracy.
    EXPECT_GRADCHECK([](Args x) { return cast(x[0], DType::F64); }, uniform({5}, -1, 1, 26));
    GradcheckOptions o;
    o.rtol = 1e-3;  // f32 forward: rounding 6e-8 |x| / h with h = 1e-3
    o.step = 1e-3;
    const auto r =
        gradcheck([](Args x) { return cast(mul(cast(x[0], DType::F32), 3.0), DType::F64); },
                  {uniform({5}, -1, 1, 27)}, o);
    EXPECT_TRUE(r.ok) << r.message;
}

TEST(GradcheckReduce, SumMeanAxes) {
    const Tensor a = uniform({2, 3, 4}, -1, 1, 28);
    EXPECT_GRADCHECK([](Args x) { return sum(x[0]); }, a);
    EXPECT_GRADCHECK([](Args x) { return mean(x[0]); }, a);
    EXPECT_GRADCHECK([](Args x) { return sum(x[0], {1}); }, a);
    EXPECT_GRADCHECK([](Args x) { return sum(x[0], {0, 2}, true); }, a);
    EXPECT_GRADCHECK([](Args x) { return mean(x[0], {-1}); }, a);
    EXPECT_GRADCHECK([](Args x) { return mean(x[0], {0, 1}); }, a);
}

TEST(GradcheckLinalg, Matmul) {
    const Tensor a = uniform({5, 3}, -1, 1, 29), b = uniform({3, 4}, -1, 1, 30);
    EXPECT_GRADCHECK([](Args x) { return matmul(x[0], x[1]); }, a, b);
    // Square matrix used on both sides: a a.
    EXPECT_GRADCHECK([](Args x) { return matmul(x[0], x[0]); }, uniform({4, 4}, -1, 1, 31));
}

// 600 rows x 32 x 32 multiply-adds: past the 2^18 per GEMM chunk, so three row chunks run and
// the chunked weight-gradient reduction is exercised. Elements are subsampled (seeded) to keep
// the test fast.
GradcheckOptions many_chunk_options() {
    GradcheckOptions o = test::grad_options();
    o.max_elements = 96;
    // s = sum(u * y) adds 19200 outputs of order 1, so s carries ~1e-13 of rounding and the
    // central difference ~1e-13 / 2e-6 = 5e-8 absolute noise; gradients that cancel to ~1e-2
    // need this floor (rtol stays 1e-6).
    o.atol = 5e-7;
    return o;
}

TEST(GradcheckLinalg, MatmulManyChunks) {
    const Tensor a = uniform({600, 32}, -1, 1, 32), b = uniform({32, 32}, -1, 1, 33);
    const auto r =
        gradcheck([](Args x) { return matmul(x[0], x[1]); }, {a, b}, many_chunk_options());
    EXPECT_TRUE(r.ok) << r.message;
}

TEST(GradcheckLinalg, LinearEveryActivation) {
    const Tensor x = uniform({6, 4}, -1, 1, 34), W = uniform({3, 4}, -1, 1, 35);
    const Tensor b = uniform({3}, -0.5, 0.5, 36);
    for (Activation act :
         {Activation::None, Activation::Sigmoid, Activation::Tanh, Activation::Softplus}) {
        SCOPED_TRACE(activation_name(act));
        EXPECT_GRADCHECK([act](Args a) { return linear(a[0], a[1], a[2], act); }, x, W, b);
    }
    EXPECT_GRADCHECK([](Args a) { return linear(a[0], a[1], Tensor()); }, x, W);
}

TEST(GradcheckLinalg, LinearRectifiersAwayFromKink) {
    // Pre-activations pushed away from 0: W = 0 and the bias alone decides the sign, then a
    // small W perturbs. Here: x W^T in [-0.4, 0.4] and |b| in [0.5, 1].
    const Tensor x = uniform({6, 4}, -0.1, 0.1, 37), W = uniform({3, 4}, -1, 1, 38);
    const Tensor b = signed_away_from_zero({3}, 0.5, 1.0, 39);
    for (Activation act : {Activation::ReLU, Activation::LeakyReLU}) {
        SCOPED_TRACE(activation_name(act));
        EXPECT_GRADCHECK([act](Args a) { return linear(a[0], a[1], a[2], act, 0.2); }, x, W, b);
    }
}

TEST(GradcheckLinalg, LinearManyChunks) {
    const Tensor x = uniform({600, 32}, -1, 1, 40), W = uniform({32, 32}, -0.2, 0.2, 41);
    const Tensor b = uniform({32}, -0.5, 0.5, 42);
    const auto r = gradcheck([](Args a) { return linear(a[0], a[1], a[2], Activation::Tanh); },
                             {x, W, b}, many_chunk_options());
    EXPECT_TRUE(r.ok) << r.message;
}

TEST(GradcheckEncoding, FourierFeatures) {
    const Tensor x = uniform({3, 2}, -1, 1, 43);
    EXPECT_GRADCHECK([](Args a) { return fourier_features(a[0], 4); }, x);
    EXPECT_GRADCHECK([](Args a) { return fourier_features(a[0], 3, true); }, x);
}

TEST(GradcheckEncoding, SphericalHarmonics) {
    const Tensor d = uniform({5, 3}, -1, 1, 44);
    for (int degree = 0; degree <= 2; ++degree) {
        SCOPED_TRACE(degree);
        EXPECT_GRADCHECK([degree](Args a) { return sh_basis(a[0], degree); }, d);
    }
}

TEST(GradcheckLoss, AllLosses) {
    const Tensor p = uniform({4, 3}, 0.1, 2, 45);
    // Residuals at least 0.1 from 0 (L1 kink) and from +-delta (Huber switch).
    const Tensor t = add(p, signed_away_from_zero({4, 3}, 0.1, 0.4, 46));
    const Tensor t_far = add(p, signed_away_from_zero({4, 3}, 0.6, 1.5, 47));
    EXPECT_GRADCHECK([](Args a) { return l1_loss(a[0], a[1]); }, p, t);
    EXPECT_GRADCHECK([](Args a) { return l2_loss(a[0], a[1]); }, p, t);
    EXPECT_GRADCHECK([](Args a) { return huber_loss(a[0], a[1], 0.5); }, p, t);      // quadratic
    EXPECT_GRADCHECK([](Args a) { return huber_loss(a[0], a[1], 0.5); }, p, t_far);  // linear
}

TEST(GradcheckLoss, RelativeL2) {
    // The denominator holds p constant (Noise2Noise), so the loss is checked as the function
    // mean (p - t)^2 / (p0^2 + eps) with p0 the point of evaluation: w.r.t. the target exactly,
    // and w.r.t. the prediction against that function built from primitives.
    const Tensor p = uniform({4, 3}, 0.1, 2, 48), t = uniform({4, 3}, 0.1, 2, 49);
    GradcheckOptions o = test::grad_options();
    o.check_input = {false, true};
    const auto rt = gradcheck([](Args a) { return relative_l2_loss(a[0], a[1], 0.01); }, {p, t}, o);
    EXPECT_TRUE(rt.ok) << rt.message;

    // The same function from primitives, the denominator a constant: its gradient by finite
    // differences, then the fused op's gradient must equal it.
    const Tensor denom = add(mul(p, p), 0.01);
    auto composite = [&](Args a) {
        const Tensor d = sub(a[0], a[1]);
        return mean(div(mul(d, d), denom));
    };
    const auto rp = gradcheck(composite, {p, t}, test::grad_options());
    EXPECT_TRUE(rp.ok) << rp.message;
    // And the fused op's own gradient w.r.t. p equals that reference's.
    Tape tape;
    ParameterSet ps;
    Parameter& pp = ps.add("p", p);
    tape.backward(relative_l2_loss(tape.param(pp), t, 0.01));
    const std::vector<double> g = pp.grad.to_vector();
    for (size_t i = 0; i < g.size(); ++i) {
        const double pi = p.at(static_cast<int64_t>(i)), ti = t.at(static_cast<int64_t>(i));
        const double want = 2 * (pi - ti) / (pi * pi + 0.01) / 12.0;
        EXPECT_NEAR(g[i], want, 1e-14 * std::abs(want)) << i;  // a few ulps: same formula
    }
}

TEST(GradcheckGraph, TensorUsedTwice) {
    // x feeds several ops, and one op twice: gradients must accumulate.
    const Tensor x = uniform({3, 4}, 0.3, 1.5, 50), w = uniform({4}, -1, 1, 51);
    EXPECT_GRADCHECK([](Args a) { return mul(a[0], a[0]); }, x);
    EXPECT_GRADCHECK([](Args a) { return add(a[0], a[0]); }, x);
    EXPECT_GRADCHECK(
        [](Args a) {
            const Tensor s = sin(a[0]);
            return add(mul(s, a[0]), mul(exp(s), a[1]));  // s used twice, x used twice
        },
        x, w);
    EXPECT_GRADCHECK(
        [](Args a) {
            const Tensor h = tanh(linear(a[0], reshape(a[1], {1, 4}), Tensor()));
            return sum(mul(h, h), {0});
        },
        x, w);
}

TEST(GradcheckGraph, FreshGradientBuffers) {
    // matmul, linear and the losses write (=) a gradient they reach first instead of zeroing it
    // and adding. Intermediates in every input slot, reached first by such an op and later by
    // others that accumulate.
    const Tensor a = uniform({4, 3}, -1, 1, 57), b = uniform({3, 2}, -1, 1, 58);
    const Tensor c = uniform({2}, -1, 1, 59);
    EXPECT_GRADCHECK(
        [](Args x) {
            const Tensor h = tanh(x[0]);
            const Tensor w = exp(x[1]);
            const Tensor s = sum(mul(h, h));  // an earlier consumer of h: accumulates after
            return add(matmul(h, w), s);
        },
        a, b);
    EXPECT_GRADCHECK(
        [](Args x) {
            const Tensor h = sin(x[0]);
            const Tensor W = mul(reshape(x[1], {2, 3}), 2.0);
            const Tensor bias = add(x[2], 1.0);
            const Tensor sW = sum(W);  // recorded before linear, so reached after it
            const Tensor y = linear(h, W, bias, Activation::Tanh);
            return add(l2_loss(y, mul(y, 0.5)), sW);
        },
        a, b, c);
}

TEST(GradcheckGraph, SmallMlpEndToEnd) {
    // Two fused layers + loss: the composition a trainer runs.
    const Tensor x = uniform({8, 3}, -1, 1, 52), W1 = uniform({5, 3}, -1, 1, 53);
    const Tensor b1 = uniform({5}, -0.1, 0.1, 54), W2 = uniform({2, 5}, -1, 1, 55);
    const Tensor t = uniform({8, 2}, -1, 1, 56);
    EXPECT_GRADCHECK(
        [&](Args a) {
            const Tensor h = linear(a[0], a[1], a[2], Activation::Softplus);
            return l2_loss(linear(h, a[3], Tensor(), Activation::Tanh), t);
        },
        x, W1, b1, W2);
}

}  // namespace
}  // namespace lsf::ad
