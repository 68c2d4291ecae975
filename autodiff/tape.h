// Tape: define-by-run reverse-mode recording, one step at a time.
//
// Every op (autodiff/ops.h) whose inputs include a tracked tensor appends one node to the tape
// of its inputs: the op, its inputs (by tape value index, never by closure) and a few saved
// scalars. Outputs, gradients and scratch buffers come from the tape's Arena, which reset()
// rewinds once per step; parameters (autodiff/parameter.h) live outside it and receive their
// gradients by accumulation (+=) into Parameter::grad.
//
// Usage, one training step:
//
//   lsf::ad::ParameterSet params;
//   lsf::ad::MLP mlp(params, "mlp", {.widths = {2, 32, 32, 1}}, /*seed=*/1);
//   lsf::ad::Adam adam(params, {.lr = 1e-3});
//   lsf::ad::Tape tape;
//   for (int step = 0; step < n; ++step) {
//       tape.reset();                                  // invalidates last step's tensors
//       Tensor y = mlp.forward(tape, x_batch);         // x_batch: a heap Tensor, used as is
//       Tensor loss = lsf::ad::l2_loss(y, y_batch);
//       params.zero_grad();
//       tape.backward(loss);                           // grads += d loss / d params
//       adam.step();                                   // skipped if a grad is NaN/Inf
//   }
//   { lsf::ad::NoGrad eval(tape); Tensor y = mlp.forward(tape, x_test); }   // nothing recorded
//
// Rules: an op takes its tape from its inputs (all inputs on one tape, or none: then it runs
// eagerly into heap memory and records nothing). Heap tensors used as inputs are referenced,
// not copied (the tape keeps their storage alive until reset()). backward() runs once per
// recording. A node whose op has no VJP rule throws at backward naming the op. Not thread-safe:
// one tape per thread; the ops themselves parallelise internally.
#pragma once

#include "autodiff/arena.h"
#include "autodiff/parameter.h"
#include "autodiff/tensor.h"

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <vector>

namespace lsf::ad {

class CustomOp;
class Tape;

namespace detail {

class VjpContext;
using VjpFn = void (*)(VjpContext&);

// A built-in primitive: its name (for errors) and its vector-Jacobian product. vjp == nullptr
// means "no rule": backward through it throws naming the op. fresh_grads: the rule handles
// VjpContext::overwrite(k), so the tape may skip zeroing an input gradient this node writes first.
struct OpDef {
    const char* name;
    VjpFn vjp;
    bool fresh_grads = false;
};

// An input as the node saw it: tracked values by index, constants by pointer.
struct InputRef {
    const void* data;
    Shape shape;
    DType dtype;
    int32_t value;  // -1: constant (no gradient)
};

struct Value {
    void* data;
    void* grad;  // null until backward reaches it; for parameters, Parameter::grad
    Shape shape;
    DType dtype;
    int32_t producer;  // node index; -1 for a leaf
};

struct Node {
    const OpDef* op = nullptr;
    const CustomOp* custom = nullptr;  // set for custom ops (op is then the custom-op trampoline)
    uint32_t in_begin = 0, in_count = 0;
    uint32_t out_begin = 0, out_count = 0;
    double f[4] = {};             // saved scalars (slopes, exponents, ...)
    int64_t i[4] = {};            // saved integers (axes, offsets, ...)
    const void* saved = nullptr;  // arena buffer saved by the forward (indices, custom state)
    size_t saved_bytes = 0;
};

// What a VJP rule sees. In-grads are zero-initialised (or already hold other contributions):
// rules must accumulate with +=, which is what makes a tensor used twice come out right.
class VjpContext {
public:
    VjpContext(Tape& tape, const Node& node, uint64_t overwrite_mask = 0);

    const Node& node() const { return node_; }
    int num_inputs() const { return static_cast<int>(node_.in_count); }
    int num_outputs() const { return static_cast<int>(node_.out_count); }
    const InputRef& input(int k) const;
    template <typename T>
    const T* in(int k) const {
        return static_cast<const T*>(input(k).data);
    }
    bool needs_grad(int k) const { return input(k).value >= 0; }
    // True when in_grad(k) is uninitialised and this rule must write (=) every element of it:
    // only for ops with OpDef::fresh_grads, when this node is the first to reach input k and
    // lists it once. Otherwise the rule accumulates (+=).
    bool overwrite(int k) const { return k < 64 && ((overwrite_mask_ >> k) & 1); }
    void* in_grad_raw(int k) const;  // null if !needs_grad(k)
    template <typename T>
    T* in_grad(int k) const {
        return static_cast<T*>(in_grad_raw(k));
    }
    const Value& output(int k = 0) const;
    template <typename T>
    const T* out(int k = 0) const {
        return static_cast<const T*>(output(k).data);
    }
    template <typename T>
    const T* out_grad(int k = 0) const {
        return static_cast<const T*>(output(k).grad);
    }
    template <typename T>
    T* scratch(int64_t count) const;  // uninitialised arena memory
    Tape& tape() const { return tape_; }

private:
    Tape& tape_;
    const Node& node_;
    uint64_t overwrite_mask_;
};

class OpBuilder;

}  // namespace detail

struct TapeStats {
    size_t arena_bytes_reserved = 0;
    size_t arena_step_peak_bytes = 0;
    size_t arena_peak_bytes = 0;
    size_t nodes = 0;
    size_t values = 0;
    size_t node_capacity = 0;  // grows only when a step records more nodes than any before
    size_t value_capacity = 0;
};

class Tape {
public:
    explicit Tape(size_t arena_bytes = size_t{1} << 20);
    Tape(const Tape&) = delete;
    Tape& operator=(const Tape&) = delete;

    // Forgets the recording and rewinds the arena; every tensor of the step becomes invalid.
    void reset();
    uint32_t generation() const { return generation_; }

    // A parameter as a graph input: tracked (gradients go to p.grad) when p.trainable and
    // gradients are enabled, otherwise a constant. No copy.
    Tensor param(Parameter& p);
    // A constant view of `t` on this tape (no copy; heap storage is kept alive until reset()).
    Tensor constant(const Tensor& t);
    // Arena tensors not tracked for gradients.
    Tensor empty(const Shape& shape, DType dtype = DType::F32);
    Tensor zeros(const Shape& shape, DType dtype = DType::F32);
    Tensor full(const Shape& shape, double value, DType dtype = DType::F32);
    Tensor copy(const Tensor& t);

    // Reverse pass from a scalar (numel() == 1), seeded with d loss / d loss = seed.
    void backward(const Tensor& loss, double seed = 1.0);
    // Vector-Jacobian product from any tracked output: seeds its gradient with output_grad
    // (same shape and dtype). Used by gradcheck.
    void backward(const Tensor& output, const Tensor& output_grad);

    // After backward: the gradient reaching a tracked tensor of this step (an untracked arena
    // view), or an undefined Tensor if none reached it.
    Tensor grad(const Tensor& t) const;

    bool grad_enabled() const { return grad_enabled_; }
    void set_grad_enabled(bool on) { grad_enabled_ = on; }
    TapeStats stats() const;
    Arena& arena() { return arena_; }

    // Throws unless t is defined and, if it is on a tape, on this one and of this step.
    void check_input(const Tensor& t, const char* op) const;
    // Keeps `object` alive until reset() (custom ops passed by shared_ptr).
    void retain(std::shared_ptr<const void> object) { retained_.push_back(std::move(object)); }

private:
    friend class detail::OpBuilder;
    friend class detail::VjpContext;

    void* alloc_zeroed(size_t bytes);
    void run_backward(int32_t start_value);

    Arena arena_;
    std::vector<detail::Node> nodes_;
    std::vector<detail::Value> values_;
    std::vector<detail::InputRef> inputs_;
    std::vector<std::shared_ptr<const void>> retained_;  // heap inputs and custom ops in use
    uint32_t generation_ = 1;
    bool grad_enabled_ = true;
    bool backward_done_ = false;
};

// Disables recording on a tape for its lifetime (evaluation, inference). Ops still run, their
// outputs still come from the arena.
class NoGrad {
public:
    explicit NoGrad(Tape& tape) : tape_(tape), previous_(tape.grad_enabled()) {
        tape.set_grad_enabled(false);
    }
    ~NoGrad() { tape_.set_grad_enabled(previous_); }
    NoGrad(const NoGrad&) = delete;
    NoGrad& operator=(const NoGrad&) = delete;

private:
    Tape& tape_;
    bool previous_;
};

namespace detail {

// How every op enters the tape: validates the inputs, picks the tape (or eager mode), allocates
// outputs and, when any input is tracked and gradients are enabled, appends the node.
//
//   OpBuilder b(kExpDef, {&x});
//   Tensor y = b.output(x.shape(), x.dtype());
//   ... compute y ...
//   return b.finish(y);
class OpBuilder {
public:
    OpBuilder(const OpDef& op, std::initializer_list<const Tensor*> inputs);
    OpBuilder(const OpDef& op, std::span<const Tensor* const> inputs);  // caller keeps the array
    OpBuilder(const OpBuilder&) = delete;
    OpBuilder& operator=(const OpBuilder&) = delete;

    const char* name() const { return op_.name; }
    Tape* tape() const { return tape_; }
    bool recording() const { return recording_; }
    Tensor output(const Shape& shape, DType dtype);  // uninitialised
    void* scratch(size_t bytes);                     // lives as long as the node
    Node& node() { return node_; }                   // fill f / i / saved before finish
    Tensor finish(Tensor out);
    void finish(std::span<Tensor> outs);

private:
    void init(std::span<const Tensor* const> inputs);

    const OpDef& op_;
    const Tensor* small_[4] = {};  // initializer_list inputs are copied here (its array dies)
    std::span<const Tensor* const> inputs_;
    Tape* tape_ = nullptr;
    bool recording_ = false;
    Node node_;
    std::vector<std::shared_ptr<void>> eager_scratch_;
};

template <typename T>
T* VjpContext::scratch(int64_t count) const {
    return tape_.arena().allocate<T>(count);
}

}  // namespace detail
}  // namespace lsf::ad
