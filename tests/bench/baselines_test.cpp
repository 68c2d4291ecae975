// The baseline shaders of `lsf bench time-vs-error` (bench/baselines.h): Lambert + SH against
// closed-form irradiance, the pre-integrated Burley table against its limits, its energy and
// finite differences, the analytic shader's fast path against its per-light reference and its
// energy under uniform light, and the Ceres fit recovering known parameters from renders.
#include "bench/baselines.h"

#include "core/error.h"
#include "core/gbuffer.h"
#include "core/procedural_mesh.h"
#include "core/raycast.h"
#include "core/shading/fresnel.h"
#include "datasets-synthetic/procedural_hdri.h"
#include "datasets-synthetic/procedural_head.h"
#include "test_util.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>

namespace lsf::bench {
namespace {

// A 1.5 cm sphere: small enough that the diffusion widening (d / r ~ 0.1 .. 0.5 for the mean
// free paths below) shows in a 32 x 32 image.
constexpr float kRadius = 0.015f;

std::shared_ptr<const Asset> sphere_asset(const Vec3f& albedo = Vec3f(0.8f, 0.6f, 0.5f)) {
    Asset a;
    a.mesh = make_uv_sphere(kRadius, 48, 24);
    a.material.albedo = albedo;
    a.material.mfp_mm = Vec3f(4.0f, 3.0f, 2.5f);
    return std::make_shared<const Asset>(std::move(a));
}

Camera sphere_camera(float yaw_deg, float pitch_deg, int size = 32) {
    // The sphere fills ~75% of the frame height.
    const float distance = 1.35f * kRadius / std::tan(15.0f * float(kPi) / 180.0f);
    return orbit_camera(Vec3f::Zero(), distance, yaw_deg, pitch_deg, 30.0f, size, size);
}

template <typename F>
EnvMap map_from_function(int W, int H, F&& f) {
    Image image = Image::rgb(W, H);
    for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i)
            image.set_rgb(i, j, f(equirect_to_direction((i + 0.5f) / W, (j + 0.5f) / H)));
    return EnvMap(std::move(image));
}

// A dim gradient sky and a soft bright lobe: a terminator for the diffusion, a highlight for GGX.
EnvMap lobe_sky() {
    const Vec3f s = Vec3f(0.5f, 0.6f, 0.6f).normalized();
    return map_from_function(128, 64, [&](const Vec3f& d) {
        const Vec3f sky = (0.6f + 0.4f * d.y()) * Vec3f(0.30f, 0.35f, 0.45f);
        return Vec3f(sky + 30.0f * std::exp((d.dot(s) - 1.0f) / 0.02f) * Vec3f(1.0f, 0.9f, 0.8f));
    });
}

// The interpolated vertex normal of a sample (what sample_features uses without a normal map).
Vec3f sample_normal(const Mesh& m, const GBufferSample& g) {
    const Vec3i& t = m.triangles[size_t(g.tri)];
    return Vec3f(g.bary[0] * m.normals[size_t(t[0])] + g.bary[1] * m.normals[size_t(t[1])] +
                 g.bary[2] * m.normals[size_t(t[2])])
        .normalized();
}

void expect_error_containing(const std::function<void()>& fn, const std::string& what) {
    try {
        fn();
        ADD_FAILURE() << "expected lsf::Error containing \"" << what << "\"";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
}

// ---- Lambert + SH -------------------------------------------------------------------------------

TEST(LambertSh, WhiteFurnaceEqualsTheEnvironment) {
    const BaselineAsset A = prepare_baseline_asset(sphere_asset(Vec3f::Ones()), 64);
    const Vec3f L(0.5f, 1.0f, 2.0f);
    SkyDomeSettings sd;
    sd.candidates = 64;
    const BaselineEnvironment E = prepare_baseline_environment(EnvMap::constant(L), sd);
    const BaselineRender r = render_lambert_sh(A, E, sphere_camera(20, 10));
    ASSERT_GT(r.samples, 200);
    // sh_project_double's midpoint rule leaves ~1e-4 relative in the band-2 coefficients of
    // a constant map (core/sh.h); the shader adds only float rounding.
    constexpr double kTol = 2e-4;
    int64_t masked = 0;
    for (int64_t p = 0; p < r.image.pixel_count(); ++p) {
        const float* v = r.image.pixels.data() + p * 4;
        if (v[3] == 0.0f) {
            EXPECT_EQ(v[0] + v[1] + v[2], 0.0f) << "unmasked pixel " << p;
            continue;
        }
        ++masked;
        for (int c = 0; c < 3; ++c)
            ASSERT_NEAR(v[c], L[c], kTol * L[c]) << "pixel " << p << " channel " << c;
    }
    EXPECT_EQ(masked, r.samples);
}

TEST(LambertSh, MatchesClosedFormIrradianceOfALinearSky) {
    // L(d) = a + b . d is band-limited to degree 1, so order-2 SH is exact:
    // E(n) = pi a + (2 pi / 3) b . n.
    const Vec3f albedo(0.7f, 0.5f, 0.3f);
    const BaselineAsset A = prepare_baseline_asset(sphere_asset(albedo), 64);
    const Vec3f a(1.0f, 0.8f, 0.6f);
    const Vec3f b(0.15f, 0.35f, -0.2f);  // |b| < min(a): positive radiance everywhere
    SkyDomeSettings sd;
    sd.candidates = 64;
    const BaselineEnvironment E = prepare_baseline_environment(
        map_from_function(256, 128,
                          [&](const Vec3f& d) { return Vec3f(a + Vec3f::Ones() * b.dot(d)); }),
        sd);
    const Camera cam = sphere_camera(-35, 25);
    const BaselineRender r = render_lambert_sh(A, E, cam);
    const std::vector<GBufferSample> px = cast_primary(cam, *A.prepared->scene);
    ASSERT_EQ(int64_t(px.size()), r.samples);
    // The map holds pixel-centre values of L; the midpoint rule costs ~1e-4 relative.
    constexpr double kTol = 1e-3;
    int checked = 0;
    for (const GBufferSample& g : px) {
        const Vec3f n = sample_normal(A.prepared->asset->mesh, g);
        if (n.dot(g.wo) < 0.05f) continue;  // where sample_features may bend n towards wo
        const float* v = r.image.pixels.data() + int64_t(g.pixel) * 4;
        for (int c = 0; c < 3; ++c) {
            const double Ec = kPi * a[c] + 2.0 * kPi / 3.0 * b.dot(n);
            const double expected = albedo[c] * kInvPi * Ec;
            ASSERT_NEAR(v[c], expected, kTol * expected) << "pixel " << g.pixel << " channel " << c;
        }
        ++checked;
    }
    EXPECT_GT(checked, 200);
}

// ---- pre-integrated Burley table
// ------------------------------------------------------------------

double table_energy(double x) {
    // integral_{-1}^{1} D(c, x) dc by Simpson.
    const BurleyDiffusionTable& D = BurleyDiffusionTable::get();
    constexpr int n = 2000;
    double sum = 0.0;
    for (int i = 0; i <= n; ++i) {
        const double c = -1.0 + 2.0 * i / n;
        sum += (i == 0 || i == n ? 1.0 : (i % 2 ? 4.0 : 2.0)) * D.eval(c, x);
    }
    return sum * (2.0 / n) / 3.0;
}

TEST(BurleyDiffusion, TendsToTheClampedCosineAsDiffusionVanishes) {
    const BurleyDiffusionTable& D = BurleyDiffusionTable::get();
    // d / r = 1e-3: the profile is ~3e-3 rad wide, so D moves off max(0, c) by about that near
    // c = 0 and much less elsewhere; the interpolant adds its kink ringing (~1e-3).
    for (int i = 0; i <= 40; ++i) {
        const double c = -1.0 + i / 20.0;
        EXPECT_NEAR(BurleyDiffusionTable::integrate(c, 1e-3), std::max(0.0, c), 3e-3) << c;
        EXPECT_NEAR(D.eval(c, 1e-3), std::max(0.0, c), 3e-3) << c;
        EXPECT_EQ(D.eval(c, 0.0), D.eval(c, -5.0)) << "concave must read as flat";
    }
}

TEST(BurleyDiffusion, RedistributesWithoutCreatingLight) {
    // The sphere integral 2 pi int D dc must stay pi: int D dc = 1/2 as for max(0, c).
    constexpr double kTol = 0.01;
    for (double x : {0.0, 0.01, 0.05, 0.2, 0.7, 2.0, 10.0, 100.0, 1e6})
        EXPECT_NEAR(table_energy(x), 0.5, kTol * 0.5) << "x = " << x;
    // The quadrature itself, off the table's nodes.
    for (double x : {0.03, 0.37, 4.1}) {
        double sum = 0.0;
        constexpr int n = 400;
        for (int i = 0; i <= n; ++i)
            sum += (i == 0 || i == n ? 1.0 : (i % 2 ? 4.0 : 2.0)) *
                   BurleyDiffusionTable::integrate(-1.0 + 2.0 * i / n, x);
        EXPECT_NEAR(sum * (2.0 / n) / 3.0, 0.5, kTol * 0.5) << "x = " << x;
    }
}

TEST(BurleyDiffusion, WidensPastTheTerminatorAsCurvatureGrows) {
    const BurleyDiffusionTable& D = BurleyDiffusionTable::get();
    double prev_back = -1.0, prev_front = 2.0;
    for (double x : {0.0, 0.05, 0.2, 1.0, 5.0}) {
        const double back = D.eval(-0.2, x), front = D.eval(1.0, x);
        EXPECT_GT(back, prev_back) << "x = " << x;
        EXPECT_LT(front, prev_front) << "x = " << x;
        prev_back = back;
        prev_front = front;
    }
}

TEST(BurleyDiffusion, InterpolantMatchesTheQuadratureOffTheNodes) {
    const BurleyDiffusionTable& D = BurleyDiffusionTable::get();
    constexpr double kTol = 2e-3;  // Catmull-Rom on 65 x 129 nodes
    for (double x : {0.013, 0.09, 0.41, 2.7})
        for (double c : {-0.83, -0.31, -0.07, 0.11, 0.52, 0.97})
            EXPECT_NEAR(D.eval(c, x), BurleyDiffusionTable::integrate(c, x), kTol)
                << "c = " << c << ", x = " << x;
}

TEST(BurleyDiffusion, JetDerivativesMatchCentralDifferences) {
    using J = ceres::Jet<double, 2>;
    const BurleyDiffusionTable& D = BurleyDiffusionTable::get();
    constexpr double h = 1e-6;
    for (const auto& [c, x] : std::vector<std::pair<double, double>>{
             {0.37, 0.23}, {-0.41, 1.7}, {0.81, 0.05}, {-0.05, 0.6}, {0.66, 12.0}}) {
        const J f = D.eval(J(c, 0), J(x, 1));
        const double dc = (D.eval(c + h, x) - D.eval(c - h, x)) / (2 * h);
        const double dx = (D.eval(c, x + h) - D.eval(c, x - h)) / (2 * h);
        EXPECT_NEAR(f.a, D.eval(c, x), 1e-15);
        EXPECT_NEAR(f.v[0], dc, 1e-6 + 1e-5 * std::abs(dc)) << "dD/dc at " << c << ", " << x;
        EXPECT_NEAR(f.v[1], dx, 1e-6 + 1e-5 * std::abs(dx)) << "dD/dx at " << c << ", " << x;
    }
}

// ---- analytic shader
// --------------------------------------------------------------------------------

AnalyticParams true_params() {
    AnalyticParams p;
    p.specular = 1.6;
    p.roughness_scale = std::sqrt(2.0);  // a node of the fit's surface-term table
    p.scatter = {1.6, 1.3, 0.8};
    p.gain = {0.8, 0.9, 1.15};
    return p;
}

TEST(Analytic, FastPathMatchesThePerLightReference) {
    const BaselineAsset A = prepare_baseline_asset(sphere_asset(), 800);
    const BaselineEnvironment E = prepare_baseline_environment(lobe_sky());
    const Camera cam = sphere_camera(40, -10);
    const BaselineRender fast = render_analytic(A, E, cam, true_params());
    AnalyticRenderOptions ro;
    ro.reference = true;
    const BaselineRender ref = render_analytic(A, E, cam, true_params(), ro);
    ASSERT_GT(fast.samples, 200);
    constexpr double kTol = 1e-5;  // the same sums in another order
    for (size_t i = 0; i < fast.image.pixels.size(); ++i)
        ASSERT_NEAR(fast.image.pixels[i], ref.image.pixels[i],
                    kTol * (1e-3 + std::abs(ref.image.pixels[i])))
            << "value " << i;
}

TEST(Analytic, KeepsEnergyUnderUniformLight) {
    // Albedo 1, no specular, every candidate an explicit light: the diffusion sum is the sphere
    // integral of D times L = pi L, so Lo = (1 - F(n . wo)) L, whatever the scattering.
    SkyDomeSettings sd;
    sd.K_max = 800;
    sd.tau_w = 0.0f;
    sd.min_energy_in_lights = 1.0f;
    const BaselineAsset A = prepare_baseline_asset(sphere_asset(Vec3f::Ones()), sd.candidates);
    const Vec3f L(1.0f, 0.7f, 0.4f);
    const BaselineEnvironment E = prepare_baseline_environment(EnvMap::constant(L), sd);
    ASSERT_EQ(int(E.lights.size()), 800);
    AnalyticParams p;
    p.specular = 0.0;
    p.scatter = {2.0, 2.0, 2.0};  // d / r ~ 0.33 .. 0.53
    const Camera cam = sphere_camera(0, 30);
    const BaselineRender r = render_analytic(A, E, cam, p);
    constexpr double kTol = 0.01;  // 800-light quadrature of a smooth D
    int checked = 0;
    for (const GBufferSample& g : cast_primary(cam, *A.prepared->scene)) {
        const Vec3f n = sample_normal(A.prepared->asset->mesh, g);
        const float cos_o = n.dot(g.wo);
        if (cos_o < 0.05f) continue;
        const double T = 1.0 - shading::fresnel_dielectric(cos_o, 1.4f);
        const float* v = r.image.pixels.data() + int64_t(g.pixel) * 4;
        for (int c = 0; c < 3; ++c)
            ASSERT_NEAR(v[c], T * L[c], kTol * T * L[c]) << "pixel " << g.pixel << " channel " << c;
        ++checked;
    }
    EXPECT_GT(checked, 200);
}

// ---- fit
// ------------------------------------------------------------------------------------------

struct FitScene {
    std::filesystem::path root;
    data::Dataset dataset;
    AnalyticParams truth;
};

// A dataset on disk, rendered by render_analytic at `truth`: one sphere (glb), one HDRI (EXR)
// under two rotations, three 32 x 32 views.
FitScene write_fit_scene(const AnalyticParams& truth) {
    FitScene s;
    s.truth = truth;
    s.root = test::temp_dir();
    std::filesystem::create_directories(s.root / "beauty");
    Asset sphere = *sphere_asset();
    write_gltf(s.root / "sphere.glb", sphere);
    write_exr(s.root / "sky.exr", lobe_sky().image());
    data::Dataset& d = s.dataset;
    d.root = s.root;
    d.assets.push_back({"sphere", "sphere.glb", "external", 0, "train"});
    d.hdris.push_back({"sky0", "sky.exr", "external", 0, 0.0f, "train"});
    d.hdris.push_back({"sky1", "sky.exr", "external", 0, 150.0f, "train"});
    d.views.push_back({"v0", sphere_camera(0, 0), "train"});
    d.views.push_back({"v1", sphere_camera(70, 20), "train"});
    d.views.push_back({"v2", sphere_camera(-60, -15), "train"});
    // Render from the files as the fit reads them (glTF and EXR round trips included).
    const BaselineAsset A = prepare_baseline_asset(
        std::make_shared<const Asset>(load_asset(s.root / "sphere.glb")), 800);
    for (const auto& h : d.hdris) {
        const BaselineEnvironment E =
            prepare_baseline_environment(EnvMap::load(s.root / h.path, h.rotation_deg));
        for (const auto& v : d.views) {
            data::DatasetImage im;
            im.asset = "sphere";
            im.hdri = h.id;
            im.view = v.id;
            im.path = std::filesystem::path("beauty") / (h.id + "_" + v.id + ".exr");
            im.split = "train";
            write_exr(s.root / im.path, render_analytic(A, E, v.camera, truth).image);
            d.images.push_back(im);
        }
    }
    return s;
}

std::vector<const data::DatasetImage*> all_images(const data::Dataset& d) {
    std::vector<const data::DatasetImage*> out;
    for (const auto& im : d.images) out.push_back(&im);
    return out;
}

TEST(AnalyticFit, RecoversKnownParameters) {
    const FitScene s = write_fit_scene(true_params());
    AnalyticFitOptions o;
    const AnalyticFit fit = fit_analytic(s.dataset, all_images(s.dataset), o);
    SCOPED_TRACE(fit.report);
    SCOPED_TRACE(fit.params.to_json().dump());
    EXPECT_GT(fit.pixels, 1000);
    EXPECT_GT(fit.initial_cost, 1.0);
    EXPECT_LT(fit.final_cost, 1e-6 * fit.initial_cost);
    // Noise-free images of the fit's own model: only conditioning limits the recovery. Blue
    // scattering is the weakest (d / r ~ 0.13 moves few pixels).
    const AnalyticParams& t = s.truth;
    const AnalyticParams& p = fit.params;
    EXPECT_NEAR(p.specular, t.specular, 0.01 * t.specular);
    EXPECT_NEAR(p.roughness_scale, t.roughness_scale, 0.01 * t.roughness_scale);
    for (size_t c = 0; c < 3; ++c) {
        EXPECT_NEAR(p.gain[c], t.gain[c], 0.01 * t.gain[c]) << "channel " << c;
        EXPECT_NEAR(p.scatter[c], t.scatter[c], 0.05 * t.scatter[c]) << "channel " << c;
    }
    std::printf("fit: %d pixels, %d iterations, %.3f s (solve %.3f s), cost %.3e -> %.3e\n",
                fit.pixels, fit.iterations, fit.seconds, fit.solve_seconds, fit.initial_cost,
                fit.final_cost);
}

TEST(AnalyticFit, ModelEqualsTheRendererAtTheTruth) {
    // The fit sums the lights onto the table's nodes and tabulates the surface term; at the
    // parameters that rendered the references (roughness_scale on a node) its cost is ~0.
    const FitScene s = write_fit_scene(true_params());
    const BaselineAsset A = prepare_baseline_asset(
        std::make_shared<const Asset>(load_asset(s.root / "sphere.glb")), 800);
    const BaselineEnvironment E =
        prepare_baseline_environment(EnvMap::load(s.root / "sky.exr", 150.0f));
    const Image ref = load_image(s.root / "beauty" / "sky1_v1.exr");
    const AnalyticFitFrame frame{&A, &E, s.dataset.views[1].camera, &ref, "sky1_v1"};
    const std::span<const AnalyticFitFrame> frames(&frame, 1);
    const double at_truth = analytic_fit_cost(frames, s.truth);
    const double at_default = analytic_fit_cost(frames, AnalyticParams{});
    EXPECT_LT(at_truth, 1e-9 * at_default) << at_truth << " vs " << at_default;
}

TEST(AnalyticFit, BadInputIsAClearError) {
    const FitScene s = write_fit_scene(AnalyticParams{});
    expect_error_containing([&] { fit_analytic(s.dataset, {}); }, "no images");
    expect_error_containing([&] { fit_analytic(std::span<const AnalyticFitFrame>()); },
                            "no images");
    // A camera that looks away from the sphere: nothing is masked.
    const BaselineAsset A = prepare_baseline_asset(sphere_asset(), 800);
    const BaselineEnvironment E = prepare_baseline_environment(EnvMap::constant(Vec3f::Ones()));
    Camera away = sphere_camera(0, 0);
    away.look_at = away.position + (away.position - Vec3f::Zero());
    const Image black(away.width, away.height, 3, 0.0f);
    const AnalyticFitFrame frame{&A, &E, away, &black, "away"};
    expect_error_containing([&] { fit_analytic(std::span<const AnalyticFitFrame>(&frame, 1)); },
                            "no usable pixels");
    // A reference of the wrong size names the image.
    const Image small(8, 8, 3, 0.0f);
    const AnalyticFitFrame wrong{&A, &E, sphere_camera(0, 0), &small, "tiny.exr"};
    expect_error_containing([&] { fit_analytic(std::span<const AnalyticFitFrame>(&wrong, 1)); },
                            "tiny.exr");
    // Parameters out of range.
    AnalyticParams bad;
    bad.gain[1] = -1.0;
    expect_error_containing([&] { render_analytic(A, E, sphere_camera(0, 0), bad); }, "gain");
    // Prepared state of different candidate counts.
    const BaselineAsset A64 = prepare_baseline_asset(sphere_asset(), 64);
    expect_error_containing([&] { render_analytic(A64, E, sphere_camera(0, 0), {}); },
                            "candidates");
}

// ---- timings (run with --gtest_also_run_disabled_tests)
// ----------------------------------------------

TEST(Baselines, DISABLED_PrintTimings) {
    using Clock = std::chrono::steady_clock;
    data::HeadOptions ho;
    ho.texture_size = 512;
    ho.target_triangles = 20000;
    data::ProceduralHead head = data::make_procedural_head(ho);
    data::HdriOptions hd;
    hd.kind = data::HdriKind::Sky;
    hd.width = 512;
    const EnvMap env(data::make_procedural_hdri(hd).image);
    const Eigen::AlignedBox3f box = head.asset.bounds();
    const BaselineAsset A =
        prepare_baseline_asset(std::make_shared<const Asset>(std::move(head.asset)));
    const BaselineEnvironment E = prepare_baseline_environment(env);
    std::printf("prepare: asset %.0f ms, environment %.0f ms, %zu lights\n", A.prepare_ms,
                E.prepare_ms, E.lights.size());
    const Camera cam = orbit_camera(box.center(), 0.65f, 25.0f, 5.0f, 30.0f, 96, 96);
    BurleyDiffusionTable::get();
    for (int rep = 0; rep < 3; ++rep) {
        const BaselineRender l = render_lambert_sh(A, E, cam);
        const BaselineRender a = render_analytic(A, E, cam, {});
        std::printf("96x96 (%lld px): lambert_sh %.2f ms, analytic %.2f ms\n", (long long)l.samples,
                    l.ms, a.ms);
    }
    // ~20k pixels: the head under the sky from several views, references from render_analytic.
    std::vector<Camera> cams;
    std::vector<Image> refs;
    for (int v = 0; v < 8; ++v) {
        cams.push_back(orbit_camera(box.center(), 0.65f, -60.0f + 17.0f * v, 5.0f, 30.0f, 96, 96));
        refs.push_back(render_analytic(A, E, cams.back(), true_params()).image);
    }
    std::vector<AnalyticFitFrame> frames;
    for (size_t v = 0; v < cams.size(); ++v) frames.push_back({&A, &E, cams[v], &refs[v], ""});
    AnalyticFitOptions o;
    o.pixels = 20000;
    const auto t0 = Clock::now();
    const AnalyticFit fit = fit_analytic(std::span<const AnalyticFitFrame>(frames), o);
    std::printf(
        "fit: %d pixels, %d iterations, %.2f s total (solve %.2f s; %.2f s wall here), "
        "cost %.3e -> %.3e\n%s\n%s\n",
        fit.pixels, fit.iterations, fit.seconds, fit.solve_seconds,
        std::chrono::duration<double>(Clock::now() - t0).count(), fit.initial_cost, fit.final_cost,
        fit.params.to_json().dump().c_str(), fit.report.c_str());
}

}  // namespace
}  // namespace lsf::bench
