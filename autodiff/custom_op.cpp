#include "autodiff/custom_op.h"

namespace lsf::ad {

using detail::fail;

namespace {

void custom_vjp(detail::VjpContext& ctx) {
    const CustomOp* op = ctx.node().custom;
    if (!op->has_vjp())
        fail("Tape::backward: op '", op->name(),
             "' has no VJP rule, but a gradient flows through it");
    BackwardContext bctx(ctx);
    op->vjp(bctx);
}

constexpr detail::OpDef kCustom{"custom", &custom_vjp};

}  // namespace

void CustomOp::vjp(BackwardContext&) const {
    fail("Tape::backward: op '", name(), "' has no VJP rule, but a gradient flows through it");
}

const TensorView& ForwardContext::input(int i) const {
    if (i < 0 || i >= num_inputs()) fail("custom op: input index ", i, " out of range");
    return inputs_[static_cast<size_t>(i)];
}

const MutableTensorView& ForwardContext::output(int k) const {
    if (k < 0 || k >= num_outputs()) fail("custom op: output index ", k, " out of range");
    return outputs_[static_cast<size_t>(k)];
}

void* ForwardContext::save_bytes(size_t bytes) {
    if (saved_) fail("custom op: save() called twice in one forward");
    saved_ = true;
    void* p = builder_.scratch(bytes);
    builder_.node().saved = p;
    builder_.node().saved_bytes = bytes;
    return p;
}

int BackwardContext::num_inputs() const { return vjp_.num_inputs(); }
int BackwardContext::num_outputs() const { return vjp_.num_outputs(); }

TensorView BackwardContext::input(int i) const {
    if (i < 0 || i >= num_inputs()) fail("custom op: input index ", i, " out of range");
    const auto& in = vjp_.input(i);
    return {in.data, in.shape, in.dtype};
}

TensorView BackwardContext::output(int k) const {
    if (k < 0 || k >= num_outputs()) fail("custom op: output index ", k, " out of range");
    const auto& v = vjp_.output(k);
    return {v.data, v.shape, v.dtype};
}

TensorView BackwardContext::output_grad(int k) const {
    if (k < 0 || k >= num_outputs()) fail("custom op: output index ", k, " out of range");
    const auto& v = vjp_.output(k);
    return {v.grad, v.shape, v.dtype};
}

bool BackwardContext::needs_input_grad(int i) const {
    if (i < 0 || i >= num_inputs()) fail("custom op: input index ", i, " out of range");
    return vjp_.needs_grad(i);
}

MutableTensorView BackwardContext::input_grad(int i) const {
    if (!needs_input_grad(i))
        fail("custom op '", vjp_.node().custom->name(), "': input ", i,
             " needs no gradient (check needs_input_grad first)");
    const auto& in = vjp_.input(i);
    return {vjp_.in_grad_raw(i), in.shape, in.dtype};
}

const void* BackwardContext::saved_data() const { return vjp_.node().saved; }
size_t BackwardContext::saved_size() const { return vjp_.node().saved_bytes; }

std::vector<Tensor> apply_op(const CustomOp& op, std::span<const Tensor> inputs) {
    std::vector<const Tensor*> ptrs;
    std::vector<TensorView> views;
    ptrs.reserve(inputs.size());
    views.reserve(inputs.size());
    Tape* tape = nullptr;
    for (size_t i = 0; i < inputs.size(); ++i) {
        const Tensor& t = inputs[i];
        if (!t.defined()) fail("op '", op.name(), "': input ", i, " is undefined");
        if (t.tape()) {
            if (tape && tape != t.tape())
                fail("op '", op.name(), "': inputs come from different tapes");
            tape = t.tape();
            tape->check_input(t, op.name());
        }
        ptrs.push_back(&t);
        views.push_back({t.raw_data(), t.shape(), t.dtype()});
    }
    detail::OpBuilder b(kCustom, std::span<const Tensor* const>(ptrs));
    const std::vector<OutputSpec> specs = op.output_specs(views);
    if (specs.empty()) fail("op '", op.name(), "': output_specs returned no outputs");
    std::vector<Tensor> outs;
    std::vector<MutableTensorView> out_views;
    outs.reserve(specs.size());
    out_views.reserve(specs.size());
    for (const OutputSpec& s : specs) {
        outs.push_back(b.output(s.shape, s.dtype));
        out_views.push_back({outs.back().raw_data(), s.shape, s.dtype});
    }
    ForwardContext ctx(views, out_views, b);
    op.forward(ctx);
    b.node().custom = &op;
    b.finish(outs);
    return outs;
}

std::vector<Tensor> apply_op(std::shared_ptr<const CustomOp> op, std::span<const Tensor> inputs) {
    if (!op) fail("custom op: null op");
    std::vector<Tensor> outs = apply_op(*op, inputs);
    if (Tape* t = outs[0].tape(); t && outs[0].requires_grad()) t->retain(std::move(op));
    return outs;
}

Tensor apply_op1(const CustomOp& op, std::span<const Tensor> inputs) {
    std::vector<Tensor> outs = apply_op(op, inputs);
    if (outs.size() != 1)
        fail("op '", op.name(), "': apply1 on an op with ", outs.size(), " outputs");
    return outs[0];
}

Tensor apply_op1(const CustomOp& op, std::initializer_list<Tensor> inputs) {
    return apply_op1(op, std::span<const Tensor>(inputs.begin(), inputs.size()));
}

}  // namespace lsf::ad
