// Energy compensation of the rough dielectric boundary (bsdfs.h RoughDielectricBsdf).
//
// A single-scattering microfacet BSDF loses the light that bounces more than once between
// microfacets. For the rough dielectric this is large: the white furnace of a non-absorbing
// sphere loses more of its light the rougher the boundary (bench/RESULTS.md, "Figures of the
// header comments"), because light inside meets the boundary several times, often at grazing
// angles where the loss is worst.
// Real skin does not lose that light, and the ground truth must not either.
//
// Compensation [1]: scale the whole BSDF (reflection and refraction) at a vertex by
// 1 / E(mu_o), where E(mu_o; alpha, eta) = R + T is the single-scattering directional albedo
// toward the viewer side, E = E[G2 / G1(wo)] over the sampled lobes. Then every vertex
// conserves energy exactly, E[weight | wo] = 1, the lobe shapes and their R : T split are
// unchanged, and the pdf is unchanged (MIS is untouched). Like [1] it is not reciprocal; the
// camera-path estimator is consistent for this (non-reciprocal) BSDF. Alternative: the
// stochastic multiple-scattering model of [2], exact but without closed-form pdfs for MIS.
//
// E is tabulated per ior, for both sides (eta = ior outside, 1 / ior inside), on 32 values of
// mu_o in (0, 1] x 16 values of roughness in [0, 1] (alpha = roughness^2 clamped), each a
// 32 x 32 midpoint quadrature over the visible-normal sample space, and interpolated
// bilinearly. Table error against a 128 x 128 quadrature is below 0.5% away from grazing.
//
// [1] E. Turquin, "Practical multiple scattering compensation for microfacet models",
//     Weta Digital technical report, 2019.
// [2] E. Heitz, J. Hanika, E. d'Eon, C. Dachsbacher, "Multiple-Scattering Microfacet BSDFs
//     with the Smith Model", SIGGRAPH 2016.
#pragma once

#include <memory>
#include <vector>

namespace lsf::data {

// E(mu_o) = R + T of the single-scattering rough dielectric (relative IOR eta = n_other /
// n_wo_side), by an n x n midpoint quadrature of the visible-normal sampling: exactly the
// expected sample weight of RoughDielectricBsdf::sample. mu_o in (0, 1].
double dielectric_directional_albedo(float cos_o, float alpha, float eta, int n);

// The same quadrature split into its reflected (R) and transmitted (T) parts, R + T = E. With
// the energy compensation the boundary reflects R / E of the light and lets T / E through:
// E_spec(wo) = R / (R + T) is the specular layer's directional albedo in the slab law of
// slab_albedo.h (0.027 at normal incidence for ior 1.4, roughness 0.4).
struct DielectricLobes {
    double reflection = 0.0;
    double transmission = 0.0;
    double total() const { return reflection + transmission; }
    double reflected_share() const { return total() > 0.0 ? reflection / total() : 1.0; }
};
DielectricLobes dielectric_directional_lobes(float cos_o, float alpha, float eta, int n);

class DielectricAlbedoTable {
public:
    // Tables for eta = ior (arriving from outside) and 1 / ior (from inside). ior >= 1.
    explicit DielectricAlbedoTable(float ior);

    // E for the viewer side (inside = true: wo is in the medium), bilinear in (mu_o, roughness)
    // with roughness = sqrt(alpha); clamped to the table's range; in (0, 1].
    float albedo(float cos_o, float alpha, bool inside) const;

    // A process-wide cache: the table for `ior` is built once and shared (thread-safe).
    static std::shared_ptr<const DielectricAlbedoTable> get(float ior);

    static constexpr int kCosSteps = 32;
    static constexpr int kRoughnessSteps = 16;
    static constexpr int kQuadrature = 32;

private:
    float ior_;
    std::vector<float> table_[2];  // [outside, inside], kRoughnessSteps x kCosSteps
};

}  // namespace lsf::data
