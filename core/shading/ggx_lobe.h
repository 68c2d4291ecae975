// The GGX reflection lobe of a dielectric against low-frequency light: its directional albedo
// and its order-2 zonal spread around the mirror direction, tabulated from the kernels of
// core/shading/ggx.h (the path tracer's own lobe). The shading model uses it to reflect the
// residual SH, the part of the environment the SkyDome lights do not hold (model/shading_model.h).
//
// For wo at cos_o = n . wo, the lobe is w(wi) = f_GGX(wi, wo; alpha, eta) (n . wi)+. Tabulated:
//   albedo  A   = integral w(wi) dwi                             (single scattering, <= 1)
//   band l  b_l = integral w(wi) P_l(r . wi) dwi / A, l = 1, 2   (r = reflect(wo, n))
// so that for a band-limited radiance L = sum c_lm Y_lm,
//   integral L(wi) w(wi) dwi ~= A sum_l b_l sum_m c_lm Y_lm(r)
// (Funk-Hecke, exact when the lobe is symmetric about r; at grazing angles and large alpha the
// lobe leans toward n and the approximation is what split-sum image-based lighting accepts).
// Known values: A -> F(1; eta) and b_l -> 1 as alpha -> 0 at normal incidence; A = 0 at eta = 1.
//
// The table is a function of (cos_o, sqrt(alpha), eta) on a grid, interpolated trilinearly: the
// lookup is a template (float, double, ceres::Jet) whose derivative in sqrt(alpha) is the
// piecewise-linear interpolant's, which is what the hand-written VJP uses too
// (ggx_lobe_with_slope).
#pragma once

#include "core/shading/ggx.h"

#include <algorithm>
#include <array>
#include <vector>

namespace lsf::shading {

template <typename T>
struct GgxLobe {
    T albedo = T(0);  // A
    T band1 = T(1);   // b_1
    T band2 = T(1);   // b_2
};

struct GgxLobeTable {
    static constexpr int kCos = 32;    // cos_o in [0, 1]
    static constexpr int kRough = 24;  // sqrt(alpha) in [0, 1]
    // eta in [1, 3] (the asset IOR range), as s = (eta - 1) / (eta + 1) in [0, 0.5] on a regular
    // grid; within a cell the weight is linear in F0 = s^2, the lobe's near-linear variable.
    static constexpr int kEta = 17;
    static constexpr double kSMax = 0.5;
    static constexpr int kStrata = 96;  // quadrature per node: kStrata^2 samples
    static constexpr int kNodes = kEta * kRough * kCos;
    static double eta_of_node(int e) {
        const double s = kSMax * e / (kEta - 1);
        return (1 + s) / (1 - s);
    }
    static double alpha_of_node(int r) {
        const double rough = double(r) / (kRough - 1);
        return std::max(rough * rough, kMinAlpha);
    }
    static double cos_of_node(int c) { return double(c) / (kCos - 1); }
    static size_t index(int e, int r, int c) { return size_t((e * kRough + r) * kCos + c); }
    // [eta][rough][cos] x (A, b1, b2): kNodes entries.
    const std::array<float, 3>* values = nullptr;
    const std::array<float, 3>& at(int e, int r, int c) const { return values[index(e, r, c)]; }
    // The cell of x on n nodes spanning [lo, hi] (clamped): node indices and i1's weight.
    struct Cell {
        int i0, i1;
        double t;
    };
    static Cell cell(double x, double lo, double hi, int n) {
        const double u = std::clamp((x - lo) / (hi - lo), 0.0, 1.0) * double(n - 1);
        const int i0 = std::min(int(u), n - 2);
        return {i0, i0 + 1, u - double(i0)};
    }
};

// The process-wide table. Its numbers are ggx_lobe_quadrature at every node with kStrata,
// computed when lsf_core is built (cmake/tools/ggx_lobe_table_gen.cpp): ~1 minute of quadrature
// that no process should repeat at start-up.
const GgxLobeTable& ggx_lobe_table();

// One node by quadrature: the table's definition. A stratified midpoint rule over
// ggx_sample_reflection's two uniforms (its weight F G2 / G1 is smooth): 96^2 samples hold the
// band moments to ~5e-4 (12^2 were 3e-2 off; tests/core/shading_test.cpp checks the table against
// an independent microfacet-space quadrature).
inline std::array<double, 3> ggx_lobe_quadrature(double cos_o, double alpha, double eta,
                                                 int strata) {
    using std::sqrt;
    // Grazing incidence is the limit of the lobe just above it (the sampler needs wo.z > 0).
    const double co = std::clamp(cos_o, 1e-3, 1.0);
    const Vec3d n(0, 0, 1);
    const Vec3d wo(sqrt(1 - co * co), 0, co);
    const Vec3d r(-wo[0], 0, co);  // reflect(wo, n)
    double A = 0, m1 = 0, m2 = 0;  // Fresnel-weighted moments
    double G = 0, g1 = 0, g2 = 0;  // the same with F = 1, for the band factors when A = 0
    for (int i = 0; i < strata; ++i) {
        for (int j = 0; j < strata; ++j) {
            const double u1 = (i + 0.5) / strata, u2 = (j + 0.5) / strata;
            const GgxReflectionSample<double> s = ggx_sample_reflection(wo, n, alpha, u1, u2);
            if (!(s.pdf > 0)) continue;
            const double wg = ggx_brdf(s.wi, wo, n, alpha, 1.0) * s.wi[2] / s.pdf;
            const Vec3d h = (s.wi + wo).normalized();
            const double w = wg * fresnel_dielectric(s.wi.dot(h), eta);
            const double x = r.dot(s.wi);
            const double P1 = x, P2 = 0.5 * (3 * x * x - 1);
            A += w;
            m1 += w * P1;
            m2 += w * P2;
            G += wg;
            g1 += wg * P1;
            g2 += wg * P2;
        }
    }
    if (A > 1e-12) return {A / double(strata * strata), m1 / A, m2 / A};
    return {0.0, G > 0 ? g1 / G : 1.0, G > 0 ? g2 / G : 1.0};
}

// A, b_1, b_2 at (cos_o, rough = sqrt(alpha), eta), and d/d rough of each. cos_o and eta are
// constants of the shading model; rough carries the roughness correction's gradient, so the
// weight along it is computed in T.
template <typename T>
inline GgxLobe<T> ggx_lobe_with_slope(double cos_o, const T& rough, double eta,
                                      GgxLobe<T>* slope = nullptr) {
    using Table = GgxLobeTable;
    const Table& tab = ggx_lobe_table();
    const Table::Cell c = Table::cell(cos_o, 0.0, 1.0, Table::kCos);
    Table::Cell e = Table::cell((eta - 1) / (eta + 1), 0.0, Table::kSMax, Table::kEta);
    {
        const double f = sqr((eta - 1) / (eta + 1));
        const double f0 = sqr(Table::kSMax * e.i0 / (Table::kEta - 1));
        const double f1 = sqr(Table::kSMax * e.i1 / (Table::kEta - 1));
        e.t = std::clamp((f - f0) / (f1 - f0), 0.0, 1.0);
    }
    const double rv = scalar_value(rough);
    const Table::Cell r = Table::cell(rv, 0.0, 1.0, Table::kRough);
    // The rough weight as a function of T (clamped outside [0, 1]: no gradient there).
    const bool inside = rv >= 0.0 && rv <= 1.0;
    const double inv_step = double(Table::kRough - 1);
    const T tr = inside ? rough * T(inv_step) - T(double(r.i0)) : T(r.t);
    std::array<double, 3> lo{}, hi{};  // bilinear in (cos, eta) at the two rough nodes
    for (int q = 0; q < 3; ++q) {
        auto bil = [&](int ri) {
            const double a = (1 - c.t) * tab.at(e.i0, ri, c.i0)[size_t(q)] +
                             c.t * tab.at(e.i0, ri, c.i1)[size_t(q)];
            const double b = (1 - c.t) * tab.at(e.i1, ri, c.i0)[size_t(q)] +
                             c.t * tab.at(e.i1, ri, c.i1)[size_t(q)];
            return (1 - e.t) * a + e.t * b;
        };
        lo[size_t(q)] = bil(r.i0);
        hi[size_t(q)] = bil(r.i1);
    }
    GgxLobe<T> out;
    out.albedo = T(lo[0]) + tr * T(hi[0] - lo[0]);
    out.band1 = T(lo[1]) + tr * T(hi[1] - lo[1]);
    out.band2 = T(lo[2]) + tr * T(hi[2] - lo[2]);
    if (slope) {
        const double k = inside ? inv_step : 0.0;
        slope->albedo = T((hi[0] - lo[0]) * k);
        slope->band1 = T((hi[1] - lo[1]) * k);
        slope->band2 = T((hi[2] - lo[2]) * k);
    }
    return out;
}

}  // namespace lsf::shading
