#include "autodiff/tape.h"

#include "autodiff/threading.h"

#include <cstring>

namespace lsf::ad {

using detail::fail;
using detail::InputRef;
using detail::Node;
using detail::Value;

Tape::Tape(size_t arena_bytes) : arena_(arena_bytes) {}

void Tape::reset() {
    nodes_.clear();
    values_.clear();
    inputs_.clear();
    retained_.clear();
    arena_.reset();
    ++generation_;
    backward_done_ = false;
}

void Tape::check_input(const Tensor& t, const char* op) const {
    if (!t.defined()) fail("op '", op, "': an input is an undefined tensor");
    if (t.tape() && t.tape() != this) fail("op '", op, "': inputs come from different tapes");
    if (t.tape() == this && t.generation() != generation_)
        fail("op '", op, "': input ", t.shape().str(),
             " is from a previous step (the tape was reset since it was made)");
}

Tensor Tape::param(Parameter& p) {
    if (!p.value.defined()) fail("Tape::param: parameter '", p.name, "' has no value");
    if (!p.grad.defined() || p.grad.shape() != p.value.shape() || p.grad.dtype() != p.value.dtype())
        fail("Tape::param: parameter '", p.name, "' has a gradient of shape ",
             p.grad.defined() ? p.grad.shape().str() : std::string("(none)"), ", expected ",
             p.value.shape().str());
    if (!p.trainable || !grad_enabled_)
        return TensorAccess::make(p.value.raw_data(), p.value.shape(), p.value.dtype(), this, -1,
                                  generation_);
    const auto id = static_cast<int32_t>(values_.size());
    values_.push_back(
        Value{p.value.raw_data(), p.grad.raw_data(), p.value.shape(), p.value.dtype(), -1});
    return TensorAccess::make(p.value.raw_data(), p.value.shape(), p.value.dtype(), this, id,
                              generation_);
}

Tensor Tape::constant(const Tensor& t) {
    check_input(t, "constant");
    if (const auto& owner = TensorAccess::owner(t)) retained_.push_back(owner);
    return TensorAccess::make(const_cast<void*>(t.raw_data()), t.shape(), t.dtype(), this, -1,
                              generation_);
}

Tensor Tape::empty(const Shape& shape, DType dtype) {
    void* p = arena_.allocate(static_cast<size_t>(shape.numel()) * dtype_size(dtype));
    return TensorAccess::make(p, shape, dtype, this, -1, generation_);
}

Tensor Tape::zeros(const Shape& shape, DType dtype) {
    Tensor t = empty(shape, dtype);
    std::memset(t.raw_data(), 0, t.nbytes());
    return t;
}

Tensor Tape::full(const Shape& shape, double value, DType dtype) {
    Tensor t = empty(shape, dtype);
    t.fill(value);
    return t;
}

Tensor Tape::copy(const Tensor& t) {
    check_input(t, "copy");
    Tensor c = empty(t.shape(), t.dtype());
    if (t.nbytes()) std::memcpy(c.raw_data(), t.raw_data(), t.nbytes());
    return c;
}

void* Tape::alloc_zeroed(size_t bytes) {
    auto* p = static_cast<std::byte*>(arena_.allocate(bytes));
    // Parallel memset: gradient buffers of big batches are megabytes.
    constexpr int64_t kChunk = int64_t{1} << 20;
    parallel_chunks(static_cast<int64_t>(bytes), kChunk, [&](int64_t, int64_t b, int64_t e) {
        std::memset(p + b, 0, static_cast<size_t>(e - b));
    });
    return p;
}

void Tape::backward(const Tensor& loss, double seed) {
    check_input(loss, "backward");
    if (loss.numel() != 1)
        fail("Tape::backward: the loss must be a scalar (one element), its shape is ",
             loss.shape().str(), "; use backward(output, output_grad) for a VJP");
    Tensor g = Tensor::full(loss.shape(), seed, loss.dtype());
    backward(loss, g);
}

void Tape::backward(const Tensor& output, const Tensor& output_grad) {
    check_input(output, "backward");
    if (output.tape() != this)
        fail(
            "Tape::backward: the output is not on this tape (was it computed under NoGrad or "
            "from constants only?)");
    if (!output.requires_grad())
        fail("Tape::backward: the output ", output.shape().str(),
             " does not depend on any trainable parameter (or was computed under NoGrad)");
    if (!output_grad.defined() || output_grad.shape() != output.shape() ||
        output_grad.dtype() != output.dtype())
        fail("Tape::backward: output_grad must have shape ", output.shape().str(), " and dtype ",
             dtype_name(output.dtype()));
    if (backward_done_)
        fail("Tape::backward: called twice on one recording; reset() the tape and record again");
    backward_done_ = true;

    Value& v = values_[static_cast<size_t>(output.value_id())];
    if (!v.grad) v.grad = alloc_zeroed(output.nbytes());
    dispatch(output.dtype(), [&](auto tag) {
        using T = decltype(tag);
        T* g = static_cast<T*>(v.grad);
        const T* s = static_cast<const T*>(output_grad.raw_data());
        for (int64_t i = 0; i < output.numel(); ++i) g[i] += s[i];
    });
    run_backward(output.value_id());
}

void Tape::run_backward(int32_t start_value) {
    const int32_t start_node = values_[static_cast<size_t>(start_value)].producer;
    // Nodes were appended in execution order, which is a topological order; walking it backwards
    // visits every consumer before its producers.
    for (int32_t n = start_node; n >= 0; --n) {
        const Node& node = nodes_[static_cast<size_t>(n)];
        bool reached = false;
        for (uint32_t k = 0; k < node.out_count; ++k)
            reached |= values_[node.out_begin + k].grad != nullptr;
        if (!reached) continue;
        if (!node.op->vjp)
            fail("Tape::backward: op '", node.op->name,
                 "' has no VJP rule, but a gradient flows through it");
        for (uint32_t k = 0; k < node.out_count; ++k) {
            Value& out = values_[node.out_begin + k];
            if (!out.grad)
                out.grad =
                    alloc_zeroed(static_cast<size_t>(out.shape.numel()) * dtype_size(out.dtype));
        }
        uint64_t overwrite = 0;
        for (uint32_t k = 0; k < node.in_count; ++k) {
            const InputRef& in = inputs_[node.in_begin + k];
            if (in.value < 0) continue;
            Value& iv = values_[static_cast<size_t>(in.value)];
            if (iv.grad) continue;
            const size_t bytes = static_cast<size_t>(iv.shape.numel()) * dtype_size(iv.dtype);
            bool listed_once = true;
            for (uint32_t j = 0; j < node.in_count; ++j)
                listed_once &= j == k || inputs_[node.in_begin + j].value != in.value;
            if (node.op->fresh_grads && k < 64 && listed_once) {
                // The rule writes every element first: skip the memset.
                iv.grad = arena_.allocate(bytes);
                overwrite |= uint64_t{1} << k;
            } else {
                iv.grad = alloc_zeroed(bytes);
            }
        }
        detail::VjpContext ctx(*this, node, overwrite);
        node.op->vjp(ctx);
    }
}

Tensor Tape::grad(const Tensor& t) const {
    check_input(t, "grad");
    if (t.tape() != this || !t.requires_grad()) return {};
    const Value& v = values_[static_cast<size_t>(t.value_id())];
    if (!v.grad) return {};
    return TensorAccess::make(v.grad, v.shape, v.dtype, const_cast<Tape*>(this), -1, generation_);
}

TapeStats Tape::stats() const {
    TapeStats s;
    s.arena_bytes_reserved = arena_.bytes_reserved();
    s.arena_step_peak_bytes = arena_.step_peak_bytes();
    s.arena_peak_bytes = arena_.peak_bytes();
    s.nodes = nodes_.size();
    s.values = values_.size();
    s.node_capacity = nodes_.capacity();
    s.value_capacity = values_.capacity();
    return s;
}

namespace detail {

VjpContext::VjpContext(Tape& tape, const Node& node, uint64_t overwrite_mask)
    : tape_(tape), node_(node), overwrite_mask_(overwrite_mask) {}

const InputRef& VjpContext::input(int k) const {
    return tape_.inputs_[node_.in_begin + static_cast<uint32_t>(k)];
}

void* VjpContext::in_grad_raw(int k) const {
    const InputRef& in = input(k);
    return in.value < 0 ? nullptr : tape_.values_[static_cast<size_t>(in.value)].grad;
}

const Value& VjpContext::output(int k) const {
    return tape_.values_[node_.out_begin + static_cast<uint32_t>(k)];
}

OpBuilder::OpBuilder(const OpDef& op, std::initializer_list<const Tensor*> inputs) : op_(op) {
    if (inputs.size() > 4) fail("op '", op.name, "': internal: more than 4 listed inputs");
    size_t i = 0;
    for (const Tensor* t : inputs) small_[i++] = t;
    init(std::span<const Tensor* const>(small_, inputs.size()));
}

OpBuilder::OpBuilder(const OpDef& op, std::span<const Tensor* const> inputs) : op_(op) {
    init(inputs);
}

void OpBuilder::init(std::span<const Tensor* const> inputs) {
    inputs_ = inputs;
    for (const Tensor* t : inputs) {
        if (!t || !t->defined()) fail("op '", op_.name, "': an input is an undefined tensor");
        if (t->tape()) {
            if (tape_ && tape_ != t->tape())
                fail("op '", op_.name, "': inputs come from different tapes");
            tape_ = t->tape();
        }
    }
    if (!tape_) return;  // eager: heap outputs, nothing recorded
    bool any_tracked = false;
    for (const Tensor* t : inputs) {
        tape_->check_input(*t, op_.name);
        any_tracked |= t->requires_grad();
    }
    recording_ = any_tracked && tape_->grad_enabled();
}

Tensor OpBuilder::output(const Shape& shape, DType dtype) {
    if (tape_) return tape_->empty(shape, dtype);
    return Tensor::empty(shape, dtype);
}

void* OpBuilder::scratch(size_t bytes) {
    if (tape_) return tape_->arena().allocate(bytes);
    eager_scratch_.push_back(allocate_shared_aligned(bytes));
    return eager_scratch_.back().get();
}

Tensor OpBuilder::finish(Tensor out) {
    finish(std::span<Tensor>(&out, 1));
    return out;
}

void OpBuilder::finish(std::span<Tensor> outs) {
    if (!recording_) return;
    Tape& t = *tape_;
    Node node = node_;
    node.op = &op_;
    node.in_begin = static_cast<uint32_t>(t.inputs_.size());
    node.in_count = static_cast<uint32_t>(inputs_.size());
    for (const Tensor* in : inputs_) {
        // Heap inputs are referenced by the node; keep their storage alive until reset().
        if (!in->tape())
            if (const auto& owner = TensorAccess::owner(*in)) t.retained_.push_back(owner);
        t.inputs_.push_back(InputRef{in->raw_data(), in->shape(), in->dtype(), in->value_id()});
    }
    const auto node_index = static_cast<int32_t>(t.nodes_.size());
    node.out_begin = static_cast<uint32_t>(t.values_.size());
    node.out_count = static_cast<uint32_t>(outs.size());
    for (Tensor& o : outs) {
        const auto id = static_cast<int32_t>(t.values_.size());
        t.values_.push_back(Value{o.raw_data(), nullptr, o.shape(), o.dtype(), node_index});
        TensorAccess::set_value(o, id);
    }
    t.nodes_.push_back(node);
}

}  // namespace detail
}  // namespace lsf::ad
