// The reference path tracer's BSDFs, composed from the shared shading kernels
// (core/shading/*.h: GGX D / G1 / G2, VNDF sampling, dielectric Fresnel, Lambert), so the ground
// truth evaluates the same forward math as the trainer and the runtime.
//
//   lambert     f = albedo / pi, cosine-weighted sampling.
//   ggx         opaque "plastic": GGX specular with the exact dielectric Fresnel of `ior` over a
//               Lambert base weighted by (1 - F(n.wo)) (the surface + diffuse split of
//               DESIGN.md section 5); albedo 0 gives a pure (black, glossy) specular surface.
//               Samples the specular lobe (VNDF) or the base (cosine) by a Fresnel-based choice.
//   dielectric  rough dielectric boundary [1]: GGX reflection and refraction through the
//               interface of relative IOR eta, microfacet normals sampled from the visible
//               normals [3], reflect with probability F(wo.m) else refract (total internal
//               reflection has F = 1). Used at the surface of skin / jade, from either side.
//
// Conventions: world-space unit directions pointing away from the surface; wo toward the
// viewer (the previous path vertex), wi toward the light (the next vertex). `n` is the unit
// shading normal on wo's side (dot(n, wo) > 0: the caller flips it). eta = n_other / n_wo_side
// (1.4 entering skin from air, 1 / 1.4 leaving it).
// `f_cos` is f(wo, wi) |n.wi| per RGB channel; `weight` = f_cos / pdf is the Monte Carlo weight
// of a sample; pdf is the solid-angle density of wi. pdf = 0 means "no sample" (the path ends:
// the single-scattering microfacet model loses that energy).
//
// Refraction and radiance scaling. The sampled refraction weight is G2 / G1(wo), i.e. the BTDF
// here carries the eta^2 of the solid-angle compression in the adjoint (importance) sense,
// f_t = (1 - F) D G2 |wo.m| |wi.m| eta^2 / (|n.wo| |n.wi| (wo.m + eta wi.m)^2), without the
// 1 / eta^2 radiance factor of [1, eq. 21]. Camera paths that reach the environment cross the
// closed boundary as often inward as outward, so those factors (eta^2 in, eta^-2 out) cancel
// exactly along every contributing path; leaving them out avoids multiplying by 1.96 and
// 1 / 1.96 in turn. The same f_t is used for sampling, evaluation (next-event estimation out of
// the medium) and MIS, so the estimator stays consistent.
//
// References
//  [1] B. Walter, S. Marschner, H. Li, K. Torrance, "Microfacet Models for Refraction through
//      Rough Surfaces", EGSR 2007 (generalised half vector, refraction Jacobian, BTDF).
//  [2] M. Pharr, W. Jakob, G. Humphreys, "Physically Based Rendering", 4th ed., section 9.7
//      (height-correlated G used for transmission too: G = 1 / (1 + Lambda(wo) + Lambda(wi))).
//  [3] E. Heitz, "Sampling the GGX Distribution of Visible Normals", JCGT 7(4), 2018.
#pragma once

#include "core/shading/fresnel.h"
#include "core/shading/ggx.h"
#include "core/shading/lambert.h"
#include "core/shading/scalar.h"

#include <algorithm>
#include <cmath>

namespace lsf::data {

struct BsdfSample {
    Vec3f wi = Vec3f::Zero();
    Vec3f weight = Vec3f::Zero();  // f |n.wi| / pdf
    float pdf = 0.0f;
    bool transmission = false;
    bool delta = false;  // a Dirac lobe (index-matched boundary): no MIS, eval() returns 0
    bool valid() const { return pdf > 0.0f; }
};

struct BsdfEval {
    Vec3f f_cos = Vec3f::Zero();  // f(wo, wi) |n.wi|
    float pdf = 0.0f;             // density the matching sample() would give wi
};

// Uniform cosine-weighted direction about +z (Malley's method on a concentric disk).
inline Vec3f sample_cosine_hemisphere(const Vec2f& u) {
    const float a = 2.0f * u[0] - 1.0f, b = 2.0f * u[1] - 1.0f;
    if (a == 0.0f && b == 0.0f) return Vec3f(0.0f, 0.0f, 1.0f);
    float r, phi;
    if (std::abs(a) > std::abs(b)) {
        r = a;
        phi = float(kPi / 4.0) * (b / a);
    } else {
        r = b;
        phi = float(kPi / 2.0) - float(kPi / 4.0) * (a / b);
    }
    const float x = r * std::cos(phi), y = r * std::sin(phi);
    return Vec3f(x, y, safe_sqrt(1.0f - x * x - y * y));
}

// Uniform direction on the unit sphere (the isotropic phase function's sampling).
inline Vec3f sample_uniform_sphere(const Vec2f& u) {
    const float z = 1.0f - 2.0f * u[0];
    const float r = safe_sqrt(1.0f - z * z);
    const float phi = float(kTwoPi) * u[1];
    return Vec3f(r * std::cos(phi), r * std::sin(phi), z);
}

// ---- Lambert --------------------------------------------------------------------------------

struct LambertBsdf {
    Vec3f albedo;

    BsdfEval eval(const Vec3f& wo, const Vec3f& wi, const Vec3f& n) const {
        const float ci = n.dot(wi), co = n.dot(wo);
        BsdfEval e;
        e.f_cos = shading::lambert_brdf<float>(albedo, ci, co) * shading::lambert_cosine(ci);
        e.pdf = ci > 0.0f ? ci * float(kInvPi) : 0.0f;
        return e;
    }
    BsdfSample sample(const Vec3f& wo, const Vec3f& n, const Vec2f& u, float /*u_lobe*/) const {
        BsdfSample s;
        const auto frame = shading::frame_from_normal<float>(n);
        s.wi = frame.to_world(sample_cosine_hemisphere(u));
        const float ci = n.dot(s.wi);
        if (!(ci > 0.0f) || !(n.dot(wo) > 0.0f)) return s;
        s.pdf = ci * float(kInvPi);
        s.weight = albedo;  // (albedo / pi) cos / (cos / pi)
        return s;
    }
};

// ---- GGX specular over a Lambert base ("ggx") -------------------------------------------------

struct PlasticBsdf {
    Vec3f albedo;
    float alpha;
    float ior;

    // Probability of sampling the specular lobe: its Fresnel weight against the base's
    // (1 - F) mean albedo, kept in [0.1, 0.9] so neither lobe is starved where the other
    // dominates the estimate but not the integrand.
    float specular_probability(float cos_o) const {
        const float F = shading::fresnel_dielectric(cos_o, ior);
        const float base = (1.0f - F) * albedo.mean();
        const float p = F / std::max(F + base, 1e-8f);
        return albedo.maxCoeff() <= 0.0f ? 1.0f : std::clamp(p, 0.1f, 0.9f);
    }

    BsdfEval eval(const Vec3f& wo, const Vec3f& wi, const Vec3f& n) const {
        BsdfEval e;
        const float ci = n.dot(wi), co = n.dot(wo);
        if (!(ci > 0.0f) || !(co > 0.0f)) return e;
        const float spec = shading::ggx_brdf_dielectric<float>(wi, wo, n, alpha, ior);
        const float base = (1.0f - shading::fresnel_dielectric(co, ior));
        e.f_cos =
            (Vec3f::Constant(spec) + base * shading::lambert_brdf<float>(albedo, ci, co)) * ci;
        const float ps = specular_probability(co);
        e.pdf = ps * shading::ggx_reflection_pdf<float>(wo, wi, n, alpha) +
                (1.0f - ps) * ci * float(kInvPi);
        return e;
    }
    BsdfSample sample(const Vec3f& wo, const Vec3f& n, const Vec2f& u, float u_lobe) const {
        BsdfSample s;
        const float co = n.dot(wo);
        if (!(co > 0.0f)) return s;
        const float ps = specular_probability(co);
        Vec3f wi;
        if (u_lobe < ps) {
            const auto r = shading::ggx_sample_reflection<float>(wo, n, alpha, u[0], u[1]);
            if (!(r.pdf > 0.0f)) return s;
            wi = r.wi;
        } else {
            wi = shading::frame_from_normal<float>(n).to_world(sample_cosine_hemisphere(u));
        }
        // One-sample MIS over the two lobes: weight by the mixture density.
        const BsdfEval e = eval(wo, wi, n);
        if (!(e.pdf > 0.0f)) return s;
        s.wi = wi;
        s.pdf = e.pdf;
        s.weight = e.f_cos / e.pdf;
        return s;
    }
};

// ---- Rough dielectric boundary ----------------------------------------------------------------

struct RoughDielectricBsdf {
    float alpha;
    float eta;           // n_other / n_wo_side
    float scale = 1.0f;  // multiplies f (energy compensation 1 / E(wo), dielectric_albedo.h)

    // Below this |eta - 1| the interface is index-matched: refraction no longer depends on the
    // microfacet normal (wi = -wo, a Dirac lobe) and the refraction Jacobian degenerates, so it
    // is handled as a straight pass-through with F = 0.
    static constexpr float kIndexMatchedEps = 1e-3f;
    bool index_matched() const { return std::abs(eta - 1.0f) < kIndexMatchedEps; }

    // Reflection (wi on n's side) or transmission (wi on the other side).
    BsdfEval eval(const Vec3f& wo, const Vec3f& wi, const Vec3f& n) const {
        using namespace shading;
        BsdfEval e;
        const Frame<float> frame = frame_from_normal<float>(n);
        const Vec3f wo_l = frame.to_local(wo), wi_l = frame.to_local(wi);
        const float co = wo_l[2], ci = wi_l[2];
        if (!(co > 0.0f) || ci == 0.0f || index_matched()) return e;
        const float G1o = ggx_G1(co, alpha);
        if (ci > 0.0f) {
            // Reflection: h = normalize(wo + wi); pdf = F D_wo(h) / (4 wo.h) = F G1 D / (4 co).
            const Vec3f h = normalize<float>(Vec3f(wo_l + wi_l));
            const float F = fresnel_dielectric(wo_l.dot(h), eta);
            e.f_cos =
                Vec3f::Constant(scale * ggx_brdf<float>(wi_l, wo_l, Vec3f(0, 0, 1), alpha, F) * ci);
            e.pdf = F * G1o * ggx_D(h[2], alpha) / (4.0f * co);
            return e;
        }
        // Transmission: generalised half vector m ~ wo + eta wi, oriented to +z [1].
        Vec3f m = wo_l + eta * wi_l;
        const float len2 = m.squaredNorm();
        if (!(len2 > 0.0f)) return e;
        m /= std::sqrt(len2);
        if (m[2] < 0.0f) m = -m;
        const float om = wo_l.dot(m), im = wi_l.dot(m);
        // Both sides of the microfacet must be consistent with a refraction through it.
        if (!(om > 0.0f) || !(im < 0.0f)) return e;
        const float F = fresnel_dielectric(om, eta);
        const float denom = om + eta * im;
        const float jacobian = eta * eta * -im / (denom * denom);  // d omega_m / d omega_i
        const float D = ggx_D(m[2], alpha);
        const float pdf_m = G1o * om * D / co;  // visible-normal density of m
        e.pdf = (1.0f - F) * pdf_m * jacobian;
        // f_t |ci| = (1 - F) D G2 om |im| eta^2 / (co denom^2), i.e. pdf * G2 / G1(wo).
        const float G2 = ggx_G2(-ci, co, alpha);
        e.f_cos = Vec3f::Constant(G1o > 0.0f ? scale * e.pdf * G2 / G1o : 0.0f);
        return e;
    }

    BsdfSample sample(const Vec3f& wo, const Vec3f& n, const Vec2f& u, float u_lobe) const {
        using namespace shading;
        BsdfSample s;
        const Frame<float> frame = frame_from_normal<float>(n);
        const Vec3f wo_l = frame.to_local(wo);
        const float co = wo_l[2];
        if (!(co > 0.0f)) return s;
        if (index_matched()) {
            s.wi = -wo;
            s.weight = Vec3f::Ones();  // lossless: no compensation
            s.pdf = 1.0f;
            s.transmission = s.delta = true;
            return s;
        }
        const Vec3f m = ggx_sample_visible_normal<float>(wo_l, alpha, u[0], u[1]);
        const float om = wo_l.dot(m);
        if (!(om > 0.0f)) return s;
        const float F = fresnel_dielectric(om, eta);
        const float G1o = ggx_G1(co, alpha);
        const float pdf_m = G1o * om * ggx_D(m[2], alpha) / co;
        Vec3f wi_l;
        if (u_lobe < F) {
            wi_l = reflect<float>(wo_l, m);
            if (!(wi_l[2] > 0.0f)) return s;
            s.pdf = F * pdf_m / (4.0f * om);
            s.transmission = false;
        } else {
            if (!refract<float>(wo_l, m, eta, &wi_l)) return s;  // F = 1 there; not reached
            const float im = wi_l.dot(m);
            if (!(wi_l[2] < 0.0f) || !(im < 0.0f)) return s;
            const float denom = om + eta * im;
            s.pdf = (1.0f - F) * pdf_m * eta * eta * -im / (denom * denom);
            s.transmission = true;
        }
        if (!(s.pdf > 0.0f) || !std::isfinite(s.pdf)) {
            s.pdf = 0.0f;
            return s;
        }
        // f |cos| / pdf = G2 / G1(wo) for both lobes (F and 1 - F cancel against the choice).
        const float G2 = ggx_G2(std::abs(wi_l[2]), co, alpha);
        s.weight = Vec3f::Constant(scale * G2 / G1o);
        s.wi = frame.to_world(wi_l).normalized();
        return s;
    }
};

// ---- Diffuse exit (the boundary seen from inside a random walk) ------------------------------

// The boundary of a random walk seen from inside: reflect back into the medium with
// probability R (cosine about n), else leave (cosine about -n). The path tracer sets R to
// walk_exit_reflectance(ior) of slab_albedo.h: F_dr(ior), core/shading/fresnel.h. f = R / pi on
// wo's side and (1 - R) / pi through, so every sample has weight 1 and the boundary conserves
// energy.
//
// Why not the rough dielectric from inside too: the walk arrives from a near-isotropic
// direction, and its next-event estimate through a glossy GGX transmission lobe of a small
// bright light (the sun, a softbox) is a rare, huge contribution: fireflies, and a PSNR that
// rose far slower than 3 dB per doubling of spp (bench/RESULTS.md, "Reference path tracer").
// Production random walks end the same way (a Lambertian exit; Cycles'
// random walk, Chiang et al. 2016); the rough dielectric stays at the entry, where the
// camera-side direction is not random and the specular reflection lives.
struct DiffuseExitBsdf {
    float reflectance = 0.0f;  // R in [0, 1]

    BsdfEval eval(const Vec3f& wo, const Vec3f& wi, const Vec3f& n) const {
        BsdfEval e;
        if (!(n.dot(wo) > 0.0f)) return e;
        const float ci = n.dot(wi);
        const float lobe = ci > 0.0f ? reflectance : 1.0f - reflectance;
        const float p = lobe * std::abs(ci) * float(kInvPi);
        e.f_cos = Vec3f::Constant(p);
        e.pdf = p;
        return e;
    }
    BsdfSample sample(const Vec3f& wo, const Vec3f& n, const Vec2f& u, float u_lobe) const {
        BsdfSample s;
        if (!(n.dot(wo) > 0.0f)) return s;
        const bool reflect = u_lobe < reflectance;
        Vec3f wi = shading::frame_from_normal<float>(n).to_world(sample_cosine_hemisphere(u));
        const float c = wi.dot(n);
        if (!(c > 0.0f)) return s;
        if (!reflect) wi = -wi;
        s.wi = wi;
        s.pdf = (reflect ? reflectance : 1.0f - reflectance) * c * float(kInvPi);
        if (!(s.pdf > 0.0f)) {
            s.pdf = 0.0f;
            return s;
        }
        s.weight = Vec3f::Ones();
        s.transmission = !reflect;
        return s;
    }
};

}  // namespace lsf::data
