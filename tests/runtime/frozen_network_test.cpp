// The frozen networks (runtime/include/lsf/frozen_network.h) against a plain double-precision
// MLP: shapes that are not multiples of the GEMM kernel's blocks (rows % 4, outputs % 8 and
// % 16), every activation, strided inputs, and the folded-bias path of split_trailing_inputs,
// for every GEMM this machine runs (Eigen, AVX2 + FMA, AVX-512); a linear map composed into the
// last layer (compose_output) and its refusals; and the AVX-512 GEMM against the AVX2 one bit for
// bit on the networks' shapes and odd row counts.
#include "lsf/frozen_network.h"
#include "core/error.h"
#include "model/simd_isa.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace lsf {
namespace {

// Float GEMM against double: each output carries ~in roundings of products of magnitude
// |x_i w_i|; relative to sum_i |x_i w_i| (+ |b|) that stays below this for widths <= 100.
constexpr double kRelTolOfMagnitude = 1e-5;

struct Net {
    NetSpec spec;
    WeightsFile file;
};

Net make_net(const std::vector<int>& widths, Activation act, Activation out_act, uint32_t seed) {
    Net n;
    n.spec.name = "field";
    n.spec.widths = widths;
    n.spec.activation = act;
    n.spec.output_activation = out_act;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (int l = 0; l < n.spec.layers(); ++l) {
        const int in = widths[size_t(l)], out = widths[size_t(l) + 1];
        WeightsTensor W{n.spec.weight_name(l), {out, in}, {}}, b{n.spec.bias_name(l), {out}, {}};
        for (int i = 0; i < out * in; ++i) W.data.push_back(u(rng) / std::sqrt(float(in)));
        for (int i = 0; i < out; ++i) b.data.push_back(0.3f * u(rng));
        n.file.tensors.push_back(W);
        n.file.tensors.push_back(b);
    }
    return n;
}

double act_d(Activation a, double v) {
    switch (a) {
        case Activation::None: return v;
        case Activation::ReLU: return v > 0 ? v : 0;
        case Activation::LeakyReLU: return v > 0 ? v : kLeakyReluSlope * v;
        case Activation::Softplus:
            return v > 0 ? v + std::log1p(std::exp(-v)) : std::log1p(std::exp(v));
        case Activation::Sigmoid: return 1.0 / (1.0 + std::exp(-v));
        case Activation::Tanh: return std::tanh(v);
    }
    return v;
}

// Row-wise reference: returns outputs and the magnitude scale of the last layer's sums.
void reference(const Net& n, const std::vector<float>& x, int rows, int stride,
               std::vector<double>* y, std::vector<double>* scale) {
    const int L = n.spec.layers();
    for (int r = 0; r < rows; ++r) {
        std::vector<double> v(x.begin() + r * stride, x.begin() + r * stride + n.spec.widths[0]);
        std::vector<double> mag;
        for (int l = 0; l < L; ++l) {
            const WeightsTensor& W = n.file.tensors[size_t(2 * l)];
            const WeightsTensor& b = n.file.tensors[size_t(2 * l + 1)];
            const int in = n.spec.widths[size_t(l)], out = n.spec.widths[size_t(l) + 1];
            std::vector<double> o(static_cast<size_t>(out));
            mag.assign(size_t(out), 0.0);
            for (int j = 0; j < out; ++j) {
                double a = b.data[size_t(j)], m = std::abs(b.data[size_t(j)]);
                for (int i = 0; i < in; ++i) {
                    a += double(W.data[size_t(j * in + i)]) * v[size_t(i)];
                    m += std::abs(double(W.data[size_t(j * in + i)]) * v[size_t(i)]);
                }
                o[size_t(j)] = act_d(l + 1 == L ? n.spec.output_activation : n.spec.activation, a);
                mag[size_t(j)] = m;
            }
            v = o;
        }
        y->insert(y->end(), v.begin(), v.end());
        scale->insert(scale->end(), mag.begin(), mag.end());
    }
}

void check(const std::vector<int>& widths, Activation act, Activation out_act, int rows,
           int extra_stride, uint32_t seed, SimdIsa isa) {
    const std::string what =
        "widths " + std::to_string(widths.front()) + ".." + std::to_string(widths.back()) +
        " rows " + std::to_string(rows) + " act " + std::to_string(int(act)) + " out " +
        std::to_string(int(out_act)) + " [" + simd_isa_name(FrozenMlp::resolve_isa(isa)) + "]";
    const Net n = make_net(widths, act, out_act, seed);
    const FrozenMlp net(n.spec, n.file);
    const int stride = widths.front() + extra_stride;
    std::mt19937 rng(seed + 1);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::vector<float> x(size_t(rows) * size_t(stride));
    for (float& v : x) v = u(rng);
    std::vector<double> want, scale;
    reference(n, x, rows, stride, &want, &scale);
    std::vector<float> y(size_t(rows) * size_t(widths.back()), -7.0f), scratch;
    net.forward(x.data(), rows, stride, y.data(), scratch, nullptr, isa);
    for (size_t i = 0; i < y.size(); ++i)
        ASSERT_NEAR(y[i], want[i], kRelTolOfMagnitude * scale[i] + 1e-7) << what << " at " << i;

    // Trailing inputs folded into the bias: the same function of the leading inputs.
    const int fold = widths.front() / 3;
    if (fold < 1) return;
    FrozenMlp split(n.spec, n.file);
    split.split_trailing_inputs(fold);
    std::vector<float> tail(x.begin() + (widths.front() - fold), x.begin() + widths.front());
    for (int r = 1; r < rows; ++r)  // every row shares row 0's trailing inputs
        std::copy(tail.begin(), tail.end(), x.begin() + r * stride + (widths.front() - fold));
    want.clear();
    scale.clear();
    reference(n, x, rows, stride, &want, &scale);
    const std::vector<float> b0 = split.folded_bias(tail.data());
    std::fill(y.begin(), y.end(), -7.0f);
    split.forward(x.data(), rows, stride, y.data(), scratch, b0.data(), isa);
    for (size_t i = 0; i < y.size(); ++i)
        ASSERT_NEAR(y[i], want[i], kRelTolOfMagnitude * scale[i] + 1e-7)
            << what << " folded, at " << i;
}

TEST(FrozenMlp, MatchesADoubleMlpOnAwkwardShapes) {
    for (SimdIsa isa : {SimdIsa::Portable, SimdIsa::Avx2, SimdIsa::Avx512}) {
        uint32_t seed = 0;
        for (int rows : {1, 3, 4, 5, 7, 13, 17, 64})
            for (const auto& widths : std::vector<std::vector<int>>{{7, 32, 32, 16},
                                                                    {25, 64, 64, 64, 12},
                                                                    {9, 13, 5},
                                                                    {3, 8},
                                                                    {40, 17, 24, 1},
                                                                    {30, 36, 80, 70}})
                check(widths, Activation::ReLU, Activation::None, rows, rows % 2 ? 3 : 0, seed++,
                      isa);
        for (Activation a : {Activation::None, Activation::LeakyReLU, Activation::Softplus,
                             Activation::Sigmoid, Activation::Tanh})
            check({11, 20, 9}, a, a, 13, 1, seed++, isa);
    }
}

// compose_output: the net with M after its last layer, in one narrower GEMM, against M applied in
// double to the double reference's outputs; with the trailing inputs folded into the bias too, as
// the field runs. The scale is the magnitude of the composed sums: sum_j |M_kj| scale_j.
TEST(FrozenMlp, AComposedOutputIsTheMapOfTheOutputs) {
    uint32_t seed = 300;
    for (SimdIsa isa : {SimdIsa::Portable, SimdIsa::Avx2, SimdIsa::Avx512})
        for (const auto& widths :
             std::vector<std::vector<int>>{{30, 64, 64, 64, 36}, {9, 13, 5}, {25, 32, 12}})
            for (int rows : {1, 5, 13, 64}) {
                const std::string what = "widths " + std::to_string(widths.front()) + ".." +
                                         std::to_string(widths.back()) + " rows " +
                                         std::to_string(rows) + " [" +
                                         simd_isa_name(FrozenMlp::resolve_isa(isa)) + "]";
                const Net n = make_net(widths, Activation::ReLU, Activation::None, seed++);
                FrozenMlp net(n.spec, n.file);
                const int in = widths.front(), out = widths.back(), m = 12;
                std::mt19937 rng(seed);
                std::uniform_real_distribution<float> u(-1.0f, 1.0f);
                FrozenMlp::RowMatrix M(m, out);
                for (int k = 0; k < m; ++k)
                    for (int j = 0; j < out; ++j) M(k, j) = u(rng);
                std::vector<float> x(size_t(rows) * size_t(in));
                for (float& v : x) v = u(rng);
                const int fold = in / 3;
                for (int r = 1; r < rows; ++r)  // the folded inputs are the same on every row
                    std::copy(x.begin() + (in - fold), x.begin() + in,
                              x.begin() + r * in + in - fold);
                std::vector<double> y, scale;
                reference(n, x, rows, in, &y, &scale);
                net.split_trailing_inputs(fold);
                const std::vector<float> b0 = net.folded_bias(x.data() + in - fold);
                const FrozenMlp::Layer last = net.compose_output(M);
                const int last_in = widths[widths.size() - 2];
                EXPECT_EQ(net.flops(rows, &last),
                          net.flops(rows) - 2 * int64_t(rows) * (out - m) * last_in)
                    << what;
                std::vector<float> got(size_t(rows) * size_t(m), -7.0f), scratch;
                net.forward(x.data(), rows, in, got.data(), scratch, b0.data(), isa, &last);
                for (int r = 0; r < rows; ++r)
                    for (int k = 0; k < m; ++k) {
                        double want = 0, mag = 0;
                        for (int j = 0; j < out; ++j) {
                            want += double(M(k, j)) * y[size_t(r * out + j)];
                            mag += std::abs(double(M(k, j))) * scale[size_t(r * out + j)];
                        }
                        ASSERT_NEAR(got[size_t(r * m + k)], want, kRelTolOfMagnitude * mag + 1e-6)
                            << what << " row " << r << " value " << k;
                    }
            }
}

TEST(FrozenMlp, ComposeOutputRefusesAnActivatedLastLayerAndAWrongWidth) {
    const Net act = make_net({9, 13, 5}, Activation::ReLU, Activation::Sigmoid, 7);
    const FrozenMlp a(act.spec, act.file);
    try {
        (void)a.compose_output(FrozenMlp::RowMatrix::Ones(3, 5));
        FAIL() << "a sigmoid last layer was composed";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("sigmoid"), std::string::npos) << e.what();
    }
    const Net lin = make_net({9, 13, 5}, Activation::ReLU, Activation::None, 8);
    const FrozenMlp b(lin.spec, lin.file);
    EXPECT_THROW((void)b.compose_output(FrozenMlp::RowMatrix::Ones(3, 4)), Error);
    // One layer: its bias is the codes' (bias0) and the composed layer's at once.
    const Net one = make_net({9, 5}, Activation::ReLU, Activation::None, 9);
    const FrozenMlp c(one.spec, one.file);
    const FrozenMlp::Layer last = c.compose_output(FrozenMlp::RowMatrix::Ones(3, 5));
    std::vector<float> x(9, 0.5f), y(3), scratch, b0(5, 0.0f);
    EXPECT_THROW(c.forward(x.data(), 1, 9, y.data(), scratch, b0.data(), SimdIsa::Best, &last),
                 Error);
}

// Both kernels add bias + sum_i x_i w_i with one FMA per i in increasing i: the same bits, whatever
// the micro-tile (rows not a multiple of any tile height, widths 12, 30, 36, 64 and wider than
// one four-vector chunk), strided inputs, ReLU or not, folded bias.
TEST(FrozenMlp, Avx512GemmEqualsAvx2BitForBit) {
    if (FrozenMlp::resolve_isa(SimdIsa::Avx512) != SimdIsa::Avx512 ||
        FrozenMlp::resolve_isa(SimdIsa::Avx2) != SimdIsa::Avx2)
        GTEST_SKIP() << "this CPU or build has no AVX-512 GEMM";
    uint32_t seed = 100;
    for (const auto& widths : std::vector<std::vector<int>>{{30, 32, 32, 12},
                                                            {30, 64, 64, 64, 36},
                                                            {12, 30, 36, 64},
                                                            {36, 100, 130, 7},
                                                            {5, 1, 17}})
        for (int rows : {1, 2, 5, 6, 7, 11, 12, 13, 16, 19, 511, 512, 515})
            for (Activation act : {Activation::ReLU, Activation::Tanh}) {
                const std::string what = "widths " + std::to_string(widths.front()) + ".." +
                                         std::to_string(widths.back()) + " rows " +
                                         std::to_string(rows) + " act " + std::to_string(int(act));
                const Net n = make_net(widths, act, Activation::None, seed++);
                FrozenMlp net(n.spec, n.file);
                const int stride = widths.front() + int(seed % 3);
                std::mt19937 rng(seed);
                std::uniform_real_distribution<float> u(-1.0f, 1.0f);
                std::vector<float> x(size_t(rows) * size_t(stride));
                for (float& v : x) v = u(rng);
                std::vector<float> y2(size_t(rows) * size_t(widths.back()), -7.0f), y5 = y2,
                                                                                    scratch;
                net.forward(x.data(), rows, stride, y2.data(), scratch, nullptr, SimdIsa::Avx2);
                net.forward(x.data(), rows, stride, y5.data(), scratch, nullptr, SimdIsa::Avx512);
                for (size_t i = 0; i < y2.size(); ++i)
                    ASSERT_EQ(y5[i], y2[i]) << what << " at " << i;
                if (widths.front() < 3) continue;
                net.split_trailing_inputs(2);
                std::vector<float> b0 = net.folded_bias(x.data() + widths.front() - 2);
                net.forward(x.data(), rows, stride, y2.data(), scratch, b0.data(), SimdIsa::Avx2);
                net.forward(x.data(), rows, stride, y5.data(), scratch, b0.data(), SimdIsa::Avx512);
                for (size_t i = 0; i < y2.size(); ++i)
                    ASSERT_EQ(y5[i], y2[i]) << what << " folded, at " << i;
            }
}

}  // namespace
}  // namespace lsf
