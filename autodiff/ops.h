// The op set: each op is one forward and one vector-Jacobian product (VJP), side by side in
// autodiff/ops/*.cpp; composites (sub, mean, the losses' building blocks) reuse primitives.
//
// Conventions for every op:
//  - Inputs of one op share a dtype (f32 or f64); a mismatch throws naming the op. cast()
//    converts explicitly.
//  - Broadcasting (add, sub, mul, div, pow and the losses' targets do not broadcast): shapes are
//    right-aligned; each pair of dims must be equal or one of them 1, which stretches. The
//    output has the larger rank. Gradients are reduced back with sum_to_shape. Nothing else
//    broadcasts.
//  - Axes may be negative (-1 is the last).
//  - Kinks (relu at 0, abs at 0, clamp at its bounds, leaky_relu at 0, the L1 / Huber switch
//    points) take the one-sided derivative of the branch that includes the point: relu'(0) = 0,
//    abs'(0) = 0, clamp' = 1 on [lo, hi].
//  - Outputs of an op on a tape come from the tape arena (see autodiff/tensor.h for lifetime);
//    with no tape among the inputs the op runs eagerly into heap tensors.
#pragma once

#include "autodiff/tensor.h"

#include <cstdint>
#include <initializer_list>
#include <span>
#include <string_view>
#include <vector>

namespace lsf::ad {

// ---- elementwise, binary with broadcasting
Tensor add(const Tensor& a, const Tensor& b);
Tensor sub(const Tensor& a, const Tensor& b);
Tensor mul(const Tensor& a, const Tensor& b);
Tensor div(const Tensor& a, const Tensor& b);
Tensor pow(const Tensor& a, const Tensor& b);      // a^b for a > 0 (d/db uses log a)
Tensor maximum(const Tensor& a, const Tensor& b);  // ties send the gradient to a
Tensor minimum(const Tensor& a, const Tensor& b);  // ties send the gradient to a

// ---- elementwise with a scalar
Tensor add(const Tensor& a, double s);
Tensor mul(const Tensor& a, double s);
Tensor rsub(const Tensor& a, double s);  // s - a
Tensor rdiv(const Tensor& a, double s);  // s / a
Tensor pow(const Tensor& a, double p);   // a^p; a > 0 unless p is a non-negative integer

// ---- elementwise, unary
Tensor neg(const Tensor& a);
Tensor exp(const Tensor& a);
Tensor log(const Tensor& a);   // natural log, a > 0
Tensor sqrt(const Tensor& a);  // a > 0 for a finite gradient
Tensor sin(const Tensor& a);
Tensor cos(const Tensor& a);
Tensor abs(const Tensor& a);
Tensor square(const Tensor& a);
Tensor relu(const Tensor& a);
Tensor leaky_relu(const Tensor& a, double slope = 0.01);  // slope >= 0
// softplus(a) = log(1 + e^a), computed as max(a, 0) + log1p(e^-|a|): no overflow for any a.
Tensor softplus(const Tensor& a);
Tensor sigmoid(const Tensor& a);  // 1 / (1 + e^-a), stable for either sign
Tensor tanh(const Tensor& a);
Tensor clamp(const Tensor& a, double lo, double hi);  // lo <= hi

enum class Activation : uint8_t { None, ReLU, LeakyReLU, Sigmoid, Tanh, Softplus };
// "none", "relu", "leaky_relu", "sigmoid", "tanh", "softplus"
constexpr const char* activation_name(Activation a) {
    switch (a) {
        case Activation::None: return "none";
        case Activation::ReLU: return "relu";
        case Activation::LeakyReLU: return "leaky_relu";
        case Activation::Sigmoid: return "sigmoid";
        case Activation::Tanh: return "tanh";
        case Activation::Softplus: return "softplus";
    }
    return "?";
}
Activation parse_activation(std::string_view name);  // throws on an unknown name
Tensor activate(const Tensor& a, Activation act, double leaky_slope = 0.01);

// ---- shape
Tensor reshape(const Tensor& a, const Shape& shape);       // same numel; no copy
Tensor expand(const Tensor& a, const Shape& shape);        // broadcast copy (rule above)
Tensor sum_to_shape(const Tensor& a, const Shape& shape);  // inverse of expand: sums stretched dims
Tensor concat(std::span<const Tensor> parts, int axis);    // same shape except along axis
Tensor concat(std::initializer_list<Tensor> parts, int axis);
Tensor slice(const Tensor& a, int axis, int64_t begin, int64_t end);  // [begin, end) along axis
// out[..., j, ...] = a[..., index[j], ...] along axis; indices may repeat (gradients add up).
Tensor gather(const Tensor& a, int axis, std::span<const int64_t> index);
Tensor cast(const Tensor& a, DType dtype);
Tensor detach(const Tensor& a);  // same values, no gradient (stop-gradient)

// ---- reductions
Tensor sum(const Tensor& a);  // all elements -> rank 0
Tensor sum(const Tensor& a, std::span<const int> axes, bool keepdim = false);
Tensor sum(const Tensor& a, std::initializer_list<int> axes, bool keepdim = false);
Tensor mean(const Tensor& a);
Tensor mean(const Tensor& a, std::span<const int> axes, bool keepdim = false);
Tensor mean(const Tensor& a, std::initializer_list<int> axes, bool keepdim = false);

// ---- linear algebra (Eigen GEMM on the raw buffers, rows split across threads)
Tensor matmul(const Tensor& a, const Tensor& b);  // [M, K] x [K, N] -> [M, N]
// Fused y = act(x W^T + b): x [B, in], W [out, in] (row-major, PyTorch layout), b [out] or an
// undefined Tensor for no bias. Saves only y: every activation's derivative is a function of
// its output, so backward needs no pre-activation buffer.
Tensor linear(const Tensor& x, const Tensor& W, const Tensor& b, Activation act = Activation::None,
              double leaky_slope = 0.01);

// ---- encodings
// Fourier features of x [B, D] with F frequencies w_k = 2^k pi (k = 0..F-1). Output
// [B, (include_input ? D : 0) + 2 F D]; row layout: the D inputs (if included), then for
// k = 0..F-1, for d = 0..D-1: sin(w_k x_d), cos(w_k x_d) adjacent. (NeRF positional encoding,
// ordered so one frequency's features are contiguous.)
Tensor fourier_features(const Tensor& x, int num_frequencies, bool include_input = false);
// Real orthonormal spherical harmonics of unit directions d [B, 3] up to `degree` (0..2), output
// [B, (degree + 1)^2] in the order (l, m) = (0,0), (1,-1), (1,0), (1,1), (2,-2), ..., (2,2):
//   Y00 = 0.282095; Y1-1 = 0.488603 y, Y10 = 0.488603 z, Y11 = 0.488603 x;
//   Y2-2 = 1.092548 xy, Y2-1 = 1.092548 yz, Y20 = 0.315392 (3z^2 - 1), Y21 = 1.092548 xz,
//   Y22 = 0.546274 (x^2 - y^2)
// with x, y, z the components as given (DESIGN.md 4.2; no Condon-Shortley phase). The input is
// not renormalised: the gradient is that of these polynomials.
Tensor sh_basis(const Tensor& dirs, int degree);

// ---- losses: the mean over all elements, a rank-0 tensor. pred and target share a shape.
Tensor l1_loss(const Tensor& pred, const Tensor& target);  // mean |p - t|
Tensor l2_loss(const Tensor& pred, const Tensor& target);  // mean (p - t)^2
// Relative L2 for HDR targets (Lehtinen et al. 2018, Noise2Noise): mean (p - t)^2 / (p^2 + eps)
// with the denominator's p held constant (no gradient through it), so noisy targets are learnt
// in expectation. Gradient w.r.t. p: 2 (p - t) / (p^2 + eps) / n.
Tensor relative_l2_loss(const Tensor& pred, const Tensor& target, double eps = 1e-2);
// Huber: mean of 0.5 d^2 for |d| <= delta, delta (|d| - 0.5 delta) beyond; d = p - t.
Tensor huber_loss(const Tensor& pred, const Tensor& target, double delta = 1.0);

// ---- operators
inline Tensor operator+(const Tensor& a, const Tensor& b) { return add(a, b); }
inline Tensor operator-(const Tensor& a, const Tensor& b) { return sub(a, b); }
inline Tensor operator*(const Tensor& a, const Tensor& b) { return mul(a, b); }
inline Tensor operator/(const Tensor& a, const Tensor& b) { return div(a, b); }
inline Tensor operator-(const Tensor& a) { return neg(a); }
inline Tensor operator+(const Tensor& a, double s) { return add(a, s); }
inline Tensor operator+(double s, const Tensor& a) { return add(a, s); }
inline Tensor operator-(const Tensor& a, double s) { return add(a, -s); }
inline Tensor operator-(double s, const Tensor& a) { return rsub(a, s); }
inline Tensor operator*(const Tensor& a, double s) { return mul(a, s); }
inline Tensor operator*(double s, const Tensor& a) { return mul(a, s); }
inline Tensor operator/(const Tensor& a, double s) { return mul(a, 1.0 / s); }
inline Tensor operator/(double s, const Tensor& a) { return rdiv(a, s); }

// The broadcast shape of a and b under the rule above; throws naming `op` if incompatible.
Shape broadcast_shapes(const Shape& a, const Shape& b, const char* op = "broadcast");

}  // namespace lsf::ad
