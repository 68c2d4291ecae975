// matmul and the fused linear layer: Eigen GEMM on the raw row-major buffers.
//
// Threads: the batch (rows of x / a) is cut into fixed chunks (their size depends only on the
// row count); each chunk runs its own single-threaded Eigen GEMM, so outputs are disjoint and
// bit-identical for any thread count. Weight gradients reduce over the batch: each chunk writes
// a partial, and the partials are added in chunk order.
//
// linear backward, per chunk, while the chunk is hot in cache:
//   dZ = dY * act'(Y)          (act' from the saved output Y alone)
//   db_c = colsum(dZ)          dW_c = dZ^T X          dX += dZ W
#include "autodiff/ops.h"
#include "autodiff/ops/activation.h"
#include "autodiff/ops/kernels.h"

#include <Eigen/Core>

#include <cmath>

namespace lsf::ad {
namespace {

using namespace detail;

template <typename T>
using RowMat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <typename T>
using MapMat = Eigen::Map<RowMat<T>>;
template <typename T>
using MapConstMat = Eigen::Map<const RowMat<T>>;

// Rows per GEMM chunk, from the sizes only: at least 2^18 multiply-adds per chunk (a GEMM call
// and a TBB task cost microseconds, and small layers are faster on one core), at most 8 chunks
// (the partial weight gradients stay small; 8 > 2 cores lets one core absorb the other's
// stalls when the machine is shared).
int64_t rows_per_chunk(int64_t rows, int64_t macs_per_row) {
    constexpr int64_t kMinMacs = int64_t{1} << 18, kMaxChunks = 8;
    const int64_t min_rows =
        (kMinMacs + std::max<int64_t>(1, macs_per_row) - 1) / std::max<int64_t>(1, macs_per_row);
    return std::max(min_rows, (rows + kMaxChunks - 1) / kMaxChunks);
}

// ---------------------------------------------------------------- matmul
void matmul_vjp(VjpContext& ctx) {
    const int64_t M = ctx.input(0).shape[0], K = ctx.input(0).shape[1], N = ctx.input(1).shape[1];
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        MapConstMat<T> A(ctx.in<T>(0), M, K), B(ctx.in<T>(1), K, N), dC(ctx.out_grad<T>(), M, N);
        const int64_t rows = rows_per_chunk(M, K * N);
        const int64_t chunks = chunk_count(M, rows);
        const bool need_a = ctx.needs_grad(0), need_b = ctx.needs_grad(1);
        T* partial = need_b ? ctx.scratch<T>(chunks * K * N) : nullptr;
        parallel_chunks(M, rows, [&](int64_t c, int64_t r0, int64_t r1) {
            const int64_t m = r1 - r0;
            if (need_a) {
                MapMat<T> dA(ctx.in_grad<T>(0) + r0 * K, m, K);
                if (ctx.overwrite(0))
                    dA.noalias() = dC.middleRows(r0, m) * B.transpose();
                else
                    dA.noalias() += dC.middleRows(r0, m) * B.transpose();
            }
            if (need_b) {
                MapMat<T> P(partial + c * K * N, K, N);
                P.noalias() = A.middleRows(r0, m).transpose() * dC.middleRows(r0, m);
            }
        });
        if (need_b) {
            T* dB = ctx.in_grad<T>(1);
            const bool set = ctx.overwrite(1);
            elementwise(K * N, [&](int64_t i) {
                T s = T(0);
                for (int64_t c = 0; c < chunks; ++c) s += partial[c * K * N + i];
                dB[i] = set ? s : dB[i] + s;
            });
        }
    });
}
constexpr OpDef kMatmul{"matmul", &matmul_vjp, true};

// ---------------------------------------------------------------- linear
// node.i[0] = activation, node.i[1] = has bias, node.f[0] = leaky slope.
void linear_vjp(VjpContext& ctx) {
    const int64_t B = ctx.input(0).shape[0], in = ctx.input(0).shape[1];
    const int64_t out = ctx.input(1).shape[0];
    const auto act = static_cast<Activation>(ctx.node().i[0]);
    const bool has_bias = ctx.node().i[1] != 0;
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        const T slope = static_cast<T>(ctx.node().f[0]);
        MapConstMat<T> X(ctx.in<T>(0), B, in), W(ctx.in<T>(1), out, in);
        const T* Y = ctx.out<T>();
        const T* dY = ctx.out_grad<T>();
        const bool need_x = ctx.needs_grad(0), need_w = ctx.needs_grad(1);
        const bool need_b = has_bias && ctx.needs_grad(2);
        const int64_t rows = rows_per_chunk(B, in * out);
        const int64_t chunks = chunk_count(B, rows);
        T* dZ_all = act == Activation::None ? nullptr : ctx.scratch<T>(B * out);
        T* pW = need_w ? ctx.scratch<T>(chunks * out * in) : nullptr;
        T* pb = need_b ? ctx.scratch<T>(chunks * out) : nullptr;
        parallel_chunks(B, rows, [&](int64_t c, int64_t r0, int64_t r1) {
            const int64_t m = r1 - r0;
            const T* dz = dY + r0 * out;
            if (dZ_all) {
                activation_backward(act, slope, Y + r0 * out, dY + r0 * out, dZ_all + r0 * out,
                                    m * out, false);
                dz = dZ_all + r0 * out;
            }
            MapConstMat<T> dZ(dz, m, out);
            if (need_b) {
                T* s = pb + c * out;
                std::fill_n(s, out, T(0));
                for (int64_t r = 0; r < m; ++r)
                    for (int64_t j = 0; j < out; ++j) s[j] += dz[r * out + j];
            }
            if (need_w) {
                MapMat<T> P(pW + c * out * in, out, in);
                P.noalias() = dZ.transpose() * X.middleRows(r0, m);
            }
            if (need_x) {
                MapMat<T> dX(ctx.in_grad<T>(0) + r0 * in, m, in);
                if (ctx.overwrite(0))
                    dX.noalias() = dZ * W;
                else
                    dX.noalias() += dZ * W;
            }
        });
        // Every input's gradient honours overwrite(k): W and b may be intermediates too.
        if (need_w) {
            T* dW = ctx.in_grad<T>(1);
            const bool set = ctx.overwrite(1);
            elementwise(out * in, [&](int64_t i) {
                T s = T(0);
                for (int64_t c = 0; c < chunks; ++c) s += pW[c * out * in + i];
                dW[i] = set ? s : dW[i] + s;
            });
        }
        if (need_b) {
            T* db = ctx.in_grad<T>(2);
            const bool set = ctx.overwrite(2);
            for (int64_t j = 0; j < out; ++j) {
                double s = 0;
                for (int64_t c = 0; c < chunks; ++c) s += static_cast<double>(pb[c * out + j]);
                db[j] = set ? static_cast<T>(s) : static_cast<T>(db[j] + static_cast<T>(s));
            }
        }
    });
}
constexpr OpDef kLinear{"linear", &linear_vjp, true};

}  // namespace

Tensor matmul(const Tensor& a, const Tensor& b) {
    OpBuilder bld(kMatmul, {&a, &b});
    require_same_dtype("matmul", a, b);
    if (a.rank() != 2 || b.rank() != 2 || a.dim(1) != b.dim(0))
        fail("op 'matmul': expected [M, K] x [K, N], got ", a.shape().str(), " x ",
             b.shape().str());
    const int64_t M = a.dim(0), K = a.dim(1), N = b.dim(1);
    Tensor y = bld.output(Shape{M, N}, a.dtype());
    dispatch(a.dtype(), [&](auto tag) {
        using T = decltype(tag);
        MapConstMat<T> A(a.data<T>(), M, K), Bm(b.data<T>(), K, N);
        T* py = y.data<T>();
        parallel_chunks(M, rows_per_chunk(M, K * N), [&](int64_t, int64_t r0, int64_t r1) {
            MapMat<T> C(py + r0 * N, r1 - r0, N);
            C.noalias() = A.middleRows(r0, r1 - r0) * Bm;
        });
    });
    return bld.finish(y);
}

Tensor linear(const Tensor& x, const Tensor& W, const Tensor& b, Activation act,
              double leaky_slope) {
    const bool has_bias = b.defined();
    const Tensor* inputs[3] = {&x, &W, &b};
    OpBuilder bld(kLinear, std::span<const Tensor* const>(inputs, has_bias ? 3 : 2));
    require_same_dtype("linear", x, W);
    if (x.rank() != 2 || W.rank() != 2 || x.dim(1) != W.dim(1))
        fail("op 'linear': expected x [B, in] and W [out, in], got x ", x.shape().str(), " and W ",
             W.shape().str());
    const int64_t B = x.dim(0), in = x.dim(1), out = W.dim(0);
    if (has_bias) {
        require_same_dtype("linear", x, b);
        if (b.rank() != 1 || b.dim(0) != out)
            fail("op 'linear': bias must be [", out, "], got ", b.shape().str());
    }
    if (act == Activation::LeakyReLU && !(leaky_slope >= 0.0))
        fail("op 'linear': leaky relu slope must be >= 0, got ", leaky_slope);
    Tensor y = bld.output(Shape{B, out}, x.dtype());
    dispatch(x.dtype(), [&](auto tag) {
        using T = decltype(tag);
        MapConstMat<T> X(x.data<T>(), B, in), Wm(W.data<T>(), out, in);
        const T* pb = has_bias ? b.data<T>() : nullptr;
        T* py = y.data<T>();
        const T slope = static_cast<T>(leaky_slope);
        parallel_chunks(B, rows_per_chunk(B, in * out), [&](int64_t, int64_t r0, int64_t r1) {
            const int64_t m = r1 - r0;
            MapMat<T> Y(py + r0 * out, m, out);
            Y.noalias() = X.middleRows(r0, m) * Wm.transpose();
            T* yb = py + r0 * out;
            if (pb)
                for (int64_t r = 0; r < m; ++r)
                    for (int64_t j = 0; j < out; ++j) yb[r * out + j] += pb[j];
            activation_forward(act, slope, yb, yb, m * out);
        });
    });
    bld.node().i[0] = static_cast<int64_t>(act);
    bld.node().i[1] = has_bias ? 1 : 0;
    bld.node().f[0] = leaky_slope;
    return bld.finish(y);
}

}  // namespace lsf::ad
