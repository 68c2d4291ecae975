#include "autodiff/nn.h"

#include <cmath>

namespace lsf::ad {

using detail::fail;

const char* init_name(Init i) {
    switch (i) {
        case Init::Auto: return "auto";
        case Init::HeUniform: return "he_uniform";
        case Init::XavierUniform: return "xavier_uniform";
        case Init::Zeros: return "zeros";
    }
    return "?";
}

Init parse_init(std::string_view name) {
    for (Init i : {Init::Auto, Init::HeUniform, Init::XavierUniform, Init::Zeros})
        if (name == init_name(i)) return i;
    fail("unknown init '", name, "' (expected auto, he_uniform, xavier_uniform or zeros)");
}

Linear::Linear(ParameterSet& params, const std::string& name, const LinearConfig& config, Rng& rng)
    : config_(config) {
    if (config.in <= 0 || config.out <= 0)
        fail("Linear '", name, "': in and out must be > 0, got ", config.in, " and ", config.out);
    Init init = config.init;
    if (init == Init::Auto) {
        const bool rectifier = config.activation == Activation::ReLU ||
                               config.activation == Activation::LeakyReLU ||
                               config.activation == Activation::Softplus;
        init = rectifier ? Init::HeUniform : Init::XavierUniform;
    }
    const double fan_in = static_cast<double>(config.in), fan_out = static_cast<double>(config.out);
    const double a = init == Init::HeUniform       ? std::sqrt(6.0 / fan_in)
                     : init == Init::XavierUniform ? std::sqrt(6.0 / (fan_in + fan_out))
                                                   : 0.0;
    Tensor w = Tensor::empty(Shape{config.out, config.in}, DType::F64);
    double* pw = w.data<double>();
    for (int64_t i = 0; i < w.numel(); ++i) pw[i] = a == 0.0 ? 0.0 : rng.uniform(-a, a);
    weight_ = &params.add(name + ".weight", cast(w, config.dtype));
    if (config.bias) bias_ = &params.add(name + ".bias", Shape{config.out}, config.dtype);
}

Tensor Linear::forward(Tape& tape, const Tensor& x) const {
    const Tensor W = tape.param(*weight_);
    const Tensor b = bias_ ? tape.param(*bias_) : Tensor();
    return linear(x, W, b, config_.activation, config_.leaky_slope);
}

MLP::MLP(ParameterSet& params, const std::string& name, const MLPConfig& config, uint64_t seed)
    : config_(config) {
    if (config.widths.size() < 2)
        fail("MLP '", name, "': widths needs at least {in, out}, got ", config.widths.size(),
             " entries");
    Rng rng(seed);
    const size_t n = config.widths.size() - 1;
    layers_.reserve(n);
    for (size_t i = 0; i < n; ++i) {
        LinearConfig lc;
        lc.in = config.widths[i];
        lc.out = config.widths[i + 1];
        lc.bias = config.bias;
        lc.activation = i + 1 == n ? config.output : config.hidden;
        lc.leaky_slope = config.leaky_slope;
        lc.init = config.init;
        lc.dtype = config.dtype;
        layers_.emplace_back(params, name + "." + std::to_string(i), lc, rng);
    }
}

Tensor MLP::forward(Tape& tape, const Tensor& x) const {
    Tensor h = x;
    for (const Linear& l : layers_) h = l.forward(tape, h);
    return h;
}

int64_t MLP::num_parameters() const {
    int64_t n = 0;
    for (const Linear& l : layers_) {
        n += l.weight().value.numel();
        if (l.bias()) n += l.bias()->value.numel();
    }
    return n;
}

double MLP::forward_gemm_flops(int64_t batch) const {
    double f = 0;
    for (const Linear& l : layers_)
        f += 2.0 * static_cast<double>(batch) * static_cast<double>(l.config().in) *
             static_cast<double>(l.config().out);
    return f;
}

}  // namespace lsf::ad
