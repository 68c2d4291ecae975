#include "train/network_ops.h"

#include "autodiff/custom_op.h"
#include "autodiff/threading.h"
#include "model/forward.h"

#include <ceres/jet.h>

#include <algorithm>
#include <array>

namespace lsf::train {

namespace {

constexpr int64_t kNetworkRowsPerChunk = 256;
constexpr int kMaxMaterialOutputs = 16;

// gx[0, n) += J^T gy for y = f(x) (m outputs), J from one forward-mode pass of f in
// ceres::Jet<T, N>: x[i] carries the unit derivative e_i. f(const J* x, J* y).
template <int N, int M, typename T, typename F>
void jet_vjp(F&& f, const T* x, int n, const T* gy, T* gx) {
    using J = ceres::Jet<T, N>;
    std::array<J, N> xj;
    for (int i = 0; i < n; ++i) xj[size_t(i)] = J(x[i], i);
    std::array<J, M> yj;
    f(xj.data(), yj.data());
    for (int k = 0; k < M; ++k)
        for (int i = 0; i < n; ++i) gx[i] += gy[k] * yj[size_t(k)].v[i];
}

class MaterialHeadsOp final : public ad::CustomOp {
public:
    explicit MaterialHeadsOp(const ModelConfig& config) : config_(config) {}
    const char* name() const override { return "lsf_material_heads"; }
    std::vector<ad::OutputSpec> output_specs(std::span<const ad::TensorView> in) const override {
        const int mo = config_.material_outputs();
        if (in.size() != 1 || in[0].shape.rank() != 2 || in[0].shape[1] != mo)
            ad::detail::fail("lsf_material_heads: expected raw [N, ", mo, "], got ",
                             in.empty() ? std::string("nothing") : in[0].shape.str());
        return {{ad::Shape{in[0].shape[0], kMaterialValues}, in[0].dtype}};
    }
    void forward(ad::ForwardContext& ctx) const override {
        ad::dispatch(ctx.input(0).dtype, [&](auto tag) {
            using T = decltype(tag);
            const T* raw = ctx.input(0).as<T>();
            T* out = ctx.output(0).as<T>();
            const int mo = config_.material_outputs();
            ad::parallel_chunks(
                ctx.input(0).shape[0], kNetworkRowsPerChunk, [&](int64_t, int64_t b, int64_t e) {
                    for (int64_t r = b; r < e; ++r)
                        material_heads(config_, raw + r * mo).write(out + r * kMaterialValues);
                });
        });
    }
    void vjp(ad::BackwardContext& ctx) const override {
        if (!ctx.needs_input_grad(0)) return;
        ad::dispatch(ctx.input(0).dtype, [&](auto tag) {
            using T = decltype(tag);
            using J = ceres::Jet<T, kMaxMaterialOutputs>;
            const T* raw = ctx.input(0).as<T>();
            const T* gout = ctx.output_grad(0).as<T>();
            T* graw = ctx.input_grad(0).as<T>();
            const int mo = config_.material_outputs();
            ad::parallel_chunks(
                ctx.input(0).shape[0], kNetworkRowsPerChunk, [&](int64_t, int64_t b, int64_t e) {
                    for (int64_t r = b; r < e; ++r)
                        jet_vjp<kMaxMaterialOutputs, kMaterialValues>(
                            [&](const J* x, J* y) { material_heads(config_, x).write(y); },
                            raw + r * mo, mo, gout + r * kMaterialValues, graw + r * mo);
                });
        });
    }

private:
    ModelConfig config_;
};

class FieldHeadOp final : public ad::CustomOp {
public:
    FieldHeadOp(const ModelTerms& terms,
                std::vector<std::shared_ptr<const PreparedLighting>> lightings,
                std::vector<int32_t> row_lighting)
        : terms_(terms), lightings_(std::move(lightings)), row_lighting_(std::move(row_lighting)) {
        for (size_t r = 0; r < row_lighting_.size(); ++r) {
            const int32_t l = row_lighting_[r];
            if (l < 0 || size_t(l) >= lightings_.size() || !lightings_[size_t(l)])
                ad::detail::fail("lsf_field_head: row ", r, " has lighting index ", l,
                                 "; expected 0 .. ", int64_t(lightings_.size()) - 1);
        }
    }
    const char* name() const override { return "lsf_field_head"; }
    std::vector<ad::OutputSpec> output_specs(std::span<const ad::TensorView> in) const override {
        const int outs = kFieldShCoeffs * field_coefficient_inputs(terms_);
        const int64_t N = int64_t(row_lighting_.size());
        if (in.size() != 1 || in[0].shape != ad::Shape{N, outs})
            ad::detail::fail("lsf_field_head: expected raw [", N, ", ", outs, "], got ",
                             in.empty() ? std::string("nothing") : in[0].shape.str());
        return {{ad::Shape{N, kFieldShCount}, in[0].dtype}};
    }
    void forward(ad::ForwardContext& ctx) const override {
        ad::dispatch(ctx.input(0).dtype, [&](auto tag) {
            using T = decltype(tag);
            const T* raw = ctx.input(0).as<T>();
            T* out = ctx.output(0).as<T>();
            const int outs = kFieldShCoeffs * field_coefficient_inputs(terms_);
            ad::parallel_chunks(int64_t(row_lighting_.size()), kNetworkRowsPerChunk,
                                [&](int64_t, int64_t b, int64_t e) {
                                    for (int64_t r = b; r < e; ++r)
                                        field_head(terms_, raw + r * outs, lighting(r),
                                                   out + r * kFieldShCount);
                                });
        });
    }
    void vjp(ad::BackwardContext& ctx) const override {
        if (!ctx.needs_input_grad(0)) return;
        ad::dispatch(ctx.input(0).dtype, [&](auto tag) {
            using T = decltype(tag);
            using J = ceres::Jet<T, 9>;
            const T* raw = ctx.input(0).as<T>();
            const T* gout = ctx.output_grad(0).as<T>();
            T* graw = ctx.input_grad(0).as<T>();
            const int w = field_coefficient_inputs(terms_);
            const int outs = kFieldShCoeffs * w;
            ad::parallel_chunks(
                int64_t(row_lighting_.size()), kNetworkRowsPerChunk,
                [&](int64_t, int64_t b, int64_t e) {
                    for (int64_t r = b; r < e; ++r) {
                        const PreparedLighting& P = lighting(r);
                        const float* env = transfer_source(terms_, P).data();
                        // Coefficient kk's three numbers read only its own w raw numbers.
                        for (int kk = 0; kk < kFieldShCoeffs; ++kk)
                            jet_vjp<9, 3>(
                                [&](const J* x, J* y) {
                                    field_head_coefficient(terms_, x, env, P.field_scale(), y);
                                },
                                raw + r * outs + kk * w, w, gout + r * kFieldShCount + kk * 3,
                                graw + r * outs + kk * w);
                    }
                });
        });
    }

private:
    const PreparedLighting& lighting(int64_t r) const {
        return *lightings_[size_t(row_lighting_[size_t(r)])];
    }
    ModelTerms terms_;
    std::vector<std::shared_ptr<const PreparedLighting>> lightings_;
    std::vector<int32_t> row_lighting_;
};

class PoolTokensOp final : public ad::CustomOp {
public:
    explicit PoolTokensOp(std::vector<float> weights) : weights_(std::move(weights)) {}
    const char* name() const override { return "lsf_pool_tokens"; }
    std::vector<ad::OutputSpec> output_specs(std::span<const ad::TensorView> in) const override {
        if (in.size() != 1 || in[0].shape.rank() != 2 || in[0].shape[0] != int64_t(weights_.size()))
            ad::detail::fail("lsf_pool_tokens: expected emb [", weights_.size(), ", D], got ",
                             in.empty() ? std::string("nothing") : in[0].shape.str());
        return {{ad::Shape{1, in[0].shape[1]}, in[0].dtype}};
    }
    void forward(ad::ForwardContext& ctx) const override {
        ad::dispatch(ctx.input(0).dtype, [&](auto tag) {
            using T = decltype(tag);
            lsf::pool_tokens(ctx.input(0).as<T>(), weights_.data(), int(weights_.size()),
                             int(ctx.input(0).shape[1]), ctx.output(0).as<T>());
        });
    }
    void vjp(ad::BackwardContext& ctx) const override {
        if (!ctx.needs_input_grad(0)) return;
        ad::dispatch(ctx.input(0).dtype, [&](auto tag) {
            using T = decltype(tag);
            const T* gz = ctx.output_grad(0).as<T>();
            T* gemb = ctx.input_grad(0).as<T>();
            const int64_t D = ctx.input(0).shape[1];
            for (size_t t = 0; t < weights_.size(); ++t)
                for (int64_t d = 0; d < D; ++d) gemb[int64_t(t) * D + d] += T(weights_[t]) * gz[d];
        });
    }

private:
    std::vector<float> weights_;
};

}  // namespace

ad::Tensor material_values(const ModelConfig& config, const ad::Tensor& raw, int64_t rows,
                           ad::DType dtype, ad::Tape& tape) {
    if (config.material_outputs() > kMaxMaterialOutputs)
        ad::detail::fail("lsf_material_heads: ", config.material_outputs(),
                         " material outputs; at most ", kMaxMaterialOutputs);
    if (raw.defined()) {
        const ad::Tensor in[1] = {raw};
        return ad::apply_op(std::make_shared<const MaterialHeadsOp>(config), in)[0];
    }
    ad::Tensor d = ad::Tensor::empty(ad::Shape{rows, kMaterialValues}, dtype);
    ad::dispatch(dtype, [&](auto tag) {
        using T = decltype(tag);
        const MaterialValues<T> defaults = material_heads<T>(config, nullptr);
        T* p = d.data<T>();
        for (int64_t r = 0; r < rows; ++r) defaults.write(p + r * kMaterialValues);
    });
    return tape.constant(d);
}

ad::Tensor field_sh(const ModelTerms& terms, const ad::Tensor& raw,
                    std::vector<std::shared_ptr<const PreparedLighting>> lightings,
                    std::vector<int32_t> row_lighting) {
    const ad::Tensor in[1] = {raw};
    return ad::apply_op(
        std::make_shared<const FieldHeadOp>(terms, std::move(lightings), std::move(row_lighting)),
        in)[0];
}

ad::Tensor pool_tokens(const ad::Tensor& emb, std::vector<float> weights) {
    const ad::Tensor in[1] = {emb};
    return ad::apply_op(std::make_shared<const PoolTokensOp>(std::move(weights)), in)[0];
}

}  // namespace lsf::train
