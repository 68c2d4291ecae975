#include "autodiff/optimizers/sgd.h"

#include "autodiff/threading.h"

namespace lsf::ad {

SGD::SGD(ParameterSet& params, const OptimizerConfig& config) : Optimizer(params, config) {
    for (const Parameter* p : trainable())
        velocity_.push_back(Tensor::zeros(p->value.shape(), p->value.dtype()));
}

void SGD::update(Parameter& p, size_t index, double grad_scale) {
    const OptimizerConfig& c = config();
    dispatch(p.value.dtype(), [&](auto tag) {
        using T = decltype(tag);
        T* w = p.value.data<T>();
        const T* g = p.grad.data<T>();
        T* v = velocity_[index].data<T>();
        const T lr = static_cast<T>(c.lr), mu = static_cast<T>(c.momentum);
        const T wd = static_cast<T>(c.weight_decay), s = static_cast<T>(grad_scale);
        const bool nesterov = c.nesterov;
        parallel_elementwise(p.value.numel(), [&](int64_t b, int64_t e) {
            for (int64_t i = b; i < e; ++i) {
                const T gi = s * g[i] + wd * w[i];
                v[i] = mu * v[i] + gi;
                w[i] -= lr * (nesterov ? gi + mu * v[i] : v[i]);
            }
        });
    });
}

std::vector<std::pair<std::string, Tensor*>> SGD::slots(size_t index) {
    return {{"velocity", &velocity_[index]}};
}

}  // namespace lsf::ad
