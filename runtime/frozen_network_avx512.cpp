// The frozen networks' GEMM for AVX-512: Y = X W^T + b (+ ReLU), on row-major tiles, with W^T
// packed [in][out rounded up to 8] as for the AVX2 kernel (loads past the packing and stores past
// `out` are masked, so no other packing is needed). Each output is bias + sum_i x_i w_i
// accumulated by one FMA per i in increasing i, as in the AVX2 kernel, so the two give the same
// bits. Compiled with -mavx512f -mavx2 -mfma (runtime/CMakeLists.txt) and called only after a CPU
// check, so it includes nothing but its plain-data interface and the intrinsics: an inline
// function or template instantiated here with EVEX encodings must never be shared with another
// translation unit.
//
// Micro-tile: R rows x NV vectors of 16 columns, the R x NV accumulators, NV weight vectors and a
// broadcast in the 32 zmm registers (R x NV <= 24), so a weight row loaded once feeds R x NV FMAs.
// The networks' widths 12 / 32 / 36 / 64 are NV = 1 / 2 / 3 / 4 (R = 16 / 12 / 8 / 6); wider
// layers go in chunks of four vectors.
#include "runtime/frozen_network_kernel.h"

#if defined(__AVX512F__) && defined(__FMA__)

// GCC 12's AVX-512 intrinsics warn that their own _mm512_undefined_* is uninitialised (GCC bug
// 105593, fixed in 13).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

namespace lsf::gemm {
namespace {

inline __mmask16 first_lanes(int n) {
    return n >= 16 ? __mmask16(0xFFFF) : n <= 0 ? __mmask16(0) : __mmask16((1u << n) - 1u);
}

// Rows [0, R) x columns [o, o + 16 NV): the accumulators stay in registers over the whole inner
// dimension.
template <int R, int NV>
inline void block(const float* X, int x_stride, const float* Wt, int in, int out_pad,
                  const float* bias, int relu, float* Y, int y_stride, int o, int out) {
    __mmask16 load[NV], store[NV];
    __m512 acc[R][NV];
#pragma GCC unroll 4
    for (int b = 0; b < NV; ++b) {
        const int col = o + 16 * b;
        load[b] = first_lanes(out_pad - col);
        store[b] = first_lanes(out - col);
        const __m512 bv = _mm512_maskz_loadu_ps(load[b], bias + col);
#pragma GCC unroll 16
        for (int r = 0; r < R; ++r) acc[r][b] = bv;
    }
    const float* w = Wt + o;
    for (int i = 0; i < in; ++i, w += out_pad) {
        __m512 wv[NV];
#pragma GCC unroll 4
        for (int b = 0; b < NV; ++b) wv[b] = _mm512_maskz_loadu_ps(load[b], w + 16 * b);
#pragma GCC unroll 16
        for (int r = 0; r < R; ++r) {
            const __m512 x = _mm512_set1_ps(X[r * x_stride + i]);
#pragma GCC unroll 4
            for (int b = 0; b < NV; ++b) acc[r][b] = _mm512_fmadd_ps(x, wv[b], acc[r][b]);
        }
    }
    const __m512 zero = _mm512_setzero_ps();
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r)
#pragma GCC unroll 4
        for (int b = 0; b < NV; ++b) {
            // max returns its second operand on NaN, as the AVX2 kernel's ReLU.
            const __m512 v = relu ? _mm512_max_ps(acc[r][b], zero) : acc[r][b];
            _mm512_mask_storeu_ps(Y + r * y_stride + o + 16 * b, store[b], v);
        }
}

// R rows, every column: chunks of four vectors, then the rest.
template <int R>
inline void rows(const float* X, int x_stride, const float* Wt, int in, int out, int out_pad,
                 const float* bias, int relu, float* Y) {
    int o = 0;
    for (; o + 64 <= out_pad; o += 64)
        block<R, 4>(X, x_stride, Wt, in, out_pad, bias, relu, Y, out, o, out);
    switch ((out_pad - o + 15) / 16) {
        case 3: return block<R, 3>(X, x_stride, Wt, in, out_pad, bias, relu, Y, out, o, out);
        case 2: return block<R, 2>(X, x_stride, Wt, in, out_pad, bias, relu, Y, out, o, out);
        case 1: return block<R, 1>(X, x_stride, Wt, in, out_pad, bias, relu, Y, out, o, out);
        default: return;
    }
}

// Rows [r, n_rows) in tiles of T while they last; returns where it stopped.
template <int T>
int tiles(const float* X, int r, int n_rows, int x_stride, const float* Wt, int in, int out,
          int out_pad, const float* bias, int relu, float* Y) {
    for (; r + T <= n_rows; r += T)
        rows<T>(X + int64_t(r) * x_stride, x_stride, Wt, in, out, out_pad, bias, relu,
                Y + int64_t(r) * out);
    return r;
}

// Rows in tiles of R, the remainder in tiles of 4, 2, 1 (R > 4).
template <int R>
void gemm_rows(const float* X, int n_rows, int x_stride, const float* Wt, int in, int out,
               int out_pad, const float* bias, int relu, float* Y) {
    int r = tiles<R>(X, 0, n_rows, x_stride, Wt, in, out, out_pad, bias, relu, Y);
    r = tiles<4>(X, r, n_rows, x_stride, Wt, in, out, out_pad, bias, relu, Y);
    r = tiles<2>(X, r, n_rows, x_stride, Wt, in, out, out_pad, bias, relu, Y);
    tiles<1>(X, r, n_rows, x_stride, Wt, in, out, out_pad, bias, relu, Y);
}

}  // namespace

bool avx512_gemm_compiled() { return true; }

void gemm_bias_avx512(const float* X, int n_rows, int x_stride, const float* Wt, int in, int out,
                      int out_pad, const float* bias_pad, int relu, float* Y) {
    // The rows per tile that keep R x NV <= 24 accumulators for the first chunk's NV.
    const int nv = (out_pad + 15) / 16;
    switch (nv >= 4 ? 4 : nv) {
        case 1: return gemm_rows<16>(X, n_rows, x_stride, Wt, in, out, out_pad, bias_pad, relu, Y);
        case 2: return gemm_rows<12>(X, n_rows, x_stride, Wt, in, out, out_pad, bias_pad, relu, Y);
        case 3: return gemm_rows<8>(X, n_rows, x_stride, Wt, in, out, out_pad, bias_pad, relu, Y);
        case 4: return gemm_rows<6>(X, n_rows, x_stride, Wt, in, out, out_pad, bias_pad, relu, Y);
        default: return;
    }
}

}  // namespace lsf::gemm

#else

namespace lsf::gemm {

bool avx512_gemm_compiled() { return false; }
void gemm_bias_avx512(const float*, int, int, const float*, int, int, int, const float*, int,
                      float*) {}

}  // namespace lsf::gemm

#endif
