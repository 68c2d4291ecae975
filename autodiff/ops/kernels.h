// Internal to autodiff/ops/*.cpp: broadcasting plans, reductions and parallel loops shared by
// the op implementations. Not a public header.
#pragma once

#include "autodiff/error.h"
#include "autodiff/tape.h"
#include "autodiff/tensor.h"
#include "autodiff/threading.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

namespace lsf::ad::detail {

inline void require_same_dtype(const char* op, const Tensor& a, const Tensor& b) {
    if (a.dtype() != b.dtype())
        fail("op '", op, "': dtype mismatch (", dtype_name(a.dtype()), " vs ",
             dtype_name(b.dtype()), "); use cast() to convert explicitly");
}

inline void require_same_shape(const char* op, const Tensor& a, const Tensor& b) {
    if (a.shape() != b.shape())
        fail("op '", op, "': shape mismatch, ", a.shape().str(), " vs ", b.shape().str(),
             " (this op does not broadcast)");
}

inline int normalize_axis(const char* op, int axis, int rank) {
    if (axis < -rank || axis >= std::max(rank, 1) || (rank == 0))
        fail("op '", op, "': axis ", axis, " out of range for rank ", rank);
    return axis < 0 ? axis + rank : axis;
}

// Strides of `in` (right-aligned to rank-4 `out`), 0 where `in` is stretched.
inline std::array<int64_t, 4> broadcast_strides(const Shape& in,
                                                const std::array<int64_t, 4>& out4) {
    const auto in4 = in.padded4();
    std::array<int64_t, 4> s{};
    int64_t stride = 1;
    for (int k = 3; k >= 0; --k) {
        const auto kk = static_cast<size_t>(k);
        s[kk] = (in4[kk] == 1 && out4[kk] != 1) ? 0 : stride;
        stride *= in4[kk];
    }
    return s;
}

// Up to two operands read with broadcast strides while writing a contiguous output. Adjacent
// dims that every operand walks contiguously are merged, so same-shape work is one flat loop.
struct BroadcastPlan {
    std::array<int64_t, 4> dims{1, 1, 1, 1};
    std::array<int64_t, 4> sa{}, sb{};

    BroadcastPlan(const Shape& out, const Shape& a, const Shape& b) {
        const auto o4 = out.padded4();
        const auto a4 = broadcast_strides(a, o4), b4 = broadcast_strides(b, o4);
        // Collapse from the innermost dim outwards.
        std::array<int64_t, 4> d{}, pa{}, pb{};
        int n = 0;
        for (int k = 3; k >= 0; --k) {
            const auto kk = static_cast<size_t>(k);
            if (o4[kk] == 1) continue;
            if (n > 0) {
                const auto j = static_cast<size_t>(n - 1);
                if (pa[j] * d[j] == a4[kk] && pb[j] * d[j] == b4[kk]) {
                    d[j] *= o4[kk];
                    continue;
                }
            }
            const auto j = static_cast<size_t>(n++);
            d[j] = o4[kk];
            pa[j] = a4[kk];
            pb[j] = b4[kk];
        }
        for (int j = 0; j < n; ++j) {
            const auto dst = static_cast<size_t>(3 - j), src = static_cast<size_t>(j);
            dims[dst] = d[src];
            sa[dst] = pa[src];
            sb[dst] = pb[src];
        }
    }
    int64_t rows() const { return dims[0] * dims[1] * dims[2]; }
    int64_t cols() const { return dims[3]; }
    void offsets(int64_t r, int64_t& oa, int64_t& ob) const {
        const int64_t i2 = r % dims[2];
        const int64_t r1 = r / dims[2];
        const int64_t i1 = r1 % dims[1];
        const int64_t i0 = r1 / dims[1];
        oa = i0 * sa[0] + i1 * sa[1] + i2 * sa[2];
        ob = i0 * sb[0] + i1 * sb[1] + i2 * sb[2];
    }
};

// fn(out_offset, a_offset, b_offset, n, a_step, b_step) per output row, rows split into chunks
// of about kElementwiseChunk elements (disjoint outputs: deterministic).
template <typename Fn>
void for_each_row(const BroadcastPlan& plan, Fn&& fn) {
    const int64_t rows = plan.rows(), cols = plan.cols();
    if (rows == 0 || cols == 0) return;
    const int64_t rows_per_chunk = std::max<int64_t>(1, kElementwiseChunk / cols);
    parallel_chunks(rows, rows_per_chunk, [&](int64_t, int64_t rb, int64_t re) {
        for (int64_t r = rb; r < re; ++r) {
            int64_t oa, ob;
            plan.offsets(r, oa, ob);
            fn(r * cols, oa, ob, cols, plan.sa[3], plan.sb[3]);
        }
    });
}

// out[i] = f(a[ia], b[ib]) over the broadcast shape; the inner loop is specialised on the
// operands' inner strides (0 or 1) so the compiler vectorises it.
template <typename T, typename F>
void binary_map(const T* a, const Shape& as, const T* b, const Shape& bs, T* out, const Shape& os,
                F f) {
    BroadcastPlan plan(os, as, bs);
    for_each_row(plan, [&](int64_t o, int64_t ia, int64_t ib, int64_t n, int64_t sa, int64_t sb) {
        const T* pa = a + ia;
        const T* pb = b + ib;
        T* po = out + o;
        if (sa == 1 && sb == 1)
            for (int64_t j = 0; j < n; ++j) po[j] = f(pa[j], pb[j]);
        else if (sa == 1)
            for (int64_t j = 0; j < n; ++j) po[j] = f(pa[j], pb[0]);
        else if (sb == 1)
            for (int64_t j = 0; j < n; ++j) po[j] = f(pa[0], pb[j]);
        else
            for (int64_t j = 0; j < n; ++j) po[j] = f(pa[0], pb[0]);
    });
}

// Contiguous elementwise loop, parallel over fixed chunks.
template <typename Fn>
void elementwise(int64_t n, Fn&& fn) {
    parallel_elementwise(n, [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) fn(i);
    });
}

// dst (+)= src broadcast to dst's shape (src's dims equal dst's or 1).
template <typename T>
void expand_into(const T* src, const Shape& src_shape, T* dst, const Shape& dst_shape,
                 bool accumulate) {
    BroadcastPlan plan(dst_shape, dst_shape, src_shape);
    for_each_row(plan, [&](int64_t o, int64_t, int64_t ib, int64_t n, int64_t, int64_t sb) {
        const T* ps = src + ib;
        T* pd = dst + o;
        if (accumulate) {
            if (sb == 1)
                for (int64_t j = 0; j < n; ++j) pd[j] += ps[j];
            else
                for (int64_t j = 0; j < n; ++j) pd[j] += ps[0];
        } else {
            if (sb == 1)
                for (int64_t j = 0; j < n; ++j) pd[j] = ps[j];
            else
                for (int64_t j = 0; j < n; ++j) pd[j] = ps[0];
        }
    });
}

// dst (+)= sum of src over the dims where dst is 1 and src is not (dst right-aligned to src).
// Deterministic: kept outer dims are split across threads (disjoint outputs); a reduced outer dim
// is split into fixed chunks whose double-precision partials are added in chunk order.
template <typename T>
void sum_into(const T* src, const Shape& src_shape, T* dst, const Shape& dst_shape,
              bool accumulate) {
    const auto s4 = src_shape.padded4();
    const auto d4 = dst_shape.padded4();
    // Collapse dims into runs of equal reduced-ness (size-1 dims dropped).
    std::array<int64_t, 4> dims{}, dstride{};
    std::array<bool, 4> red{};
    int n = 0;
    for (int k = 0; k < 4; ++k) {
        const auto kk = static_cast<size_t>(k);
        if (s4[kk] == 1) continue;
        const bool r = d4[kk] == 1;
        if (n > 0 && red[static_cast<size_t>(n - 1)] == r) {
            dims[static_cast<size_t>(n - 1)] *= s4[kk];
        } else {
            dims[static_cast<size_t>(n)] = s4[kk];
            red[static_cast<size_t>(n)] = r;
            ++n;
        }
    }
    const int64_t dst_n = dst_shape.numel();
    if (!accumulate) std::fill_n(dst, dst_n, T(0));
    if (src_shape.numel() == 0) return;
    if (n == 0) {  // a single element
        dst[0] += src[0];
        return;
    }
    // Right-align the collapsed dims into 4 slots.
    std::array<int64_t, 4> D{1, 1, 1, 1};
    std::array<bool, 4> R{};
    for (int j = 0; j < n; ++j) {
        D[static_cast<size_t>(4 - n + j)] = dims[static_cast<size_t>(j)];
        R[static_cast<size_t>(4 - n + j)] = red[static_cast<size_t>(j)];
    }
    int64_t st = 1;
    for (int k = 3; k >= 0; --k) {
        const auto kk = static_cast<size_t>(k);
        dstride[kk] = R[kk] ? 0 : st;
        if (!R[kk]) st *= D[kk];
    }
    const int64_t inner = D[1] * D[2] * D[3];  // src elements per index of dim 0
    // Accumulates src rows [b, e) of dim 0 into acc (indexed like dst).
    auto block = [&](auto* acc, int64_t b, int64_t e) {
        using A = std::remove_pointer_t<decltype(acc)>;
        for (int64_t i0 = b; i0 < e; ++i0)
            for (int64_t i1 = 0; i1 < D[1]; ++i1)
                for (int64_t i2 = 0; i2 < D[2]; ++i2) {
                    const T* ps = src + ((i0 * D[1] + i1) * D[2] + i2) * D[3];
                    A* pd = acc + i0 * dstride[0] + i1 * dstride[1] + i2 * dstride[2];
                    if (dstride[3] == 0) {
                        double h = 0;
                        for (int64_t j = 0; j < D[3]; ++j) h += static_cast<double>(ps[j]);
                        pd[0] += static_cast<A>(h);
                    } else {
                        for (int64_t j = 0; j < D[3]; ++j) pd[j] += static_cast<A>(ps[j]);
                    }
                }
    };
    const int64_t rows_per_chunk =
        std::max<int64_t>(1, kElementwiseChunk / std::max<int64_t>(1, inner));
    if (!R[0]) {
        parallel_chunks(D[0], rows_per_chunk,
                        [&](int64_t, int64_t b, int64_t e) { block(dst, b, e); });
        return;
    }
    const int64_t chunks = chunk_count(D[0], rows_per_chunk);
    if (chunks == 1 || dst_n > (int64_t{1} << 16)) {
        std::vector<double> acc(static_cast<size_t>(dst_n), 0.0);
        block(acc.data(), 0, D[0]);
        for (int64_t i = 0; i < dst_n; ++i) dst[i] += static_cast<T>(acc[static_cast<size_t>(i)]);
        return;
    }
    std::vector<double> partial(static_cast<size_t>(chunks * dst_n), 0.0);
    parallel_chunks(D[0], rows_per_chunk, [&](int64_t c, int64_t b, int64_t e) {
        block(partial.data() + c * dst_n, b, e);
    });
    for (int64_t i = 0; i < dst_n; ++i) {
        double s = 0;
        for (int64_t c = 0; c < chunks; ++c) s += partial[static_cast<size_t>(c * dst_n + i)];
        dst[i] += static_cast<T>(s);
    }
}

// Gradient of a broadcast operand: g (shape out) times a per-element factor, reduced into
// grad (shape in). When the shapes agree it accumulates in place, otherwise via scratch.
template <typename T, typename Factor>
void reduce_grad(VjpContext& ctx, T* grad, const Shape& in_shape, const Shape& out_shape,
                 Factor factor /* (int64_t out_index) -> T */) {
    const int64_t n = out_shape.numel();
    if (in_shape == out_shape) {
        elementwise(n, [&](int64_t i) { grad[i] += factor(i); });
        return;
    }
    T* full = ctx.scratch<T>(n);
    elementwise(n, [&](int64_t i) { full[i] = factor(i); });
    sum_into(full, out_shape, grad, in_shape, true);
}

}  // namespace lsf::ad::detail
