// Forward values of the ops at known points, stable forms at extreme inputs, the large (multi-
// chunk) kernels against naive loops, and rejection of bad arguments.
#include "autodiff/ops.h"
#include "autodiff/tape.h"
#include "test_helpers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace lsf::ad {
namespace {

using test::uniform;

// Exact for these small double computations up to a few ulps.
constexpr double kExact = 1e-14;

TEST(OpValues, BroadcastAddFollowsTheRule) {
    const Tensor a = Tensor::from_values({2, 1}, {1, 2});
    const Tensor b = Tensor::from_values({3}, {10, 20, 30});
    const Tensor y = add(a, b);
    ASSERT_EQ(y.shape(), Shape({2, 3}));
    const std::vector<double> want = {11, 21, 31, 12, 22, 32};
    EXPECT_EQ(y.to_vector(), want);
    EXPECT_THROW(add(Tensor::zeros({2, 3}, DType::F64), Tensor::zeros({2}, DType::F64)), Error);
    EXPECT_EQ(broadcast_shapes({4, 1, 3}, {5, 1}), Shape({4, 5, 3}));
}

TEST(OpValues, DtypeMismatchNamesTheOp) {
    try {
        mul(Tensor::zeros({2}, DType::F32), Tensor::zeros({2}, DType::F64));
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("'mul'"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("dtype"), std::string::npos) << e.what();
    }
}

TEST(OpValues, StableSoftplusAndSigmoid) {
    const Tensor x = Tensor::from_values({5}, {-1000, -40, 0, 40, 1000});
    const auto sp = softplus(x).to_vector();
    EXPECT_NEAR(sp[0], 0.0, kExact);
    EXPECT_NEAR(sp[1], std::exp(-40.0), 1e-30);  // log1p(e^-40) ~ e^-40, no cancellation
    EXPECT_NEAR(sp[2], std::log(2.0), kExact);
    EXPECT_NEAR(sp[3], 40.0, kExact);
    EXPECT_EQ(sp[4], 1000.0);
    const auto sg = sigmoid(x).to_vector();
    EXPECT_NEAR(sg[0], 0.0, 1e-300);  // e^-1000 underflows; a denormal is as good as 0
    EXPECT_GE(sg[0], 0.0);
    EXPECT_NEAR(sg[1], std::exp(-40.0), 1e-30);
    EXPECT_EQ(sg[2], 0.5);
    EXPECT_EQ(sg[4], 1.0);
    for (double v : sp) EXPECT_TRUE(std::isfinite(v));
    // f32 too: e^1000 would overflow in a naive form.
    for (double v : softplus(cast(x, DType::F32)).to_vector()) EXPECT_TRUE(std::isfinite(v));
}

TEST(OpValues, SumMeanAxes) {
    const Tensor a = Tensor::from_values({2, 3}, {1, 2, 3, 4, 5, 6});
    EXPECT_EQ(sum(a).item(), 21.0);
    EXPECT_EQ(sum(a).rank(), 0);
    EXPECT_EQ(sum(a, {0}).to_vector(), (std::vector<double>{5, 7, 9}));
    EXPECT_EQ(sum(a, {1}, true).shape(), Shape({2, 1}));
    EXPECT_EQ(sum(a, {-1}).to_vector(), (std::vector<double>{6, 15}));
    EXPECT_EQ(mean(a, {0}).to_vector(), (std::vector<double>{2.5, 3.5, 4.5}));
    EXPECT_THROW(sum(a, {0, 0}), Error);
    EXPECT_THROW(sum(a, {2}), Error);
}

TEST(OpValues, ConcatSliceGather) {
    const Tensor a = Tensor::from_values({2, 2}, {1, 2, 3, 4});
    const Tensor b = Tensor::from_values({2, 1}, {9, 8});
    EXPECT_EQ(concat({a, b}, 1).to_vector(), (std::vector<double>{1, 2, 9, 3, 4, 8}));
    EXPECT_EQ(slice(a, 1, 1, 2).to_vector(), (std::vector<double>{2, 4}));
    const std::vector<int64_t> idx = {1, 1, 0};
    EXPECT_EQ(gather(a, 0, idx).to_vector(), (std::vector<double>{3, 4, 3, 4, 1, 2}));
    const std::vector<int64_t> bad = {2};
    EXPECT_THROW(gather(a, 0, bad), Error);
    EXPECT_THROW(slice(a, 0, 1, 3), Error);
    EXPECT_THROW(concat({a, Tensor::zeros({3, 1}, DType::F64)}, 1), Error);
}

TEST(OpValues, LinearMatchesNaiveLoops) {
    const Tensor x = uniform({7, 5}, -1, 1, 1), W = uniform({3, 5}, -1, 1, 2);
    const Tensor b = uniform({3}, -1, 1, 3);
    const Tensor y = linear(x, W, b, Activation::Tanh);
    for (int64_t r = 0; r < 7; ++r)
        for (int64_t o = 0; o < 3; ++o) {
            double z = b.at(o);
            for (int64_t i = 0; i < 5; ++i) z += x.at(r * 5 + i) * W.at(o * 5 + i);
            EXPECT_NEAR(y.at(r * 3 + o), std::tanh(z), kExact);
        }
    EXPECT_THROW(linear(x, uniform({3, 4}, -1, 1, 4), b), Error);
    EXPECT_THROW(linear(x, W, uniform({4}, -1, 1, 5)), Error);
}

TEST(OpValues, FourierFeaturesLayout) {
    const Tensor x = Tensor::from_values({1, 2}, {0.25, -0.5});
    const auto y = fourier_features(x, 2, true).to_vector();
    ASSERT_EQ(y.size(), 2u + 2 * 2 * 2);
    const double pi = std::numbers::pi;
    // [x0, x1, sin(pi x0), cos(pi x0), sin(pi x1), cos(pi x1), sin(2pi x0), cos(2pi x0), ...]
    const std::vector<double> want = {0.25,
                                      -0.5,
                                      std::sin(pi * 0.25),
                                      std::cos(pi * 0.25),
                                      std::sin(-pi * 0.5),
                                      std::cos(-pi * 0.5),
                                      std::sin(2 * pi * 0.25),
                                      std::cos(2 * pi * 0.25),
                                      std::sin(-2 * pi * 0.5),
                                      std::cos(-2 * pi * 0.5)};
    for (size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(y[i], want[i], kExact) << i;
}

TEST(OpValues, SphericalHarmonicsKnownDirections) {
    // +z: Y00, Y10 = 0.488603, Y20 = 0.315392 * 2; +x: Y11 = 0.488603, Y22 = 0.546274.
    const Tensor d = Tensor::from_values({2, 3}, {0, 0, 1, 1, 0, 0});
    const auto y = sh_basis(d, 2).to_vector();
    constexpr double kTable = 1e-6;  // the constants in the header are rounded to 6 digits
    EXPECT_NEAR(y[0], 0.282095, kTable);
    EXPECT_NEAR(y[1], 0.0, kExact);
    EXPECT_NEAR(y[2], 0.488603, kTable);
    EXPECT_NEAR(y[6], 2 * 0.315392, 2 * kTable);
    EXPECT_NEAR(y[8], 0.0, kExact);  // x^2 - y^2 = 0 on the pole
    EXPECT_NEAR(y[9 + 3], 0.488603, kTable);
    EXPECT_NEAR(y[9 + 8], 0.546274, kTable);
    EXPECT_NEAR(y[9 + 6], -0.315392, kTable);
    // Orthonormality: the integral of Y_i Y_j over the sphere is delta_ij. Midpoint rule in
    // (theta, phi), 200 x 400 cells: error ~1e-5.
    const int nt = 200, np = 400;
    std::vector<double> dirs;
    std::vector<double> w;
    for (int i = 0; i < nt; ++i)
        for (int j = 0; j < np; ++j) {
            const double th = (i + 0.5) * std::numbers::pi / nt,
                         ph = (j + 0.5) * 2 * std::numbers::pi / np;
            dirs.insert(dirs.end(),
                        {std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)});
            w.push_back(std::sin(th) * (std::numbers::pi / nt) * (2 * std::numbers::pi / np));
        }
    const Tensor D = Tensor::from_values({nt * np, 3}, dirs);
    const auto Y = sh_basis(D, 2).to_vector();
    constexpr double kQuadrature = 1e-4;
    for (int a = 0; a < 9; ++a)
        for (int b = 0; b < 9; ++b) {
            double s = 0;
            for (size_t k = 0; k < w.size(); ++k)
                s += w[k] * Y[k * 9 + static_cast<size_t>(a)] * Y[k * 9 + static_cast<size_t>(b)];
            EXPECT_NEAR(s, a == b ? 1.0 : 0.0, kQuadrature) << a << "," << b;
        }
}

TEST(OpValues, LossesAtKnownPoints) {
    const Tensor p = Tensor::from_values({4}, {1, 2, 3, 4});
    const Tensor t = Tensor::from_values({4}, {1, 0, 3, 7});
    EXPECT_NEAR(l1_loss(p, t).item(), (0 + 2 + 0 + 3) / 4.0, kExact);
    EXPECT_NEAR(l2_loss(p, t).item(), (0 + 4 + 0 + 9) / 4.0, kExact);
    EXPECT_NEAR(huber_loss(p, t, 1.0).item(), (0 + 1.5 + 0 + 2.5) / 4.0, kExact);
    EXPECT_NEAR(relative_l2_loss(p, t, 0.01).item(), (4 / 4.01 + 9 / 16.01) / 4.0, kExact);
    EXPECT_THROW(l2_loss(p, Tensor::zeros({3}, DType::F64)), Error);
}

TEST(OpValues, LargeReductionsMatchNaive) {
    // Sizes past the 32768-element chunk: the parallel, partial-sum paths.
    const Tensor a = uniform({40000, 3}, -1, 1, 6);
    const auto col = sum(a, {0}).to_vector();
    const auto row = sum(a, {1}).to_vector();
    const double all = sum(a).item();
    std::vector<double> col_ref(3, 0.0);
    double all_ref = 0;
    for (int64_t r = 0; r < 40000; ++r) {
        double rs = 0;
        for (int64_t c = 0; c < 3; ++c) {
            col_ref[static_cast<size_t>(c)] += a.at(r * 3 + c);
            rs += a.at(r * 3 + c);
        }
        all_ref += rs;
        EXPECT_NEAR(row[static_cast<size_t>(r)], rs, kExact);
    }
    // Summation order differs from the naive loop: 40000 terms of order 1, ~1e-12.
    constexpr double kReorder = 1e-10;
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(col[static_cast<size_t>(c)], col_ref[static_cast<size_t>(c)], kReorder);
    EXPECT_NEAR(all, all_ref, kReorder);
}

TEST(OpValues, LargeBroadcastGradientMatchesNaive) {
    Tape tape;
    ParameterSet ps;
    Parameter& a = ps.add("a", uniform({50000, 2}, -1, 1, 7));
    Parameter& b = ps.add("b", uniform({2}, -1, 1, 8));
    const Tensor w = uniform({50000, 2}, -1, 1, 9);
    tape.backward(sum(mul(mul(tape.param(a), tape.param(b)), w)));
    double gb0 = 0, gb1 = 0;
    for (int64_t r = 0; r < 50000; ++r) {
        gb0 += a.value.at(r * 2) * w.at(r * 2);
        gb1 += a.value.at(r * 2 + 1) * w.at(r * 2 + 1);
        ASSERT_NEAR(a.grad.at(r * 2), b.value.at(0) * w.at(r * 2), kExact);
    }
    constexpr double kReorder = 1e-10;
    EXPECT_NEAR(b.grad.at(0), gb0, kReorder);
    EXPECT_NEAR(b.grad.at(1), gb1, kReorder);
}

TEST(OpValues, EagerModeNeedsNoTape) {
    // No tape among the inputs: the op runs into heap memory and records nothing.
    const Tensor y = exp(Tensor::from_values({2}, {0, 1}));
    EXPECT_EQ(y.tape(), nullptr);
    EXPECT_FALSE(y.requires_grad());
    EXPECT_NEAR(y.at(1), std::exp(1.0), kExact);
}

}  // namespace
}  // namespace lsf::ad
