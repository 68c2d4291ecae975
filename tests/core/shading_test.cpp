// Shading kernels: derivatives (ceres::Jet vs central differences), known values at special
// points, energy (white furnace, albedo <= 1), and sampling against its pdf (chi-square).
#include "core/shading/shading.h"
#include "core/shading/effective_albedo.h"
#include "core/shading/ggx_lobe.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <tuple>
#include <vector>

namespace lsf::shading {
namespace {

// ---- derivative checking -----------------------------------------------------------------

// Central differences in double: truncation error ~ h^2 f''' / 6, rounding ~ eps |f| / h;
// h = 1e-5 puts both near 1e-10 relative for the O(1)-curvature arguments used below.
constexpr double kFdStep = 1e-5;
// Agreement required between the Jet derivative and the central difference, relative to the
// larger of |derivative| and the function's scale (values span 1e-3 .. 1e5 here).
constexpr double kFdRelTol = 1e-6;
// A Jet's value part must equal the double evaluation (same operations, same order).
constexpr double kValueRelTol = 1e-13;

template <typename R>
struct Outputs;  // scalar or Vec3 results, viewed as a list of numbers
template <>
struct Outputs<double> {
    static constexpr int size = 1;
    static double get(double r, int) { return r; }
};
template <>
struct Outputs<Vec3d> {
    static constexpr int size = 3;
    static double get(const Vec3d& r, int k) { return r[k]; }
};
template <int N>
struct JetOutputs {
    using J = ceres::Jet<double, N>;
    static const J& get(const J& r, int) { return r; }
    static const J& get(const Vec3<J>& r, int k) { return r[k]; }
};

// Checks d f / d x_i from ceres::Jet against central differences of the double evaluation,
// for every argument i and every output component. `f` is a generic lambda of N scalars.
template <int N, typename F>
void expect_derivatives_match(const char* name, F f, const std::array<double, N>& x) {
    using J = ceres::Jet<double, N>;
    std::array<J, N> xj;
    for (int i = 0; i < N; ++i) xj[i] = J(x[i], i);
    const auto yj = std::apply(f, xj);
    const auto y0 = std::apply(f, x);
    using R = std::decay_t<decltype(y0)>;
    for (int k = 0; k < Outputs<R>::size; ++k) {
        const double v0 = Outputs<R>::get(y0, k);
        const J& vj = JetOutputs<N>::get(yj, k);
        ASSERT_TRUE(std::isfinite(v0)) << name << " output " << k;
        EXPECT_NEAR(vj.a, v0, kValueRelTol * (1.0 + std::abs(v0))) << name << " value " << k;
        for (int i = 0; i < N; ++i) {
            std::array<double, N> xp = x, xm = x;
            xp[i] += kFdStep;
            xm[i] -= kFdStep;
            const double fd =
                (Outputs<R>::get(std::apply(f, xp), k) - Outputs<R>::get(std::apply(f, xm), k)) /
                (2.0 * kFdStep);
            const double scale = std::max({std::abs(fd), std::abs(vj.v[i]), std::abs(v0), 1.0});
            EXPECT_NEAR(vj.v[i], fd, kFdRelTol * scale)
                << name << ": d(out " << k << ")/d(arg " << i << ")";
        }
    }
}

// Unit vector from spherical angles (theta from +z, phi about z), for any scalar type.
template <typename T>
Vec3<T> spherical(const T& theta, const T& phi) {
    using std::cos;
    using std::sin;
    return Vec3<T>(sin(theta) * cos(phi), sin(theta) * sin(phi), cos(theta));
}

Vec3d spherical_d(double theta_deg, double phi_deg) {
    return spherical(theta_deg * kPi / 180.0, phi_deg * kPi / 180.0);
}

// ---- GGX ---------------------------------------------------------------------------------

TEST(Ggx, DerivativesMatchJet) {
    for (double alpha : {0.05, 0.3, 0.9}) {
        for (double c : {0.2, 0.7, 0.97}) {
            expect_derivatives_match<2>("ggx_D", [](auto c, auto a) { return ggx_D(c, a); },
                                        {c, alpha});
            expect_derivatives_match<2>(
                "ggx_Lambda", [](auto c, auto a) { return ggx_Lambda(c, a); }, {c, alpha});
            expect_derivatives_match<2>("ggx_G1", [](auto c, auto a) { return ggx_G1(c, a); },
                                        {c, alpha});
            expect_derivatives_match<3>("ggx_G2",
                                        [](auto ci, auto co, auto a) { return ggx_G2(ci, co, a); },
                                        {c, 0.55, alpha});
        }
        expect_derivatives_match<1>(
            "roughness_to_alpha", [](auto r) { return roughness_to_alpha(r); }, {std::sqrt(alpha)});
    }
    // Full BRDF: wi, wo, n by spherical angles, alpha, F (value) / eta (dielectric).
    auto brdf = [](auto ti, auto pi, auto to, auto po, auto tn, auto pn, auto a, auto F) {
        return ggx_brdf(spherical(ti, pi), spherical(to, po), spherical(tn, pn), a, F);
    };
    auto brdf_dielectric = [](auto ti, auto pi, auto to, auto po, auto tn, auto pn, auto a,
                              auto eta) {
        return ggx_brdf_dielectric(spherical(ti, pi), spherical(to, po), spherical(tn, pn), a, eta);
    };
    for (double alpha : {0.1, 0.4, 1.0}) {
        expect_derivatives_match<8>("ggx_brdf", brdf, {0.5, 0.3, 0.8, 2.9, 0.1, 1.0, alpha, 0.7});
        expect_derivatives_match<8>("ggx_brdf_dielectric", brdf_dielectric,
                                    {1.1, 0.2, 0.4, 3.5, 0.15, -0.5, alpha, 1.4});
    }
}

TEST(Ggx, KnownValues) {
    constexpr double kTol = 1e-12;
    for (double alpha : {0.01, 0.2, 1.0}) {
        EXPECT_NEAR(ggx_D(1.0, alpha), 1.0 / (kPi * alpha * alpha), kTol / (alpha * alpha));
        EXPECT_DOUBLE_EQ(ggx_Lambda(1.0, alpha), 0.0);
        EXPECT_DOUBLE_EQ(ggx_G1(1.0, alpha), 1.0);
        EXPECT_DOUBLE_EQ(ggx_G2(1.0, 1.0, alpha), 1.0);
        // Normal incidence and view: f = F / (4 pi alpha^2).
        const Vec3d n(0, 0, 1);
        EXPECT_NEAR(ggx_brdf<double>(n, n, n, alpha, 0.5), 0.5 / (4.0 * kPi * alpha * alpha),
                    kTol / (alpha * alpha));
        EXPECT_EQ(ggx_D(0.0, alpha), 0.0);
        EXPECT_EQ(ggx_G1(-0.2, alpha), 0.0);
        EXPECT_EQ(ggx_G2(0.5, -0.1, alpha), 0.0);
    }
    // alpha = 1: D is 1 / pi everywhere on the hemisphere.
    for (double c : {0.1, 0.5, 0.9}) EXPECT_NEAR(ggx_D(c, 1.0), kInvPi, kTol);
    // Lambda at 45 degrees, alpha = 1: tan = 1 -> (sqrt(2) - 1) / 2.
    EXPECT_NEAR(ggx_Lambda(1.0 / std::sqrt(2.0), 1.0), 0.5 * (std::sqrt(2.0) - 1.0), kTol);
    EXPECT_NEAR(roughness_to_alpha(0.5), 0.25, kTol);
    EXPECT_EQ(roughness_to_alpha(0.0), kMinAlpha);
    // Below the surface: 0, never NaN.
    EXPECT_EQ(ggx_brdf<double>(Vec3d(0, 0, -1), Vec3d(0, 0, 1), Vec3d(0, 0, 1), 0.3, 1.0), 0.0);
    EXPECT_EQ(ggx_brdf<float>(Vec3f(1, 0, 0), Vec3f(0, 0, 1), Vec3f(0, 0, 1), 1e-3f, 1.0f), 0.0f);
}

TEST(Ggx, DistributionIsNormalised) {
    // integral of D(h) (n.h) dh = 2 pi integral_0^1 D(c) c dc = 1. Midpoint rule in c with
    // 2e5 cells resolves the peak of width ~alpha^2 for alpha >= 0.05 to ~1e-6.
    constexpr double kTol = 1e-4;
    constexpr int kCells = 200000;
    for (double alpha : {0.05, 0.3, 1.0}) {
        double sum = 0.0;
        for (int i = 0; i < kCells; ++i) {
            const double c = (i + 0.5) / kCells;
            sum += ggx_D(c, alpha) * c;
        }
        EXPECT_NEAR(kTwoPi * sum / kCells, 1.0, kTol) << "alpha " << alpha;
    }
}

TEST(Ggx, HeightCorrelatedG2LiesBetweenUncorrelatedAndMin) {
    // Heitz 2014: G1(i) G1(o) <= G2 <= min(G1(i), G1(o)).
    constexpr double kTol = 1e-14;
    for (double alpha : {0.01, 0.2, 0.6, 1.0})
        for (double ci = 0.05; ci <= 1.0; ci += 0.1)
            for (double co = 0.05; co <= 1.0; co += 0.1) {
                const double g2 = ggx_G2(ci, co, alpha);
                const double g1i = ggx_G1(ci, alpha), g1o = ggx_G1(co, alpha);
                EXPECT_LE(g2, std::min(g1i, g1o) + kTol);
                EXPECT_GE(g2, g1i * g1o - kTol);
                // And it is 1 / (1 + Lambda_i + Lambda_o) by definition.
                EXPECT_NEAR(g2, 1.0 / (1.0 + ggx_Lambda(ci, alpha) + ggx_Lambda(co, alpha)), 1e-12);
            }
}

TEST(Ggx, DielectricBrdfIsReciprocal) {
    for (double alpha : {0.1, 0.5}) {
        const Vec3d n = spherical_d(10, 30), wi = spherical_d(50, 100), wo = spherical_d(30, 250);
        EXPECT_NEAR(ggx_brdf_dielectric(wi, wo, n, alpha, 1.4),
                    ggx_brdf_dielectric(wo, wi, n, alpha, 1.4), 1e-14);
    }
}

// Quadrature over the hemisphere of microfacet normals wm: calls g(wm, weight) on a midpoint
// grid so that the sum of weight * g(wm) approximates the integral of g over solid angle.
// The grid is the inverse CDF of D(wm)(n.wm) (tan^2 theta = alpha^2 xi / (1 - xi)), which
// puts cells where the lobe is, reparametrised by xi = 1 - s^2 so that the 1 / (n.wm) of
// that density stays bounded near the horizon (midpoint in xi would converge like sqrt(h)).
// Independent of the VNDF sampler.
template <typename G>
void microfacet_quadrature(double alpha, int grid, G&& g) {
    for (int i = 0; i < grid; ++i) {
        const double s = (i + 0.5) / grid;
        const double xi1 = 1.0 - s * s;
        const double cos_h = std::sqrt((1.0 - xi1) / (1.0 - xi1 + alpha * alpha * xi1));
        const double weight = 2.0 * s / (ggx_D(cos_h, alpha) * cos_h) / (double(grid) * grid);
        for (int j = 0; j < grid; ++j)
            g(spherical(std::acos(cos_h), kTwoPi * (j + 0.5) / grid), weight);
    }
}

// Directional albedo E(wo) = integral f(wi, wo) (n.wi) dwi with F = 1, integrated over
// microfacet normals: wi = reflect(wo, wm), dwi = 4 (wo.wm) dwm.
double ggx_albedo_quadrature(double theta_o, double alpha, int grid) {
    const Vec3d n(0, 0, 1);
    const Vec3d wo = spherical(theta_o, 0.0);
    double E = 0.0;
    microfacet_quadrature(alpha, grid, [&](const Vec3d& wm, double weight) {
        const double wo_m = wo.dot(wm);
        if (wo_m <= 0.0) return;
        const Vec3d wi = reflect(wo, wm);
        if (wi.z() <= 0.0) return;
        E += weight * ggx_brdf(wi, wo, n, alpha, 1.0) * wi.z() * 4.0 * wo_m;
    });
    return E;
}

// The albedo quadrature's error comes from the wi.z > 0 cut through grid cells (O(1 / grid)):
// grid 256 and grid 2048 differ by at most 5.1e-4 over the grid of angles and roughnesses
// below (measured), so 1e-3 bounds it with a 2x margin.
constexpr double kAlbedoQuadratureTol = 1e-3;
// The visible-normal integrand has only the wo.wm > 0 kink: 256 vs 2048 differ by < 5e-6.
constexpr double kVisibleNormalQuadratureTol = 1e-4;

TEST(Ggx, DirectionalAlbedoNeverExceedsOne) {
    constexpr int kGrid = 256;
    for (double roughness : {0.032, 0.1, 0.2, 0.35, 0.5, 0.7, 0.85, 1.0}) {
        const double alpha = roughness_to_alpha(roughness);
        for (double theta_deg : {0.0, 20.0, 40.0, 60.0, 75.0, 85.0, 89.0}) {
            const double E = ggx_albedo_quadrature(theta_deg * kPi / 180.0, alpha, kGrid);
            EXPECT_LE(E, 1.0 + kAlbedoQuadratureTol)
                << "roughness " << roughness << " theta_o " << theta_deg;
            EXPECT_GT(E, 0.0);
        }
    }
}

TEST(Ggx, DirectionalAlbedoIsNearOneWhenSmooth) {
    // A near-mirror loses almost nothing to masking (single-scattering loss ~ alpha); this shows
    // the albedo bound above is not met by being trivially small.
    constexpr int kGrid = 256;
    constexpr double kSmoothLoss = 0.01;
    for (double roughness : {0.032, 0.1, 0.2})
        for (double theta_deg : {0.0, 30.0, 60.0}) {
            const double E = ggx_albedo_quadrature(theta_deg * kPi / 180.0,
                                                   roughness_to_alpha(roughness), kGrid);
            EXPECT_GT(E, 1.0 - kSmoothLoss) << "roughness " << roughness << " theta " << theta_deg;
        }
    // Closed form at alpha = 1, wo = n: D = 1 / pi, G2 = G1(wi) = 2 ci / (ci + 1), wi = 2 theta_h,
    // so E = 2 int_{1/sqrt2}^{1} (2u - 1/u) du = 1 - ln 2 (u = cos theta_h): a rough
    // single-scattering microfacet surface loses ~70% of the energy at normal incidence.
    EXPECT_NEAR(ggx_albedo_quadrature(0.0, 1.0, kGrid), 1.0 - std::log(2.0), kAlbedoQuadratureTol);
}

TEST(Ggx, VndfEstimatorMatchesQuadrature) {
    // Monte Carlo albedo with the sampler: mean of f cos / pdf over samples (0 for pdf = 0).
    // 4e4 samples of a weight in [0, 1]: standard error <= 2.5e-3; 5 sigma below.
    constexpr int kSamples = 40000;
    constexpr double kTol = 0.0125;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    const Vec3d n(0, 0, 1);
    for (double alpha : {0.1, 0.5, 1.0})
        for (double theta_deg : {10.0, 50.0, 80.0}) {
            const Vec3d wo = spherical_d(theta_deg, 40.0);
            double sum = 0.0;
            for (int s = 0; s < kSamples; ++s) {
                const auto smp = ggx_sample_reflection(wo, n, alpha, U(rng), U(rng));
                if (smp.pdf > 0.0)
                    sum += ggx_brdf(smp.wi, wo, n, alpha, 1.0) * smp.wi.z() / smp.pdf;
            }
            const double E_q = ggx_albedo_quadrature(theta_deg * kPi / 180.0, alpha, 256);
            EXPECT_NEAR(sum / kSamples, E_q, kTol) << "alpha " << alpha << " theta " << theta_deg;
        }
}

// The reflection lobe of core/shading/ggx_lobe.h by the independent microfacet quadrature:
// A = integral f_GGX (n.wi) dwi with the dielectric Fresnel, and b_l its P_l(r.wi) moments / A.
std::array<double, 3> lobe_by_microfacets(double cos_o, double alpha, double eta, int grid) {
    const Vec3d n(0, 0, 1);
    const Vec3d wo(std::sqrt(1 - cos_o * cos_o), 0, cos_o);
    const Vec3d r(-wo.x(), 0, cos_o);
    double A = 0, m1 = 0, m2 = 0;
    microfacet_quadrature(alpha, grid, [&](const Vec3d& wm, double weight) {
        const double wo_m = wo.dot(wm);
        if (wo_m <= 0.0) return;
        const Vec3d wi = reflect(wo, wm);
        if (wi.z() <= 0.0) return;
        const double w = weight * ggx_brdf_dielectric(wi, wo, n, alpha, eta) * wi.z() * 4 * wo_m;
        const double x = r.dot(wi);
        A += w;
        m1 += w * x;
        m2 += w * 0.5 * (3 * x * x - 1);
    });
    return {A, m1 / A, m2 / A};
}

// The table against that quadrature, between its nodes (cos_o, sqrt(alpha), eta all off-grid),
// over skin and jade's range and beyond. Measured worst: 1.2e-3 in A and 3.1e-3 in b_l for
// cos_o >= 0.2; at grazing (cos_o = 0.06, between the nodes at 0 and 1/31, where F and the
// masking rise fastest) 4.3e-3 in A and 4.5e-3 in b_l. The limits leave a 2x margin.
constexpr double kLobeAlbedoTol = 3e-3, kLobeAlbedoGrazingTol = 1e-2;
constexpr double kLobeBandTol = 6e-3, kLobeBandGrazingTol = 1e-2;

TEST(GgxLobe, TableMatchesAnIndependentQuadrature) {
    double worst[2][2] = {{0, 0}, {0, 0}};  // [grazing][A, b]
    for (double rough : {0.07, 0.31, 0.47, 0.66, 0.93})
        for (double cos_o : {0.06, 0.23, 0.51, 0.78, 0.97})
            for (double eta : {1.33, 1.4, 1.62, 2.4}) {
                const double alpha = rough * rough;
                const std::array<double, 3> q = lobe_by_microfacets(cos_o, alpha, eta, 512);
                const GgxLobe<double> t = ggx_lobe_with_slope(cos_o, rough, eta);
                const std::string at = "rough " + std::to_string(rough) + " cos_o " +
                                       std::to_string(cos_o) + " eta " + std::to_string(eta);
                const bool grazing = cos_o < 0.2;
                const double tol_A = grazing ? kLobeAlbedoGrazingTol : kLobeAlbedoTol;
                const double tol_b = grazing ? kLobeBandGrazingTol : kLobeBandTol;
                EXPECT_NEAR(t.albedo, q[0], tol_A) << at;
                EXPECT_NEAR(t.band1, q[1], tol_b) << at;
                EXPECT_NEAR(t.band2, q[2], tol_b) << at;
                double* w = worst[grazing ? 1 : 0];
                w[0] = std::max(w[0], std::abs(t.albedo - q[0]));
                w[1] = std::max({w[1], std::abs(t.band1 - q[1]), std::abs(t.band2 - q[2])});
            }
    std::printf("GgxLobe table vs quadrature, worst |dA| |db|: %.2e %.2e; grazing %.2e %.2e\n",
                worst[0][0], worst[0][1], worst[1][0], worst[1][1]);
}

TEST(GgxLobe, TableHoldsItsDefinitionAtTheNodes) {
    // The build-time table is ggx_lobe_quadrature at the nodes, to float rounding.
    using T = GgxLobeTable;
    const T& tab = ggx_lobe_table();
    for (const auto& [e, r, c] : {std::tuple{0, 5, 9}, {2, 0, 31}, {3, 11, 20}, {8, 23, 1}}) {
        const std::array<double, 3> q = ggx_lobe_quadrature(T::cos_of_node(c), T::alpha_of_node(r),
                                                            T::eta_of_node(e), T::kStrata);
        for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(tab.at(e, r, c)[size_t(k)], q[size_t(k)],
                        1e-6 * std::max(1.0, q[size_t(k)]))
                << e << " " << r << " " << c << " " << k;
    }
}

TEST(GgxLobe, KnownValues) {
    // A near-mirror at normal incidence reflects F(1) = ((eta - 1) / (eta + 1))^2 into r = n.
    for (double eta : {1.4, 1.6}) {
        const GgxLobe<double> t = ggx_lobe_with_slope(1.0, 0.0, eta);
        EXPECT_NEAR(t.albedo, sqr((eta - 1) / (eta + 1)), 1e-4) << eta;
        EXPECT_NEAR(t.band1, 1.0, 1e-3);
        EXPECT_NEAR(t.band2, 1.0, 1e-3);
    }
    // eta = 1: no interface, nothing reflected.
    EXPECT_EQ(ggx_lobe_with_slope(0.6, 0.5, 1.0).albedo, 0.0);
    // Rougher lobes spread further: b_l falls with roughness; and nothing exceeds the F = 1
    // directional albedo.
    double prev1 = 2, prev2 = 2;
    for (double rough = 0.05; rough <= 1.0; rough += 0.1) {
        const GgxLobe<double> t = ggx_lobe_with_slope(0.8, rough, 1.4);
        EXPECT_LT(t.band1, prev1) << rough;
        EXPECT_LT(t.band2, prev2) << rough;
        EXPECT_LE(t.albedo, ggx_albedo_quadrature(std::acos(0.8), rough * rough, 256)) << rough;
        prev1 = t.band1;
        prev2 = t.band2;
    }
}

TEST(GgxLobe, SlopeIsTheJetDerivative) {
    using J = ceres::Jet<double, 1>;
    for (double rough : {0.12, 0.45, 0.8}) {
        GgxLobe<double> slope;
        const GgxLobe<double> v = ggx_lobe_with_slope(0.7, rough, 1.45, &slope);
        const GgxLobe<J> j = ggx_lobe_with_slope(0.7, J(rough, 0), 1.45);
        EXPECT_DOUBLE_EQ(j.albedo.a, v.albedo);
        EXPECT_NEAR(j.albedo.v[0], slope.albedo, 1e-12);
        EXPECT_NEAR(j.band1.v[0], slope.band1, 1e-12);
        EXPECT_NEAR(j.band2.v[0], slope.band2, 1e-12);
        // and a central difference inside the cell
        const double h = 1e-7;
        const double fd = (ggx_lobe_with_slope(0.7, rough + h, 1.45).band2 -
                           ggx_lobe_with_slope(0.7, rough - h, 1.45).band2) /
                          (2 * h);
        EXPECT_NEAR(fd, slope.band2, 1e-6 * std::max(1.0, std::abs(fd)));
    }
}

TEST(Ggx, VisibleNormalPdfIntegratesToOne) {
    // integral of D_wo(wm) dwm = 1: the visible microfacets project to the macro-surface.
    constexpr int kGrid = 256;
    for (double alpha : {0.05, 0.3, 1.0})
        for (double theta_deg : {0.0, 45.0, 85.0}) {
            const Vec3d wo = spherical_d(theta_deg, 0.0);
            double sum = 0.0;
            microfacet_quadrature(alpha, kGrid, [&](const Vec3d& wm, double weight) {
                sum += weight * ggx_visible_normal_pdf(wo, wm, alpha);
            });
            EXPECT_NEAR(sum, 1.0, kVisibleNormalQuadratureTol)
                << "alpha " << alpha << " theta " << theta_deg;
        }
}

// Wilson-Hilferty approximation of the chi-square quantile with k degrees of freedom at
// standard-normal quantile z (accurate to ~1% for k >= 10).
double chi2_quantile(int k, double z) {
    const double a = 2.0 / (9.0 * k);
    return k * std::pow(1.0 - a + z * std::sqrt(a), 3.0);
}
// Significance of the chi-square tests: z = 3.72 is p = 1e-4 (the seeds are fixed, so the
// tests are deterministic; this bounds how unlucky a seed may be).
constexpr double kChi2Z = 3.72;
constexpr double kMinExpected = 5.0;  // pool bins below this (chi-square validity)

// Chi-square statistic and degrees of freedom, pooling small bins into one.
std::pair<double, int> chi2(const std::vector<double>& observed,
                            const std::vector<double>& expected) {
    double stat = 0.0, pool_o = 0.0, pool_e = 0.0;
    int bins = 0;
    for (size_t i = 0; i < observed.size(); ++i) {
        if (expected[i] < kMinExpected) {
            pool_o += observed[i];
            pool_e += expected[i];
        } else {
            stat += sqr(observed[i] - expected[i]) / expected[i];
            ++bins;
        }
    }
    if (pool_e >= kMinExpected) {
        stat += sqr(pool_o - pool_e) / pool_e;
        ++bins;
    } else if (pool_o > 10.0 * kMinExpected) {
        stat += 1e9;  // samples where the pdf says there is (almost) nothing
    }
    return {stat, bins - 1};
}

TEST(Ggx, VndfSamplingMatchesPdfChiSquare) {
    constexpr int kThetaBins = 16, kPhiBins = 32, kSub = 8, kSamples = 100000;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    const Vec3d n(0, 0, 1);
    for (double alpha : {0.3, 0.6, 1.0})
        for (double theta_deg : {20.0, 60.0, 80.0}) {
            const Vec3d wo = spherical_d(theta_deg, 30.0);
            // Bins in (cos theta, phi) over the upper hemisphere + one for "no sample".
            const int nb = kThetaBins * kPhiBins;
            std::vector<double> observed(nb + 1, 0.0), expected(nb + 1, 0.0);
            for (int s = 0; s < kSamples; ++s) {
                const auto smp = ggx_sample_reflection(wo, n, alpha, U(rng), U(rng));
                if (!(smp.pdf > 0.0)) {
                    observed[nb] += 1;
                    continue;
                }
                const double c = smp.wi.z();
                double phi = std::atan2(smp.wi.y(), smp.wi.x());
                if (phi < 0) phi += kTwoPi;
                const int bt = std::min(kThetaBins - 1, int(c * kThetaBins));
                const int bp = std::min(kPhiBins - 1, int(phi / kTwoPi * kPhiBins));
                observed[bt * kPhiBins + bp] += 1;
            }
            // Expected counts: the pdf integrated over each bin (dw = dcos dphi), midpoint rule.
            double mass = 0.0;
            for (int bt = 0; bt < kThetaBins; ++bt)
                for (int bp = 0; bp < kPhiBins; ++bp) {
                    double sum = 0.0;
                    for (int a = 0; a < kSub; ++a)
                        for (int b = 0; b < kSub; ++b) {
                            const double c = (bt + (a + 0.5) / kSub) / kThetaBins;
                            const double phi = kTwoPi * (bp + (b + 0.5) / kSub) / kPhiBins;
                            const double st = std::sqrt(1.0 - c * c);
                            const Vec3d wi(st * std::cos(phi), st * std::sin(phi), c);
                            sum += ggx_reflection_pdf(wo, wi, n, alpha);
                        }
                    const double p = sum / (kSub * kSub) * (1.0 / kThetaBins) * (kTwoPi / kPhiBins);
                    expected[bt * kPhiBins + bp] = p * kSamples;
                    mass += p;
                }
            expected[nb] = std::max(0.0, 1.0 - mass) * kSamples;
            const auto [stat, dof] = chi2(observed, expected);
            EXPECT_LT(stat, chi2_quantile(dof, kChi2Z))
                << "alpha " << alpha << " theta " << theta_deg << " dof " << dof;
        }
}

TEST(Ggx, WorldSpaceSamplingIsConsistentWithPdf) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    const Vec3d n = spherical_d(40, 70);
    const Vec3d wo = spherical_d(60, 20);
    ASSERT_GT(n.dot(wo), 0.0);
    for (int s = 0; s < 1000; ++s) {
        const auto smp = ggx_sample_reflection(wo, n, 0.4, U(rng), U(rng));
        if (!(smp.pdf > 0.0)) continue;
        EXPECT_NEAR(smp.wi.norm(), 1.0, 1e-12);
        EXPECT_GT(smp.wi.dot(n), 0.0);
        EXPECT_NEAR(smp.pdf, ggx_reflection_pdf(wo, smp.wi, n, 0.4), 1e-9 * smp.pdf);
    }
}

TEST(Ggx, VisibleNormalSamplingDerivativesMatchJet) {
    auto sample = [](auto u1, auto u2, auto to, auto po, auto a) {
        return ggx_sample_visible_normal(spherical(to, po), a, u1, u2);
    };
    auto pdf = [](auto to, auto po, auto tm, auto pm, auto a) {
        return ggx_visible_normal_pdf(spherical(to, po), spherical(tm, pm), a);
    };
    for (double alpha : {0.1, 0.5, 1.0}) {
        expect_derivatives_match<5>("ggx_sample_visible_normal", sample,
                                    {0.3, 0.6, 0.7, 0.4, alpha});
        expect_derivatives_match<5>("ggx_visible_normal_pdf", pdf, {0.7, 0.4, 0.3, 0.9, alpha});
    }
}

// ---- Fresnel -----------------------------------------------------------------------------

TEST(Fresnel, KnownValues) {
    constexpr double kTol = 1e-12;
    EXPECT_NEAR(f0_from_ior(1.4), sqr(0.4 / 2.4), kTol);
    EXPECT_NEAR(f0_from_ior(1.4), 0.0277777777777, 1e-12);
    for (double eta : {1.33, 1.4, 1.5, 2.4}) {
        EXPECT_NEAR(fresnel_dielectric(1.0, eta), f0_from_ior(eta), kTol);
        EXPECT_NEAR(fresnel_dielectric(0.0, eta), 1.0, kTol);
        EXPECT_NEAR(fresnel_schlick(1.0, f0_from_ior(eta)), f0_from_ior(eta), kTol);
        EXPECT_NEAR(fresnel_schlick(0.0, f0_from_ior(eta)), 1.0, kTol);
        // Brewster's angle: rp = 0, rs = (1 - eta^2) / (1 + eta^2).
        const double cos_b = std::cos(std::atan(eta));
        EXPECT_NEAR(fresnel_dielectric(cos_b, eta), 0.5 * sqr((1 - eta * eta) / (1 + eta * eta)),
                    kTol);
        // From inside: total internal reflection past the critical angle sin = 1 / eta.
        const double cos_crit = std::sqrt(1.0 - 1.0 / (eta * eta));
        EXPECT_EQ(fresnel_dielectric(-(cos_crit - 1e-6), eta), 1.0);
        EXPECT_LT(fresnel_dielectric(-(cos_crit + 1e-3), eta), 1.0);
        EXPECT_NEAR(fresnel_dielectric(-1.0, eta), f0_from_ior(eta), kTol);
    }
}

TEST(Fresnel, ReflectanceIsTheSameFromBothSidesOfARefraction) {
    // Stokes relations: a ray and its refracted partner see the same reflectance.
    for (double eta : {1.4, 1.7})
        for (double theta_deg : {0.0, 20.0, 45.0, 70.0, 85.0}) {
            const double cos_i = std::cos(theta_deg * kPi / 180.0);
            const Vec3d n(0, 0, 1), wi = spherical_d(theta_deg, 10.0);
            Vec3d wt;
            ASSERT_TRUE(refract(wi, n, eta, &wt));
            EXPECT_NEAR(wt.norm(), 1.0, 1e-12);
            EXPECT_LT(wt.z(), 0.0);
            // Snell: sin_t = sin_i / eta, in the plane of incidence (azimuth flips by pi).
            EXPECT_NEAR(std::sqrt(1 - wt.z() * wt.z()), std::sin(std::acos(cos_i)) / eta, 1e-12);
            EXPECT_NEAR(fresnel_dielectric(cos_i, eta), fresnel_dielectric(wt.z(), eta), 1e-12);
            // Reversibility: light arriving from inside along -wt leaves along wi.
            Vec3d back;
            ASSERT_TRUE(refract(wt, n, eta, &back));
            EXPECT_NEAR((back - wi).norm(), 0.0, 1e-12);
        }
    Vec3d wt;
    EXPECT_FALSE(refract(Vec3d(spherical_d(180.0 - 60.0, 0.0)), Vec3d(0, 0, 1), 1.4, &wt));
}

TEST(Fresnel, DerivativesMatchJet) {
    for (double c : {0.1, 0.5, 0.95, -0.9, -0.75}) {
        expect_derivatives_match<2>("fresnel_dielectric",
                                    [](auto c, auto e) { return fresnel_dielectric(c, e); },
                                    {c, 1.4});
        expect_derivatives_match<2>("fresnel_schlick",
                                    [](auto c, auto f0) { return fresnel_schlick(c, f0); },
                                    {std::abs(c), 0.04});
    }
    expect_derivatives_match<1>("f0_from_ior", [](auto e) { return f0_from_ior(e); }, {1.4});
    expect_derivatives_match<3>("reflect",
                                [](auto t, auto p, auto tm) {
                                    return reflect(spherical(t, p),
                                                   spherical(tm, decltype(t)(0.3)));
                                },
                                {0.6, 0.2, 0.4});
}

TEST(Fresnel, InternalDiffuseReflectanceMatchesQuadrature) {
    // F_dr = int_0^1 F(-mu, eta) 2 mu dmu (light from inside), midpoint rule on 20000 cells.
    for (double eta : {1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.7, 2.0, 2.5, 3.0}) {
        constexpr int kCells = 20000;
        double q = 0.0;
        for (int i = 0; i < kCells; ++i) {
            const double mu = (i + 0.5) / kCells;
            q += fresnel_dielectric(-mu, eta) * 2.0 * mu / kCells;
        }
        // Egan and Hilgeman's fit: 0.002 up to eta = 2, 0.016 at 3 (a fit of smaller IORs).
        EXPECT_NEAR(internal_diffuse_reflectance(eta), q, eta <= 2.0 ? 0.002 : 0.02)
            << "eta " << eta;
    }
    EXPECT_NEAR(internal_diffuse_reflectance(1.4), 0.5295, 1e-4);
    EXPECT_EQ(internal_diffuse_reflectance(0.5), internal_diffuse_reflectance(1.0));  // clamped
}

TEST(EffectiveAlbedo, KnownValuesAndShape) {
    for (double F : {0.0, 0.3, 0.5295, 0.9}) {
        EXPECT_DOUBLE_EQ(effective_albedo(0.0, F), 0.0);
        EXPECT_DOUBLE_EQ(effective_albedo(1.0, F), 1.0);  // white furnace: nothing absorbed
    }
    for (double A : {0.1, 0.55, 0.9}) EXPECT_DOUBLE_EQ(effective_albedo(A, 0.0), A);  // matched
    // Convex and monotone in A, below A: a dark albedo loses relatively more.
    const double F = internal_diffuse_reflectance(1.4);
    double prev = 0.0;
    for (int i = 1; i <= 20; ++i) {
        const double A = i / 20.0, a = effective_albedo(A, F);
        EXPECT_GT(a, prev);
        EXPECT_LE(a, A + 1e-15);
        if (i > 1 && i < 20) {
            EXPECT_LT(a, 0.5 * (effective_albedo(A - 0.05, F) + effective_albedo(A + 0.05, F)));
        }
        prev = a;
    }
    // Skin's green 0.55 vs 0.65: 28% apart shaded, 18% apart on the map.
    EXPECT_NEAR(effective_albedo(0.65, F) / effective_albedo(0.55, F), 1.277, 0.002);
    // The per-channel form uses the IOR's F.
    const Vec3d a = effective_albedo(Vec3d(0.8, 0.55, 0.5), 1.4);
    EXPECT_DOUBLE_EQ(a[1], effective_albedo(0.55, F));
    EXPECT_NEAR(a[1], 0.55 * (1 - 0.5295) / (1 - 0.5295 * 0.55), 1e-4);
}

// ---- Lambert -----------------------------------------------------------------------------

TEST(Lambert, WhiteFurnaceAndDerivatives) {
    // integral of f (n.wi) dwi over the hemisphere = albedo: 2 pi int_0^1 (a/pi) c dc = a.
    constexpr int kCells = 10000;
    double sum = 0.0;
    for (int i = 0; i < kCells; ++i) {
        const double c = (i + 0.5) / kCells;
        sum += lambert_brdf<double>(Vec3d(1, 1, 1), c, 0.5)[0] * lambert_cosine(c);
    }
    EXPECT_NEAR(kTwoPi * sum / kCells, 1.0, 1e-8);
    EXPECT_EQ(lambert_brdf<double>(Vec3d(1, 1, 1), -0.1, 0.5)[0], 0.0);
    expect_derivatives_match<5>("lambert_direct",
                                [](auto r, auto g, auto b, auto c, auto L) {
                                    using T = decltype(r);
                                    return lambert_direct(Vec3<T>(r, g, b), c,
                                                          Vec3<T>(L, T(2) * L, T(0.5) * L));
                                },
                                {0.8, 0.6, 0.5, 0.7, 1.3});
}

// ---- Burley ------------------------------------------------------------------------------

TEST(Burley, ScalingKnownValues) {
    EXPECT_NEAR(burley_scaling(0.33), 3.5, 1e-12);
    EXPECT_NEAR(burley_scaling(0.8), 3.5 + 100.0 * std::pow(0.47, 4), 1e-12);
    EXPECT_NEAR(burley_d(0.33, 7.0), 2.0, 1e-12);
    // R in terms of l and s equals R in terms of d = l / s.
    const double A = 0.6, l = 2.0, s = burley_scaling(A), r = 0.7;
    EXPECT_NEAR(burley_profile_mfp(r, A, l),
                A * s * (std::exp(-s * r / l) + std::exp(-s * r / (3 * l))) / (8 * kPi * l * r),
                1e-12);
    EXPECT_NEAR(burley_pdf_r(0.0, 0.5), 1.0, 1e-12);  // 1 / (2 d)
}

TEST(Burley, ProfileIntegratesToAlbedo) {
    // integral_0^inf 2 pi r R(r) dr = A. Midpoint rule on [0, 60 d] (the tail beyond is
    // 0.75 e^-20 ~ 2e-9) with 6e4 cells: error ~1e-8, far inside the required 1e-3.
    constexpr double kAlbedoTol = 1e-3;
    constexpr int kCells = 60000;
    for (double A : {0.1, 0.33, 0.5, 0.8, 0.99})
        for (double l : {0.68, 1.37, 3.67, 20.0}) {
            const double d = burley_d(A, l), rmax = 60.0 * d, h = rmax / kCells;
            double sum = 0.0;
            for (int i = 0; i < kCells; ++i) {
                const double r = (i + 0.5) * h;
                sum += kTwoPi * r * burley_profile_mfp(r, A, l) * h;
            }
            EXPECT_NEAR(sum, A, kAlbedoTol) << "A " << A << " l " << l;
        }
}

TEST(Burley, CdfIsMonotoneFromZeroToOneAndInvertsExactly) {
    for (double d : {0.1, 1.0, 5.0}) {
        EXPECT_EQ(burley_cdf(0.0, d), 0.0);
        EXPECT_NEAR(burley_cdf(200.0 * d, d), 1.0, 1e-15);
        double prev = 0.0;
        for (int i = 1; i <= 2000; ++i) {
            const double r = 0.02 * d * i;
            const double F = burley_cdf(r, d);
            EXPECT_GT(F, prev);
            EXPECT_LE(F, 1.0);
            prev = F;
        }
        // Inverse CDF round trips, including deep in the tail (u -> 1).
        for (double u : {1e-9, 0.01, 0.25, 0.5, 0.75, 0.99, 1.0 - 1e-6, 1.0 - 1e-12}) {
            const double r = burley_sample_r(u, d);
            EXPECT_NEAR(burley_cdf(r, d), u, 1e-13) << "u " << u;
        }
        for (double r : {1e-6, 0.3, 2.0, 10.0})
            EXPECT_NEAR(burley_sample_r(burley_cdf(r * d, d), d), r * d, 1e-9 * d * (1 + r));
        EXPECT_NEAR(burley_sample_r(0.0, d), 0.0, 1e-12 * d);
    }
    // Float keeps working in the tail (no NaN, monotone).
    EXPECT_TRUE(std::isfinite(burley_sample_r(1.0f - 1e-7f, 1.0f)));
    EXPECT_GT(burley_sample_r(0.999f, 1.0f), burley_sample_r(0.99f, 1.0f));
}

TEST(Burley, PdfIsTheCdfDerivativeAndIntegratesToOne) {
    using J = ceres::Jet<double, 1>;
    for (double d : {0.2, 1.5})
        for (double r : {0.01, 0.5, 3.0, 12.0}) {
            const J F = burley_cdf(J(r * d, 0), J(d));
            EXPECT_NEAR(F.v[0], burley_pdf_r(r * d, d), 1e-12 / d);
            EXPECT_NEAR(kTwoPi * r * d * burley_profile(r * d, 0.7, d),
                        0.7 * burley_pdf_r(r * d, d), 1e-12 / d);
        }
}

TEST(Burley, SamplingMatchesPdfChiSquare) {
    // Samples from stratification-free uniforms; expected bin counts from integrating the pdf
    // numerically (independent of the CDF used by the sampler).
    constexpr int kBins = 60, kSub = 64, kSamples = 200000;
    constexpr double d = 0.8, rmax = 20.0 * d;
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    std::vector<double> observed(kBins + 1, 0.0), expected(kBins + 1, 0.0);
    for (int s = 0; s < kSamples; ++s) {
        const double r = burley_sample_r(U(rng), d);
        ASSERT_GE(r, 0.0);
        observed[r >= rmax ? kBins : int(r / rmax * kBins)] += 1;
    }
    double mass = 0.0;
    for (int b = 0; b < kBins; ++b) {
        double sum = 0.0;
        for (int k = 0; k < kSub; ++k)
            sum += burley_pdf_r((b + (k + 0.5) / kSub) * rmax / kBins, d);
        const double p = sum / kSub * rmax / kBins;
        expected[b] = p * kSamples;
        mass += p;
    }
    expected[kBins] = (1.0 - mass) * kSamples;
    const auto [stat, dof] = chi2(observed, expected);
    EXPECT_LT(stat, chi2_quantile(dof, kChi2Z)) << "dof " << dof;
}

TEST(Burley, DerivativesMatchJet) {
    for (double A : {0.2, 0.8})
        for (double r : {0.05, 0.5, 3.0}) {
            expect_derivatives_match<3>(
                "burley_profile", [](auto r, auto A, auto d) { return burley_profile(r, A, d); },
                {r, A, 0.7});
            expect_derivatives_match<3>(
                "burley_profile_mfp",
                [](auto r, auto A, auto l) { return burley_profile_mfp(r, A, l); }, {r, A, 2.5});
            expect_derivatives_match<2>("burley_cdf",
                                        [](auto r, auto d) { return burley_cdf(r, d); }, {r, 0.7});
            expect_derivatives_match<2>(
                "burley_pdf_r", [](auto r, auto d) { return burley_pdf_r(r, d); }, {r, 0.7});
        }
    for (double A : {0.1, 0.5, 0.9})
        expect_derivatives_match<1>("burley_scaling", [](auto A) { return burley_scaling(A); },
                                    {A});
    for (double u : {0.05, 0.5, 0.95})
        expect_derivatives_match<2>("burley_sample_r",
                                    [](auto u, auto d) { return burley_sample_r(u, d); }, {u, 0.7});
}

// ---- scattering cosine -------------------------------------------------------------------

TEST(ScatterCosine, WhiteFurnaceIntegralIsPiForEveryWidth) {
    // 2 pi integral_{-1}^{1} g_w(c) dc; midpoint rule, kink error O(h^2).
    constexpr int kCells = 200000;
    constexpr double kTol = 1e-8;
    for (double w : {0.0, 0.1, 0.5, 0.99, 1.0, 1.01, 1.5, 3.0, 10.0}) {
        double sum = 0.0;
        for (int i = 0; i < kCells; ++i) sum += scatter_cosine(-1.0 + 2.0 * (i + 0.5) / kCells, w);
        EXPECT_NEAR(kTwoPi * sum * 2.0 / kCells, kPi, kTol) << "w " << w;
    }
}

TEST(ScatterCosine, KnownValues) {
    for (double c : {-0.5, 0.0, 0.3, 1.0}) EXPECT_EQ(scatter_cosine(c, 0.0), std::max(c, 0.0));
    EXPECT_NEAR(scatter_cosine(0.0, 0.5), 2.0 / 9.0, 1e-15);
    EXPECT_NEAR(scatter_cosine(1.0, 1.0), 0.5, 1e-15);
    EXPECT_NEAR(scatter_cosine(-1.0, 3.0), 1.0 / 6.0, 1e-15);
    EXPECT_EQ(scatter_cosine(-0.6, 0.5), 0.0);
    EXPECT_EQ(scatter_cosine(0.4, -2.0), 0.4);  // negative width is the plain cosine
    EXPECT_NEAR(scatter_width_from_raw(0.0), std::log(2.0), 1e-15);
    EXPECT_NEAR(scatter_width_from_raw(50.0), 50.0, 1e-12);
    EXPECT_GT(scatter_width_from_raw(-50.0), 0.0);
    const Vec3d g = scatter_cosine_rgb(0.2, Vec3d(0.8, 0.3, 0.0));
    EXPECT_GT(g[0], 0.0);
    EXPECT_NEAR(g[2], 0.2, 1e-15);
}

TEST(ScatterCosine, DerivativesMatchJetAndAreContinuousInWidth) {
    for (double w : {0.2, 0.7, 1.6, 4.0})
        for (double c : {-0.1, 0.4, 0.9})
            expect_derivatives_match<2>(
                "scatter_cosine", [](auto c, auto w) { return scatter_cosine(c, w); }, {c, w});
    for (double x : {-3.0, 0.0, 2.0})
        expect_derivatives_match<1>("scatter_width_from_raw",
                                    [](auto x) { return scatter_width_from_raw(x); }, {x});
    // N(w) is C1 at w = 1, so value and d/dw match from both sides.
    using J = ceres::Jet<double, 1>;
    constexpr double kEps = 1e-9;
    for (double c : {-0.5, 0.2, 1.0}) {
        const J lo = scatter_cosine(J(c), J(1.0 - kEps, 0));
        const J hi = scatter_cosine(J(c), J(1.0 + kEps, 0));
        EXPECT_NEAR(lo.a, hi.a, 1e-8);
        EXPECT_NEAR(lo.v[0], hi.v[0], 1e-7);
    }
}

// ---- float (the runtime's type) ---------------------------------------------------------

TEST(Kernels, FloatAgreesWithDouble) {
    // Float keeps ~1e-7 relative per operation; these kernels chain a few dozen, and D at small
    // alpha amplifies the rounding of 1 - c near the peak by ~1 / alpha^2 in relative terms.
    constexpr double kFloatRelTol = 2e-5;
    auto expect_close = [&](const char* name, double f, double d) {
        EXPECT_NEAR(f, d, kFloatRelTol * std::max(1.0, std::abs(d))) << name;
    };
    for (float alpha : {0.001f, 0.05f, 0.5f, 1.0f})
        for (float c : {0.05f, 0.5f, 0.99f}) {
            const double scale = ggx_D(1.0, double(alpha));  // the peak sets the float error
            EXPECT_NEAR(ggx_D(c, alpha), ggx_D(double(c), double(alpha)), kFloatRelTol * scale)
                << "ggx_D";
            expect_close("ggx_G1", ggx_G1(c, alpha), ggx_G1(double(c), double(alpha)));
            expect_close("ggx_G2", ggx_G2(c, 0.3f, alpha), ggx_G2(double(c), 0.3, double(alpha)));
            expect_close("fresnel_dielectric", fresnel_dielectric(c, 1.4f),
                         fresnel_dielectric(double(c), 1.4));
            expect_close("scatter_cosine", scatter_cosine(c - 0.3f, alpha),
                         scatter_cosine(double(c) - 0.3, double(alpha)));
        }
    const Vec3f nf = Vec3f(0.1f, 0.2f, 1.0f).normalized(),
                wof = Vec3f(0.5f, -0.2f, 0.8f).normalized(),
                wif = Vec3f(-0.4f, 0.1f, 0.7f).normalized();
    const Vec3d nd = nf.cast<double>(), wod = wof.cast<double>(), wid = wif.cast<double>();
    for (float alpha : {0.05f, 0.3f, 1.0f})
        expect_close("ggx_brdf_dielectric", ggx_brdf_dielectric(wif, wof, nf, alpha, 1.4f),
                     ggx_brdf_dielectric(wid, wod, nd, double(alpha), 1.4));
    for (float u : {0.001f, 0.5f, 0.999f})
        expect_close("burley_sample_r", burley_sample_r(u, 1.0f), burley_sample_r(double(u), 1.0));
    expect_close("burley_profile", burley_profile(0.3f, 0.7f, 0.5f), burley_profile(0.3, 0.7, 0.5));
}

// ---- shade_surface_direct ----------------------------------------------------------------

template <typename T>
SurfaceSample<T> make_sample(const Vec3<T>& n, const Vec3<T>& wo, const Vec3<T>& albedo, T alpha,
                             T eta, T specular, const Vec3<T>& width) {
    SurfaceSample<T> s;
    s.n = n;
    s.wo = wo;
    s.albedo = albedo;
    s.alpha = alpha;
    s.eta = eta;
    s.specular = specular;
    s.scatter_width = width;
    return s;
}

TEST(ShadeSurfaceDirect, MatchesItsTermsAndSkipsBackFacing) {
    const Vec3d n(0, 0, 1), wo = spherical_d(30, 0), wi = spherical_d(50, 160);
    const Vec3d albedo(0.8, 0.6, 0.5), L(2.0, 1.0, 0.5);
    // Subsurface only, w = 0: (1 - F(wo)) albedo / pi (n.wi) L V.
    auto s = make_sample<double>(n, wo, albedo, 0.3, 1.4, 0.0, Vec3d::Zero());
    const Vec3d Lo = shade_surface_direct(s, wi, L, 0.5);
    const double T_o = 1.0 - fresnel_dielectric(wo.z(), 1.4);
    for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(Lo[k], 0.5 * L[k] * T_o * albedo[k] * kInvPi * wi.z(), 1e-14);
    // Specular only: s f (n.wi) L.
    s = make_sample<double>(n, wo, Vec3d::Zero(), 0.3, 1.4, 0.7, Vec3d::Zero());
    const Vec3d Ls = shade_surface_direct(s, wi, L, 1.0);
    for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(Ls[k], 0.7 * ggx_brdf_dielectric(wi, wo, n, 0.3, 1.4) * wi.z() * L[k], 1e-14);
    // A light just behind the terminator still reaches the subsurface term when w > 0.
    s = make_sample<double>(n, wo, albedo, 0.3, 1.4, 1.0, Vec3d(0.5, 0.0, 0.0));
    const Vec3d Lb = shade_surface_direct(s, Vec3d(spherical_d(100, 0)), L, 1.0);
    EXPECT_GT(Lb[0], 0.0);
    EXPECT_EQ(Lb[1], 0.0);
    // Back-facing sample: nothing.
    s.wo = spherical_d(120, 0);
    EXPECT_EQ(shade_surface_direct(s, wi, L, 1.0), Vec3d::Zero());
}

TEST(ShadeSurfaceDirect, DerivativesMatchJet) {
    auto geometric = [](auto tn, auto pn, auto to, auto po, auto ti, auto pi, auto a, auto eta) {
        using T = decltype(tn);
        const auto s =
            make_sample<T>(spherical(tn, pn), spherical(to, po), Vec3<T>(T(0.8), T(0.6), T(0.5)), a,
                           eta, T(0.9), Vec3<T>(T(0.4), T(0.2), T(0.1)));
        return shade_surface_direct(s, spherical(ti, pi), Vec3<T>(T(1.5), T(1.0), T(0.7)), T(1));
    };
    expect_derivatives_match<8>("shade_surface_direct(geometry)", geometric,
                                {0.2, 0.3, 0.7, 2.0, 0.9, -0.6, 0.35, 1.4});
    auto material = [](auto r, auto g, auto b, auto wr, auto wg, auto wb, auto spec, auto V) {
        using T = decltype(r);
        const auto s = make_sample<T>(Vec3<T>(T(0), T(0), T(1)), spherical(T(0.5), T(0.0)),
                                      Vec3<T>(r, g, b), T(0.2), T(1.4), spec, Vec3<T>(wr, wg, wb));
        return shade_surface_direct(s, spherical(T(1.2), T(2.0)), Vec3<T>(T(3), T(2), T(1)), V);
    };
    expect_derivatives_match<8>("shade_surface_direct(material)", material,
                                {0.8, 0.6, 0.5, 0.6, 0.3, 1.7, 0.5, 0.8});
}

}  // namespace
}  // namespace lsf::shading
