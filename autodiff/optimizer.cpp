#include "autodiff/optimizer.h"

#include "autodiff/optimizers/adam.h"
#include "autodiff/optimizers/sgd.h"
#include "autodiff/threading.h"

#include <cmath>

namespace lsf::ad {

using detail::fail;

namespace {

// Sum of squares of one gradient in double: fixed chunks, partials added in order.
double sum_squares(const Tensor& g) {
    return dispatch(g.dtype(), [&](auto tag) {
        using T = decltype(tag);
        const T* p = g.data<T>();
        const int64_t n = g.numel();
        const int64_t chunks = chunk_count(n, kElementwiseChunk);
        std::vector<double> partial(static_cast<size_t>(std::max<int64_t>(chunks, 1)), 0.0);
        parallel_chunks(n, kElementwiseChunk, [&](int64_t c, int64_t b, int64_t e) {
            double s = 0;
            for (int64_t i = b; i < e; ++i)
                s += static_cast<double>(p[i]) * static_cast<double>(p[i]);
            partial[static_cast<size_t>(c)] = s;
        });
        double s = 0;
        for (double v : partial) s += v;
        return s;
    });
}

void check_values(const OptimizerConfig& c) {
    if (!(c.lr >= 0.0) || !std::isfinite(c.lr))
        fail("optimizer: lr must be finite and >= 0, got ", c.lr);
    if (!(c.beta1 >= 0.0 && c.beta1 < 1.0))
        fail("optimizer: beta1 must be in [0, 1), got ", c.beta1);
    if (!(c.beta2 >= 0.0 && c.beta2 < 1.0))
        fail("optimizer: beta2 must be in [0, 1), got ", c.beta2);
    if (!(c.eps > 0.0)) fail("optimizer: eps must be > 0, got ", c.eps);
    if (!(c.momentum >= 0.0 && c.momentum < 1.0))
        fail("optimizer: momentum must be in [0, 1), got ", c.momentum);
    if (!(c.weight_decay >= 0.0))
        fail("optimizer: weight_decay must be >= 0, got ", c.weight_decay);
    if (!(c.clip_norm >= 0.0))
        fail("optimizer: clip_norm must be >= 0 (0 = off), got ", c.clip_norm);
}

}  // namespace

double global_grad_norm(const ParameterSet& params) {
    double s = 0;
    for (const Parameter& p : params)
        if (p.trainable) s += sum_squares(p.grad);
    return std::sqrt(s);
}

double clip_grad_norm(ParameterSet& params, double max_norm) {
    const double norm = global_grad_norm(params);
    if (std::isfinite(norm) && norm > max_norm && norm > 0) {
        const double scale = max_norm / norm;
        for (Parameter& p : params) {
            if (!p.trainable) continue;
            dispatch(p.grad.dtype(), [&](auto tag) {
                using T = decltype(tag);
                T* g = p.grad.data<T>();
                parallel_elementwise(p.grad.numel(), [&](int64_t b, int64_t e) {
                    for (int64_t i = b; i < e; ++i) g[i] = static_cast<T>(g[i] * scale);
                });
            });
        }
    }
    return norm;
}

Optimizer::Optimizer(ParameterSet& params, const OptimizerConfig& config) : config_(config) {
    check_values(config);
    for (Parameter& p : params)
        if (p.trainable) params_.push_back(&p);
}

void Optimizer::set_learning_rate(double lr) {
    if (!(lr >= 0.0) || !std::isfinite(lr)) fail("optimizer: lr must be finite and >= 0, got ", lr);
    config_.lr = lr;
}

StepResult Optimizer::step() {
    StepResult r;
    double s = 0;
    for (const Parameter* p : params_) s += sum_squares(p->grad);
    r.grad_norm = std::sqrt(s);
    if (!std::isfinite(r.grad_norm)) {
        ++skipped_;
        return r;
    }
    if (config_.clip_norm > 0.0 && r.grad_norm > config_.clip_norm)
        r.clip_scale = config_.clip_norm / r.grad_norm;
    ++step_;
    for (size_t i = 0; i < params_.size(); ++i) update(*params_[i], i, r.clip_scale);
    r.applied = true;
    return r;
}

void Optimizer::zero_grad() {
    for (Parameter* p : params_) p->grad.fill(0.0);
}

OptimizerState Optimizer::state() const {
    OptimizerState s;
    s.type = type();
    s.step = step_;
    s.skipped = skipped_;
    s.lr = config_.lr;
    auto* self = const_cast<Optimizer*>(this);  // slots() hands out pointers; we only read
    for (size_t i = 0; i < params_.size(); ++i)
        for (auto& [slot, t] : self->slots(i))
            s.tensors.emplace_back(params_[i]->name + "/" + slot, t->clone());
    return s;
}

void Optimizer::load_state(const OptimizerState& s) {
    if (s.type != type())
        fail("optimizer state: type is '", s.type, "', this optimizer is '", type(), "'");
    if (s.step < 0 || s.skipped < 0 || !(s.lr >= 0.0) || !std::isfinite(s.lr))
        fail("optimizer state: invalid step ", s.step, ", skipped ", s.skipped, " or lr ", s.lr);
    // Validate everything first so a bad state changes nothing.
    std::vector<std::pair<Tensor*, const Tensor*>> copies;
    size_t k = 0;
    for (size_t i = 0; i < params_.size(); ++i)
        for (auto& [slot, t] : slots(i)) {
            const std::string want = params_[i]->name + "/" + slot;
            if (k >= s.tensors.size()) fail("optimizer state: missing tensor '", want, "'");
            const auto& [name, src] = s.tensors[k++];
            if (name != want)
                fail("optimizer state: expected tensor '", want, "', found '", name, "'");
            if (!src.defined() || src.shape() != t->shape() || src.dtype() != t->dtype())
                fail("optimizer state: tensor '", name, "' has shape ",
                     src.defined() ? src.shape().str() : std::string("(none)"), " ",
                     src.defined() ? dtype_name(src.dtype()) : "", ", expected ", t->shape().str(),
                     " ", dtype_name(t->dtype()));
            copies.emplace_back(t, &src);
        }
    if (k != s.tensors.size())
        fail("optimizer state: ", s.tensors.size() - k, " unexpected extra tensor(s), first '",
             s.tensors[k].first, "'");
    for (auto& [dst, src] : copies) dst->copy_from(*src);
    step_ = s.step;
    skipped_ = s.skipped;
    config_.lr = s.lr;
}

void validate(const OptimizerConfig& config) {
    if (config.type != "sgd" && config.type != "adam" && config.type != "adamw")
        fail("unknown optimizer type '", config.type, "' (expected sgd, adam or adamw)");
    check_values(config);
}

std::unique_ptr<Optimizer> make_optimizer(ParameterSet& params, const OptimizerConfig& config) {
    validate(config);
    if (config.type == "sgd") return std::make_unique<SGD>(params, config);
    if (config.type == "adam") return std::make_unique<Adam>(params, config);
    return std::make_unique<AdamW>(params, config);
}

}  // namespace lsf::ad
