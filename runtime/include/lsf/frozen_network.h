// Frozen MLP inference for the runtime: the networks of a .lsfw file (model/weights_file.h,
// model/model_config.h) evaluated on row-major tiles of samples.
//
// A layer is y = act(x W^T + b) with W [out, in] row-major as stored in the file. forward runs,
// per layer, one GEMM of the whole tile (rows x in) x (in x out) into a row-major buffer, then
// one fused pass adding the bias and applying the activation (the activation switch is hoisted
// out of the loop so the pass vectorises). The GEMM is Eigen's, except where the CPU has AVX2 +
// FMA or AVX-512 (lsf::SimdIsa, model/simd_isa.h): then a register-blocked kernel over W^T packed
// at load time, with the bias and a ReLU fused into its stores (runtime/frozen_network_avx2.cpp,
// runtime/frozen_network_avx512.cpp; the two give the same bits). Eigen rounds differently (no
// FMA), so results are reproducible per instruction set family. Everything runs on the calling
// thread: the
// renderer parallelises over tiles, so Eigen never spawns threads of its own.
//
// Input folding (an honest speedup, exact up to float rounding): when the trailing `count`
// inputs of layer 0 are the same for every row of a frame (the field's lighting codes z, z_d),
// W_code z is a constant. split_trailing_inputs() drops those columns from layer 0, and the
// caller passes b0 + W_code z as layer 0's bias (folded_bias()), computed once per lighting, so
// a tile's first GEMM is narrower by 2 x code_width columns and no code is copied per row.
//
// Output folding (the same kind of speedup): when the last layer has no activation and its
// outputs only ever pass through a linear map M that is the same for every row (the field's head,
// the transfer through the environment's SH times E), M (W x + b) = (M W) x + M b, so
// compose_output() builds that narrower last layer once per lighting and forward runs it in
// place of the stored one: the field's last GEMM writes 12 numbers per row instead of 36, and no
// per-row head is applied after it.
//
// Thread-safety: a FrozenMlp is immutable after construction; forward is const and reentrant
// (the scratch buffers are the caller's).
#pragma once

#include "model/model_config.h"
#include "model/simd_isa.h"
#include "model/weights_file.h"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace lsf {

class FrozenMlp {
public:
    using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

    FrozenMlp() = default;
    // Copies spec's tensors out of `file`; throws lsf::Error naming the tensor if one is absent
    // or has the wrong shape (decode_weights_file already guarantees both for a valid file).
    FrozenMlp(const NetSpec& spec, const WeightsFile& file);

    bool empty() const { return layers_.empty(); }
    const NetSpec& spec() const { return spec_; }
    int in() const;   // input width of layer 0 (after split_trailing_inputs)
    int out() const;  // output width of the last layer
    int layers() const { return int(layers_.size()); }
    int max_width() const;  // widest layer output (scratch size per row)

    // Moves the last `count` input columns of layer 0 out of the GEMM (see the header comment).
    // Throws lsf::Error when count >= in().
    void split_trailing_inputs(int count);
    int split_inputs() const { return int(W_split_.cols()); }
    // b0 + W_split v for the split-off inputs' values v (split_inputs() floats).
    std::vector<float> folded_bias(const float* values) const;

    struct Layer;
    // Y [rows, out()] = net(X) for X [rows, in()] with row stride x_stride (>= in(), floats).
    // bias0: layer 0's bias override (folded_bias()), or null for the stored bias (which is only
    // correct when nothing was split). last: the last layer's override (compose_output(); then Y
    // is [rows, last->W.rows()]), or null; not with bias0 on a one-layer net. scratch: reused
    // between calls, grown as needed. isa: the GEMM's instruction set (resolve_isa; Portable is
    // Eigen's GEMM).
    void forward(const float* X, int rows, int x_stride, float* Y, std::vector<float>& scratch,
                 const float* bias0 = nullptr, SimdIsa isa = SimdIsa::Best,
                 const Layer* last = nullptr) const;
    // The GEMM that `isa` runs on this machine: Avx512, Avx2 or Portable (never Best).
    static SimdIsa resolve_isa(SimdIsa isa);

    // The last layer followed by the linear map M [m, out()]: W' = M W, b' = M b (in double),
    // packed for forward's `last`. Throws lsf::Error when the last layer has an activation (M
    // would not commute with it) or M's width is not out().
    Layer compose_output(const RowMatrix& M) const;

    // Multiply-adds x 2 of one forward over `rows` rows (the GEMMs only; with `last` in place of
    // the stored last layer when given).
    int64_t flops(int rows, const Layer* last = nullptr) const;

    struct Layer {
        RowMatrix W;        // [out, in]
        Eigen::VectorXf b;  // [out]
        Activation act = Activation::None;
        // W^T packed [in][out_pad] (out_pad = out rounded up to 8, zeros) and b padded, for the
        // AVX2 and AVX-512 kernels.
        std::vector<float> Wt, b_pad;
        int out_pad = 0;
    };
    const Layer& layer(int i) const { return layers_[size_t(i)]; }

private:
    void pack();                     // fills each layer's Wt / b_pad from W / b
    static void pack(Layer& layer);  // one layer's

    NetSpec spec_;
    std::vector<Layer> layers_;
    RowMatrix W_split_;  // [out0, count] the split-off columns of layer 0
};

// act(y + b) over a rows x cols row-major block, in place (the fused pass of forward).
void add_bias_activate(float* Y, int rows, int cols, const float* b, Activation act);

}  // namespace lsf
