// Modules: an MLP fits a smooth 2D function, seeded initialisation, names and layout.
#include "autodiff/nn.h"
#include "autodiff/optimizers/adam.h"
#include "autodiff/schedule.h"
#include "test_helpers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace lsf::ad {
namespace {

TEST(MLP, FitsSin3xCos2yToMseBelow1e4WithAdam) {
    // 16 x 16 grid on [-1, 1]^2; 2 hidden layers of 32, tanh; full-batch Adam (beta2 = 0.99,
    // which adapts faster on a fixed batch) with a cosine schedule 1e-2 -> 1e-5 over 6000 steps.
    // Seeds 1..5 all end between 2e-5 and 4e-5, so the bound has a margin of 2.5x or more.
    constexpr int kGrid = 16;
    std::vector<float> xs, ys;
    for (int i = 0; i < kGrid; ++i)
        for (int j = 0; j < kGrid; ++j) {
            const float x = -1.0f + 2.0f * static_cast<float>(i) / (kGrid - 1);
            const float y = -1.0f + 2.0f * static_cast<float>(j) / (kGrid - 1);
            xs.insert(xs.end(), {x, y});
            ys.push_back(std::sin(3 * x) * std::cos(2 * y));
        }
    const Tensor X = Tensor::from_floats({kGrid * kGrid, 2}, xs);
    const Tensor Y = Tensor::from_floats({kGrid * kGrid, 1}, ys);

    ParameterSet params;
    MLPConfig cfg;
    cfg.widths = {2, 32, 32, 1};
    cfg.hidden = Activation::Tanh;
    MLP mlp(params, "mlp", cfg, 1234);
    OptimizerConfig oc;
    oc.lr = 1e-2;
    oc.beta2 = 0.99;
    Adam adam(params, oc);
    constexpr int kSteps = 6000;
    auto schedule =
        make_schedule({.type = "cosine", .lr = 1e-2, .min_lr = 1e-5, .total_steps = kSteps});
    Tape tape;
    for (int step = 0; step < kSteps; ++step) {
        tape.reset();
        const Tensor loss = l2_loss(mlp.forward(tape, X), Y);
        params.zero_grad();
        tape.backward(loss);
        adam.set_learning_rate(schedule->lr(step));
        ASSERT_TRUE(adam.step().applied);
    }
    tape.reset();
    NoGrad ng(tape);
    const double mse = l2_loss(mlp.forward(tape, X), Y).item();
    EXPECT_LT(mse, 1e-4);
}

TEST(MLP, SeededInitIsDeterministicAndNamed) {
    MLPConfig cfg;
    cfg.widths = {3, 5, 2};
    ParameterSet a, b, c;
    MLP ma(a, "net", cfg, 42), mb(b, "net", cfg, 42), mc(c, "net", cfg, 43);
    ASSERT_EQ(a.size(), 4u);
    EXPECT_EQ(a[0].name, "net.0.weight");
    EXPECT_EQ(a[0].value.shape(), Shape({5, 3}));
    EXPECT_EQ(a[1].name, "net.0.bias");
    EXPECT_EQ(a[3].name, "net.1.bias");
    EXPECT_EQ(ma.num_parameters(), 5 * 3 + 5 + 2 * 5 + 2);
    for (size_t i = 0; i < a.size(); ++i)
        EXPECT_EQ(std::memcmp(a[i].value.raw_data(), b[i].value.raw_data(), a[i].value.nbytes()),
                  0);
    EXPECT_NE(std::memcmp(a[0].value.raw_data(), c[0].value.raw_data(), a[0].value.nbytes()), 0);
    // He-uniform bound for the relu layer, Glorot for the linear output layer.
    const double he = std::sqrt(6.0 / 3), glorot = std::sqrt(6.0 / (5 + 2));
    for (double w : a[0].value.to_vector()) EXPECT_LE(std::abs(w), he);
    for (double w : a[2].value.to_vector()) EXPECT_LE(std::abs(w), glorot);
    for (double w : a[1].value.to_vector()) EXPECT_EQ(w, 0.0);
    EXPECT_THROW(MLP(a, "net", cfg, 1), Error);  // duplicate names
}

TEST(MLP, Float32AgreesWithFloat64) {
    MLPConfig cfg;
    cfg.widths = {4, 16, 16, 3};
    cfg.hidden = Activation::Softplus;
    cfg.dtype = DType::F64;
    ParameterSet p64, p32;
    MLP m64(p64, "m", cfg, 9);
    cfg.dtype = DType::F32;
    MLP m32(p32, "m", cfg, 9);  // same seed: the f32 weights are the f64 ones rounded
    const Tensor x = test::uniform({10, 4}, -1, 1, 3);
    Tape tape;
    const auto y64 = m64.forward(tape, x).to_vector();
    const auto y32 = m32.forward(tape, cast(x, DType::F32)).to_vector();
    // float32 rounding through 3 layers of width 16: ~1e-6 relative on outputs of order 1.
    for (size_t i = 0; i < y64.size(); ++i) EXPECT_NEAR(y32[i], y64[i], 1e-5);
}

TEST(Activation, NamesRoundTrip) {
    for (Activation a : {Activation::None, Activation::ReLU, Activation::LeakyReLU,
                         Activation::Sigmoid, Activation::Tanh, Activation::Softplus})
        EXPECT_EQ(parse_activation(activation_name(a)), a);
    EXPECT_THROW(parse_activation("gelu"), Error);
    EXPECT_EQ(parse_init("he_uniform"), Init::HeUniform);
    EXPECT_THROW(parse_init("orthogonal"), Error);
}

}  // namespace
}  // namespace lsf::ad
