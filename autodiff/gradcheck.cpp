#include "autodiff/gradcheck.h"

#include "autodiff/rng.h"
#include "autodiff/tape.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

namespace lsf::ad {

using detail::fail;

namespace {

double get(const Tensor& t, int64_t i) { return t.at(i); }
void set(Tensor& t, int64_t i, double v) {
    if (t.dtype() == DType::F32)
        t.data<float>()[i] = static_cast<float>(v);
    else
        t.data<double>()[i] = v;
}

}  // namespace

GradcheckResult gradcheck(const GradcheckFn& f, std::span<const Tensor> inputs,
                          const GradcheckOptions& o) {
    if (!o.check_input.empty() && o.check_input.size() != inputs.size())
        fail("gradcheck: check_input has ", o.check_input.size(), " flags for ", inputs.size(),
             " inputs");
    ParameterSet params;
    for (size_t i = 0; i < inputs.size(); ++i) {
        if (!inputs[i].defined()) fail("gradcheck: input ", i, " is undefined");
        Parameter& p = params.add("input" + std::to_string(i), inputs[i]);
        p.trainable = o.check_input.empty() || o.check_input[i];
    }
    Tape tape;
    tape.arena().set_poison(true);  // a rule that reads a buffer before writing it gets NaN
    std::vector<Tensor> args(inputs.size());
    auto bind = [&] {
        tape.reset();
        for (size_t i = 0; i < inputs.size(); ++i) args[i] = tape.param(params[i]);
    };

    // Analytic: one VJP with a fixed random cotangent.
    bind();
    Tensor y = f(args);
    if (!y.defined()) fail("gradcheck: f returned an undefined tensor");
    Rng rng(o.seed);
    Tensor u = Tensor::empty(y.shape(), y.dtype());
    for (int64_t i = 0; i < u.numel(); ++i) set(u, i, rng.uniform(-1.0, 1.0));
    if (y.requires_grad()) tape.backward(y, u);
    // Gradients of parameters are in params[i].grad (zero where f does not depend on them).

    const std::vector<double> uw = u.to_vector();
    auto weighted = [&](const Tensor& out) {
        return dispatch(out.dtype(), [&](auto tag) {
            using T = decltype(tag);
            const T* o = out.data<T>();
            double s = 0;
            for (size_t i = 0; i < uw.size(); ++i) s += uw[i] * static_cast<double>(o[i]);
            return s;
        });
    };
    auto eval = [&] {
        bind();
        NoGrad ng(tape);
        const Tensor out = f(args);
        if (out.shape() != u.shape() || out.dtype() != u.dtype())
            fail("gradcheck: f is not deterministic in its output shape");
        return weighted(out);
    };

    GradcheckResult r;
    double worst_ratio = -1;
    for (size_t k = 0; k < inputs.size(); ++k) {
        Parameter& p = params[k];
        if (!p.trainable) continue;
        const int64_t n = p.value.numel();
        std::vector<int64_t> idx(static_cast<size_t>(n));
        std::iota(idx.begin(), idx.end(), 0);
        if (o.max_elements > 0 && n > o.max_elements) {
            for (int64_t i = 0; i < o.max_elements; ++i)  // partial Fisher-Yates
                std::swap(idx[static_cast<size_t>(i)],
                          idx[static_cast<size_t>(
                              i + static_cast<int64_t>(rng.below(static_cast<uint64_t>(n - i))))]);
            idx.resize(static_cast<size_t>(o.max_elements));
            std::sort(idx.begin(), idx.end());
        }
        for (int64_t j : idx) {
            const double x = get(p.value, j);
            const double h = o.step * std::max(1.0, std::abs(x));
            set(p.value, j, x + h);
            const double xp = get(p.value, j);  // the step after rounding to the dtype
            const double sp = eval();
            set(p.value, j, x - h);
            const double xm = get(p.value, j);
            const double sm = eval();
            set(p.value, j, x);
            const double numeric = (sp - sm) / (xp - xm);
            const double analytic = get(p.grad, j);
            const double diff = std::abs(analytic - numeric);
            const double scale = std::max(std::abs(analytic), std::abs(numeric));
            // NaN anywhere (a rule reading poisoned memory, a non-finite f) must fail, and NaN
            // compares false: map it to +inf first.
            double ratio = diff / (o.atol + o.rtol * scale);
            if (!std::isfinite(ratio)) ratio = std::numeric_limits<double>::infinity();
            if (scale > 0 || !std::isfinite(diff))
                r.max_rel_error =
                    std::max(r.max_rel_error, std::isfinite(diff) ? diff / scale : ratio);
            ++r.checked;
            if (ratio > worst_ratio) {
                worst_ratio = ratio;
                r.worst_input = static_cast<int>(k);
                r.worst_index = j;
                r.worst_analytic = analytic;
                r.worst_numeric = numeric;
            }
            if (ratio > 1.0) r.ok = false;
        }
    }
    if (!r.ok) {
        std::ostringstream os;
        os.precision(12);
        os << "input " << r.worst_input << " [" << r.worst_index << "]: analytic "
           << r.worst_analytic << " vs numeric " << r.worst_numeric << " (tolerance " << o.atol
           << " + " << o.rtol << " * max; max relative error " << r.max_rel_error << ", "
           << r.checked << " elements)";
        r.message = os.str();
    }
    return r;
}

GradcheckResult gradcheck(const GradcheckFn& f, std::initializer_list<Tensor> inputs,
                          const GradcheckOptions& o) {
    return gradcheck(f, std::span<const Tensor>(inputs.begin(), inputs.size()), o);
}

}  // namespace lsf::ad
