// Custom fused ops: how another library adds an op with its own forward and VJP.
//
// Subclass CustomOp, then call apply_op(op, inputs). The op takes N input tensors (any shapes and
// dtypes it accepts), produces one or more outputs, and its VJP adds into the gradient of each
// input that needs one. It is recorded on the tape like a built-in op, so it composes with
// everything in autodiff/ops.h, NoGrad and gradcheck (autodiff/gradcheck.h).
//
// Contract:
//  - output_specs(inputs) validates the inputs (throw lsf::ad::Error naming the op and what was
//    expected) and returns each output's shape and dtype.
//  - forward(ctx) writes every element of every output (they start uninitialised). It may keep
//    per-call state for backward with ctx.save<T>(n), once per call (arena memory; the inputs
//    and outputs themselves are always available in backward, so save only what is extra).
//  - vjp(ctx) receives the output gradients (zeros for outputs nobody used) and must ADD
//    (+=, never =) into ctx.input_grad(i) for each i with ctx.needs_input_grad(i): an input
//    may appear twice, or also feed other ops. An op without a VJP returns has_vjp() false;
//    backward through it then throws naming the op.
//  - The op object must outlive the step's backward(); pass a shared_ptr to have the tape keep
//    it alive. It is const: per-call values go in the inputs or in save().
//  - Use lsf::ad::parallel_chunks (autodiff/threading.h) for threads: fixed chunks keep results
//    bit-identical run to run.
//
// Example: y = a * b (elementwise, f64), written by hand.
//
//   struct MulOp : lsf::ad::CustomOp {
//       const char* name() const override { return "my_mul"; }
//       std::vector<OutputSpec> output_specs(std::span<const TensorView> in) const override {
//           if (in.size() != 2 || in[0].shape != in[1].shape) lsf::ad::detail::fail("my_mul: ...");
//           return {{in[0].shape, in[0].dtype}};
//       }
//       void forward(ForwardContext& ctx) const override {
//           const double* a = ctx.input(0).as<double>();
//           const double* b = ctx.input(1).as<double>();
//           double* y = ctx.output(0).as<double>();
//           for (int64_t i = 0; i < ctx.output(0).numel(); ++i) y[i] = a[i] * b[i];
//       }
//       void vjp(BackwardContext& ctx) const override {
//           const double* g = ctx.output_grad(0).as<double>();
//           for (int k = 0; k < 2; ++k) {
//               if (!ctx.needs_input_grad(k)) continue;
//               const double* other = ctx.input(1 - k).as<double>();
//               double* gk = ctx.input_grad(k).as<double>();
//               for (int64_t i = 0; i < ctx.input(k).numel(); ++i) gk[i] += g[i] * other[i];
//           }
//       }
//   };
//   static const MulOp kMyMul;
//   Tensor y = lsf::ad::apply_op1(kMyMul, {a, b});
#pragma once

#include "autodiff/tape.h"
#include "autodiff/tensor.h"

#include <initializer_list>
#include <memory>
#include <span>
#include <vector>

namespace lsf::ad {

// Read-only look at a tensor's buffer.
struct TensorView {
    const void* data = nullptr;
    Shape shape;
    DType dtype = DType::F32;
    int64_t numel() const { return shape.numel(); }
    template <typename T>
    const T* as() const {
        if (dtype_of<T>() != dtype)
            detail::fail("custom op: reading a ", dtype_name(dtype), " tensor ", shape.str(),
                         " as ", dtype_name(dtype_of<T>()));
        return static_cast<const T*>(data);
    }
};

// Writable look at an output or a gradient buffer.
struct MutableTensorView {
    void* data = nullptr;
    Shape shape;
    DType dtype = DType::F32;
    int64_t numel() const { return shape.numel(); }
    template <typename T>
    T* as() const {
        if (dtype_of<T>() != dtype)
            detail::fail("custom op: writing a ", dtype_name(dtype), " tensor ", shape.str(),
                         " as ", dtype_name(dtype_of<T>()));
        return static_cast<T*>(data);
    }
};

struct OutputSpec {
    Shape shape;
    DType dtype = DType::F32;
};

class ForwardContext {
public:
    int num_inputs() const { return static_cast<int>(inputs_.size()); }
    const TensorView& input(int i) const;
    int num_outputs() const { return static_cast<int>(outputs_.size()); }
    const MutableTensorView& output(int k) const;
    // Per-call state for backward (uninitialised), once per call.
    template <typename T>
    std::span<T> save(int64_t count) {
        return {static_cast<T*>(save_bytes(static_cast<size_t>(count) * sizeof(T))),
                static_cast<size_t>(count)};
    }
    void* save_bytes(size_t bytes);

private:
    friend std::vector<Tensor> apply_op(const CustomOp&, std::span<const Tensor>);
    ForwardContext(std::span<const TensorView> in, std::span<const MutableTensorView> out,
                   detail::OpBuilder& builder)
        : inputs_(in), outputs_(out), builder_(builder) {}
    std::span<const TensorView> inputs_;
    std::span<const MutableTensorView> outputs_;
    detail::OpBuilder& builder_;
    bool saved_ = false;
};

class BackwardContext {
public:
    int num_inputs() const;
    TensorView input(int i) const;
    int num_outputs() const;
    TensorView output(int k) const;
    TensorView output_grad(int k) const;  // zeros if nothing consumed output k
    bool needs_input_grad(int i) const;
    MutableTensorView input_grad(int i) const;  // throws unless needs_input_grad(i); ADD into it
    template <typename T>
    std::span<const T> saved() const {
        return {static_cast<const T*>(saved_data()), saved_size() / sizeof(T)};
    }
    template <typename T>
    T* scratch(int64_t count) const {
        return vjp_.scratch<T>(count);
    }  // uninitialised

    explicit BackwardContext(detail::VjpContext& vjp) : vjp_(vjp) {}

private:
    const void* saved_data() const;
    size_t saved_size() const;
    detail::VjpContext& vjp_;
};

class CustomOp {
public:
    virtual ~CustomOp() = default;
    virtual const char* name() const = 0;  // used in every error about this op
    virtual std::vector<OutputSpec> output_specs(std::span<const TensorView> inputs) const = 0;
    virtual void forward(ForwardContext& ctx) const = 0;
    virtual bool has_vjp() const { return true; }
    virtual void vjp(BackwardContext& ctx) const;  // default: throws "no VJP rule"
};

// Runs the op; records it when an input is tracked. Outputs are in output_specs order.
std::vector<Tensor> apply_op(const CustomOp& op, std::span<const Tensor> inputs);
std::vector<Tensor> apply_op(std::shared_ptr<const CustomOp> op, std::span<const Tensor> inputs);
// Single-output convenience.
Tensor apply_op1(const CustomOp& op, std::initializer_list<Tensor> inputs);
Tensor apply_op1(const CustomOp& op, std::span<const Tensor> inputs);

}  // namespace lsf::ad
