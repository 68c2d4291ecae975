#include "model/forward.h"

#include <Eigen/Core>

#include <algorithm>
#include <vector>

namespace lsf {

namespace {

// Aligned, and a multiple of 16 long: Eigen then takes every element through its packet path.
// Otherwise an unaligned head and the last rows % packet elements go through scalar std::exp
// and friends, and a sample's heads would depend on where it sits in its tile.
using Column = Eigen::Map<Eigen::ArrayXf, Eigen::AlignedMax>;
constexpr int kColumnPad = 16;

// apply_activation's Sigmoid and Softplus by the same formulas, one exp of -|x| each, so
// neither overflows; in place over a contiguous column.
void sigmoid(Column x) {
    const Eigen::ArrayXf e = (-x.abs()).exp();
    x = (x >= 0.0f).select(1.0f / (1.0f + e), e / (1.0f + e));
}
// log1p(e) as log(u) e / (u - 1), u = 1 + e (Goldberg's formula, Eigen's own packet log1p):
// Eigen 3.4 evaluates ArrayXf::log1p one scalar log1pf at a time, but log vectorises.
void softplus(Column x) {
    const Eigen::ArrayXf e = (-x.abs()).exp(), u = 1.0f + e;
    x = x.max(0.0f) + (u == 1.0f).select(e, u.log() * e / (u - 1.0f));
}
void exp_tanh(Column x, float range) { x = (range * x.tanh()).exp(); }

}  // namespace

void material_heads_rows(const ModelConfig& cfg, const float* raw, int rows, float* out) {
    if (rows <= 0) return;
    const MaterialValues<float> defaults;  // the disabled heads' values
    if (!raw) {
        for (int r = 0; r < rows; ++r) defaults.write(out + int64_t(r) * kMaterialValues);
        return;
    }
    // The tile by value columns (kMaterialValues x rows, contiguous), so that each head is one
    // vectorised pass; then back to rows.
    const int padded = (rows + kColumnPad - 1) / kColumnPad * kColumnPad;
    std::vector<float, Eigen::aligned_allocator<float>> cols(size_t(kMaterialValues) *
                                                             size_t(padded));
    const auto col = [&](int value) {
        return Column(cols.data() + size_t(value) * padded, padded);
    };
    float d[kMaterialValues];
    defaults.write(d);
    for (int k = 0; k < kMaterialValues; ++k) col(k).setConstant(d[k]);
    const MaterialHeadList list = material_head_list(cfg);
    const int mo = list.count;
    for (int i = 0; i < list.count; ++i) {
        const MaterialHead& h = list.heads[size_t(i)];
        float* c = cols.data() + size_t(h.value) * padded;
        for (int r = 0; r < rows; ++r) c[r] = raw[int64_t(r) * mo + i];
        std::fill(c + rows, c + padded, 0.0f);
        Column x = col(h.value);
        switch (h.fn) {
            case MaterialHead::Fn::ScaledSigmoid:
                sigmoid(x);
                if (h.scale != 1.0f) x *= h.scale;
                break;
            case MaterialHead::Fn::Softplus: softplus(x); break;
            case MaterialHead::Fn::ExpTanh: exp_tanh(x, h.scale); break;
        }
    }
    for (int r = 0; r < rows; ++r)
        for (int k = 0; k < kMaterialValues; ++k)
            out[int64_t(r) * kMaterialValues + k] = cols[size_t(k) * padded + size_t(r)];
}

}  // namespace lsf
