#include "lsf/frozen_network.h"

#include "core/error.h"
#include "model/simd_isa.h"
#include "runtime/frozen_network_kernel.h"

#include <algorithm>

namespace lsf {

namespace {

template <typename Fn>
void bias_act_loop(float* Y, int rows, int cols, const float* b, Fn&& fn) {
    for (int r = 0; r < rows; ++r) {
        float* y = Y + int64_t(r) * cols;
        for (int o = 0; o < cols; ++o) y[o] = fn(y[o] + b[o]);
    }
}

}  // namespace

void add_bias_activate(float* Y, int rows, int cols, const float* b, Activation act) {
    switch (act) {
        case Activation::None: return bias_act_loop(Y, rows, cols, b, [](float v) { return v; });
        case Activation::ReLU:
            return bias_act_loop(Y, rows, cols, b, [](float v) { return v > 0.0f ? v : 0.0f; });
        case Activation::LeakyReLU:
            return bias_act_loop(Y, rows, cols, b,
                                 [](float v) { return v > 0.0f ? v : kLeakyReluSlope * v; });
        case Activation::Softplus:
            return bias_act_loop(Y, rows, cols, b,
                                 [](float v) { return apply_activation(Activation::Softplus, v); });
        case Activation::Sigmoid:
            return bias_act_loop(Y, rows, cols, b,
                                 [](float v) { return apply_activation(Activation::Sigmoid, v); });
        case Activation::Tanh:
            return bias_act_loop(Y, rows, cols, b,
                                 [](float v) { return apply_activation(Activation::Tanh, v); });
    }
}

FrozenMlp::FrozenMlp(const NetSpec& spec, const WeightsFile& file) : spec_(spec) {
    for (int l = 0; l < spec.layers(); ++l) {
        const int in = spec.widths[size_t(l)], out = spec.widths[size_t(l) + 1];
        const WeightsTensor& W = file.at(spec.weight_name(l));
        const WeightsTensor& B = file.at(spec.bias_name(l));
        if (W.shape != std::vector<int64_t>{out, in} || B.shape != std::vector<int64_t>{out})
            fail("FrozenMlp", "tensors of {} layer {} do not have the shapes [{}, {}] and [{}]",
                 spec.name, l, out, in, out);
        Layer layer;
        layer.W = Eigen::Map<const RowMatrix>(W.data.data(), out, in);
        layer.b = Eigen::Map<const Eigen::VectorXf>(B.data.data(), out);
        layer.act = l + 1 == spec.layers() ? spec.output_activation : spec.activation;
        layers_.push_back(std::move(layer));
    }
    pack();
}

void FrozenMlp::pack() {
    for (Layer& l : layers_) pack(l);
}

void FrozenMlp::pack(Layer& l) {
    const int in = int(l.W.cols()), out = int(l.W.rows());
    l.out_pad = (out + 7) / 8 * 8;
    l.Wt.assign(size_t(in) * size_t(l.out_pad), 0.0f);
    for (int i = 0; i < in; ++i)
        for (int o = 0; o < out; ++o) l.Wt[size_t(i) * size_t(l.out_pad) + size_t(o)] = l.W(o, i);
    l.b_pad.assign(size_t(l.out_pad), 0.0f);
    for (int o = 0; o < out; ++o) l.b_pad[size_t(o)] = l.b[o];
}

FrozenMlp::Layer FrozenMlp::compose_output(const RowMatrix& M) const {
    if (layers_.empty()) fail("FrozenMlp", "{} has no layers to compose", spec_.name);
    const Layer& L = layers_.back();
    if (L.act != Activation::None)
        fail("FrozenMlp",
             "{}: its last layer's activation is {}, so a map after it cannot be folded",
             spec_.name, activation_name(L.act));
    if (M.cols() != L.W.rows())
        fail("FrozenMlp", "{}: the map after the last layer reads {} values, the layer gives {}",
             spec_.name, M.cols(), L.W.rows());
    // Double accumulation: once per lighting, so precision is free.
    const Eigen::MatrixXd Md = M.cast<double>();
    Layer out;
    out.W = (Md * L.W.cast<double>()).cast<float>();
    out.b = (Md * L.b.cast<double>()).cast<float>();
    out.act = Activation::None;
    pack(out);
    return out;
}

int FrozenMlp::in() const { return layers_.empty() ? 0 : int(layers_.front().W.cols()); }
int FrozenMlp::out() const { return layers_.empty() ? 0 : int(layers_.back().W.rows()); }
int FrozenMlp::max_width() const {
    int w = 0;
    for (const Layer& l : layers_) w = std::max(w, int(l.W.rows()));
    return w;
}

void FrozenMlp::split_trailing_inputs(int count) {
    if (layers_.empty() || count <= 0) return;
    RowMatrix& W = layers_.front().W;
    if (count >= W.cols())
        fail("FrozenMlp", "cannot fold {} of the {} inputs of {}", count, W.cols(), spec_.name);
    const int keep = int(W.cols()) - count;
    W_split_ = W.rightCols(count);
    RowMatrix kept = W.leftCols(keep);
    W = std::move(kept);
    pack();
}

std::vector<float> FrozenMlp::folded_bias(const float* values) const {
    const Layer& l0 = layers_.front();
    std::vector<float> b(size_t(l0.b.size()));
    for (int o = 0; o < int(b.size()); ++o) {
        // Double accumulation: once per lighting, so precision is free.
        double a = l0.b[o];
        for (int i = 0; i < int(W_split_.cols()); ++i) a += double(W_split_(o, i)) * values[i];
        b[size_t(o)] = float(a);
    }
    return b;
}

SimdIsa FrozenMlp::resolve_isa(SimdIsa isa) {
    switch (resolve_simd_isa(isa)) {
        case SimdIsa::Avx512:
            if (gemm::avx512_gemm_compiled()) return SimdIsa::Avx512;
            [[fallthrough]];
        case SimdIsa::Avx2:
            if (gemm::avx2_gemm_compiled()) return SimdIsa::Avx2;
            [[fallthrough]];
        default: return SimdIsa::Portable;
    }
}

void FrozenMlp::forward(const float* X, int rows, int x_stride, float* Y,
                        std::vector<float>& scratch, const float* bias0, SimdIsa isa,
                        const Layer* last) const {
    if (rows <= 0 || layers_.empty()) return;
    // A one-layer net's composed last layer would be its layer 0 too, whose bias bias0 replaces.
    if (last && bias0 && layers() == 1)
        fail("FrozenMlp", "{}: one layer cannot take both a bias override and a composed output",
             spec_.name);
    const int w = max_width();
    if (scratch.size() < size_t(2) * size_t(rows) * size_t(w))
        scratch.resize(size_t(2) * size_t(rows) * size_t(w));
    float* bufs[2] = {scratch.data(), scratch.data() + size_t(rows) * size_t(w)};
    using Stride = Eigen::OuterStride<>;
    const float* in = X;
    int in_stride = x_stride;
    const SimdIsa gemm_isa = resolve_isa(isa);
    for (int l = 0; l < layers(); ++l) {
        const Layer& L = last && l + 1 == layers() ? *last : layers_[size_t(l)];
        const int n_in = int(L.W.cols()), n_out = int(L.W.rows());
        float* out = l + 1 == layers() ? Y : bufs[l % 2];
        if (gemm_isa != SimdIsa::Portable) {
            // Bias fused, and ReLU; another activation in a pass of its own (over a zero bias).
            std::vector<float> folded;
            const float* bias = L.b_pad.data();
            if (l == 0 && bias0) {
                folded.assign(size_t(L.out_pad), 0.0f);
                std::copy(bias0, bias0 + n_out, folded.begin());
                bias = folded.data();
            }
            const bool relu = L.act == Activation::ReLU;
            if (gemm_isa == SimdIsa::Avx512)
                gemm::gemm_bias_avx512(in, rows, in_stride, L.Wt.data(), n_in, n_out, L.out_pad,
                                       bias, relu ? 1 : 0, out);
            else
                gemm::gemm_bias_avx2(in, rows, in_stride, L.Wt.data(), n_in, n_out, L.out_pad, bias,
                                     relu ? 1 : 0, out);
            if (!relu && L.act != Activation::None) {
                const std::vector<float> zero(size_t(n_out), 0.0f);
                add_bias_activate(out, rows, n_out, zero.data(), L.act);
            }
            in = out;
            in_stride = n_out;
            continue;
        }
        Eigen::Map<const RowMatrix, 0, Stride> Xm(in, rows, n_in, Stride(in_stride));
        Eigen::Map<RowMatrix> Ym(out, rows, n_out);
        Ym.noalias() = Xm * L.W.transpose();
        add_bias_activate(out, rows, n_out, l == 0 && bias0 ? bias0 : L.b.data(), L.act);
        in = out;
        in_stride = n_out;
    }
}

int64_t FrozenMlp::flops(int rows, const Layer* last) const {
    int64_t f = 0;
    for (int i = 0; i < layers(); ++i) {
        const Layer& l = last && i + 1 == layers() ? *last : layers_[size_t(i)];
        f += 2 * int64_t(rows) * l.W.rows() * l.W.cols();
    }
    return f;
}

}  // namespace lsf
