// Elementwise primitives. Each op is a struct holding its forward f and its local derivative,
// side by side; unary_vjp / binary_vjp turn the derivative into the VJP
// (grad_in += grad_out * derivative), reducing broadcast operands with sum_into.
#include "autodiff/ops.h"
#include "autodiff/ops/activation.h"
#include "autodiff/ops/kernels.h"

#include <cmath>

namespace lsf::ad {
namespace {

using namespace detail;

// ---------------------------------------------------------------- unary
// Op::f(x, p) forward; Op::df(x, y, p) = dy/dx, given the input x and the output y; p holds the
// op's saved scalars (node f[]).

template <typename Op>
void unary_vjp(VjpContext& ctx) {
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        const T* x = ctx.in<T>(0);
        const T* y = ctx.out<T>();
        const T* g = ctx.out_grad<T>();
        T* gx = ctx.in_grad<T>(0);
        const double* p = ctx.node().f;
        elementwise(ctx.input(0).shape.numel(),
                    [&](int64_t i) { gx[i] += g[i] * Op::df(x[i], y[i], p); });
    });
}

template <typename Op>
Tensor unary(const Tensor& x, double p0 = 0, double p1 = 0) {
    static constexpr OpDef def{Op::name, &unary_vjp<Op>};
    OpBuilder b(def, {&x});
    Tensor y = b.output(x.shape(), x.dtype());
    b.node().f[0] = p0;
    b.node().f[1] = p1;
    const double p[2] = {p0, p1};
    dispatch(x.dtype(), [&](auto tag) {
        using T = decltype(tag);
        const T* px = x.data<T>();
        T* py = y.data<T>();
        elementwise(x.numel(), [&](int64_t i) { py[i] = Op::f(px[i], p); });
    });
    return b.finish(y);
}

// The rectifiers and squashing functions share the fused linear layer's kernels
// (ops/activation.h): node.f[0] = leaky slope.
template <Activation A>
void activation_vjp(VjpContext& ctx) {
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        const T* y = ctx.out<T>();
        const T* g = ctx.out_grad<T>();
        T* gx = ctx.in_grad<T>(0);
        const T slope = static_cast<T>(ctx.node().f[0]);
        parallel_elementwise(ctx.input(0).shape.numel(), [&](int64_t b, int64_t e) {
            activation_backward(A, slope, y + b, g + b, gx + b, e - b, true);
        });
    });
}

template <Activation A>
Tensor activation_op(const Tensor& x, double slope) {
    static constexpr OpDef def{activation_name(A), &activation_vjp<A>};
    OpBuilder b(def, {&x});
    Tensor y = b.output(x.shape(), x.dtype());
    b.node().f[0] = slope;
    dispatch(x.dtype(), [&](auto tag) {
        using T = decltype(tag);
        const T* px = x.data<T>();
        T* py = y.data<T>();
        parallel_elementwise(x.numel(), [&](int64_t lo, int64_t hi) {
            activation_forward(A, static_cast<T>(slope), px + lo, py + lo, hi - lo);
        });
    });
    return b.finish(y);
}

struct Neg {
    static constexpr const char* name = "neg";
    template <typename T>
    static T f(T x, const double*) {
        return -x;
    }
    template <typename T>
    static T df(T, T, const double*) {
        return T(-1);
    }
};
struct Exp {
    static constexpr const char* name = "exp";
    template <typename T>
    static T f(T x, const double*) {
        return std::exp(x);
    }
    template <typename T>
    static T df(T, T y, const double*) {
        return y;
    }
};
struct Log {
    static constexpr const char* name = "log";
    template <typename T>
    static T f(T x, const double*) {
        return std::log(x);
    }
    template <typename T>
    static T df(T x, T, const double*) {
        return T(1) / x;
    }
};
struct Sqrt {
    static constexpr const char* name = "sqrt";
    template <typename T>
    static T f(T x, const double*) {
        return std::sqrt(x);
    }
    template <typename T>
    static T df(T, T y, const double*) {
        return T(0.5) / y;
    }
};
struct Sin {
    static constexpr const char* name = "sin";
    template <typename T>
    static T f(T x, const double*) {
        return std::sin(x);
    }
    template <typename T>
    static T df(T x, T, const double*) {
        return std::cos(x);
    }
};
struct Cos {
    static constexpr const char* name = "cos";
    template <typename T>
    static T f(T x, const double*) {
        return std::cos(x);
    }
    template <typename T>
    static T df(T x, T, const double*) {
        return -std::sin(x);
    }
};
struct Abs {
    static constexpr const char* name = "abs";
    template <typename T>
    static T f(T x, const double*) {
        return std::abs(x);
    }
    template <typename T>
    static T df(T x, T, const double*) {
        return x > T(0) ? T(1) : (x < T(0) ? T(-1) : T(0));
    }
};
struct Square {
    static constexpr const char* name = "square";
    template <typename T>
    static T f(T x, const double*) {
        return x * x;
    }
    template <typename T>
    static T df(T x, T, const double*) {
        return T(2) * x;
    }
};
struct Clamp {  // p = {lo, hi}
    static constexpr const char* name = "clamp";
    template <typename T>
    static T f(T x, const double* p) {
        return std::min(std::max(x, T(p[0])), T(p[1]));
    }
    template <typename T>
    static T df(T x, T, const double* p) {
        return (x >= T(p[0]) && x <= T(p[1])) ? T(1) : T(0);
    }
};
struct AddScalar {  // p[0] = s
    static constexpr const char* name = "add_scalar";
    template <typename T>
    static T f(T x, const double* p) {
        return x + T(p[0]);
    }
    template <typename T>
    static T df(T, T, const double*) {
        return T(1);
    }
};
struct MulScalar {  // p[0] = s
    static constexpr const char* name = "mul_scalar";
    template <typename T>
    static T f(T x, const double* p) {
        return x * T(p[0]);
    }
    template <typename T>
    static T df(T, T, const double* p) {
        return T(p[0]);
    }
};
struct RSub {  // s - x
    static constexpr const char* name = "rsub_scalar";
    template <typename T>
    static T f(T x, const double* p) {
        return T(p[0]) - x;
    }
    template <typename T>
    static T df(T, T, const double*) {
        return T(-1);
    }
};
struct RDiv {  // s / x
    static constexpr const char* name = "rdiv_scalar";
    template <typename T>
    static T f(T x, const double* p) {
        return T(p[0]) / x;
    }
    template <typename T>
    static T df(T x, T y, const double*) {
        return -y / x;
    }
};
struct PowScalar {  // x^p
    static constexpr const char* name = "pow_scalar";
    template <typename T>
    static T f(T x, const double* p) {
        return std::pow(x, T(p[0]));
    }
    template <typename T>
    static T df(T x, T, const double* p) {
        return p[0] == 0.0 ? T(0) : T(p[0]) * std::pow(x, T(p[0] - 1.0));
    }
};

// ---------------------------------------------------------------- binary
// Op::f(a, b); Op::da(a, b, y) = dy/da; Op::db(a, b, y) = dy/db.

template <typename Op>
void binary_vjp(VjpContext& ctx) {
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        const InputRef& A = ctx.input(0);
        const InputRef& B = ctx.input(1);
        const Shape& os = ctx.output().shape;
        const T* a = ctx.in<T>(0);
        const T* b = ctx.in<T>(1);
        const T* y = ctx.out<T>();
        const T* g = ctx.out_grad<T>();
        const BroadcastPlan plan(os, A.shape, B.shape);
        for (int k = 0; k < 2; ++k) {
            if (!ctx.needs_grad(k)) continue;
            const Shape& ks = k == 0 ? A.shape : B.shape;
            T* gk = ctx.in_grad<T>(k);
            const bool direct = ks == os;
            T* target = direct ? gk : ctx.scratch<T>(os.numel());
            for_each_row(
                plan, [&](int64_t o, int64_t ia, int64_t ib, int64_t n, int64_t sa, int64_t sb) {
                    for (int64_t j = 0; j < n; ++j) {
                        const T av = a[ia + j * sa], bv = b[ib + j * sb];
                        const T d = k == 0 ? Op::da(av, bv, y[o + j]) : Op::db(av, bv, y[o + j]);
                        if (direct)
                            target[o + j] += g[o + j] * d;
                        else
                            target[o + j] = g[o + j] * d;
                    }
                });
            if (!direct) sum_into(target, os, gk, ks, true);
        }
    });
}

template <typename Op>
Tensor binary(const Tensor& a, const Tensor& b) {
    static constexpr OpDef def{Op::name, &binary_vjp<Op>};
    OpBuilder bld(def, {&a, &b});
    require_same_dtype(Op::name, a, b);
    const Shape os = broadcast_shapes(a.shape(), b.shape(), Op::name);
    Tensor y = bld.output(os, a.dtype());
    dispatch(a.dtype(), [&](auto tag) {
        using T = decltype(tag);
        binary_map(a.data<T>(), a.shape(), b.data<T>(), b.shape(), y.data<T>(), os,
                   [](T x, T z) { return Op::f(x, z); });
    });
    return bld.finish(y);
}

struct Add {
    static constexpr const char* name = "add";
    template <typename T>
    static T f(T a, T b) {
        return a + b;
    }
    template <typename T>
    static T da(T, T, T) {
        return T(1);
    }
    template <typename T>
    static T db(T, T, T) {
        return T(1);
    }
};
struct Sub {
    static constexpr const char* name = "sub";
    template <typename T>
    static T f(T a, T b) {
        return a - b;
    }
    template <typename T>
    static T da(T, T, T) {
        return T(1);
    }
    template <typename T>
    static T db(T, T, T) {
        return T(-1);
    }
};
struct Mul {
    static constexpr const char* name = "mul";
    template <typename T>
    static T f(T a, T b) {
        return a * b;
    }
    template <typename T>
    static T da(T, T b, T) {
        return b;
    }
    template <typename T>
    static T db(T a, T, T) {
        return a;
    }
};
struct Div {
    static constexpr const char* name = "div";
    template <typename T>
    static T f(T a, T b) {
        return a / b;
    }
    template <typename T>
    static T da(T, T b, T) {
        return T(1) / b;
    }
    template <typename T>
    static T db(T, T b, T y) {
        return -y / b;
    }
};
struct Pow {
    static constexpr const char* name = "pow";
    template <typename T>
    static T f(T a, T b) {
        return std::pow(a, b);
    }
    template <typename T>
    static T da(T a, T b, T) {
        return b * std::pow(a, b - T(1));
    }
    template <typename T>
    static T db(T a, T, T y) {
        return y * std::log(a);
    }
};
struct Maximum {
    static constexpr const char* name = "maximum";
    template <typename T>
    static T f(T a, T b) {
        return a >= b ? a : b;
    }
    template <typename T>
    static T da(T a, T b, T) {
        return a >= b ? T(1) : T(0);
    }
    template <typename T>
    static T db(T a, T b, T) {
        return a >= b ? T(0) : T(1);
    }
};
struct Minimum {
    static constexpr const char* name = "minimum";
    template <typename T>
    static T f(T a, T b) {
        return a <= b ? a : b;
    }
    template <typename T>
    static T da(T a, T b, T) {
        return a <= b ? T(1) : T(0);
    }
    template <typename T>
    static T db(T a, T b, T) {
        return a <= b ? T(0) : T(1);
    }
};

}  // namespace

Shape broadcast_shapes(const Shape& a, const Shape& b, const char* op) {
    const int rank = std::max(a.rank(), b.rank());
    std::array<int64_t, kMaxRank> d{};
    for (int k = 0; k < rank; ++k) {
        const int ia = a.rank() - rank + k, ib = b.rank() - rank + k;
        const int64_t da = ia >= 0 ? a[ia] : 1, db = ib >= 0 ? b[ib] : 1;
        if (da != db && da != 1 && db != 1)
            fail("op '", op, "': shapes ", a.str(), " and ", b.str(),
                 " do not broadcast (dims must be equal or 1, right-aligned)");
        d[static_cast<size_t>(k)] = da == 1 ? db : da;
    }
    return Shape(std::span<const int64_t>(d.data(), static_cast<size_t>(rank)));
}

Tensor add(const Tensor& a, const Tensor& b) { return binary<Add>(a, b); }
Tensor sub(const Tensor& a, const Tensor& b) { return binary<Sub>(a, b); }
Tensor mul(const Tensor& a, const Tensor& b) { return binary<Mul>(a, b); }
Tensor div(const Tensor& a, const Tensor& b) { return binary<Div>(a, b); }
Tensor pow(const Tensor& a, const Tensor& b) { return binary<Pow>(a, b); }
Tensor maximum(const Tensor& a, const Tensor& b) { return binary<Maximum>(a, b); }
Tensor minimum(const Tensor& a, const Tensor& b) { return binary<Minimum>(a, b); }

Tensor add(const Tensor& a, double s) { return unary<AddScalar>(a, s); }
Tensor mul(const Tensor& a, double s) { return unary<MulScalar>(a, s); }
Tensor rsub(const Tensor& a, double s) { return unary<RSub>(a, s); }
Tensor rdiv(const Tensor& a, double s) { return unary<RDiv>(a, s); }
Tensor pow(const Tensor& a, double p) { return unary<PowScalar>(a, p); }

Tensor neg(const Tensor& a) { return unary<Neg>(a); }
Tensor exp(const Tensor& a) { return unary<Exp>(a); }
Tensor log(const Tensor& a) { return unary<Log>(a); }
Tensor sqrt(const Tensor& a) { return unary<Sqrt>(a); }
Tensor sin(const Tensor& a) { return unary<Sin>(a); }
Tensor cos(const Tensor& a) { return unary<Cos>(a); }
Tensor abs(const Tensor& a) { return unary<Abs>(a); }
Tensor square(const Tensor& a) { return unary<Square>(a); }
Tensor relu(const Tensor& a) { return activation_op<Activation::ReLU>(a, 0.0); }
Tensor leaky_relu(const Tensor& a, double slope) {
    // The derivative is read from the output's sign, which needs slope >= 0.
    if (!(slope >= 0.0)) fail("op 'leaky_relu': slope must be >= 0, got ", slope);
    return activation_op<Activation::LeakyReLU>(a, slope);
}
Tensor softplus(const Tensor& a) { return activation_op<Activation::Softplus>(a, 0.0); }
Tensor sigmoid(const Tensor& a) { return activation_op<Activation::Sigmoid>(a, 0.0); }
Tensor tanh(const Tensor& a) { return activation_op<Activation::Tanh>(a, 0.0); }
Tensor clamp(const Tensor& a, double lo, double hi) {
    if (!(lo <= hi)) fail("op 'clamp': lo (", lo, ") must be <= hi (", hi, ")");
    return unary<Clamp>(a, lo, hi);
}

Activation parse_activation(std::string_view name) {
    for (Activation a : {Activation::None, Activation::ReLU, Activation::LeakyReLU,
                         Activation::Sigmoid, Activation::Tanh, Activation::Softplus})
        if (name == activation_name(a)) return a;
    fail("unknown activation '", name,
         "' (expected none, relu, leaky_relu, sigmoid, tanh or softplus)");
}

Tensor activate(const Tensor& a, Activation act, double leaky_slope) {
    switch (act) {
        case Activation::None: return a;
        case Activation::ReLU: return relu(a);
        case Activation::LeakyReLU: return leaky_relu(a, leaky_slope);
        case Activation::Sigmoid: return sigmoid(a);
        case Activation::Tanh: return tanh(a);
        case Activation::Softplus: return softplus(a);
    }
    return a;
}

}  // namespace lsf::ad
