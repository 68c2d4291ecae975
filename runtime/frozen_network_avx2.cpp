// The frozen networks' GEMM for AVX2 + FMA: Y = X W^T + b (+ ReLU), on row-major tiles, with
// W^T packed [in][out rounded up to 8] (zero padding). Compiled with -mavx2 -mfma
// (runtime/CMakeLists.txt) and called only after a CPU check (lsf::best_simd_isa), so it includes
// nothing but its plain-data interface and the intrinsics: an inline function or template
// instantiated here with AVX encodings must never be shared with a baseline translation unit.
#include "runtime/frozen_network_kernel.h"

#if defined(__AVX2__) && defined(__FMA__)

#include <immintrin.h>

namespace lsf::gemm {
namespace {

// Columns [o, o + 8 * NB) of R rows (R <= 6, NB <= 2): the accumulators stay in registers over
// the whole inner dimension. Six rows by two blocks keep 12 accumulators in flight, enough to
// cover the FMA's latency on two pipes (8, as 4 x 2 had, is the bare minimum), with 15 of the
// 16 ymm registers. Every output is the same FMA chain in i order for any R and NB, so the
// blocking changes no bit (and AVX-512's equals it).
template <int R, int NB>
inline void block(const float* X, int x_stride, const float* Wt, int in, int out_pad,
                  const float* bias, int relu, float* Y, int y_stride, int o, int out) {
    __m256 acc[R][NB];
#pragma GCC unroll 2
    for (int b = 0; b < NB; ++b) {
        const __m256 bv = _mm256_loadu_ps(bias + o + 8 * b);
#pragma GCC unroll 6
        for (int r = 0; r < R; ++r) acc[r][b] = bv;
    }
    const float* w = Wt + o;
    for (int i = 0; i < in; ++i, w += out_pad) {
        __m256 wv[NB];
#pragma GCC unroll 2
        for (int b = 0; b < NB; ++b) wv[b] = _mm256_loadu_ps(w + 8 * b);
#pragma GCC unroll 6
        for (int r = 0; r < R; ++r) {
            const __m256 x = _mm256_broadcast_ss(X + r * x_stride + i);
#pragma GCC unroll 2
            for (int b = 0; b < NB; ++b) acc[r][b] = _mm256_fmadd_ps(x, wv[b], acc[r][b]);
        }
    }
    const __m256 zero = _mm256_setzero_ps();
    // Unrolled, like every loop over acc: an index the compiler cannot fold keeps acc in memory,
    // and GCC 12 then stores all of it on every step of the inner loop.
#pragma GCC unroll 2
    for (int b = 0; b < NB; ++b) {
        const int col = o + 8 * b;
        const int n = out - col < 8 ? out - col : 8;
        const __m256i mask =
            _mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
#pragma GCC unroll 6
        for (int r = 0; r < R; ++r) {
            const __m256 v = relu ? _mm256_max_ps(acc[r][b], zero) : acc[r][b];
            if (n == 8)
                _mm256_storeu_ps(Y + r * y_stride + col, v);
            else
                _mm256_maskstore_ps(Y + r * y_stride + col, mask, v);
        }
    }
}

template <int R>
inline void rows(const float* X, int x_stride, const float* Wt, int in, int out, int out_pad,
                 const float* bias, int relu, float* Y) {
    int o = 0;
    for (; o + 16 <= out_pad; o += 16)
        block<R, 2>(X, x_stride, Wt, in, out_pad, bias, relu, Y, out, o, out);
    if (o < out_pad) block<R, 1>(X, x_stride, Wt, in, out_pad, bias, relu, Y, out, o, out);
}

}  // namespace

bool avx2_gemm_compiled() { return true; }

void gemm_bias_avx2(const float* X, int rows_, int x_stride, const float* Wt, int in, int out,
                    int out_pad, const float* bias_pad, int relu, float* Y) {
    int r = 0;
    for (; r + 6 <= rows_; r += 6)
        rows<6>(X + int64_t(r) * x_stride, x_stride, Wt, in, out, out_pad, bias_pad, relu,
                Y + int64_t(r) * out);
    for (; r + 4 <= rows_; r += 4)
        rows<4>(X + int64_t(r) * x_stride, x_stride, Wt, in, out, out_pad, bias_pad, relu,
                Y + int64_t(r) * out);
    for (; r < rows_; ++r)
        rows<1>(X + int64_t(r) * x_stride, x_stride, Wt, in, out, out_pad, bias_pad, relu,
                Y + int64_t(r) * out);
}

}  // namespace lsf::gemm

#else

namespace lsf::gemm {

bool avx2_gemm_compiled() { return false; }
void gemm_bias_avx2(const float*, int, int, const float*, int, int, int, const float*, int,
                    float*) {}

}  // namespace lsf::gemm

#endif
