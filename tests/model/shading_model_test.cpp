// The section 5 shading equation of one sample (model/shading_model.h): its VJP against
// ceres::Jet and central differences, culling, term flags, a white-furnace value, scale
// equivariance and the clamped field irradiance.
#include "model/shading_model.h"

#include "core/envmap.h"
#include "core/fibonacci.h"
#include "core/skydome.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <functional>
#include <random>
#include <vector>

namespace lsf {
namespace {

constexpr int kS = 2;                               // field samples in the gradient tests
constexpr int kMat = 14;                            // s, sigma x3, rf, gamma x3, tau x3, beta x3
constexpr int kParams = kMat + kS * kFieldShCount;  // ... then the field

// Derivatives in double agree with a forward-mode Jet to rounding: the VJP and the Jet evaluate
// the same closed forms in different orders (~1e-15 relative), far below this.
constexpr double kJetRelTol = 1e-9;
// Central differences with h = 1e-6 in double: truncation ~h^2 |f'''| and rounding
// ~1e-16 |f| / h, both ~1e-9 relative for these smooth O(1) inputs.
constexpr double kFdRelTol = 1e-6;

struct Scene {
    std::vector<Vec3f> dirs, L;
    std::vector<float> V;
    SH9 residual;
    LightsView view() const { return {int(dirs.size()), dirs.data(), L.data()}; }
};

// K random lights over the whole sphere (half below any horizon), visibility in {0, 0.4, 1}.
Scene random_scene(int K, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    Scene s;
    for (int k = 0; k < K; ++k) {
        s.dirs.push_back(fibonacci_direction((k * 37 + int(seed)) % 97, 97));
        s.L.push_back(Vec3f(0.1f + u(rng), 0.1f + u(rng), 0.1f + u(rng)));
        const float r = u(rng);
        s.V.push_back(r < 0.2f ? 0.0f : r < 0.5f ? 0.4f : 1.0f);
    }
    for (int k = 0; k < 9; ++k)
        s.residual[size_t(k)] = Vec3f(0.3f * u(rng), 0.2f * u(rng), 0.1f * u(rng));
    s.residual[0] += Vec3f(1.0f, 1.0f, 1.0f);
    return s;
}

// The learned parameters theta = (s, sigma, rf, field) of a test point.
std::vector<double> default_theta(uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<double> t(kParams);
    t[0] = 1.1 + 0.3 * u(rng);
    t[1] = 0.6 + 0.3 * u(rng);  // sigma R: past 0.3 .. 0.9
    t[2] = 0.3 + 0.2 * u(rng);
    t[3] = 1.4 + 0.2 * u(rng);  // sigma B > 1: the other branch of N(w)
    t[4] = 0.9 + 0.2 * u(rng);
    for (int c = 0; c < 3; ++c) t[size_t(5 + c)] = 1.0 + 0.3 * u(rng);   // gamma
    for (int c = 0; c < 3; ++c) t[size_t(8 + c)] = 0.5 + 0.3 * u(rng);   // tau
    for (int c = 0; c < 3; ++c) t[size_t(11 + c)] = 0.3 + 0.4 * u(rng);  // beta
    for (int i = kMat; i < kParams; ++i) t[size_t(i)] = 0.4 * u(rng);
    for (int j = 0; j < kS; ++j)  // mostly positive E in every channel
        for (int c = 0; c < 3; ++c) t[size_t(kMat + j * kFieldShCount + c)] += 1.5;
    return t;
}

template <typename T>
ShadeInputs<T> make_inputs(const Scene& sc, const std::vector<T>& theta) {
    ShadeInputs<T> in;
    in.n = Vec3<T>(T(0.3), T(0.8), T(0.52)).normalized();
    in.wo = Vec3<T>(T(-0.4), T(0.7), T(0.6)).normalized();
    in.albedo = Vec3<T>(T(0.8), T(0.55), T(0.45));
    in.roughness = T(0.45);
    in.eta = T(1.4);
    in.specular = theta[0];
    in.sigma = Vec3<T>(theta[1], theta[2], theta[3]);
    in.roughness_factor = theta[4];
    in.diffuse_gain = Vec3<T>(theta[5], theta[6], theta[7]);
    in.transmittance = Vec3<T>(theta[8], theta[9], theta[10]);
    in.back = Vec3<T>(T(0.9), T(0.4), T(0.2));  // light through the sample's thin part
    in.diffusion_weight = Vec3<T>(theta[11], theta[12], theta[13]);
    in.diffusion = Vec3<T>(T(0.6), T(0.3), T(0.1));  // a shadowed sample's neighbours are lit
    in.field_sh = theta.data() + kMat;
    in.field_samples = kS;
    in.visibility = sc.V.data();
    in.residual = &sc.residual;
    return in;
}

std::vector<double> vjp(const Scene& sc, const std::vector<double>& theta, const Vec3d& dLo,
                        const ShadeTerms& terms = {}) {
    ShadeInputs<double> in = make_inputs(sc, theta);
    in.terms = terms;
    std::vector<double> g(kParams, 0.0);
    ShadeGrads<double> grads;
    grads.field_sh = g.data() + kMat;
    shade_sample_vjp(in, sc.view(), dLo, &grads);
    g[0] = grads.specular;
    g[1] = grads.sigma[0];
    g[2] = grads.sigma[1];
    g[3] = grads.sigma[2];
    g[4] = grads.roughness_factor;
    for (int c = 0; c < 3; ++c) g[size_t(5 + c)] = grads.diffuse_gain[c];
    for (int c = 0; c < 3; ++c) g[size_t(8 + c)] = grads.transmittance[c];
    for (int c = 0; c < 3; ++c) g[size_t(11 + c)] = grads.diffusion_weight[c];
    return g;
}

void expect_close(double expected, double actual, double rel, const std::string& what) {
    const double scale = std::max({std::abs(expected), std::abs(actual), 1e-12});
    EXPECT_LE(std::abs(expected - actual), rel * scale)
        << what << ": expected " << expected << ", got " << actual;
}

TEST(ShadingModel, VjpMatchesCeresJet) {
    using J = ceres::Jet<double, kParams>;
    for (uint32_t seed : {1u, 2u, 3u}) {
        const Scene sc = random_scene(40, seed);
        const std::vector<double> theta = default_theta(seed);
        std::vector<J> tj(kParams);
        for (int i = 0; i < kParams; ++i) tj[size_t(i)] = J(theta[size_t(i)], i);
        const Vec3<J> Lo = shade_sample(make_inputs(sc, tj), sc.view());
        const Vec3d dLo(0.7, -0.3, 1.1);
        const std::vector<double> g = vjp(sc, theta, dLo);
        for (int i = 0; i < kParams; ++i) {
            const double jet = dLo[0] * Lo[0].v[i] + dLo[1] * Lo[1].v[i] + dLo[2] * Lo[2].v[i];
            expect_close(jet, g[size_t(i)], kJetRelTol,
                         "seed " + std::to_string(seed) + " param " + std::to_string(i));
        }
        // The Jet's value part is the double forward itself.
        const Vec3d Ld = shade_sample(make_inputs(sc, theta), sc.view());
        for (int c = 0; c < 3; ++c) EXPECT_DOUBLE_EQ(Ld[c], Lo[c].a);
    }
}

TEST(ShadingModel, VjpMatchesCentralDifferences) {
    const Scene sc = random_scene(60, 7);
    const std::vector<double> theta = default_theta(7);
    const Vec3d dLo(0.2, 0.9, -0.5);
    auto f = [&](const std::vector<double>& t) {
        return dLo.dot(shade_sample(make_inputs(sc, t), sc.view()));
    };
    const std::vector<double> g = vjp(sc, theta, dLo);
    for (int i = 0; i < kParams; ++i) {
        const double h = 1e-6 * std::max(1.0, std::abs(theta[size_t(i)]));
        std::vector<double> tp = theta, tm = theta;
        tp[size_t(i)] += h;
        tm[size_t(i)] -= h;
        const double fd = (f(tp) - f(tm)) / (2 * h);
        EXPECT_LE(std::abs(fd - g[size_t(i)]), kFdRelTol * std::max(1.0, std::abs(fd)))
            << "param " << i << ": central difference " << fd << ", VJP " << g[size_t(i)];
    }
    // Every learned input matters here (none is stuck at a clamp).
    for (int i = 0; i < kMat; ++i) EXPECT_NE(g[size_t(i)], 0.0) << "param " << i;
}

TEST(ShadingModel, VjpPerTermMatchesJet) {
    // Each term alone: the VJP must be right for every flag combination the model can export.
    using J = ceres::Jet<double, kParams>;
    const Scene sc = random_scene(30, 11);
    const std::vector<double> theta = default_theta(11);
    std::vector<J> tj(kParams);
    for (int i = 0; i < kParams; ++i) tj[size_t(i)] = J(theta[size_t(i)], i);
    const Vec3d dLo(1.0, 0.5, 0.25);
    for (int term = 0; term < 6; ++term) {
        ShadeTerms t{term == 0, term == 1, term == 2, term == 3};
        t.transmission = term == 4;
        t.diffusion = term == 5;
        ShadeInputs<J> in = make_inputs(sc, tj);
        in.terms = t;
        const Vec3<J> Lo = shade_sample(in, sc.view());
        const std::vector<double> g = vjp(sc, theta, dLo, t);
        for (int i = 0; i < kParams; ++i) {
            const double jet = dLo[0] * Lo[0].v[i] + dLo[1] * Lo[1].v[i] + dLo[2] * Lo[2].v[i];
            expect_close(jet, g[size_t(i)], kJetRelTol,
                         "term " + std::to_string(term) + " param " + std::to_string(i));
        }
    }
}

TEST(ShadingModel, CullingChangesNothing) {
    for (uint32_t seed = 0; seed < 20; ++seed) {
        const Scene sc = random_scene(97, seed);
        std::vector<float> theta(kParams);
        const std::vector<double> td = default_theta(seed);
        for (int i = 0; i < kParams; ++i) theta[size_t(i)] = float(td[size_t(i)]);
        theta[1] = seed % 2 ? 0.0f : theta[1];  // also a channel with a zero width
        ShadeInputs<float> in = make_inputs(sc, theta);
        const Vec3f culled = shade_sample(in, sc.view(), /*cull=*/true);
        const Vec3f full = shade_sample(in, sc.view(), /*cull=*/false);
        for (int c = 0; c < 3; ++c) EXPECT_EQ(culled[c], full[c]) << "seed " << seed << " ch " << c;
    }
}

TEST(ShadingModel, PerLightSumIsShadeSurfaceDirect) {
    // With only the direct terms, the equation is the sum of the shared kernel over the lights.
    const Scene sc = random_scene(50, 5);
    std::vector<double> theta = default_theta(5);
    ShadeInputs<double> in = make_inputs(sc, theta);
    in.terms.residual = in.terms.field = in.terms.transmission = in.terms.diffusion = false;
    in.terms.residual_specular = false;
    in.diffuse_gain = Vec3d(1, 1, 1);  // the kernel has no gain
    const Vec3d Lo = shade_sample(in, sc.view());
    shading::SurfaceSample<double> s{
        in.n,      in.wo,
        in.albedo, shading::roughness_to_alpha(in.roughness * in.roughness_factor),
        in.eta,    in.specular,
        in.sigma};
    Vec3d ref = Vec3d::Zero();
    for (size_t k = 0; k < sc.dirs.size(); ++k)
        ref += shading::shade_surface_direct(s, Vec3d(sc.dirs[k].cast<double>()),
                                             Vec3d(sc.L[k].cast<double>()), double(sc.V[k]));
    for (int c = 0; c < 3; ++c) expect_close(ref[c], Lo[c], 1e-12, "channel " + std::to_string(c));
}

TEST(ShadingModel, TermFlagsSelectTerms) {
    const Scene sc = random_scene(50, 9);
    const std::vector<double> theta = default_theta(9);
    ShadeInputs<double> in = make_inputs(sc, theta);
    const Vec3d all = shade_sample(in, sc.view());
    Vec3d sum = Vec3d::Zero();
    for (int term = 0; term < 6; ++term) {
        in.terms = ShadeTerms{term == 0, term == 1, term == 2, term == 3};
        in.terms.transmission = term == 4;
        in.terms.diffusion = term == 5;
        const Vec3d one = shade_sample(in, sc.view());
        EXPECT_GT(one.minCoeff(), 0.0) << "term " << term << " alone contributes nothing";
        sum += one;
        if (term == 4) {  // transmission alone: T_o albedo tau B
            const double T_o = (1.0 - shading::fresnel_dielectric(in.n.dot(in.wo), 1.4)) / kPi;
            for (int c = 0; c < 3; ++c)
                expect_close(T_o * in.albedo[c] * in.transmittance[c] * in.back[c], one[c], 1e-12,
                             "transmission");
        }
        if (term == 5) {  // diffusion alone: T_o albedo beta Delta
            const double T_o = (1.0 - shading::fresnel_dielectric(in.n.dot(in.wo), 1.4)) / kPi;
            for (int c = 0; c < 3; ++c)
                expect_close(T_o * in.albedo[c] * in.diffusion_weight[c] * in.diffusion[c], one[c],
                             1e-12, "diffusion");
        }
    }
    for (int c = 0; c < 3; ++c) expect_close(all[c], sum[c], 1e-12, "sum of terms");
    // Surface alone is grey (s f_GGX does not depend on the albedo) up to the light colours.
    in.terms = ShadeTerms{false, false, false, false};
    in.terms.transmission = in.terms.diffusion = false;
    EXPECT_EQ(shade_sample(in, sc.view()), Vec3d::Zero());
}

// Albedo 1, uniform environment L, no specular, sigma = 0, all visible: Lo = (1 - F(n.wo)) L.
// Residual only (K_max = 0): E_residual = pi L up to sh_project's quadrature error (bounded by
// ~1e-4 in core/sh.h; measured 2.6e-5 here). Explicit lights only (all 800 kept): sum_k L Omega_k
// (n.w_k)+ is a Fibonacci quadrature of the (wrapped) clamped cosine; measured 8.4e-4 at worst
// (sigma = 0, whose kink at the horizon is the hardest to integrate).
constexpr double kResidualFurnaceTol = 1e-4;
constexpr double kLightsFurnaceTol = 2e-3;

TEST(ShadingModel, WhiteFurnaceLikeValue) {
    const Vec3f L(0.7f, 1.3f, 2.0f);
    const EnvMap env = EnvMap::constant(L);
    for (int mode = 0; mode < 2; ++mode) {
        SkyDomeSettings st;
        if (mode == 0) {
            st.K_max = 0;
        } else {
            st.K_max = 800;
            st.min_energy_in_lights = 1.0f;
            st.tau_w = 0.0f;
        }
        const LightSet lights = build_skydome(env, st);
        if (mode == 1) {
            ASSERT_EQ(lights.size(), 800u);
        }
        for (const Vec3f& nn : {Vec3f(0, 1, 0), Vec3f(0.6f, -0.3f, 0.74f), Vec3f(-1, 0, 0)}) {
            for (float sigma : {0.0f, 0.5f, 2.0f}) {  // g_sigma keeps energy for every width
                ShadeInputs<double> in;
                in.n = nn.normalized().cast<double>();
                in.wo = (in.n + Vec3d(0.3, 0.2, -0.1)).normalized();
                in.albedo = Vec3d(1, 1, 1);
                in.sigma = Vec3d(sigma, sigma, sigma);
                in.residual = &lights.residual;
                in.terms.surface = false;
                in.terms.field = false;
                const Vec3d Lo = shade_sample(in, lights_view(lights));
                const double F = shading::fresnel_dielectric(in.n.dot(in.wo), 1.4);
                const double tol = mode == 0 ? kResidualFurnaceTol : kLightsFurnaceTol;
                for (int c = 0; c < 3; ++c)
                    expect_close(
                        (1.0 - F) * L[c], Lo[c], tol,
                        "mode " + std::to_string(mode) + " sigma " + std::to_string(sigma));
            }
        }
    }
}

// The specular's own furnace: albedo 0, uniform environment L held in the residual (K_max = 0):
// Lo = s A(n.wo) L, A the lobe's directional albedo. Against a brute-force Monte Carlo of the
// kernel over the hemisphere (not the table's quadrature): 2e5 VNDF samples of a weight in
// [0, F], standard error < 1e-4 A; the table's interpolation adds ~1e-3 (core shading test).
constexpr double kSpecularFurnaceRelTol = 5e-3;

double lobe_integral(const Vec3d& n, const Vec3d& wo, double alpha, double eta,
                     const std::function<Vec3d(const Vec3d&)>& L, int c) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    constexpr int kSamples = 200000;
    double sum = 0;
    for (int s = 0; s < kSamples; ++s) {
        const auto smp = shading::ggx_sample_reflection(wo, n, alpha, U(rng), U(rng));
        if (smp.pdf > 0.0)
            sum += shading::ggx_brdf_dielectric(smp.wi, wo, n, alpha, eta) * smp.wi.dot(n) /
                   smp.pdf * L(smp.wi)[c];
    }
    return sum / kSamples;
}

TEST(ShadingModel, ResidualSpecularIsTheLobesFurnace) {
    const Vec3f L(0.7f, 1.3f, 2.0f);
    SkyDomeSettings st;
    st.K_max = 0;
    const LightSet lights = build_skydome(EnvMap::constant(L), st);
    for (double rough : {0.3, 0.55}) {
        for (const Vec3d& wo_off : {Vec3d(0.1, 0.05, 0.0), Vec3d(0.9, -0.4, 0.2)}) {
            ShadeInputs<double> in;
            in.n = Vec3d(0.2, 0.9, -0.3).normalized();
            in.wo = (in.n + wo_off).normalized();
            in.albedo = Vec3d::Zero();
            in.roughness = rough;
            in.eta = 1.55;
            in.specular = 1.3;
            in.residual = &lights.residual;
            in.terms.field = false;
            const Vec3d Lo = shade_sample(in, lights_view(lights));
            const double A = lobe_integral(
                in.n, in.wo, rough * rough, 1.55, [](const Vec3d&) { return Vec3d(1, 1, 1); }, 0);
            for (int c = 0; c < 3; ++c)
                expect_close(1.3 * A * L[c], Lo[c], kSpecularFurnaceRelTol,
                             "rough " + std::to_string(rough) + " channel " + std::to_string(c));
            // Off, the specular sees no light at all here (there are no lights).
            in.terms.residual_specular = false;
            EXPECT_EQ(shade_sample(in, lights_view(lights)), Vec3d::Zero());
        }
    }
}

TEST(ShadingModel, EnvSpecularIsTheLobesFurnaceAndReplacesTheLights) {
    // With env_specular the specular reflects the prefiltered map instead of the lights and
    // the residual: under a constant map, albedo 0, it is s A L V whatever the lights.
    const Vec3f L(0.7f, 1.3f, 2.0f);
    const EnvMap env = EnvMap::constant(L);
    SkyDomeSettings st;
    st.K_max = 800;
    st.min_energy_in_lights = 1.0f;
    st.tau_w = 0.0f;
    const LightSet lights = build_skydome(env, st);  // every bit of the map in the lights
    const SpecularMap map = SpecularMap::build(env);
    ShadeInputs<double> in;
    in.n = Vec3d(0.2, 0.9, -0.3).normalized();
    in.wo = (in.n + Vec3d(0.5, -0.2, 0.1)).normalized();
    in.albedo = Vec3d::Zero();
    in.roughness = 0.2;  // smooth: all of the specular from the map
    in.eta = 1.5;
    in.specular = 1.2;
    in.residual = &lights.residual;
    in.specular_map = &map;
    in.specular_visibility = 0.8;
    in.terms.field = false;
    in.terms.env_specular = true;
    ASSERT_EQ(detail::env_specular_weight(in), 1.0);
    const Vec3d Lo = shade_sample(in, lights_view(lights));
    auto one = [](const Vec3d&) { return Vec3d(1, 1, 1); };
    const double A = lobe_integral(in.n, in.wo, 0.04, 1.5, one, 0);
    for (int c = 0; c < 3; ++c)
        expect_close(1.2 * 0.8 * A * L[c], Lo[c], kSpecularFurnaceRelTol, std::to_string(c));
    // Without the map the lights carry it (800 lights: the same light, to their quadrature; a
    // lobe this narrow falls between them, hence the 10%).
    in.specular_map = nullptr;
    in.specular_visibility = 1.0;
    const Vec3d Ll = shade_sample(in, lights_view(lights));
    for (int c = 0; c < 3; ++c) expect_close(1.2 * A * L[c], Ll[c], 0.1, std::to_string(c));
    // Rough: the lights only, as without env_specular.
    in.specular_map = &map;
    in.specular_visibility = 0.8;
    in.roughness = 0.5;
    EXPECT_EQ(detail::env_specular_weight(in), 0.0);
    const Vec3d rough_env = shade_sample(in, lights_view(lights));
    in.terms.env_specular = false;
    EXPECT_EQ(rough_env, shade_sample(in, lights_view(lights)));
    // Between: the blend, linear in the asset's roughness.
    in.terms.env_specular = true;
    in.roughness = 0.3;
    EXPECT_NEAR(detail::env_specular_weight(in), 0.5, 1e-12);
    const Vec3d mixed = shade_sample(in, lights_view(lights));
    in.specular_map = nullptr;
    const Vec3d lights_only = shade_sample(in, lights_view(lights));
    const double A3 = lobe_integral(in.n, in.wo, 0.09, 1.5, one, 0);
    for (int c = 0; c < 3; ++c)
        expect_close(0.5 * lights_only[c] + 0.5 * 1.2 * 0.8 * A3 * L[c], mixed[c],
                     kSpecularFurnaceRelTol, "blend " + std::to_string(c));
}

TEST(ShadingModel, EnvSpecularVjpMatchesCeresJet) {
    using J = ceres::Jet<double, kParams>;
    const Scene sc = random_scene(40, 21);
    const SpecularMap map = SpecularMap::build(EnvMap(
        [] {
            Image im = Image::rgb(64, 32);
            for (int j = 0; j < 32; ++j)
                for (int i = 0; i < 64; ++i)
                    im.set_rgb(i, j, Vec3f(0.2f + 0.02f * i, 0.5f + 0.03f * j, 1.0f));
            return im;
        }(),
        30.0f));
    const std::vector<double> theta = default_theta(21);
    std::vector<J> tj(kParams);
    for (int i = 0; i < kParams; ++i) tj[size_t(i)] = J(theta[size_t(i)], i);
    ShadeInputs<J> inj = make_inputs(sc, tj);
    inj.specular_map = &map;
    inj.specular_visibility = J(0.7);
    inj.terms.env_specular = true;
    inj.roughness = J(0.28);  // the blend: the map's share 0.7, the lights' 0.3
    const Vec3<J> Lo = shade_sample(inj, sc.view());
    ShadeInputs<double> in = make_inputs(sc, theta);
    in.specular_map = &map;
    in.specular_visibility = 0.7;
    in.terms.env_specular = true;
    in.roughness = 0.28;
    ASSERT_NEAR(detail::env_specular_weight(in), 0.7, 1e-12);
    const Vec3d dLo(0.4, 1.0, -0.6);
    std::vector<double> g(kParams, 0.0);
    ShadeGrads<double> grads;
    grads.field_sh = g.data() + kMat;
    shade_sample_vjp(in, sc.view(), dLo, &grads);
    auto jet = [&](int i) {
        return dLo[0] * Lo[0].v[i] + dLo[1] * Lo[1].v[i] + dLo[2] * Lo[2].v[i];
    };
    expect_close(jet(0), grads.specular, kJetRelTol, "specular");
    expect_close(jet(4), grads.roughness_factor, kJetRelTol, "roughness factor");
    EXPECT_NE(grads.roughness_factor, 0.0);
    // The term is on: the sample differs from the lights' specular.
    const Vec3d on = shade_sample(in, sc.view());
    in.terms.env_specular = false;
    EXPECT_GT((on - shade_sample(in, sc.view())).norm(), 1e-3 * on.norm());
}

// A residual with direction: L(w) = a + b . w + (w_z^2 weighted), band-limited to order 2, so
// the SH holds it exactly. At normal incidence the lobe is symmetric about r = n and the
// Funk-Hecke reduction is exact; the tolerance is the table's (b_l to ~1e-2 of a band's share).
constexpr double kResidualSpecularDirectionalTol = 1e-2;

TEST(ShadingModel, ResidualSpecularFollowsTheResidualsDirection) {
    auto radiance = [](const Vec3d& w) {
        return Vec3d(1.0 + 0.8 * w.z(), 1.0 - 0.5 * w.x() + 0.6 * w.z() * w.z(),
                     0.6 + 0.3 * w.y() + 0.4 * w.x() * w.z());
    };
    // Project it exactly (a fine Fibonacci quadrature of a degree-2 polynomial).
    SH9d c = sh_zero<double, 9>();
    constexpr int kQuad = 20000;
    for (int i = 0; i < kQuad; ++i) {
        const Vec3d w = fibonacci_direction(i, kQuad).cast<double>();
        sh_accumulate<9>(c, radiance(w) * (4 * kPi / kQuad), w);
    }
    const SH9 residual = sh_cast<float>(c);
    double err = 0, err_mirror = 0;
    for (const Vec3d& n : {Vec3d(0, 0, 1), Vec3d(0.6, -0.3, 0.74).normalized()}) {
        ShadeInputs<double> in;
        in.n = n;
        in.wo = n;
        in.albedo = Vec3d::Zero();
        in.roughness = 0.6;
        in.eta = 1.4;
        in.residual = &residual;
        in.terms.field = false;
        const Vec3d Lo = shade_sample(in, LightsView{});
        const double A = lobe_integral(
            n, n, 0.36, 1.4, [](const Vec3d&) { return Vec3d(1, 1, 1); }, 0);
        for (int ch = 0; ch < 3; ++ch) {
            const double ref = lobe_integral(n, n, 0.36, 1.4, radiance, ch);
            expect_close(ref, Lo[ch], kResidualSpecularDirectionalTol,
                         "channel " + std::to_string(ch));
            err += std::abs(Lo[ch] - ref);
            // The mirror direction's radiance alone (every b_l = 1).
            err_mirror += std::abs(A * radiance(n)[ch] - ref);
        }
    }
    // The lobe's spread matters at this roughness: the mirror radiance is 10x further off.
    EXPECT_LT(10 * err, err_mirror);
}

// Float rounding of a few hundred terms: ~1e-7 relative per term, summed.
constexpr float kScaleRelTol = 1e-5f;

TEST(ShadingModel, ScaleEquivariance) {
    const Scene sc = random_scene(80, 13);
    const std::vector<double> td = default_theta(13);
    std::vector<float> theta(td.begin(), td.end());
    const Vec3f base = shade_sample(make_inputs(sc, theta), sc.view());
    for (float k : {1e-6f, 3.0f, 1e6f}) {
        Scene s2 = sc;
        for (Vec3f& l : s2.L) l *= k;
        for (Vec3f& r : s2.residual) r *= k;
        std::vector<float> t2 = theta;
        for (int i = kMat; i < kParams; ++i) t2[size_t(i)] *= k;  // the field only
        ShadeInputs<float> in2 = make_inputs(s2, t2);
        in2.back *= k;       // B is light too
        in2.diffusion *= k;  // and so is Delta
        const Vec3f scaled = shade_sample(in2, s2.view());
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(scaled[c] / k, base[c], kScaleRelTol * base[c]) << "k " << k;
    }
}

TEST(ShadingModel, VjpOfTheClampedFieldVariantMatchesJet) {
    // signed_field = false: each field sample's irradiance is clamped (the field only adds).
    using J = ceres::Jet<double, kParams>;
    const Scene sc = random_scene(30, 5);
    std::vector<double> theta = default_theta(5);
    // Sample 1's red irradiance negative (its DC term below the dipole's): clamped, no gradient.
    theta[size_t(kMat + kFieldShCount + 0)] = -1.0;
    std::vector<J> tj(kParams);
    for (int i = 0; i < kParams; ++i) tj[size_t(i)] = J(theta[size_t(i)], i);
    ShadeTerms t;
    t.signed_field = false;
    ShadeInputs<J> in = make_inputs(sc, tj);
    in.terms = t;
    const Vec3<J> Lo = shade_sample(in, sc.view());
    const Vec3d dLo(0.4, 1.0, -0.6);
    const std::vector<double> g = vjp(sc, theta, dLo, t);
    for (int i = 0; i < kParams; ++i) {
        const double jet = dLo[0] * Lo[0].v[i] + dLo[1] * Lo[1].v[i] + dLo[2] * Lo[2].v[i];
        expect_close(jet, g[size_t(i)], kJetRelTol, "param " + std::to_string(i));
    }
    EXPECT_EQ(g[size_t(kMat + kFieldShCount + 0)], 0.0);  // the clamped sample's red DC
}

TEST(ShadingModel, SignedFieldDarkensAndTheOuterClampPassesNoGradient) {
    // A signed field with negative irradiance removes light from the direct terms ...
    const Scene sc = random_scene(40, 9);
    std::vector<double> theta = default_theta(9);
    ShadeInputs<double> in = make_inputs(sc, theta);
    std::vector<double> none(kS * kFieldShCount, 0.0);
    in.field_sh = none.data();
    const Vec3d base = shade_sample(in, sc.view());
    std::vector<double> neg(kS * kFieldShCount, 0.0);
    for (int j = 0; j < kS; ++j) neg[size_t(j * kFieldShCount + 0)] = -0.05;  // red DC < 0
    in.field_sh = neg.data();
    const Vec3d darker = shade_sample(in, sc.view());
    const double T_o = (1.0 - shading::fresnel_dielectric(in.n.dot(in.wo), in.eta)) / kPi;
    const double dE = kPi * kShY00 * -0.05;  // A_0 Y00 c_00, the same for both samples
    expect_close(base[0] + T_o * in.albedo[0] * in.diffuse_gain[0] * dE, darker[0], 1e-12,
                 "signed field");
    EXPECT_EQ(darker[1], base[1]);
    // ... and when it pulls a channel below zero, Lo is 0 there and passes no gradient.
    for (int j = 0; j < kS; ++j) neg[size_t(j * kFieldShCount + 0)] = -1e3;
    const Vec3d clamped = shade_sample(in, sc.view());
    EXPECT_EQ(clamped[0], 0.0);
    EXPECT_GT(clamped[1], 0.0);
    std::vector<double> g(kS * kFieldShCount, 0.0);
    ShadeGrads<double> grads;
    grads.field_sh = g.data();
    shade_sample_vjp(in, sc.view(), Vec3d(1, 0, 0), &grads);
    EXPECT_EQ(grads.specular, 0.0);
    EXPECT_EQ(grads.diffuse_gain[0], 0.0);
    for (double v : g) EXPECT_EQ(v, 0.0);
}

TEST(ShadingModel, FieldIrradianceIsClampedAndPassesNoGradientWhenClamped) {
    // signed_field = false. A field of one strong light from +x: E(n = -x) = A0 Y00 c0 -
    // A1 Y1 c1 < 0 -> clamped to 0.
    std::vector<double> field(kFieldShCount, 0.0);
    const double Phi = 5.0;
    for (int c = 0; c < 3; ++c) {
        field[size_t(0 * 3 + c)] = kShY00 * Phi;
        field[size_t(3 * 3 + c)] = kShY1 * Phi;  // Y11 = x
    }
    ShadeInputs<double> in;
    in.terms = ShadeTerms{false, false, false, true, false};
    in.field_sh = field.data();
    in.field_samples = 1;
    in.n = Vec3d(-1, 0, 0);
    in.wo = Vec3d(-1, 0, 0);
    EXPECT_EQ(shade_sample(in, LightsView{}), Vec3d::Zero());
    std::vector<double> g(kFieldShCount, 0.0);
    ShadeGrads<double> grads;
    grads.field_sh = g.data();
    shade_sample_vjp(in, LightsView{}, Vec3d(1, 1, 1), &grads);
    for (double v : g) EXPECT_EQ(v, 0.0);
    // Facing the light: E = Phi (A0 Y00^2 + A1 Y1^2) = Phi (1/4 + 1/2) = 0.75 Phi.
    in.n = in.wo = Vec3d(1, 0, 0);
    const Vec3d Lo = shade_sample(in, LightsView{});
    const double T_o = (1.0 - shading::fresnel_dielectric(1.0, 1.4)) / kPi;
    for (int c = 0; c < 3; ++c) expect_close(T_o * 0.75 * Phi, Lo[c], 1e-12, "facing the light");
}

TEST(ShadingModel, BackFacingSampleIsBlack) {
    const Scene sc = random_scene(20, 3);
    const std::vector<double> theta = default_theta(3);
    ShadeInputs<double> in = make_inputs(sc, theta);
    in.wo = -in.n;
    EXPECT_EQ(shade_sample(in, sc.view()), Vec3d::Zero());
    const std::vector<double> g = [&] {
        std::vector<double> gg(kParams, 0.0);
        ShadeGrads<double> grads;
        grads.field_sh = gg.data() + kMat;
        shade_sample_vjp(in, sc.view(), Vec3d(1, 1, 1), &grads);
        return gg;
    }();
    for (double v : g) EXPECT_EQ(v, 0.0);
}

}  // namespace
}  // namespace lsf
