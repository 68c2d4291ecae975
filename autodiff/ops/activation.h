// Internal: the activation kernels shared by the unary ops (relu, leaky_relu, sigmoid, tanh,
// softplus) and the fused linear layer, so both give bit-identical values. Vectorised with Eigen
// arrays (glibc's scalar tanhf / expm1f cost more than the GEMM of a 32-wide layer).
// Derivatives are written in terms of the output y.
#pragma once

#include "autodiff/ops.h"

#include <Eigen/Core>

namespace lsf::ad::detail {

template <typename T>
using ArrayMap = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;
template <typename T>
using ConstArrayMap = Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>;

// y = act(z); y may alias z.
template <typename T>
void activation_forward(Activation act, T slope, const T* z_ptr, T* y_ptr, int64_t n) {
    ConstArrayMap<T> z(z_ptr, n);
    ArrayMap<T> y(y_ptr, n);
    switch (act) {
        case Activation::None:
            if (y_ptr != z_ptr) y = z;
            break;
        case Activation::ReLU: y = z.max(T(0)); break;
        case Activation::LeakyReLU:
            // max / min vectorise (select() does not in Eigen 3.4); exact: one term is 0.
            y = z.max(T(0)) + slope * z.min(T(0));
            break;
        case Activation::Sigmoid: {
            // e = e^-|z| <= 1 never overflows; 1 / (1 + e) for z >= 0, e / (1 + e) below.
            Eigen::Array<T, 1024, 1> e, r;
            for (int64_t b = 0; b < n; b += 1024) {
                const int64_t m = std::min<int64_t>(1024, n - b);
                e.head(m) = (-z.segment(b, m).abs()).exp();
                r.head(m) = (T(1) + e.head(m)).inverse();
                for (int64_t i = 0; i < m; ++i) {  // branch-free select, as in rect below
                    const bool pos = z_ptr[b + i] >= T(0);
                    y_ptr[b + i] = pos * r[i] + (!pos) * (e[i] * r[i]);
                }
            }
            break;
        }
        case Activation::Tanh: y = z.tanh(); break;
        case Activation::Softplus: {
            // max(z, 0) + log1p(e^-|z|)
            Eigen::Array<T, 1024, 1> t;
            for (int64_t b = 0; b < n; b += 1024) {
                const int64_t m = std::min<int64_t>(1024, n - b);
                t.head(m) = (-z.segment(b, m).abs()).exp().log1p();
                y.segment(b, m) = z.segment(b, m).max(T(0)) + t.head(m);
            }
            break;
        }
    }
}

// dz (+)= dy * act'(y), act' from the output y. accumulate: += into dz, else =.
template <typename T>
void activation_backward(Activation act, T slope, const T* y_ptr, const T* dy_ptr, T* dz_ptr,
                         int64_t n, bool accumulate) {
    ConstArrayMap<T> y(y_ptr, n), dy(dy_ptr, n);
    ArrayMap<T> dz(dz_ptr, n);
    auto put = [&](const auto& expr) {
        if (accumulate)
            dz += expr;
        else
            dz = expr;
    };
    // The rectifiers as branch-free loops: select() is scalar in Eigen 3.4, and GCC will not
    // if-convert a float select under -ftrapping-math, but it vectorises the mask arithmetic.
    // Exact for finite gradients (g * 1 + 0 or g * 0 + below * g); non-finite ones stay
    // non-finite. below = 0 for relu, slope for leaky relu.
    auto rect = [&](T below) {
        if (accumulate) {
            for (int64_t i = 0; i < n; ++i) {
                const T g = dy_ptr[i], h = below * g;
                const bool pos = y_ptr[i] > T(0);
                dz_ptr[i] += pos * g + (!pos) * h;
            }
        } else {
            for (int64_t i = 0; i < n; ++i) {
                const T g = dy_ptr[i], h = below * g;
                const bool pos = y_ptr[i] > T(0);
                dz_ptr[i] = pos * g + (!pos) * h;
            }
        }
    };
    switch (act) {
        case Activation::None: put(dy); break;
        case Activation::ReLU: rect(T(0)); break;
        case Activation::LeakyReLU: rect(slope); break;
        case Activation::Sigmoid: put(dy * y * (T(1) - y)); break;
        case Activation::Tanh: put(dy * (T(1) - y * y)); break;
        // d softplus / dz = sigmoid(z) = 1 - e^-y, via expm1 for accuracy when y is tiny.
        case Activation::Softplus: put(-dy * (-y).expm1()); break;
    }
}

}  // namespace lsf::ad::detail
