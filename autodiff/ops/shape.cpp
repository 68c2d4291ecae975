// Shape primitives: reshape, expand / sum_to_shape (each the other's VJP), concat / slice (each
// the other's VJP), gather (VJP: scatter-add), cast, detach.
#include "autodiff/ops.h"
#include "autodiff/ops/kernels.h"

namespace lsf::ad {
namespace {

using namespace detail;

// Outer / inner extents around `axis` (row-major): the tensor is [outer, dim(axis), inner].
void split_at(const Shape& s, int axis, int64_t& outer, int64_t& inner) {
    outer = 1;
    inner = 1;
    for (int k = 0; k < axis; ++k) outer *= s[k];
    for (int k = axis + 1; k < s.rank(); ++k) inner *= s[k];
}

// ---- reshape: a view on tape memory; the gradient is the output's, flat.
void reshape_vjp(VjpContext& ctx) {
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        T* gx = ctx.in_grad<T>(0);
        const T* g = ctx.out_grad<T>();
        elementwise(ctx.input(0).shape.numel(), [&](int64_t i) { gx[i] += g[i]; });
    });
}
constexpr OpDef kReshape{"reshape", &reshape_vjp};

// ---- expand / sum_to_shape
void expand_vjp(VjpContext& ctx) {
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        sum_into(ctx.out_grad<T>(), ctx.output().shape, ctx.in_grad<T>(0), ctx.input(0).shape,
                 true);
    });
}
constexpr OpDef kExpand{"expand", &expand_vjp};

void sum_to_shape_vjp(VjpContext& ctx) {
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        expand_into(ctx.out_grad<T>(), ctx.output().shape, ctx.in_grad<T>(0), ctx.input(0).shape,
                    true);
    });
}
constexpr OpDef kSumToShape{"sum_to_shape", &sum_to_shape_vjp};

// ---- concat / slice: copies of [outer, len, inner] blocks.
template <typename T>
void copy_blocks(const T* src, int64_t src_len, int64_t src_off, T* dst, int64_t dst_len,
                 int64_t dst_off, int64_t len, int64_t outer, int64_t inner, bool accumulate) {
    const int64_t row = len * inner;
    const int64_t rows_per_chunk =
        std::max<int64_t>(1, kElementwiseChunk / std::max<int64_t>(1, row));
    parallel_chunks(outer, rows_per_chunk, [&](int64_t, int64_t b, int64_t e) {
        for (int64_t o = b; o < e; ++o) {
            const T* s = src + (o * src_len + src_off) * inner;
            T* d = dst + (o * dst_len + dst_off) * inner;
            if (accumulate)
                for (int64_t j = 0; j < row; ++j) d[j] += s[j];
            else
                std::copy_n(s, row, d);
        }
    });
}

void concat_vjp(VjpContext& ctx) {
    const int axis = static_cast<int>(ctx.node().i[0]);
    const Shape& os = ctx.output().shape;
    int64_t outer, inner;
    split_at(os, axis, outer, inner);
    dispatch(ctx.output().dtype, [&](auto tag) {
        using T = decltype(tag);
        int64_t off = 0;
        for (int k = 0; k < ctx.num_inputs(); ++k) {
            const int64_t len = ctx.input(k).shape[axis];
            if (ctx.needs_grad(k))
                copy_blocks(ctx.out_grad<T>(), os[axis], off, ctx.in_grad<T>(k), len, 0, len, outer,
                            inner, true);
            off += len;
        }
    });
}
constexpr OpDef kConcat{"concat", &concat_vjp};

void slice_vjp(VjpContext& ctx) {
    const int axis = static_cast<int>(ctx.node().i[0]);
    const int64_t begin = ctx.node().i[1];
    const Shape& is = ctx.input(0).shape;
    const Shape& os = ctx.output().shape;
    int64_t outer, inner;
    split_at(is, axis, outer, inner);
    dispatch(ctx.output().dtype, [&](auto tag) {
        using T = decltype(tag);
        copy_blocks(ctx.out_grad<T>(), os[axis], 0, ctx.in_grad<T>(0), is[axis], begin, os[axis],
                    outer, inner, true);
    });
}
constexpr OpDef kSlice{"slice", &slice_vjp};

// ---- gather along an axis; VJP scatter-adds. Split over `outer` only, so repeated indices
// are summed in index order: deterministic.
void gather_vjp(VjpContext& ctx) {
    const int axis = static_cast<int>(ctx.node().i[0]);
    const auto* index = static_cast<const int64_t*>(ctx.node().saved);
    const Shape& is = ctx.input(0).shape;
    const Shape& os = ctx.output().shape;
    int64_t outer, inner;
    split_at(is, axis, outer, inner);
    const int64_t n_index = os[axis], src_len = is[axis];
    dispatch(ctx.output().dtype, [&](auto tag) {
        using T = decltype(tag);
        const T* g = ctx.out_grad<T>();
        T* gx = ctx.in_grad<T>(0);
        const int64_t rows_per_chunk =
            std::max<int64_t>(1, kElementwiseChunk / std::max<int64_t>(1, n_index * inner));
        parallel_chunks(outer, rows_per_chunk, [&](int64_t, int64_t b, int64_t e) {
            for (int64_t o = b; o < e; ++o)
                for (int64_t j = 0; j < n_index; ++j) {
                    const T* s = g + (o * n_index + j) * inner;
                    T* d = gx + (o * src_len + index[j]) * inner;
                    for (int64_t c = 0; c < inner; ++c) d[c] += s[c];
                }
        });
    });
}
constexpr OpDef kGather{"gather", &gather_vjp};

// ---- cast: the gradient is cast back.
void cast_vjp(VjpContext& ctx) {
    const int64_t n = ctx.input(0).shape.numel();
    dispatch(ctx.input(0).dtype, [&](auto tin) {
        using Tin = decltype(tin);
        dispatch(ctx.output().dtype, [&](auto tout) {
            using Tout = decltype(tout);
            Tin* gx = ctx.in_grad<Tin>(0);
            const Tout* g = ctx.out_grad<Tout>();
            elementwise(n, [&](int64_t i) { gx[i] += static_cast<Tin>(g[i]); });
        });
    });
}
constexpr OpDef kCast{"cast", &cast_vjp};

}  // namespace

Tensor reshape(const Tensor& a, const Shape& shape) {
    if (!a.defined()) fail("op 'reshape': undefined input");
    if (shape.numel() != a.numel())
        fail("op 'reshape': cannot reshape ", a.shape().str(), " (", a.numel(), " elements) to ",
             shape.str(), " (", shape.numel(), ")");
    OpBuilder b(kReshape, {&a});
    Tensor y;
    if (a.tape()) {
        // Tape memory and parameters outlive the step: alias instead of copying.
        y = TensorAccess::make(const_cast<void*>(a.raw_data()), shape, a.dtype(), a.tape(), -1,
                               a.tape()->generation());
    } else {
        y = Tensor::empty(shape, a.dtype());
        if (a.nbytes()) std::memcpy(y.raw_data(), a.raw_data(), a.nbytes());
    }
    return b.finish(y);
}

Tensor expand(const Tensor& a, const Shape& shape) {
    OpBuilder b(kExpand, {&a});
    if (broadcast_shapes(a.shape(), shape, "expand") != shape)
        fail("op 'expand': ", a.shape().str(), " cannot be expanded to ", shape.str());
    Tensor y = b.output(shape, a.dtype());
    dispatch(a.dtype(), [&](auto tag) {
        using T = decltype(tag);
        expand_into(a.data<T>(), a.shape(), y.data<T>(), shape, false);
    });
    return b.finish(y);
}

Tensor sum_to_shape(const Tensor& a, const Shape& shape) {
    OpBuilder b(kSumToShape, {&a});
    if (shape.rank() > a.rank() || broadcast_shapes(shape, a.shape(), "sum_to_shape") != a.shape())
        fail("op 'sum_to_shape': ", a.shape().str(), " cannot be summed to ", shape.str(),
             " (the target's dims must equal the input's or be 1, right-aligned)");
    Tensor y = b.output(shape, a.dtype());
    dispatch(a.dtype(), [&](auto tag) {
        using T = decltype(tag);
        sum_into(a.data<T>(), a.shape(), y.data<T>(), shape, false);
    });
    return b.finish(y);
}

Tensor concat(std::span<const Tensor> parts, int axis) {
    if (parts.empty()) fail("op 'concat': no inputs");
    const Tensor& first = parts[0];
    if (!first.defined()) fail("op 'concat': input 0 is undefined");
    axis = normalize_axis("concat", axis, first.rank());
    std::vector<const Tensor*> ptrs;
    ptrs.reserve(parts.size());
    int64_t total = 0;
    for (size_t k = 0; k < parts.size(); ++k) {
        const Tensor& p = parts[k];
        if (!p.defined()) fail("op 'concat': input ", k, " is undefined");
        require_same_dtype("concat", first, p);
        bool ok = p.rank() == first.rank();
        for (int d = 0; ok && d < first.rank(); ++d) ok = d == axis || p.dim(d) == first.dim(d);
        if (!ok)
            fail("op 'concat': input ", k, " has shape ", p.shape().str(), ", expected ",
                 first.shape().str(), " except along axis ", axis);
        total += p.dim(axis);
        ptrs.push_back(&p);
    }
    OpBuilder b(kConcat, std::span<const Tensor* const>(ptrs));
    const Shape os = first.shape().with_dim(axis, total);
    Tensor y = b.output(os, first.dtype());
    int64_t outer, inner;
    split_at(os, axis, outer, inner);
    dispatch(first.dtype(), [&](auto tag) {
        using T = decltype(tag);
        int64_t off = 0;
        for (const Tensor& p : parts) {
            copy_blocks(p.data<T>(), p.dim(axis), 0, y.data<T>(), total, off, p.dim(axis), outer,
                        inner, false);
            off += p.dim(axis);
        }
    });
    b.node().i[0] = axis;
    return b.finish(y);
}

Tensor concat(std::initializer_list<Tensor> parts, int axis) {
    return concat(std::span<const Tensor>(parts.begin(), parts.size()), axis);
}

Tensor slice(const Tensor& a, int axis, int64_t begin, int64_t end) {
    OpBuilder b(kSlice, {&a});
    axis = normalize_axis("slice", axis, a.rank());
    if (begin < 0 || end < begin || end > a.dim(axis))
        fail("op 'slice': range [", begin, ", ", end, ") is invalid for dim ", axis, " of size ",
             a.dim(axis), " (shape ", a.shape().str(), ")");
    const Shape os = a.shape().with_dim(axis, end - begin);
    Tensor y = b.output(os, a.dtype());
    int64_t outer, inner;
    split_at(a.shape(), axis, outer, inner);
    dispatch(a.dtype(), [&](auto tag) {
        using T = decltype(tag);
        copy_blocks(a.data<T>(), a.dim(axis), begin, y.data<T>(), end - begin, 0, end - begin,
                    outer, inner, false);
    });
    b.node().i[0] = axis;
    b.node().i[1] = begin;
    return b.finish(y);
}

Tensor gather(const Tensor& a, int axis, std::span<const int64_t> index) {
    OpBuilder b(kGather, {&a});
    axis = normalize_axis("gather", axis, a.rank());
    const int64_t len = a.dim(axis);
    for (size_t j = 0; j < index.size(); ++j)
        if (index[j] < 0 || index[j] >= len)
            fail("op 'gather': index[", j, "] = ", index[j], " is out of range [0, ", len,
                 ") for axis ", axis, " of ", a.shape().str());
    auto* saved = static_cast<int64_t*>(b.scratch(index.size() * sizeof(int64_t)));
    std::copy(index.begin(), index.end(), saved);
    const int64_t n_index = static_cast<int64_t>(index.size());
    const Shape os = a.shape().with_dim(axis, n_index);
    Tensor y = b.output(os, a.dtype());
    int64_t outer, inner;
    split_at(a.shape(), axis, outer, inner);
    dispatch(a.dtype(), [&](auto tag) {
        using T = decltype(tag);
        const T* x = a.data<T>();
        T* py = y.data<T>();
        const int64_t rows_per_chunk =
            std::max<int64_t>(1, kElementwiseChunk / std::max<int64_t>(1, n_index * inner));
        parallel_chunks(outer, rows_per_chunk, [&](int64_t, int64_t rb, int64_t re) {
            for (int64_t o = rb; o < re; ++o)
                for (int64_t j = 0; j < n_index; ++j)
                    std::copy_n(x + (o * len + saved[j]) * inner, inner,
                                py + (o * n_index + j) * inner);
        });
    });
    b.node().i[0] = axis;
    b.node().saved = saved;
    b.node().saved_bytes = index.size() * sizeof(int64_t);
    return b.finish(y);
}

Tensor cast(const Tensor& a, DType dtype) {
    OpBuilder b(kCast, {&a});
    Tensor y = b.output(a.shape(), dtype);
    dispatch(a.dtype(), [&](auto tin) {
        using Tin = decltype(tin);
        dispatch(dtype, [&](auto tout) {
            using Tout = decltype(tout);
            const Tin* x = a.data<Tin>();
            Tout* py = y.data<Tout>();
            elementwise(a.numel(), [&](int64_t i) { py[i] = static_cast<Tout>(x[i]); });
        });
    });
    return b.finish(y);
}

Tensor detach(const Tensor& a) {
    if (!a.defined()) fail("op 'detach': undefined input");
    if (!a.tape()) return a;
    a.tape()->check_input(a, "detach");
    return TensorAccess::make(const_cast<void*>(a.raw_data()), a.shape(), a.dtype(), a.tape(), -1,
                              a.generation());
}

}  // namespace lsf::ad
