// Custom fused ops: N inputs, several outputs, hand-written VJPs checked by gradcheck, the
// missing-rule error, and lifetime through shared_ptr.
#include "autodiff/custom_op.h"
#include "autodiff/ops.h"
#include "test_helpers.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lsf::ad {
namespace {

using test::uniform;
using Args = std::span<const Tensor>;

// A shading-like op over N inputs x_k of shape [B] with two outputs:
//   out0[b] = sum_{k < N-1} x_k[b]^2 x_{k+1}[b]        out1[b] = sum_k sin(x_k[b])
// and a hand-written VJP, the way train/ writes its shading op.
class ChainOp : public CustomOp {
public:
    const char* name() const override { return "chain_op"; }
    std::vector<OutputSpec> output_specs(std::span<const TensorView> in) const override {
        if (in.size() < 2) detail::fail("chain_op: needs at least 2 inputs, got ", in.size());
        for (const TensorView& v : in)
            if (v.shape != in[0].shape || v.dtype != DType::F64 || v.shape.rank() != 1)
                detail::fail("chain_op: every input must be f64 [B] like input 0 ",
                             in[0].shape.str());
        return {{in[0].shape, DType::F64}, {in[0].shape, DType::F64}};
    }
    void forward(ForwardContext& ctx) const override {
        const int64_t B = ctx.output(0).numel();
        double* o0 = ctx.output(0).as<double>();
        double* o1 = ctx.output(1).as<double>();
        // cos(x_k) saved for backward, to exercise save().
        std::span<double> saved = ctx.save<double>(B * ctx.num_inputs());
        for (int64_t b = 0; b < B; ++b) {
            o0[b] = 0;
            o1[b] = 0;
            for (int k = 0; k < ctx.num_inputs(); ++k) {
                const double xk = ctx.input(k).as<double>()[b];
                if (k + 1 < ctx.num_inputs()) o0[b] += xk * xk * ctx.input(k + 1).as<double>()[b];
                o1[b] += std::sin(xk);
                saved[static_cast<size_t>(b * ctx.num_inputs() + k)] = std::cos(xk);
            }
        }
    }
    void vjp(BackwardContext& ctx) const override {
        const int n = ctx.num_inputs();
        const int64_t B = ctx.input(0).numel();
        const double* g0 = ctx.output_grad(0).as<double>();
        const double* g1 = ctx.output_grad(1).as<double>();
        std::span<const double> cosx = ctx.saved<double>();
        for (int k = 0; k < n; ++k) {
            if (!ctx.needs_input_grad(k)) continue;
            double* gk = ctx.input_grad(k).as<double>();
            const double* xk = ctx.input(k).as<double>();
            for (int64_t b = 0; b < B; ++b) {
                double d = g1[b] * cosx[static_cast<size_t>(b * n + k)];
                if (k + 1 < n) d += g0[b] * 2 * xk[b] * ctx.input(k + 1).as<double>()[b];
                if (k > 0) {
                    const double xp = ctx.input(k - 1).as<double>()[b];
                    d += g0[b] * xp * xp;
                }
                gk[b] += d;
            }
        }
    }
};

class NoVjpOp : public CustomOp {
public:
    const char* name() const override { return "frozen_lookup"; }
    std::vector<OutputSpec> output_specs(std::span<const TensorView> in) const override {
        return {{in[0].shape, in[0].dtype}};
    }
    void forward(ForwardContext& ctx) const override {
        const double* x = ctx.input(0).as<double>();
        double* y = ctx.output(0).as<double>();
        for (int64_t i = 0; i < ctx.output(0).numel(); ++i) y[i] = std::floor(x[i]);
    }
    bool has_vjp() const override { return false; }
};

const ChainOp kChain;

// The same op with a VJP that is wrong by 1% on one input: gradcheck must notice.
class WrongVjpOp : public ChainOp {
public:
    void vjp(BackwardContext& ctx) const override {
        ChainOp::vjp(ctx);
        if (ctx.needs_input_grad(1)) {
            double* g = ctx.input_grad(1).as<double>();
            for (int64_t b = 0; b < ctx.input(1).numel(); ++b) g[b] *= 1.01;
        }
    }
};

TEST(Gradcheck, DetectsAWrongVjp) {
    static const WrongVjpOp op;
    const std::vector<Tensor> inputs = {uniform({4}, 0.5, 1.5, 11), uniform({4}, 0.5, 1.5, 12)};
    const auto r =
        gradcheck([](Args a) { return apply_op(op, a)[0]; }, inputs, test::grad_options());
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.worst_input, 1);
    EXPECT_NEAR(r.max_rel_error, 0.01 / 1.01, 1e-6);
    EXPECT_NE(r.message.find("input 1"), std::string::npos) << r.message;
}

// Forgets the last output element: gradcheck's NaN-poisoned arena must expose it.
class PartialWriteOp : public CustomOp {
public:
    const char* name() const override { return "partial_write"; }
    std::vector<OutputSpec> output_specs(std::span<const TensorView> in) const override {
        return {{in[0].shape, in[0].dtype}};
    }
    void forward(ForwardContext& ctx) const override {
        const double* x = ctx.input(0).as<double>();
        double* y = ctx.output(0).as<double>();
        for (int64_t i = 0; i + 1 < ctx.output(0).numel(); ++i) y[i] = 2 * x[i];
    }
    void vjp(BackwardContext& ctx) const override {
        const double* g = ctx.output_grad(0).as<double>();
        double* gx = ctx.input_grad(0).as<double>();
        for (int64_t i = 0; i < ctx.input(0).numel(); ++i) gx[i] += 2 * g[i];
    }
};

TEST(Gradcheck, FailsOnAnUnwrittenOutput) {
    static const PartialWriteOp op;
    const auto r = gradcheck([](Args a) { return apply_op1(op, a); }, {uniform({4}, -1, 1, 13)},
                             test::grad_options());
    EXPECT_FALSE(r.ok);
}

TEST(CustomOp, ManyInputsTwoOutputsGradcheck) {
    // 12 inputs of [6]; both outputs feed the result, so both output gradients are non-zero.
    std::vector<Tensor> inputs;
    for (int k = 0; k < 12; ++k) inputs.push_back(uniform({6}, -1.5, 1.5, 100 + k));
    const auto r = gradcheck(
        [](Args a) {
            const std::vector<Tensor> out = apply_op(kChain, a);
            return add(mul(out[0], 0.7), mul(out[1], out[1]));
        },
        inputs, test::grad_options());
    EXPECT_TRUE(r.ok) << r.message;
    EXPECT_EQ(r.checked, 72);
}

TEST(CustomOp, UnusedOutputGetsZeroGradient) {
    std::vector<Tensor> inputs = {uniform({4}, -1, 1, 1), uniform({4}, -1, 1, 2)};
    const auto r =
        gradcheck([](Args a) { return apply_op(kChain, a)[1]; }, inputs, test::grad_options());
    EXPECT_TRUE(r.ok) << r.message;
}

TEST(CustomOp, SameTensorTwiceAsInput) {
    // x passed as input 0 and 1: the VJP's += must add both contributions.
    const auto r = gradcheck(
        [](Args a) {
            const Tensor ins[2] = {a[0], a[0]};
            return apply_op(kChain, ins)[0];
        },
        {uniform({5}, -1, 1, 3)}, test::grad_options());
    EXPECT_TRUE(r.ok) << r.message;
}

TEST(CustomOp, ComposesWithBuiltInOps) {
    const auto r = gradcheck(
        [](Args a) {
            const Tensor h = tanh(a[0]);
            const Tensor ins[3] = {h, a[1], exp(h)};
            return sum(apply_op(kChain, ins)[0]);
        },
        {uniform({5}, -1, 1, 4), uniform({5}, -1, 1, 5)}, test::grad_options());
    EXPECT_TRUE(r.ok) << r.message;
}

TEST(CustomOp, MissingVjpNamesTheOp) {
    static const NoVjpOp op;
    ParameterSet ps;
    Parameter& w = ps.add("w", uniform({3}, 0, 5, 6));
    Tape tape;
    const Tensor y = apply_op1(op, {tape.param(w)});
    EXPECT_EQ(y.at(0), std::floor(w.value.at(0)));
    try {
        tape.backward(sum(y));
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("frozen_lookup"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("no VJP"), std::string::npos) << e.what();
    }
    // Forward-only use is fine.
    tape.reset();
    NoGrad ng(tape);
    EXPECT_NO_THROW(apply_op1(op, {tape.param(w)}));
}

TEST(CustomOp, BadInputsAreRejectedByTheOp) {
    const Tensor a = uniform({3}, -1, 1, 7), b = uniform({4}, -1, 1, 8);
    const Tensor ins[2] = {a, b};
    try {
        apply_op(kChain, ins);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("chain_op"), std::string::npos) << e.what();
    }
}

TEST(CustomOp, SharedPtrKeepsTheOpAlive) {
    ParameterSet ps;
    Parameter& w = ps.add("w", uniform({4}, -1, 1, 9));
    Parameter& v = ps.add("v", uniform({4}, -1, 1, 10));
    Tape tape;
    Tensor loss;
    {
        auto op = std::make_shared<ChainOp>();
        const Tensor ins[2] = {tape.param(w), tape.param(v)};
        loss = sum(apply_op(std::shared_ptr<const CustomOp>(op), ins)[1]);
    }  // the op's last outside owner is gone
    tape.backward(loss);
    for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(w.grad.at(i), std::cos(w.value.at(i)));
}

}  // namespace
}  // namespace lsf::ad
