// Losses as fused primitives: one pass for the value, one for the gradient. Each is a function
// of the residual d = p - t (relative L2's denominator uses p but carries no gradient), so the
// target's gradient is minus the prediction's.
#include "autodiff/ops.h"
#include "autodiff/ops/kernels.h"

#include <cmath>

namespace lsf::ad {
namespace {

using namespace detail;

// Sum of fn(i) over [0, n) in double: fixed chunks, partials added in chunk order.
template <typename Fn>
double deterministic_sum(int64_t n, Fn&& fn) {
    const int64_t chunks = chunk_count(n, kElementwiseChunk);
    if (chunks <= 1) {
        double s = 0;
        for (int64_t i = 0; i < n; ++i) s += fn(i);
        return s;
    }
    std::vector<double> partial(static_cast<size_t>(chunks), 0.0);
    parallel_chunks(n, kElementwiseChunk, [&](int64_t c, int64_t b, int64_t e) {
        double s = 0;
        for (int64_t i = b; i < e; ++i) s += fn(i);
        partial[static_cast<size_t>(c)] = s;
    });
    double s = 0;
    for (double v : partial) s += v;
    return s;
}

// Op::value(p, t, param) and Op::dp(p, t, param) = d value / d p.
struct L1 {
    static constexpr const char* name = "l1_loss";
    template <typename T>
    static double value(T p, T t, double) {
        return std::abs(double(p) - t);
    }
    template <typename T>
    static T dp(T p, T t, double) {
        return p > t ? T(1) : (p < t ? T(-1) : T(0));
    }
};
struct L2 {
    static constexpr const char* name = "l2_loss";
    template <typename T>
    static double value(T p, T t, double) {
        const double d = double(p) - t;
        return d * d;
    }
    template <typename T>
    static T dp(T p, T t, double) {
        return T(2) * (p - t);
    }
};
struct RelL2 {  // param = eps
    static constexpr const char* name = "relative_l2_loss";
    template <typename T>
    static double value(T p, T t, double eps) {
        const double d = double(p) - t;
        return d * d / (double(p) * p + eps);
    }
    template <typename T>
    static T dp(T p, T t, double eps) {
        return T(2) * (p - t) / (p * p + T(eps));
    }
};
struct Huber {  // param = delta
    static constexpr const char* name = "huber_loss";
    template <typename T>
    static double value(T p, T t, double delta) {
        const double d = std::abs(double(p) - t);
        return d <= delta ? 0.5 * d * d : delta * (d - 0.5 * delta);
    }
    template <typename T>
    static T dp(T p, T t, double delta) {
        const T d = p - t;
        return std::abs(d) <= T(delta) ? d : (d > T(0) ? T(delta) : T(-delta));
    }
};

template <typename Op>
void loss_vjp(VjpContext& ctx) {
    const int64_t n = ctx.input(0).shape.numel();
    const double param = ctx.node().f[0];
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        const T* p = ctx.in<T>(0);
        const T* t = ctx.in<T>(1);
        const T scale =
            static_cast<T>(static_cast<double>(ctx.out_grad<T>()[0]) / static_cast<double>(n));
        T* gp = ctx.in_grad<T>(0);
        T* gt = ctx.in_grad<T>(1);
        const bool set_p = ctx.overwrite(0), set_t = ctx.overwrite(1);
        elementwise(n, [&](int64_t i) {
            const T d = scale * Op::dp(p[i], t[i], param);
            if (gp) gp[i] = set_p ? d : gp[i] + d;
            if (gt) gt[i] = set_t ? -d : gt[i] - d;
        });
    });
}

template <typename Op>
Tensor loss(const Tensor& pred, const Tensor& target, double param) {
    static constexpr OpDef def{Op::name, &loss_vjp<Op>, true};
    OpBuilder b(def, {&pred, &target});
    require_same_dtype(Op::name, pred, target);
    require_same_shape(Op::name, pred, target);
    const int64_t n = pred.numel();
    if (n == 0) fail("op '", Op::name, "': empty prediction");
    Tensor y = b.output(Shape{}, pred.dtype());
    dispatch(pred.dtype(), [&](auto tag) {
        using T = decltype(tag);
        const T* p = pred.data<T>();
        const T* t = target.data<T>();
        const double s =
            deterministic_sum(n, [&](int64_t i) { return Op::value(p[i], t[i], param); });
        y.data<T>()[0] = static_cast<T>(s / static_cast<double>(n));
    });
    b.node().f[0] = param;
    return b.finish(y);
}

}  // namespace

Tensor l1_loss(const Tensor& pred, const Tensor& target) { return loss<L1>(pred, target, 0.0); }
Tensor l2_loss(const Tensor& pred, const Tensor& target) { return loss<L2>(pred, target, 0.0); }
Tensor relative_l2_loss(const Tensor& pred, const Tensor& target, double eps) {
    if (!(eps > 0.0)) fail("op 'relative_l2_loss': eps must be > 0, got ", eps);
    return loss<RelL2>(pred, target, eps);
}
Tensor huber_loss(const Tensor& pred, const Tensor& target, double delta) {
    if (!(delta > 0.0)) fail("op 'huber_loss': delta must be > 0, got ", delta);
    return loss<Huber>(pred, target, delta);
}

}  // namespace lsf::ad
