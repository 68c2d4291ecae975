// Optimizers against hand-computed references, the non-finite guard, clipping, schedules.
#include "autodiff/optimizer.h"
#include "autodiff/optimizers/adam.h"
#include "autodiff/optimizers/sgd.h"
#include "autodiff/schedule.h"
#include "test_helpers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace lsf::ad {
namespace {

using test::uniform;

// f64 parameters and the same formula: only rounding separates the two (~1e-16 relative per
// step); the spec asks for 1e-7, this is tighter.
constexpr double kRefTol = 1e-13;

// Three steps with fixed gradients, each step's gradient given by the test.
const double kGrads[3][3] = {{0.5, -2.0, 1e-3}, {-0.25, 1.0, 0.0}, {1.5, 3.0, -1e-3}};

TEST(Adam, MatchesHandComputedReferenceOverThreeSteps) {
    ParameterSet ps;
    Parameter& p = ps.add("p", Tensor::from_values({3}, {1.0, -1.0, 0.5}));
    OptimizerConfig c;
    c.lr = 0.1;
    c.beta1 = 0.9;
    c.beta2 = 0.999;
    c.eps = 1e-8;
    Adam adam(ps, c);
    double w[3] = {1.0, -1.0, 0.5}, m[3] = {}, v[3] = {};
    for (int t = 1; t <= 3; ++t) {
        for (int i = 0; i < 3; ++i) p.grad.data<double>()[i] = kGrads[t - 1][i];
        const StepResult r = adam.step();
        ASSERT_TRUE(r.applied);
        for (int i = 0; i < 3; ++i) {
            const double g = kGrads[t - 1][i];
            m[i] = 0.9 * m[i] + 0.1 * g;
            v[i] = 0.999 * v[i] + 0.001 * g * g;
            const double mh = m[i] / (1 - std::pow(0.9, t)), vh = v[i] / (1 - std::pow(0.999, t));
            w[i] -= 0.1 * mh / (std::sqrt(vh) + 1e-8);
            EXPECT_NEAR(p.value.at(i), w[i], kRefTol) << "step " << t << " element " << i;
        }
    }
    // Known value: the first step moves by lr g / (|g| + eps): p0 = 1 - 0.1 * 0.5 / (0.5 + 1e-8).
    ParameterSet one;
    Parameter& q = one.add("q", Tensor::from_values({1}, {1.0}));
    Adam first(one, c);
    q.grad.data<double>()[0] = 0.5;
    first.step();
    EXPECT_NEAR(q.value.at(0), 1.0 - 0.1 * 0.5 / (0.5 + 1e-8), kRefTol);
}

TEST(Adam, Float32MatchesReferenceToFloatPrecision) {
    ParameterSet ps;
    Parameter& p = ps.add("p", Tensor::from_values({3}, {1.0, -1.0, 0.5}, DType::F32));
    OptimizerConfig c;
    c.lr = 0.01;
    Adam adam(ps, c);
    double w[3] = {1.0, -1.0, 0.5}, m[3] = {}, v[3] = {};
    for (int t = 1; t <= 3; ++t) {
        for (int i = 0; i < 3; ++i) p.grad.data<float>()[i] = static_cast<float>(kGrads[t - 1][i]);
        adam.step();
        for (int i = 0; i < 3; ++i) {
            const double g = static_cast<float>(kGrads[t - 1][i]);
            m[i] = 0.9 * m[i] + 0.1 * g;
            v[i] = 0.999 * v[i] + 0.001 * g * g;
            w[i] -= 0.01 * (m[i] / (1 - std::pow(0.9, t))) /
                    (std::sqrt(v[i] / (1 - std::pow(0.999, t))) + 1e-8);
            // float arithmetic: a few ulps of values near 1 per step.
            EXPECT_NEAR(p.value.at(i), w[i], 1e-6) << "step " << t;
        }
    }
}

TEST(AdamW, DecaysWeightsDecoupledFromTheGradient) {
    ParameterSet ps;
    Parameter& p = ps.add("p", Tensor::from_values({2}, {2.0, -3.0}));
    OptimizerConfig c;
    c.lr = 0.05;
    c.weight_decay = 0.1;
    AdamW opt(ps, c);
    EXPECT_STREQ(opt.type(), "adamw");
    double w[2] = {2.0, -3.0}, m[2] = {}, v[2] = {};
    for (int t = 1; t <= 3; ++t) {
        for (int i = 0; i < 2; ++i) p.grad.data<double>()[i] = kGrads[t - 1][i];
        opt.step();
        for (int i = 0; i < 2; ++i) {
            const double g = kGrads[t - 1][i];
            w[i] *= 1 - 0.05 * 0.1;
            m[i] = 0.9 * m[i] + 0.1 * g;
            v[i] = 0.999 * v[i] + 0.001 * g * g;
            w[i] -= 0.05 * (m[i] / (1 - std::pow(0.9, t))) /
                    (std::sqrt(v[i] / (1 - std::pow(0.999, t))) + 1e-8);
            EXPECT_NEAR(p.value.at(i), w[i], kRefTol);
        }
    }
}

TEST(SGD, MomentumAndNesterovMatchReference) {
    for (bool nesterov : {false, true}) {
        SCOPED_TRACE(nesterov);
        ParameterSet ps;
        Parameter& p = ps.add("p", Tensor::from_values({3}, {1.0, -1.0, 0.5}));
        OptimizerConfig c;
        c.type = "sgd";
        c.lr = 0.1;
        c.momentum = 0.9;
        c.nesterov = nesterov;
        c.weight_decay = 0.01;
        auto opt = make_optimizer(ps, c);
        double w[3] = {1.0, -1.0, 0.5}, vel[3] = {};
        for (int t = 0; t < 3; ++t) {
            for (int i = 0; i < 3; ++i) p.grad.data<double>()[i] = kGrads[t][i];
            opt->step();
            for (int i = 0; i < 3; ++i) {
                const double g = kGrads[t][i] + 0.01 * w[i];
                vel[i] = 0.9 * vel[i] + g;
                w[i] -= 0.1 * (nesterov ? g + 0.9 * vel[i] : vel[i]);
                EXPECT_NEAR(p.value.at(i), w[i], kRefTol);
            }
        }
    }
}

// Bytes of every parameter and every state tensor, to compare bit-for-bit.
std::vector<uint8_t> snapshot(const ParameterSet& ps, const Optimizer& opt) {
    std::vector<uint8_t> out;
    auto put = [&](const Tensor& t) {
        const auto* p = static_cast<const uint8_t*>(t.raw_data());
        out.insert(out.end(), p, p + t.nbytes());
    };
    for (const Parameter& p : ps) put(p.value);
    for (const auto& [name, t] : opt.state().tensors) put(t);
    return out;
}

TEST(NonFiniteGuard, NaNGradientLeavesEveryParameterUntouched) {
    for (const char* type : {"sgd", "adam", "adamw"}) {
        SCOPED_TRACE(type);
        ParameterSet ps;
        Parameter& a = ps.add("a", uniform({4, 3}, -1, 1, 1, DType::F32));
        Parameter& b = ps.add("b", uniform({3}, -1, 1, 2, DType::F32));
        OptimizerConfig c;
        c.type = type;
        c.lr = 0.1;
        c.weight_decay = 0.01;
        auto opt = make_optimizer(ps, c);
        // One good step first, so the moments are non-zero and must also stay put.
        a.grad.fill(0.3);
        b.grad.fill(-0.2);
        ASSERT_TRUE(opt->step().applied);
        const auto before = snapshot(ps, *opt);
        const int64_t steps_before = opt->step_count();

        b.grad.data<float>()[1] = std::numeric_limits<float>::quiet_NaN();  // one bad element
        const StepResult r = opt->step();
        EXPECT_FALSE(r.applied);
        EXPECT_TRUE(std::isnan(r.grad_norm));
        EXPECT_EQ(snapshot(ps, *opt), before) << "a skipped step changed parameters or state";
        EXPECT_EQ(opt->skipped_steps(), 1);
        EXPECT_EQ(opt->step_count(), steps_before);

        a.grad.data<float>()[0] = std::numeric_limits<float>::infinity();
        b.grad.fill(-0.2);
        EXPECT_FALSE(opt->step().applied);
        EXPECT_EQ(snapshot(ps, *opt), before);
        EXPECT_EQ(opt->skipped_steps(), 2);

        a.grad.fill(0.3);  // finite again: the step goes through
        EXPECT_TRUE(opt->step().applied);
        EXPECT_NE(snapshot(ps, *opt), before);
    }
}

TEST(Clipping, GlobalNormScalesTheUpdate) {
    // SGD without momentum: the update is exactly -lr * scale * g.
    ParameterSet ps;
    Parameter& a = ps.add("a", Tensor::from_values({2}, {0.0, 0.0}));
    Parameter& b = ps.add("b", Tensor::from_values({1}, {0.0}));
    OptimizerConfig c;
    c.type = "sgd";
    c.lr = 1.0;
    c.momentum = 0.0;
    c.clip_norm = 1.0;
    auto opt = make_optimizer(ps, c);
    a.grad.data<double>()[0] = 3.0;  // ||g|| = sqrt(9 + 16 + 0) = 5
    a.grad.data<double>()[1] = 4.0;
    const StepResult r = opt->step();
    EXPECT_DOUBLE_EQ(r.grad_norm, 5.0);
    EXPECT_DOUBLE_EQ(r.clip_scale, 0.2);
    EXPECT_DOUBLE_EQ(a.value.at(0), -0.6);
    EXPECT_DOUBLE_EQ(a.value.at(1), -0.8);
    EXPECT_DOUBLE_EQ(b.value.at(0), 0.0);
    EXPECT_DOUBLE_EQ(a.grad.at(0), 3.0) << "step() must not modify the stored gradients";
    // Below the threshold nothing is scaled.
    a.grad.fill(0.1);
    EXPECT_DOUBLE_EQ(opt->step().clip_scale, 1.0);
    // The free function clips in place.
    a.grad.data<double>()[0] = 6.0;
    a.grad.data<double>()[1] = 8.0;
    EXPECT_DOUBLE_EQ(clip_grad_norm(ps, 2.0), 10.0);
    EXPECT_NEAR(global_grad_norm(ps), 2.0, 1e-15);
}

TEST(Optimizer, RejectsBadConfig) {
    ParameterSet ps;
    ps.add("a", Shape{2}, DType::F64);
    OptimizerConfig c;
    c.type = "rmsprop";
    EXPECT_THROW(make_optimizer(ps, c), Error);
    c.type = "adam";
    c.beta2 = 1.0;
    EXPECT_THROW(make_optimizer(ps, c), Error);
    c.beta2 = 0.999;
    c.lr = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(make_optimizer(ps, c), Error);
}

TEST(Schedule, KnownValues) {
    ScheduleConfig c;
    c.lr = 1.0;
    EXPECT_DOUBLE_EQ(make_schedule(c)->lr(12345), 1.0);
    c.type = "cosine";
    c.min_lr = 0.1;
    c.total_steps = 100;
    auto cos = make_schedule(c);
    EXPECT_DOUBLE_EQ(cos->lr(0), 1.0);
    EXPECT_NEAR(cos->lr(50), 0.55, 1e-15);  // halfway: the mean of lr and min_lr
    EXPECT_DOUBLE_EQ(cos->lr(100), 0.1);
    EXPECT_DOUBLE_EQ(cos->lr(1000), 0.1);
    c.type = "step";
    c.step_size = 10;
    c.gamma = 0.5;
    auto st = make_schedule(c);
    EXPECT_DOUBLE_EQ(st->lr(9), 1.0);
    EXPECT_DOUBLE_EQ(st->lr(10), 0.5);
    EXPECT_DOUBLE_EQ(st->lr(25), 0.25);
    c.warmup_steps = 4;
    auto wu = make_schedule(c);
    EXPECT_DOUBLE_EQ(wu->lr(0), 0.25);
    EXPECT_DOUBLE_EQ(wu->lr(3), 1.0);
    EXPECT_DOUBLE_EQ(wu->lr(4 + 10), 0.5);  // the inner schedule starts after the warmup
    EXPECT_EQ(wu->config().warmup_steps, 4);
    EXPECT_EQ(wu->config().type, "step");
    c.type = "linear";
    EXPECT_THROW(make_schedule(c), Error);
}

}  // namespace
}  // namespace lsf::ad
