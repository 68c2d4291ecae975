#include "train/shading_op.h"

#include "autodiff/threading.h"

#include <array>

namespace lsf::train {

namespace {

// Rows per parallel chunk: a row costs K light evaluations (~100 ns each), so 32 rows keep a
// chunk well above the TBB dispatch cost.
constexpr int64_t kShadeRowsPerChunk = 32;
constexpr int kMaxFieldSamples = 64;

template <typename T>
struct RowView {
    ShadeInputs<T> in;
    LightsView lights;
};

template <typename T>
void load_row(const ShadingOpConfig& cfg, int64_t r, const T* material, const T* field,
              const T* features, const float* visibility, int64_t K, RowView<T>& v) {
    const int S = cfg.field_samples;
    const PreparedLighting& P = *cfg.lightings[size_t(cfg.row_lighting[size_t(r)])];
    const FeatureLayout& L = cfg.layout;
    const ShadeGeometry<T> g =
        shade_geometry_from_row(L, features + r * L.count, cfg.effective_albedo);
    v.in.n = g.n;
    v.in.wo = g.wo;
    v.in.albedo = g.albedo;
    v.in.roughness = g.roughness;
    v.in.eta = g.ior;
    set_material(v.in, MaterialValues<T>::read(material + r * kMaterialValues));
    v.in.back = cfg.row_back.empty() ? Vec3<T>(T(0), T(0), T(0))
                                     : cfg.row_back[size_t(r)].template cast<T>();
    v.in.diffusion = cfg.row_diffusion.empty() ? Vec3<T>(T(0), T(0), T(0))
                                               : cfg.row_diffusion[size_t(r)].template cast<T>();
    v.in.field_sh = field + r * S * kFieldShCount;
    v.in.field_samples = S;
    v.in.visibility = visibility + r * K;
    v.in.residual = &P.lights.residual;
    v.in.specular_map = &P.specular;
    v.in.specular_visibility =
        cfg.row_mirror_visibility.empty() ? T(1) : T(cfg.row_mirror_visibility[size_t(r)]);
    v.in.terms = cfg.terms;
    v.lights = lights_view(P.lights);
}

}  // namespace

ShadingOp::ShadingOp(ShadingOpConfig config) : config_(std::move(config)) {
    if (config_.field_samples < 1 || config_.field_samples > kMaxFieldSamples)
        ad::detail::fail("lsf_shade: field_samples is ", config_.field_samples, "; expected 1 .. ",
                         kMaxFieldSamples);
    for (size_t i = 0; i < config_.lightings.size(); ++i)
        if (!config_.lightings[i]) ad::detail::fail("lsf_shade: lighting ", i, " is null");
    for (size_t r = 0; r < config_.row_lighting.size(); ++r) {
        const int32_t l = config_.row_lighting[r];
        if (l < 0 || size_t(l) >= config_.lightings.size())
            ad::detail::fail("lsf_shade: row ", r, " has lighting index ", l, "; expected 0 .. ",
                             int64_t(config_.lightings.size()) - 1);
    }
    if (!config_.row_back.empty() && config_.row_back.size() != config_.row_lighting.size())
        ad::detail::fail("lsf_shade: ", config_.row_back.size(), " back irradiances for ",
                         config_.row_lighting.size(), " rows");
    if (!config_.row_diffusion.empty() &&
        config_.row_diffusion.size() != config_.row_lighting.size())
        ad::detail::fail("lsf_shade: ", config_.row_diffusion.size(), " diffusion deltas for ",
                         config_.row_lighting.size(), " rows");
    if (!config_.row_mirror_visibility.empty() &&
        config_.row_mirror_visibility.size() != config_.row_lighting.size())
        ad::detail::fail("lsf_shade: ", config_.row_mirror_visibility.size(),
                         " mirror visibilities for ", config_.row_lighting.size(), " rows");
    if (config_.layout.wo < 0 || config_.layout.roughness < 0 || config_.layout.ior < 0)
        ad::detail::fail("lsf_shade: the feature layout lacks wo / roughness / ior columns");
}

std::vector<ad::OutputSpec> ShadingOp::output_specs(std::span<const ad::TensorView> in) const {
    if (in.size() != 4)
        ad::detail::fail(
            "lsf_shade: expected 4 inputs (material, field, features, visibility), got ",
            in.size());
    const ad::TensorView &mat = in[0], &field = in[1], &feat = in[2], &vis = in[3];
    const int64_t N = int64_t(config_.row_lighting.size());
    const int S = config_.field_samples;
    if (mat.shape != ad::Shape{N, kMaterialValues})
        ad::detail::fail("lsf_shade: material is ", mat.shape.str(), "; expected [", N, ", ",
                         kMaterialValues, "] (s, sigma RGB, rf, gamma RGB, tau RGB, beta RGB)");
    if (field.shape != ad::Shape{N, int64_t(S) * kFieldShCount})
        ad::detail::fail("lsf_shade: field is ", field.shape.str(), "; expected [", N, ", ",
                         S * kFieldShCount, "]");
    if (feat.shape != ad::Shape{N, config_.layout.count})
        ad::detail::fail("lsf_shade: features is ", feat.shape.str(), "; expected [", N, ", ",
                         config_.layout.count, "]");
    if (vis.shape.rank() != 2 || vis.shape[0] != N)
        ad::detail::fail("lsf_shade: visibility is ", vis.shape.str(), "; expected [", N, ", K]");
    if (vis.dtype != ad::DType::F32) ad::detail::fail("lsf_shade: visibility must be f32");
    if (field.dtype != mat.dtype || feat.dtype != mat.dtype)
        ad::detail::fail("lsf_shade: material, field and features must share a dtype (got ",
                         ad::dtype_name(mat.dtype), ", ", ad::dtype_name(field.dtype), ", ",
                         ad::dtype_name(feat.dtype), ")");
    for (const PreparedLighting* P : config_.lightings)
        if (int64_t(P->lights.size()) > vis.shape[1])
            ad::detail::fail("lsf_shade: a lighting has ", P->lights.size(),
                             " lights but visibility has only ", vis.shape[1], " columns");
    return {{ad::Shape{N, 3}, mat.dtype}};
}

void ShadingOp::forward(ad::ForwardContext& ctx) const {
    ad::dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        const T* material = ctx.input(0).as<T>();
        const T* field = ctx.input(1).as<T>();
        const T* features = ctx.input(2).as<T>();
        const float* vis = ctx.input(3).as<float>();
        const int64_t K = ctx.input(3).shape[1];
        T* out = ctx.output(0).as<T>();
        const int64_t N = ctx.output(0).shape[0];
        ad::parallel_chunks(N, kShadeRowsPerChunk, [&](int64_t, int64_t b, int64_t e) {
            RowView<T> v;
            for (int64_t r = b; r < e; ++r) {
                load_row(config_, r, material, field, features, vis, K, v);
                const Vec3<T> Lo = shade_sample(v.in, v.lights);
                for (int c = 0; c < 3; ++c) out[r * 3 + c] = Lo[c];
            }
        });
    });
}

void ShadingOp::vjp(ad::BackwardContext& ctx) const {
    const bool want_mat = ctx.needs_input_grad(0), want_field = ctx.needs_input_grad(1);
    if (!want_mat && !want_field) return;
    ad::dispatch(ctx.input(0).dtype, [&](auto tag) {
        using T = decltype(tag);
        const T* material = ctx.input(0).as<T>();
        const T* field = ctx.input(1).as<T>();
        const T* features = ctx.input(2).as<T>();
        const float* vis = ctx.input(3).as<float>();
        const int64_t K = ctx.input(3).shape[1];
        const T* gout = ctx.output_grad(0).as<T>();
        T* gmat = want_mat ? ctx.input_grad(0).as<T>() : nullptr;
        T* gfield = want_field ? ctx.input_grad(1).as<T>() : nullptr;
        const int S = config_.field_samples;
        const int64_t N = ctx.input(0).shape[0];
        ad::parallel_chunks(N, kShadeRowsPerChunk, [&](int64_t, int64_t b, int64_t e) {
            RowView<T> v;
            std::array<T, kMaxFieldSamples * kFieldShCount> gf;
            for (int64_t r = b; r < e; ++r) {
                load_row(config_, r, material, field, features, vis, K, v);
                const Vec3<T> dLo(gout[r * 3], gout[r * 3 + 1], gout[r * 3 + 2]);
                ShadeGrads<T> g;
                if (gfield) {
                    std::fill(gf.begin(), gf.begin() + S * kFieldShCount, T(0));
                    g.field_sh = gf.data();
                }
                shade_sample_vjp(v.in, v.lights, dLo, &g);
                if (gmat) {
                    T gm[kMaterialValues];
                    MaterialValues<T>{.specular = g.specular,
                                      .sigma = g.sigma,
                                      .roughness_factor = g.roughness_factor,
                                      .diffuse_gain = g.diffuse_gain,
                                      .transmittance = g.transmittance,
                                      .diffusion_weight = g.diffusion_weight}
                        .write(gm);
                    for (int k = 0; k < kMaterialValues; ++k)
                        gmat[r * kMaterialValues + k] += gm[k];
                }
                if (gfield) {
                    T* gr = gfield + r * S * kFieldShCount;
                    for (int i = 0; i < S * kFieldShCount; ++i) gr[i] += gf[size_t(i)];
                }
            }
        });
    });
}

ad::Tensor shade(ShadingOpConfig config, const ad::Tensor& material, const ad::Tensor& field,
                 const ad::Tensor& features, const ad::Tensor& visibility) {
    auto op = std::make_shared<const ShadingOp>(std::move(config));
    const ad::Tensor inputs[4] = {material, field, features, visibility};
    return ad::apply_op(std::shared_ptr<const ad::CustomOp>(op), inputs)[0];
}

}  // namespace lsf::train
