// Input encodings: Fourier features and the real SH basis to l = 2 (formulas in ops.h).
#include "autodiff/ops.h"
#include "autodiff/ops/kernels.h"

#include <cmath>
#include <numbers>

namespace lsf::ad {
namespace {

using namespace detail;

// ---------------------------------------------------------------- Fourier features
// node.i[0] = F, node.i[1] = include_input. d/dx sin(w x) = w cos(w x) and
// d/dx cos(w x) = -w sin(w x): both read back from the output.
void fourier_vjp(VjpContext& ctx) {
    const int64_t B = ctx.input(0).shape[0], D = ctx.input(0).shape[1];
    const int64_t F = ctx.node().i[0];
    const bool inc = ctx.node().i[1] != 0;
    const int64_t C = ctx.output().shape[1];
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        const T* y = ctx.out<T>();
        const T* g = ctx.out_grad<T>();
        T* gx = ctx.in_grad<T>(0);
        parallel_chunks(B, std::max<int64_t>(1, kElementwiseChunk / std::max<int64_t>(1, C)),
                        [&](int64_t, int64_t b0, int64_t b1) {
                            for (int64_t b = b0; b < b1; ++b) {
                                const T* yr = y + b * C;
                                const T* gr = g + b * C;
                                T* gxr = gx + b * D;
                                const int64_t base = inc ? D : 0;
                                for (int64_t d = 0; d < D; ++d) {
                                    T acc = inc ? gr[d] : T(0);
                                    for (int64_t k = 0; k < F; ++k) {
                                        const T w = static_cast<T>(
                                            std::ldexp(std::numbers::pi, static_cast<int>(k)));
                                        const int64_t j = base + (k * D + d) * 2;
                                        acc += w * (gr[j] * yr[j + 1] - gr[j + 1] * yr[j]);
                                    }
                                    gxr[d] += acc;
                                }
                            }
                        });
    });
}
constexpr OpDef kFourier{"fourier_features", &fourier_vjp};

// ---------------------------------------------------------------- SH basis
// Real orthonormal SH constants (exact forms of the rounded values in ops.h).
constexpr double kC0 = 0.28209479177387814;  // 1/2 sqrt(1/pi)
constexpr double kC1 = 0.48860251190291992;  // sqrt(3/(4 pi))
constexpr double kC2 = 1.09254843059207907;  // 1/2 sqrt(15/pi)
constexpr double kC3 = 0.31539156525252005;  // 1/4 sqrt(5/pi)
constexpr double kC4 = 0.54627421529603959;  // 1/4 sqrt(15/pi)

template <typename T>
void sh_eval(T x, T y, T z, int nc, T* out) {
    out[0] = T(kC0);
    if (nc == 1) return;
    out[1] = T(kC1) * y;
    out[2] = T(kC1) * z;
    out[3] = T(kC1) * x;
    if (nc == 4) return;
    out[4] = T(kC2) * x * y;
    out[5] = T(kC2) * y * z;
    out[6] = T(kC3) * (T(3) * z * z - T(1));
    out[7] = T(kC2) * x * z;
    out[8] = T(kC4) * (x * x - y * y);
}

void sh_vjp(VjpContext& ctx) {
    const int64_t B = ctx.input(0).shape[0];
    const int nc = static_cast<int>(ctx.output().shape[1]);
    dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        const T* d = ctx.in<T>(0);
        const T* g = ctx.out_grad<T>();
        T* gd = ctx.in_grad<T>(0);
        elementwise(B, [&](int64_t b) {
            const T x = d[b * 3], y = d[b * 3 + 1], z = d[b * 3 + 2];
            const T* gr = g + b * nc;
            T gx = 0, gy = 0, gz = 0;
            if (nc > 1) {
                gy += T(kC1) * gr[1];
                gz += T(kC1) * gr[2];
                gx += T(kC1) * gr[3];
            }
            if (nc > 4) {
                gx += T(kC2) * y * gr[4];
                gy += T(kC2) * x * gr[4];
                gy += T(kC2) * z * gr[5];
                gz += T(kC2) * y * gr[5];
                gz += T(6 * kC3) * z * gr[6];
                gx += T(kC2) * z * gr[7];
                gz += T(kC2) * x * gr[7];
                gx += T(2 * kC4) * x * gr[8];
                gy -= T(2 * kC4) * y * gr[8];
            }
            gd[b * 3] += gx;
            gd[b * 3 + 1] += gy;
            gd[b * 3 + 2] += gz;
        });
    });
}
constexpr OpDef kSH{"sh_basis", &sh_vjp};

}  // namespace

Tensor fourier_features(const Tensor& x, int num_frequencies, bool include_input) {
    OpBuilder b(kFourier, {&x});
    if (x.rank() != 2) fail("op 'fourier_features': expected x [B, D], got ", x.shape().str());
    if (num_frequencies < 0 || num_frequencies > 24)
        fail("op 'fourier_features': num_frequencies must be in [0, 24], got ", num_frequencies);
    const int64_t B = x.dim(0), D = x.dim(1), F = num_frequencies;
    const int64_t C = (include_input ? D : 0) + 2 * F * D;
    Tensor y = b.output(Shape{B, C}, x.dtype());
    dispatch(x.dtype(), [&](auto tag) {
        using T = decltype(tag);
        const T* px = x.data<T>();
        T* py = y.data<T>();
        parallel_chunks(B, std::max<int64_t>(1, kElementwiseChunk / std::max<int64_t>(1, C)),
                        [&](int64_t, int64_t b0, int64_t b1) {
                            for (int64_t r = b0; r < b1; ++r) {
                                const T* xr = px + r * D;
                                T* yr = py + r * C;
                                const int64_t base = include_input ? D : 0;
                                for (int64_t d = 0; d < base; ++d) yr[d] = xr[d];
                                for (int64_t k = 0; k < F; ++k) {
                                    const T w = static_cast<T>(
                                        std::ldexp(std::numbers::pi, static_cast<int>(k)));
                                    for (int64_t d = 0; d < D; ++d) {
                                        const T a = w * xr[d];
                                        yr[base + (k * D + d) * 2] = std::sin(a);
                                        yr[base + (k * D + d) * 2 + 1] = std::cos(a);
                                    }
                                }
                            }
                        });
    });
    b.node().i[0] = F;
    b.node().i[1] = include_input ? 1 : 0;
    return b.finish(y);
}

Tensor sh_basis(const Tensor& dirs, int degree) {
    OpBuilder b(kSH, {&dirs});
    if (dirs.rank() != 2 || dirs.dim(1) != 3)
        fail("op 'sh_basis': expected directions [B, 3], got ", dirs.shape().str());
    if (degree < 0 || degree > 2) fail("op 'sh_basis': degree must be 0, 1 or 2, got ", degree);
    const int nc = (degree + 1) * (degree + 1);
    const int64_t B = dirs.dim(0);
    Tensor y = b.output(Shape{B, nc}, dirs.dtype());
    dispatch(dirs.dtype(), [&](auto tag) {
        using T = decltype(tag);
        const T* d = dirs.data<T>();
        T* py = y.data<T>();
        elementwise(
            B, [&](int64_t r) { sh_eval(d[r * 3], d[r * 3 + 1], d[r * 3 + 2], nc, py + r * nc); });
    });
    return b.finish(y);
}

}  // namespace lsf::ad
