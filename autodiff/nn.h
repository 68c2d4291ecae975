// Modules: Linear and MLP over parameters in a ParameterSet, with seeded initialisation.
//
// Layout (what a checkpoint or weights file holds, and what the runtime reads back):
//   "<name>.<i>.weight"  [out, in]  row-major: y = act(x W^T + b), PyTorch's convention
//   "<name>.<i>.bias"    [out]      (absent when bias is off)
// for layers i = 0 .. widths.size() - 2. Hidden layers use `hidden`, the last uses `output`.
//
// Initialisation is deterministic for a seed (autodiff/rng.h): weights uniform in [-a, a] with
//   He (Kaiming) a = sqrt(6 / fan_in)            for relu / leaky relu / softplus layers,
//   Glorot (Xavier) a = sqrt(6 / (fan_in + fan_out)) for sigmoid / tanh / linear layers,
// biases zero (Init::Auto); or forced with MLPConfig::init.
#pragma once

#include "autodiff/ops.h"
#include "autodiff/parameter.h"
#include "autodiff/rng.h"
#include "autodiff/tape.h"

#include <string>
#include <string_view>
#include <vector>

namespace lsf::ad {

enum class Init : uint8_t { Auto, HeUniform, XavierUniform, Zeros };
const char* init_name(Init i);           // "auto", "he_uniform", "xavier_uniform", "zeros"
Init parse_init(std::string_view name);  // throws on an unknown name

struct LinearConfig {
    int64_t in = 0, out = 0;
    bool bias = true;
    Activation activation = Activation::None;
    double leaky_slope = 0.01;
    Init init = Init::Auto;
    DType dtype = DType::F32;
};

class Linear {
public:
    Linear(ParameterSet& params, const std::string& name, const LinearConfig& config, Rng& rng);
    // x [B, in] (heap or tape tensor) -> [B, out]. Fused GEMM + bias + activation.
    Tensor forward(Tape& tape, const Tensor& x) const;
    Parameter& weight() const { return *weight_; }
    Parameter* bias() const { return bias_; }
    const LinearConfig& config() const { return config_; }

private:
    LinearConfig config_;
    Parameter* weight_;
    Parameter* bias_ = nullptr;
};

struct MLPConfig {
    std::vector<int64_t> widths;  // {in, hidden..., out}; at least 2 entries
    Activation hidden = Activation::ReLU;
    Activation output = Activation::None;
    double leaky_slope = 0.01;
    bool bias = true;
    Init init = Init::Auto;
    DType dtype = DType::F32;
};

class MLP {
public:
    MLP(ParameterSet& params, const std::string& name, const MLPConfig& config, uint64_t seed);
    Tensor forward(Tape& tape, const Tensor& x) const;
    const MLPConfig& config() const { return config_; }
    size_t num_layers() const { return layers_.size(); }
    const Linear& layer(size_t i) const { return layers_[i]; }
    int64_t num_parameters() const;
    // FLOPs of one forward pass on `batch` rows, GEMMs only (2 * batch * in * out per layer).
    double forward_gemm_flops(int64_t batch) const;

private:
    MLPConfig config_;
    std::vector<Linear> layers_;
};

}  // namespace lsf::ad
