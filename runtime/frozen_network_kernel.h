// Plain-data interface of the frozen networks' AVX2 and AVX-512 GEMMs
// (runtime/frozen_network_avx2.cpp, runtime/frozen_network_avx512.cpp; see there why nothing
// else may be included). Not installed API.
#pragma once

#include <cstdint>

namespace lsf::gemm {

// Y [rows, out] (row stride out) = act(X [rows, in] (row stride x_stride) W^T + b), act = ReLU
// when relu, else identity; Wt is W^T packed [in][out_pad] (out_pad = out rounded up to 8, zero
// padded), bias_pad has out_pad entries. Requires AVX2 + FMA.
void gemm_bias_avx2(const float* X, int rows, int x_stride, const float* Wt, int in, int out,
                    int out_pad, const float* bias_pad, int relu, float* Y);
bool avx2_gemm_compiled();
// The same with AVX-512 F (runtime/frozen_network_avx512.cpp), bit-identical to gemm_bias_avx2.
// Requires AVX-512 F.
void gemm_bias_avx512(const float* X, int rows, int x_stride, const float* Wt, int in, int out,
                      int out_pad, const float* bias_pad, int relu, float* Y);
bool avx512_gemm_compiled();

}  // namespace lsf::gemm
