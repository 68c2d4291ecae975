// The lsf shading model of one sample (DESIGN.md section 5) and its hand-written VJP.
//
//   Lo = max(0, sum_k V_k (L_k Omega_k) s f_GGX(w_k, wo; alpha) (n . w_k)+         surface, direct
//      + s A(n . wo; alpha, eta) R_residual(r; alpha)                             surface, residual
//      + T_o albedo gamma [ sum_k V_k (L_k Omega_k) g_sigma(n . w_k)             subsurface, direct
//                          + E_residual(n) + E_field(n) ]                        residual, field
//      + T_o albedo tau B                                                        transmission
//      + T_o albedo beta Delta)                                                  diffusion
//   T_o = (1 - F(n . wo; eta)) / pi,   alpha = roughness_to_alpha(roughness * rf),
//
// per RGB channel, with
//   f_GGX       GGX + height-correlated Smith G2 + exact dielectric Fresnel (core/shading/ggx.h),
//   g_sigma     the per-channel scattering cosine of width sigma_c (core/shading/scatter_cosine.h),
//   E_residual  max(0, order-2 irradiance of the LightSet's residual SH)      (core/sh.h),
//   A, R_residual  the specular lobe's directional albedo and the residual SH's radiance at the
//               mirror direction r = 2 (n . wo) n - wo, its bands scaled by the lobe's spread
//               b_l (core/shading/ggx_lobe.h), clamped >= 0 per channel. Without it the specular
//               sees only the lights: under an overcast sky 38% of the light is in the residual,
//               and on dark skin the specular is half of what the camera sees (bench/RESULTS.md,
//               "Generalization").
// With terms.env_specular (and a map) a smooth surface's specular is instead s A P(r; rough) V_r:
// P the whole environment prefiltered by the lobe (core/specular_map.h), V_r the sample's
// visibility toward r from the visibility cache (model/visibility.h mirror_visibility), and the
// lights carry none of it; a rough one keeps the lights and the residual; the share w of the
// map blends between (env_specular_weight). A smooth surface then mirrors the HDRI, where 256
// point lights (13 degrees apart) give it specks.
//   E_field     the mean over the S field samples (surface + shell, see model/model_config.h) of
//               the degree-1 irradiance of the field's 12 SH numbers, per channel: signed by
//               default (terms.signed_field), so the field corrects the physical terms both ways
//               (subsurface light bleeds into shadows and leaves the lit side); each sample's
//               irradiance clamped to >= 0 when signed_field is false (the field only adds light).
//   gamma       the learned diffuse gain (RGB, > 0): the effective albedo of a translucent,
//               finite body is not the albedo map's (light leaves through the boundary, thin
//               parts transmit), and differs per channel.
//   tau B       light through thin parts: B the back-side irradiance (model/transmission.h, a
//               constant input), tau in [0, 1] the learned per-channel transmittance.
//   beta Delta  light carried sideways under the skin: Delta the blurred minus the local direct
//               irradiance (model/diffusion.h, a constant input), beta in [0, 1] the learned
//               per-channel share of the blur.
// The outer max(0, .) only acts when a signed field pulls a channel below zero; it passes no
// gradient there.
// The per-light sum is exactly core/shading/shading.h shade_surface_direct, with the light-
// independent factors (T_o, alpha) hoisted out of the loop. Lo = 0 when n . wo <= 0 (the sample
// does not face the viewer), as in shade_surface_direct.
//
// Learned inputs (the VJP's outputs): s (specular strength), sigma (3 widths >= 0), rf (roughness
// factor > 0), gamma (3 diffuse gains > 0), tau (3 transmittances) and beta (3 diffusion shares)
// from the material network's heads, and the field SH (S x 12, already multiplied by the
// lighting's energy normaliser E). n, wo, albedo, roughness, eta, visibility, lights, the
// residual, B and Delta are constants of the op.
//
// Field SH layout: field_sh[j * 12 + k * 3 + c], sample j < S, SH coefficient k < 4 (order of
// core/sh.h: Y00, Y1-1 (y), Y10 (z), Y11 (x)), channel c < 3. They are SH coefficients of the
// local incoming *radiance*; E_field(n) applies the clamped-cosine convolution A_0 = pi,
// A_1 = 2 pi / 3.
//
// Horizon culling: a light contributes exactly 0 when V_k = 0, or when n . w_k <= 0 (no surface
// term) and n . w_k + sigma_c <= 0 for every channel (no subsurface term: g_sigma is 0 there).
// shade_sample skips those lights; adding an exact +0 to a float sum never changes it, so culling
// gives bit-identical results to evaluating every light (`cull = false`, tested). The runtime
// relies on this to skip work.
//
// Known value (white furnace-like): albedo 1, uniform environment L (residual only: c_00 =
// 2 sqrt(pi) L), specular off, sigma = 0, gamma = 1, no field: Lo = (1 - F(n . wo)) L. With the
// specular on and albedo 0 instead: Lo = s A(n . wo) L, the lobe's own furnace.
// Scale equivariance: every term is linear in (L_Omega, residual, field_sh) and max(0, k x) =
// k max(0, x) for k > 0; scaling all three by k scales Lo by k.
//
// Templated on T (float, double, ceres::Jet) like the kernels it calls; header-only so the
// runtime (core + model) and the trainer's fused op (train/shading_op.h) share the one definition.
#pragma once

#include "core/math.h"
#include "core/sh.h"
#include "core/shading/ggx_lobe.h"
#include "core/shading/shading.h"
#include "core/skydome.h"
#include "core/specular_map.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace lsf {

// Which terms of the equation are evaluated (ablations; a model exported without a term skips it).
struct ShadeTerms {
    bool surface = true;       // s f_GGX direct specular
    bool subsurface = true;    // T_o albedo sum_k V_k L_k g_sigma direct diffuse / subsurface
    bool residual = true;      // T_o albedo E_residual
    bool field = true;         // T_o albedo E_field
    bool signed_field = true;  // E_field unclamped (false: each field sample's E clamped >= 0)
    bool transmission = true;  // T_o albedo tau B (0 anyway while B = 0)
    bool diffusion = true;     // T_o albedo beta Delta (0 anyway while Delta = 0)
    // s A R(r): the residual SH reflected by the specular lobe (with `surface` only).
    bool residual_specular = true;
    // s A P(r) V: a smooth surface's specular reflects the prefiltered environment
    // (ShadeInputs::specular_map) instead of the lights and the residual, blended by roughness
    // (env_specular_weight; with `surface` only; needs the map).
    bool env_specular = false;
};

inline constexpr int kFieldShCoeffs = 4;                  // degree-1 SH
inline constexpr int kFieldShCount = kFieldShCoeffs * 3;  // x RGB: 12 numbers per field sample

// The SkyDome lights the equation sums over (a non-owning view; float storage).
struct LightsView {
    int K = 0;
    const Vec3f* directions = nullptr;  // unit, toward the light
    const Vec3f* L_Omega = nullptr;     // radiance x solid angle (RGB)
};
inline LightsView lights_view(const LightSet& lights) {
    return {int(lights.size()), lights.directions.data(), lights.L_Omega.data()};
}

template <typename T>
struct ShadeInputs {
    Vec3<T> n = Vec3<T>(T(0), T(0), T(1));       // unit shading normal (normal map applied)
    Vec3<T> wo = Vec3<T>(T(0), T(0), T(1));      // unit direction toward the viewer
    Vec3<T> albedo = Vec3<T>(T(1), T(1), T(1));  // linear RGB in [0, 1]
    T roughness = T(0.4);  // the asset's perceptual roughness, before the correction
    T eta = T(1.4);        // IOR n_inside / n_outside
    // Material network heads (model/model_config.h); the physical defaults.
    T specular = T(1);                          // s >= 0
    Vec3<T> sigma = Vec3<T>(T(0), T(0), T(0));  // scattering-cosine widths >= 0 (0: Lambert cosine)
    T roughness_factor = T(1);                  // rf > 0: roughness' = roughness * rf
    Vec3<T> diffuse_gain = Vec3<T>(T(1), T(1), T(1));   // gamma > 0, multiplies the bracket
    Vec3<T> transmittance = Vec3<T>(T(0), T(0), T(0));  // tau in [0, 1]
    Vec3<T> back = Vec3<T>(T(0), T(0), T(0));  // B, the back-side irradiance (model/transmission.h)
    Vec3<T> diffusion_weight = Vec3<T>(T(0), T(0), T(0));  // beta in [0, 1]
    Vec3<T> diffusion = Vec3<T>(T(0), T(0), T(0));         // Delta (model/diffusion.h)
    // Field SH, field_samples x 12 (layout in the header comment), already times E. May be null
    // when terms.field is false.
    const T* field_sh = nullptr;
    int field_samples = 1;
    const float* visibility = nullptr;  // K values in [0, 1]; null = every light visible
    const SH9* residual = nullptr;      // the LightSet's residual radiance SH; null = none
    // The prefiltered environment (terms.env_specular) and the share of it the sample sees
    // toward its mirror direction (mirror_visibility, model/visibility.h).
    const SpecularMap* specular_map = nullptr;
    T specular_visibility = T(1);
    ShadeTerms terms;
};

// Gradients of a scalar loss w.r.t. the learned inputs. shade_sample_vjp ADDS into them.
template <typename T>
struct ShadeGrads {
    T specular = T(0);
    Vec3<T> sigma = Vec3<T>(T(0), T(0), T(0));
    T roughness_factor = T(0);
    Vec3<T> diffuse_gain = Vec3<T>(T(0), T(0), T(0));
    Vec3<T> transmittance = Vec3<T>(T(0), T(0), T(0));
    Vec3<T> diffusion_weight = Vec3<T>(T(0), T(0), T(0));
    T* field_sh = nullptr;  // field_samples x 12, accumulated (+=); null: not wanted
};

namespace detail {

// Where the specular comes from. With env_specular (and a map) a smooth surface reflects the
// prefiltered map; a rough one the explicit lights plus the residual SH, and between the two
// the shares blend linearly in the asset's roughness (a constant of the op: no gradient). The
// reason is sampling: 256 point lights stand ~13 degrees apart, and a lobe narrower than that
// (rough <= 0.25: alpha 0.06, ~7 degrees) falls between them and shows specks, while the map
// prefiltered for an isotropic lobe blurs a compact source's highlight that an exact GGX per
// light draws right once the lobe spans the lights (rough >= 0.35: bench/RESULTS.md,
// "Generalization").
inline constexpr double kEnvSpecularFullRough = 0.25, kEnvSpecularNoneRough = 0.35;
// The map's share at the asset's roughness, the terms and the map present.
inline double env_specular_share(double roughness) {
    return std::clamp(
        (kEnvSpecularNoneRough - roughness) / (kEnvSpecularNoneRough - kEnvSpecularFullRough), 0.0,
        1.0);
}
template <typename T>
inline double env_specular_weight(const ShadeInputs<T>& in) {
    if (!(in.terms.surface && in.terms.env_specular && in.specular_map)) return 0.0;
    return env_specular_share(shading::scalar_value(in.roughness));
}
// Light-independent factors of one sample.
template <typename T>
struct ShadeCommon {
    T cos_o;
    T transmit;  // T_o = (1 - F(n.wo)) / pi
    T alpha;
    T rough;  // roughness * rf, before squaring
    bool alpha_clamped;
    T max_width;       // max_c max0(sigma_c), for culling
    double env_share;  // env_specular_weight: the prefiltered map's share of the specular
};

template <typename T>
inline ShadeCommon<T> shade_common(const ShadeInputs<T>& in) {
    using namespace shading;
    ShadeCommon<T> c;
    c.cos_o = dot(in.n, in.wo);
    c.transmit = (T(1) - fresnel_dielectric(c.cos_o, in.eta)) * T(kInvPi);
    c.rough = in.roughness * in.roughness_factor;
    const T a = c.rough * c.rough;
    c.alpha_clamped = a < T(kMinAlpha);
    c.alpha = c.alpha_clamped ? T(kMinAlpha) : a;
    c.max_width = max0(in.sigma[0]);
    if (max0(in.sigma[1]) > c.max_width) c.max_width = max0(in.sigma[1]);
    if (max0(in.sigma[2]) > c.max_width) c.max_width = max0(in.sigma[2]);
    c.env_share = env_specular_weight(in);
    return c;
}

template <typename T>
inline bool env_specular_on(const ShadeCommon<T>& c) {
    return c.env_share > 0.0;
}
template <typename T>
inline bool light_specular_on(const ShadeInputs<T>& in, const ShadeCommon<T>& c) {
    return in.terms.surface && c.env_share < 1.0;
}

// True when light k contributes exactly 0 (see "Horizon culling").
template <typename T>
inline bool light_is_culled(const ShadeInputs<T>& in, const ShadeCommon<T>& c, float V,
                            const T& cos_i) {
    if (!(V > 0.0f)) return true;
    const bool surface_zero = !light_specular_on(in, c) || !(cos_i > T(0));
    const bool subsurface_zero = !in.terms.subsurface || !(cos_i + c.max_width > T(0));
    return surface_zero && subsurface_zero;
}

// The specular of the light the explicit lights do not carry, s A R, and the pieces its VJP
// needs. R is the residual SH at the mirror direction (its bands scaled by the lobe's spread,
// clamped >= 0) times 1 - w, plus, with env_specular's share w, the prefiltered map there
// times the sample's visibility toward it; the lights' specular sum is scaled by 1 - w.
template <typename T>
struct AmbientSpecular {
    Vec3<T> value = Vec3<T>(T(0), T(0), T(0));       // s A R, per channel
    T albedo = T(0), d_albedo = T(0);                // A and dA / d rough
    Vec3<T> radiance = Vec3<T>(T(0), T(0), T(0));    // R
    Vec3<T> d_radiance = Vec3<T>(T(0), T(0), T(0));  // dR / d rough
};

template <typename T>
inline bool residual_specular_on(const ShadeInputs<T>& in, const ShadeCommon<T>& c) {
    return light_specular_on(in, c) && in.terms.residual_specular && in.residual;
}
template <typename T>
inline bool has_ambient_specular(const ShadeInputs<T>& in, const ShadeCommon<T>& c) {
    return env_specular_on(c) || residual_specular_on(in, c);
}

template <typename T>
inline AmbientSpecular<T> ambient_specular(const ShadeInputs<T>& in, const ShadeCommon<T>& c) {
    using namespace shading;
    AmbientSpecular<T> p;
    // The lobe is tabulated over rough = sqrt(alpha); a clamped alpha is a constant rough.
    const T rough = c.alpha_clamped ? T(std::sqrt(kMinAlpha)) : c.rough;
    GgxLobe<T> slope;
    const GgxLobe<T> lobe =
        ggx_lobe_with_slope(scalar_value(c.cos_o), rough, scalar_value(in.eta), &slope);
    p.albedo = lobe.albedo;
    p.d_albedo = slope.albedo;
    const Vec3<T> r = in.n * (T(2) * c.cos_o) - in.wo;
    const double w = c.env_share;
    if (w > 0.0) {
        const Vec3f rf(float(scalar_value(r[0])), float(scalar_value(r[1])),
                       float(scalar_value(r[2])));
        Vec3<T> dP;
        const Vec3<T> P = in.specular_map->eval(rf, rough, &dP);
        p.radiance += P * (in.specular_visibility * T(w));
        p.d_radiance += dP * (in.specular_visibility * T(w));
    }
    if (residual_specular_on(in, c)) {
        const std::array<T, 9> Y = sh_basis<9>(r);
        std::array<Vec3<T>, 3> band;  // sum_m c_lm Y_lm(r), bands 0, 1, 2
        band.fill(Vec3<T>(T(0), T(0), T(0)));
        for (size_t k = 0; k < 9; ++k)
            for (int ch = 0; ch < 3; ++ch)
                band[size_t(sh_band(k))][ch] += T((*in.residual)[k][ch]) * Y[k];
        for (int ch = 0; ch < 3; ++ch) {
            const T R = band[0][ch] + lobe.band1 * band[1][ch] + lobe.band2 * band[2][ch];
            if (!(R > T(0))) continue;  // clamped: no light, no gradient
            p.radiance[ch] += R * T(1.0 - w);
            p.d_radiance[ch] +=
                (slope.band1 * band[1][ch] + slope.band2 * band[2][ch]) * T(1.0 - w);
        }
    }
    for (int ch = 0; ch < 3; ++ch) p.value[ch] = in.specular * p.albedo * p.radiance[ch];
    return p;
}

// Degree-1 irradiance of field sample j, channel-wise, unclamped.
template <typename T>
inline Vec3<T> field_irradiance(const T* sh, const std::array<T, 4>& Y) {
    Vec3<T> E(T(0), T(0), T(0));
    for (int k = 0; k < kFieldShCoeffs; ++k) {
        const T w = T(kShIrradianceA[sh_band(size_t(k))]) * Y[size_t(k)];
        for (int ch = 0; ch < 3; ++ch) E[ch] += w * sh[k * 3 + ch];
    }
    return E;
}

}  // namespace detail

// E_residual + E_field of the equation (the bracket's light-independent part): E_residual
// clamped >= 0; E_field signed, or clamped per sample when terms.signed_field is false.
template <typename T>
inline Vec3<T> shade_ambient_irradiance(const ShadeInputs<T>& in) {
    Vec3<T> E(T(0), T(0), T(0));
    if (in.terms.residual && in.residual) {
        SHCoeffs<T, 9> r;
        for (size_t k = 0; k < 9; ++k)
            r[k] =
                Vec3<T>(T((*in.residual)[k][0]), T((*in.residual)[k][1]), T((*in.residual)[k][2]));
        E += sh_irradiance_clamped(r, in.n);
    }
    if (in.terms.field && in.field_sh && in.field_samples > 0) {
        const std::array<T, 4> Y = sh_basis<4>(in.n);
        const T inv_S = T(1.0 / double(in.field_samples));
        for (int j = 0; j < in.field_samples; ++j) {
            const Vec3<T> Ej = detail::field_irradiance(in.field_sh + j * kFieldShCount, Y);
            for (int ch = 0; ch < 3; ++ch)
                if (in.terms.signed_field || Ej[ch] > T(0)) E[ch] += inv_S * Ej[ch];
        }
    }
    return E;
}

// The two light sums of the equation, per channel, before the light-independent factors:
//   surface    S_c = sum_k V_k (L_k Omega_k)_c s f_GGX(w_k, wo; alpha) (n . w_k)+
//   subsurface D_c = sum_k V_k (L_k Omega_k)_c g_sigma_c(n . w_k)
// This loop is the hot spot of every renderer (~145 lights per sample); a vectorised float
// kernel may replace it as long as it returns these two sums (to rounding) and culls exactly
// the lights light_is_culled culls. Both sums are 0 when n . wo <= 0.
template <typename T>
struct LightSums {
    Vec3<T> surface = Vec3<T>(T(0), T(0), T(0));
    Vec3<T> subsurface = Vec3<T>(T(0), T(0), T(0));
};

template <typename T>
inline LightSums<T> shade_light_sums(const ShadeInputs<T>& in, const detail::ShadeCommon<T>& c,
                                     const LightsView& lights, bool cull = true) {
    using namespace shading;
    LightSums<T> sums;
    if (!(c.cos_o > T(0))) return sums;
    for (int k = 0; k < lights.K; ++k) {
        const float Vf = in.visibility ? in.visibility[k] : 1.0f;
        const Vec3<T> wi = lights.directions[k].template cast<T>();
        const T cos_i = dot(in.n, wi);
        if (cull && detail::light_is_culled(in, c, Vf, cos_i)) continue;
        const T V = T(Vf);
        const Vec3<T> L = lights.L_Omega[k].template cast<T>();
        if (detail::light_specular_on(in, c)) {
            const T spec =
                in.specular * ggx_brdf_dielectric(wi, in.wo, in.n, c.alpha, in.eta) * max0(cos_i);
            for (int ch = 0; ch < 3; ++ch) sums.surface[ch] += V * L[ch] * spec;
        }
        if (in.terms.subsurface)
            for (int ch = 0; ch < 3; ++ch)
                sums.subsurface[ch] += V * L[ch] * scatter_cosine(cos_i, in.sigma[ch]);
    }
    return sums;
}

// T_o albedo (tau B + beta Delta) of one channel (the terms present).
template <typename T>
inline T transmission_and_diffusion(const ShadeInputs<T>& in, const detail::ShadeCommon<T>& c,
                                    int ch) {
    T x = T(0);
    if (in.terms.transmission) x += in.transmittance[ch] * in.back[ch];
    if (in.terms.diffusion) x += in.diffusion_weight[ch] * in.diffusion[ch];
    return c.transmit * in.albedo[ch] * x;
}

// The two layers Lo is the clamped sum of: the specular (the surface terms: light that leaves
// at the interface) and the diffuse (everything that entered: subsurface, residual, field,
// transmission, diffusion). The runtime's `RenderOptions::layer` shows either alone, as the path
// tracer's albedo-0 image and its remainder split the ground truth.
template <typename T>
struct ShadeLayers {
    Vec3<T> specular = Vec3<T>(T(0), T(0), T(0));
    Vec3<T> diffuse = Vec3<T>(T(0), T(0), T(0));
};

template <typename T>
inline ShadeLayers<T> shade_layers(const ShadeInputs<T>& in, const detail::ShadeCommon<T>& c,
                                   const LightSums<T>& sums) {
    ShadeLayers<T> out;
    if (!(c.cos_o > T(0))) return out;
    const Vec3<T> E = shade_ambient_irradiance(in);
    out.specular = sums.surface * T(1.0 - c.env_share);
    if (detail::has_ambient_specular(in, c)) out.specular += detail::ambient_specular(in, c).value;
    for (int ch = 0; ch < 3; ++ch)
        out.diffuse[ch] =
            c.transmit * in.albedo[ch] * in.diffuse_gain[ch] * (sums.subsurface[ch] + E[ch]) +
            transmission_and_diffusion(in, c, ch);
    return out;
}

// Lo from the light sums: max(0, S + s A R + T_o albedo gamma (D + E_residual + E_field) +
// T_o albedo (tau B + beta Delta)). The runtime calls it directly when D comes from its per-vertex
// cache.
template <typename T>
inline Vec3<T> shade_compose(const ShadeInputs<T>& in, const detail::ShadeCommon<T>& c,
                             const LightSums<T>& sums) {
    const ShadeLayers<T> l = shade_layers(in, c, sums);
    Vec3<T> Lo;
    for (int ch = 0; ch < 3; ++ch) Lo[ch] = shading::max0(l.specular[ch] + l.diffuse[ch]);
    return Lo;
}

// Lo of one sample (RGB). `cull` = false evaluates every light (the reference for the culling
// test); the result is identical either way.
template <typename T>
inline Vec3<T> shade_sample(const ShadeInputs<T>& in, const LightsView& lights, bool cull = true) {
    const detail::ShadeCommon<T> c = detail::shade_common(in);
    return shade_compose(in, c, shade_light_sums(in, c, lights, cull));
}

// Vector-Jacobian product of shade_sample: given dLoss/dLo (RGB), ADDS dLoss/d{s, sigma, rf,
// gamma, tau, beta, field_sh} into `grads`. Derivatives at the kinks are one-sided like the
// kernels' (a clamped alpha, a clamped irradiance, a zero scattering cosine or a channel clamped
// at Lo = 0 pass no gradient). One pass over the lights: the per-channel parts are accumulated,
// then the outer clamp's mask is applied.
template <typename T>
inline void shade_sample_vjp(const ShadeInputs<T>& in, const LightsView& lights, const Vec3<T>& dLo,
                             ShadeGrads<T>* grads) {
    using namespace shading;
    const detail::ShadeCommon<T> c = detail::shade_common(in);
    if (!(c.cos_o > T(0))) return;
    // d alpha / d rf (alpha = (r rf)^2 unless clamped).
    const T dalpha_drf = c.alpha_clamped ? T(0) : T(2) * c.rough * in.roughness;
    const T a2 = c.alpha * c.alpha;
    const T co = c.cos_o;
    using std::sqrt;
    const T So = sqrt(a2 + (T(1) - a2) * co * co);
    // Per channel: the two light sums (forward) and the light sums of their derivatives.
    LightSums<T> sums;
    Vec3<T> d_s(T(0), T(0), T(0)), d_rf(T(0), T(0), T(0)), d_sigma(T(0), T(0), T(0));
    for (int k = 0; k < lights.K; ++k) {
        const float Vf = in.visibility ? in.visibility[k] : 1.0f;
        const Vec3<T> wi = lights.directions[k].template cast<T>();
        const T ci = dot(in.n, wi);
        if (detail::light_is_culled(in, c, Vf, ci)) continue;
        const T V = T(Vf);
        const Vec3<T> L = lights.L_Omega[k].template cast<T>();
        if (detail::light_specular_on(in, c) && ci > T(0)) {
            // f = D(n.h) Vis F with Vis = 1 / (2 (co Si + ci So)) (as in ggx_brdf).
            const Vec3<T> h = normalize(Vec3<T>(wi + in.wo));
            const T ch_ = dot(in.n, h);
            const T F = fresnel_dielectric(dot(wi, h), in.eta);
            const T Si = sqrt(a2 + (T(1) - a2) * ci * ci);
            const T X = co * Si + ci * So;
            const T Vis = T(1) / (T(2) * X);
            const T D = ggx_D(ch_, c.alpha);
            const T f = D * Vis * F;
            T df_rf = T(0);  // d(s f ci) / d rf
            if (!c.alpha_clamped && ch_ > T(0)) {
                // dD/da2 = (t - 2 a2 c^2) / (pi t^3), t = (1 - c^2) + a2 c^2.
                const T t = (T(1) - ch_) * (T(1) + ch_) + a2 * ch_ * ch_;
                const T dD_da2 = (t - T(2) * a2 * ch_ * ch_) / (T(kPi) * t * t * t);
                // dVis/da2 = -dX/da2 / (2 X^2), dS/da2 = (1 - c^2) / (2 S).
                const T dX_da2 =
                    co * (T(1) - ci * ci) / (T(2) * Si) + ci * (T(1) - co * co) / (T(2) * So);
                const T dVis_da2 = -dX_da2 / (T(2) * X * X);
                const T df_dalpha = F * (dD_da2 * Vis + D * dVis_da2) * (T(2) * c.alpha);
                df_rf = in.specular * ci * df_dalpha * dalpha_drf;
            }
            for (int ch = 0; ch < 3; ++ch) {
                const T VL = V * L[ch];
                sums.surface[ch] += VL * in.specular * f * ci;
                d_s[ch] += VL * f * ci;
                d_rf[ch] += VL * df_rf;
            }
        }
        if (in.terms.subsurface) {
            for (int ch = 0; ch < 3; ++ch) {
                const T w = in.sigma[ch];
                sums.subsurface[ch] += V * L[ch] * scatter_cosine(ci, w);
                if (!(w > T(0)) || !(ci + w > T(0))) continue;  // max0(width): no gradient below 0
                // g = (c + w) / N(w); dg/dw = 1 / N - (c + w) N' / N^2.
                const T N = w > T(1) ? T(4) * w : sqr(T(1) + w);
                const T dN = w > T(1) ? T(4) : T(2) * (T(1) + w);
                d_sigma[ch] += V * L[ch] * (T(1) / N - (ci + w) * dN / (N * N));
            }
        }
    }
    const Vec3<T> E = shade_ambient_irradiance(in);
    const bool amb_spec = detail::has_ambient_specular(in, c);
    detail::AmbientSpecular<T> rs;
    if (amb_spec) rs = detail::ambient_specular(in, c);
    const T light_share = T(1.0 - c.env_share);  // of the lights' specular
    // d rough / d rf of the lobe's lookup (a clamped alpha is a constant rough).
    const T drough_drf = c.alpha_clamped ? T(0) : in.roughness;
    Vec3<T> m(T(0), T(0), T(0));  // dLo through the outer clamp
    for (int ch = 0; ch < 3; ++ch) {
        const T bracket = sums.subsurface[ch] + E[ch];
        const T k = c.transmit * in.albedo[ch];
        if (!(light_share * sums.surface[ch] + rs.value[ch] + k * in.diffuse_gain[ch] * bracket +
                  transmission_and_diffusion(in, c, ch) >
              T(0)))
            continue;
        m[ch] = dLo[ch];
        if (in.terms.transmission) grads->transmittance[ch] += m[ch] * k * in.back[ch];
        if (in.terms.diffusion) grads->diffusion_weight[ch] += m[ch] * k * in.diffusion[ch];
        grads->specular += m[ch] * light_share * d_s[ch];
        grads->roughness_factor += m[ch] * light_share * d_rf[ch];
        if (amb_spec) {
            grads->specular += m[ch] * rs.albedo * rs.radiance[ch];
            const T dR = rs.d_albedo * rs.radiance[ch] + rs.albedo * rs.d_radiance[ch];
            grads->roughness_factor += m[ch] * in.specular * dR * drough_drf;
        }
        grads->sigma[ch] += m[ch] * k * in.diffuse_gain[ch] * d_sigma[ch];
        grads->diffuse_gain[ch] += m[ch] * k * bracket;
    }
    if (grads->field_sh && in.terms.field && in.field_sh && in.field_samples > 0) {
        const std::array<T, 4> Y = sh_basis<4>(in.n);
        const T inv_S = T(1.0 / double(in.field_samples));
        for (int j = 0; j < in.field_samples; ++j) {
            const Vec3<T> Ej = detail::field_irradiance(in.field_sh + j * kFieldShCount, Y);
            for (int ch = 0; ch < 3; ++ch) {
                if (!in.terms.signed_field && !(Ej[ch] > T(0))) continue;  // clamped: no gradient
                const T up = m[ch] * c.transmit * in.albedo[ch] * in.diffuse_gain[ch] * inv_S;
                for (int kk = 0; kk < kFieldShCoeffs; ++kk)
                    grads->field_sh[j * kFieldShCount + kk * 3 + ch] +=
                        up * T(kShIrradianceA[sh_band(size_t(kk))]) * Y[size_t(kk)];
            }
        }
    }
}

}  // namespace lsf
