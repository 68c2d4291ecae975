// Optimizer interface: one step over the trainable parameters of a ParameterSet.
//
// step() does, in order:
//   1. the global gradient norm ||g|| over all trainable parameters (double, fixed order);
//   2. the non-finite guard: if ||g|| is NaN or Inf (any gradient element NaN / Inf, or squares
//      overflowing double), the step is skipped: parameters and optimizer state stay
//      bit-for-bit untouched, skipped_steps() counts it and the StepResult says so;
//   3. clipping by global norm: with clip_norm > 0 and ||g|| > clip_norm, every gradient is
//      used scaled by clip_norm / ||g|| (the stored gradients are not modified);
//   4. the variant's update (optimizers/sgd.h, optimizers/adam.h).
// step() never zeroes gradients; call zero_grad() (or ParameterSet::zero_grad()) yourself, which
// is what allows gradient accumulation over several backward() calls.
//
// The learning rate is the optimizer's; a schedule (autodiff/schedule.h) sets it per step.
// state() / load_state() carry everything a bit-exact resume needs (step counts, lr, moments);
// autodiff/serialize.h writes them. Hyper-parameters come from the config, not the state.
#pragma once

#include "autodiff/parameter.h"

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace lsf::ad {

struct OptimizerConfig {
    std::string type = "adam";  // "sgd", "adam", "adamw"
    double lr = 1e-3;
    double beta1 = 0.9, beta2 = 0.999, eps = 1e-8;  // adam, adamw
    double momentum = 0.9;                          // sgd
    bool nesterov = false;                          // sgd
    double weight_decay = 0.0;  // sgd, adam: L2 added to the gradient; adamw: decoupled
    double clip_norm = 0.0;     // global-norm clipping threshold; 0 = off
};

struct StepResult {
    bool applied = false;    // false: skipped by the non-finite guard
    double grad_norm = 0.0;  // before clipping (NaN / Inf when skipped)
    double clip_scale = 1.0;
};

struct OptimizerState {
    std::string type;
    int64_t step = 0;     // applied steps
    int64_t skipped = 0;  // steps skipped by the non-finite guard
    double lr = 0.0;
    std::vector<std::pair<std::string, Tensor>> tensors;  // "<param name>/<slot>"
};

class Optimizer {
public:
    Optimizer(ParameterSet& params, const OptimizerConfig& config);
    virtual ~Optimizer() = default;
    Optimizer(const Optimizer&) = delete;
    Optimizer& operator=(const Optimizer&) = delete;

    StepResult step();
    void zero_grad();

    double learning_rate() const { return config_.lr; }
    void set_learning_rate(double lr);
    int64_t step_count() const { return step_; }
    int64_t skipped_steps() const { return skipped_; }
    const OptimizerConfig& config() const { return config_; }
    virtual const char* type() const = 0;

    OptimizerState state() const;  // deep copies
    // Validates type, tensor names, shapes and dtypes; on error throws and changes nothing.
    void load_state(const OptimizerState& state);

protected:
    // The update of trainable parameter `index` with gradient factor `grad_scale` (clipping);
    // step_count() already counts this step (1 on the first).
    virtual void update(Parameter& p, size_t index, double grad_scale) = 0;
    // Named state tensors of parameter `index` (e.g. {"m", &m_[index]}).
    virtual std::vector<std::pair<std::string, Tensor*>> slots(size_t index) = 0;

    const std::vector<Parameter*>& trainable() const { return params_; }

private:
    std::vector<Parameter*> params_;  // trainable parameters, in ParameterSet order
    OptimizerConfig config_;
    int64_t step_ = 0;
    int64_t skipped_ = 0;
};

// Factory keyed by config.type; throws on an unknown type.
std::unique_ptr<Optimizer> make_optimizer(ParameterSet& params, const OptimizerConfig& config);
// What make_optimizer would refuse in `config` (its type, then its values), without parameters.
void validate(const OptimizerConfig& config);

// sqrt(sum of squared gradient elements) of the trainable parameters, in double; NaN / Inf if
// any element is non-finite.
double global_grad_norm(const ParameterSet& params);
// Scales the gradients in place so their global norm is at most max_norm; returns the norm
// before clipping. Non-finite norms leave the gradients unchanged.
double clip_grad_norm(ParameterSet& params, double max_norm);

}  // namespace lsf::ad
