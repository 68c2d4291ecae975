// Shader behaviour: the skips change nothing they should not, prepared state is reused and never
// mutated, render is thread-safe, bad input is an lsf::Error, outputs are never NaN.
#include "core/error.h"
#include "core/metrics.h"
#include "datasets-synthetic/procedural_hdri.h"
#include "datasets-synthetic/procedural_head.h"
#include "runtime_fixtures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>

namespace lsf {
namespace {

struct Rig {
    ModelConfig cfg;
    test::ExportedModel em;
    Shader shader;
    PreparedAsset asset;
    PreparedEnvironment env;

    explicit Rig(const ModelConfig& c, const std::string& material = "skin")
        : cfg(c), em(test::export_tiny_model(c)), shader(Shader::from_bytes(em.bytes, "rig")) {
        Asset a;
        a.mesh = make_icosphere(0.1f, 2);
        finalize_mesh(a.mesh, a.report, "rig");
        a.material.type = material;
        asset = shader.prepare(a);
        env = shader.prepare(test::fixture_env());
    }
    RenderResult render(const RenderOptions& o = {}, int size = 16) const {
        return shader.render(asset, env, test::fixture_camera(size), o);
    }
};

// Exact equality of two images, reporting the first difference.
void expect_identical(const Image& a, const Image& b, const std::string& what) {
    ASSERT_EQ(a.pixels.size(), b.pixels.size()) << what;
    size_t diffs = 0, first = 0;
    for (size_t i = 0; i < a.pixels.size(); ++i)
        if (a.pixels[i] != b.pixels[i] && diffs++ == 0) first = i;
    EXPECT_EQ(diffs, 0u) << what << ": first difference at float " << first << ": "
                         << a.pixels[first] << " vs " << b.pixels[first];
}

bool all_finite(const Image& img) {
    for (float v : img.pixels)
        if (!std::isfinite(v)) return false;
    return true;
}

TEST(Shader, LightCullingIsBitIdenticalToEvaluatingEveryLight) {
    Rig rig(test::tiny_config());
    RenderOptions off;
    off.cull_lights = false;
    const RenderResult a = rig.render(), b = rig.render(off);
    expect_identical(a.image, b.image, "cull on vs off");
    EXPECT_EQ(b.stats.light_evaluations, b.stats.samples_shaded * b.stats.lights);
    EXPECT_LT(a.stats.light_evaluations, b.stats.light_evaluations);
    EXPECT_GT(a.stats.lights_below_horizon, 0);
    EXPECT_EQ(a.stats.light_evaluations + a.stats.lights_below_horizon + a.stats.lights_occluded,
              (a.stats.samples_shaded - a.stats.samples_backfacing) * a.stats.lights);
}

TEST(Shader, OpaqueSkipIsExactWhereScatteringIsZero) {
    // Without learned scattering sigma is 0 anyway and S = 1: skipping must change nothing.
    ModelConfig c = test::tiny_config();
    c.terms.learned_scattering = false;
    Rig rig(c, "lambert");
    // The skip of the learned terms: the physical shading of opaque materials (tested below) off.
    RenderOptions learned, keep;
    learned.opaque_physical = keep.opaque_physical = false;
    keep.opaque_skips_subsurface = false;
    const RenderResult a = rig.render(learned), b = rig.render(keep);
    expect_identical(a.image, b.image, "opaque skip on vs off");
    EXPECT_FALSE(a.stats.skipped.empty());

    // With learned scattering and shell samples the skip does remove work (fewer lights survive
    // a sigma = 0 horizon, one field sample), and only for opaque materials.
    ModelConfig d = test::tiny_config();
    d.shell.samples = 3;
    Rig opaque(d, "lambert"), skin(d, "skin");
    const RenderResult o = opaque.render(learned);
    EXPECT_EQ(o.stats.field_samples, 1);
    EXPECT_LE(o.stats.light_evaluations, opaque.render(keep).stats.light_evaluations);
    EXPECT_EQ(skin.render(learned).stats.field_samples, 3);
    expect_identical(skin.render(learned).image, skin.render(keep).image,
                     "skin: skip does not apply");
}

TEST(Shader, SpecularAndDiffuseLayersSplitTheImage) {
    // With an unsigned field no term is negative, so the outer clamp never acts and the two
    // layers add up to the whole image (to the rounding of a float sum).
    ModelConfig c = test::tiny_config();
    c.terms.signed_field = false;
    Rig rig(c);
    RenderOptions spec, diff;
    spec.layer = RenderOptions::Layer::Specular;
    diff.layer = RenderOptions::Layer::Diffuse;
    const Image all = rig.render().image, s = rig.render(spec).image, d = rig.render(diff).image;
    double sum_s = 0, sum_d = 0;
    for (int y = 0; y < all.height; ++y)
        for (int x = 0; x < all.width; ++x) {
            const Vec3f a = all.rgb_at(x, y), split = s.rgb_at(x, y) + d.rgb_at(x, y);
            for (int ch = 0; ch < 3; ++ch) {
                EXPECT_NEAR(split[ch], a[ch], 1e-5f * (1.0f + a[ch])) << x << "," << y;
                sum_s += s.rgb_at(x, y)[ch];
                sum_d += d.rgb_at(x, y)[ch];
            }
        }
    EXPECT_GT(sum_s, 0.0);  // both layers carry light: neither is the whole
    EXPECT_GT(sum_d, 0.0);

    // Black albedo: nothing enters, the diffuse layer is black and the specular is the image.
    Asset a;
    a.mesh = make_icosphere(0.1f, 2);
    finalize_mesh(a.mesh, a.report, "rig");
    a.material.albedo = Vec3f::Zero();
    const PreparedAsset black = rig.shader.prepare(a);
    const Camera cam = test::fixture_camera(16);
    expect_identical(rig.shader.render(black, rig.env, cam, spec).image,
                     rig.shader.render(black, rig.env, cam).image, "albedo 0: specular = all");
    const Image black_diffuse = rig.shader.render(black, rig.env, cam, diff).image;
    for (int y = 0; y < black_diffuse.height; ++y)
        for (int x = 0; x < black_diffuse.width; ++x)
            EXPECT_EQ(black_diffuse.rgb_at(x, y), Vec3f::Zero()) << x << "," << y;
}

TEST(Shader, OpaqueMaterialsAreShadedByThePhysicalTerms) {
    // A Lambert sphere under a uniform white sky shows its albedo (Lo = albedo L: no interface,
    // no Fresnel loss, nothing occludes a convex body), whatever the model's untrained heads and
    // field say; with the learned terms on it does not.
    Rig rig(test::tiny_config(), "lambert");
    Asset a;
    a.mesh = make_icosphere(0.1f, 3);
    finalize_mesh(a.mesh, a.report, "rig");
    a.material.type = "lambert";
    a.material.albedo = Vec3f(0.5f, 0.3f, 0.2f);
    const PreparedAsset sphere = rig.shader.prepare(a);
    Image white = Image::rgb(64, 32);
    std::fill(white.pixels.begin(), white.pixels.end(), 1.0f);
    const PreparedEnvironment sky = rig.shader.prepare(EnvMap(white));
    RenderOptions physical, learned;
    physical.antialias = learned.antialias = 1;
    learned.opaque_physical = false;
    const Camera cam = test::fixture_camera(24);
    const RenderResult p = rig.shader.render(sphere, sky, cam, physical);
    const RenderResult l = rig.shader.render(sphere, sky, cam, learned);
    EXPECT_EQ(p.stats.field_samples, 0);
    int pixels = 0;
    double worst = 0.0, worst_learned = 0.0;
    for (int y = 0; y < p.image.height; ++y)
        for (int x = 0; x < p.image.width; ++x) {
            if (p.image.at(x, y)[3] < 1.0f) continue;  // covered pixels only
            ++pixels;
            for (int ch = 0; ch < 3; ++ch) {
                const float want = a.material.albedo[ch];
                worst = std::max(worst, double(std::abs(p.image.at(x, y)[ch] / want - 1.0f)));
                worst_learned =
                    std::max(worst_learned, double(std::abs(l.image.at(x, y)[ch] / want - 1.0f)));
            }
        }
    EXPECT_GT(pixels, 50);
    EXPECT_LT(worst, 0.03) << "the physical Lambert sphere, worst relative error";
    EXPECT_GT(worst_learned, 0.05) << "the learned terms should change the image";
}

TEST(Shader, VertexCacheChangesNothingWithoutTheTermsItCaches) {
    // The cache holds the field and the direct subsurface sum; without both it must be exact.
    ModelConfig c = test::tiny_config();
    c.terms.field = false;
    c.terms.subsurface = false;
    Rig rig(c);
    const PreparedVertexTerms vt = rig.shader.prepare(rig.asset, rig.env);
    const RenderResult a = rig.render();
    const RenderResult b = rig.shader.render(rig.asset, rig.env, test::fixture_camera(16), {}, vt);
    expect_identical(a.image, b.image, "vertex cache without field");
}

TEST(Shader, VertexCacheIsReusedAcrossCameras) {
    Rig rig(test::tiny_config());
    const PreparedVertexTerms vt = rig.shader.prepare(rig.asset, rig.env);
    for (float x : {0.1f, -0.2f}) {
        Camera cam = test::fixture_camera(16);
        cam.position.x() = x;
        const RenderResult r = rig.shader.render(rig.asset, rig.env, cam, {}, vt);
        EXPECT_TRUE(r.stats.vertex_cache);
        EXPECT_FALSE(r.stats.field_network);
        // Only the material network runs per sample.
        EXPECT_LT(r.stats.network_flops,
                  rig.shader.render(rig.asset, rig.env, cam).stats.network_flops);
        EXPECT_TRUE(all_finite(r.image));
    }
    // The light loop keeps only the surface term: fewer (sample, light) pairs.
    const RenderResult cached =
        rig.shader.render(rig.asset, rig.env, test::fixture_camera(16), {}, vt);
    const RenderResult plain = rig.render();
    EXPECT_LT(cached.stats.light_evaluations, plain.stats.light_evaluations);
    // Options can switch the cache off even when it is passed.
    RenderOptions no_cache;
    no_cache.vertex_cache = false;
    expect_identical(
        rig.shader.render(rig.asset, rig.env, test::fixture_camera(16), no_cache, vt).image,
        rig.render().image, "vertex_cache = false");
}

TEST(Shader, VertexCacheApproximatesThePerSampleImage) {
    // A smooth sphere and an untrained model: the cached terms differ from the per-sample ones
    // only by interpolation across triangles and the vertex's view (cos_o = 1). Measured 29.7 dB
    // here; dropping the cached direct subsurface term gives 17.3 dB, so 25 dB catches a wrong
    // or missing term with margin for the approximation.
    // The field is clamped per sample here (signed_field = false), as when this was measured: an
    // untrained *signed* field is noise of both signs whose interpolation error (24.8 dB) says
    // nothing about the cache; a trained field is smooth.
    constexpr double kMinVertexCachePsnrDb = 25.0;
    ModelConfig cfg = test::tiny_config();
    cfg.terms.signed_field = false;
    Rig rig(cfg);
    const PreparedVertexTerms vt = rig.shader.prepare(rig.asset, rig.env);
    const RenderResult a = rig.render({}, 32);
    const RenderResult b = rig.shader.render(rig.asset, rig.env, test::fixture_camera(32), {}, vt);
    const ImageMetrics m = compare_images(b.image, a.image, coverage_mask(a.image));
    RecordProperty("vertex_cache_psnr_db", std::to_string(m.psnr));
    EXPECT_GT(m.psnr, kMinVertexCachePsnrDb);
    EXPECT_LT(m.psnr, kPsnrCapDb) << "the cache should not be exact here";
    RenderOptions other;
    other.opaque_skips_subsurface = false;
    Rig lambert(test::tiny_config(), "lambert");
    const PreparedVertexTerms lvt = lambert.shader.prepare(lambert.asset, lambert.env);
    EXPECT_THROW(
        lambert.shader.render(lambert.asset, lambert.env, test::fixture_camera(8), other, lvt),
        Error);
}

TEST(Shader, OnlyMaskedPixelsAreShaded) {
    Rig rig(test::tiny_config());
    RenderOptions centre_only;
    centre_only.antialias = 1;
    const RenderResult r = rig.render(centre_only);
    int64_t masked = 0;
    for (int64_t p = 0; p < r.image.pixel_count(); ++p) {
        const float* v = r.image.pixels.data() + p * 4;
        if (v[3] == 1.0f)
            ++masked;
        else
            EXPECT_TRUE(v[0] == 0.0f && v[1] == 0.0f && v[2] == 0.0f && v[3] == 0.0f) << p;
    }
    EXPECT_EQ(masked, r.stats.samples_shaded);
    EXPECT_EQ(r.stats.pixels_skipped + r.stats.samples_shaded, r.stats.pixels);
    EXPECT_GT(r.stats.pixels_skipped, 0);
    EXPECT_EQ(r.image.channel_names, (std::vector<std::string>{"R", "G", "B", "A"}));
}

// An edge pixel at antialias n is the mean of the n x n pixel centres of the same camera at n
// times the resolution (the sub-pixel rays are exactly those rays), background included; every
// other pixel is its centre sample.
TEST(Shader, AntialiasingAveragesTheSubPixelRaysOfEdgePixels) {
    Rig rig(test::tiny_config());
    const EnvMap background = test::fixture_env();
    constexpr int kSize = 16, kN = 3;
    for (const EnvMap* bg : {static_cast<const EnvMap*>(nullptr), &background}) {
        SCOPED_TRACE(bg ? "environment background" : "no background");
        RenderOptions aa, centre, fine;
        aa.antialias = kN;
        centre.antialias = fine.antialias = 1;
        aa.background = centre.background = fine.background = bg;
        const RenderResult a = rig.render(aa, kSize);
        const RenderResult c = rig.render(centre, kSize);
        const RenderResult f = rig.render(fine, kSize * kN);
        EXPECT_EQ(a.stats.masked_pixels, c.stats.samples_shaded);
        ASSERT_GT(a.stats.edge_pixels, 0);
        EXPECT_GT(a.stats.samples_shaded, c.stats.samples_shaded);
        int64_t edges = 0, partial = 0;
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) {
                const float* pa = a.image.at(x, y);
                const float* pc = c.image.at(x, y);
                bool same = true;
                for (int k = 0; k < 4; ++k) same = same && pa[k] == pc[k];
                float box[4] = {0, 0, 0, 0};
                for (int j = 0; j < kN; ++j)
                    for (int i = 0; i < kN; ++i)
                        for (int k = 0; k < 4; ++k)
                            box[k] += f.image.at(x * kN + i, y * kN + j)[k] / float(kN * kN);
                bool is_box = true;
                for (int k = 0; k < 4; ++k)
                    is_box =
                        is_box && std::abs(pa[k] - box[k]) <= 1e-4f * (1.0f + std::abs(box[k]));
                if (!same) {
                    ++edges;
                    EXPECT_TRUE(is_box) << "edge pixel " << x << "," << y << ": " << pa[0]
                                        << " vs the fine mean " << box[0];
                }
                if (pa[3] > 0.0f && pa[3] < 1.0f) ++partial;
                for (int k = 0; k < 4; ++k) EXPECT_TRUE(std::isfinite(pa[k]));
            }
        EXPECT_GT(edges, 0);
        EXPECT_GT(partial, 0) << "silhouette pixels have fractional coverage";
        EXPECT_LE(edges, a.stats.edge_pixels);

        // Supersampling every pixel: the whole frame is the fine frame's box average.
        RenderOptions all = aa;
        all.antialias_all_pixels = true;
        const RenderResult s = rig.render(all, kSize);
        EXPECT_GE(s.stats.edge_pixels, s.stats.masked_pixels);  // + unmasked edge pixels
        int64_t covered = 0;
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x)
                for (int k = 3; k >= 0; --k) {  // alpha first: covered pixels only
                    float box = 0.0f;
                    for (int j = 0; j < kN; ++j)
                        for (int i = 0; i < kN; ++i)
                            box += f.image.at(x * kN + i, y * kN + j)[k] / float(kN * kN);
                    if (k == 3 && box == 0.0f) break;  // background only: shown at the centre
                    covered += k == 3;
                    EXPECT_NEAR(s.image.at(x, y)[k], box, 1e-4f * (1.0f + std::abs(box)))
                        << x << "," << y << " channel " << k;
                }
        EXPECT_GT(covered, s.stats.masked_pixels / 2);
    }
    // Unmasked pixels show the background, with alpha 0.
    RenderOptions shown;
    shown.background = &background;
    const RenderResult r = rig.render(shown, kSize);
    const float* corner = r.image.at(0, 0);
    EXPECT_EQ(corner[3], 0.0f);
    EXPECT_GT(corner[0] + corner[1] + corner[2], 0.0f);
    RenderOptions bad;
    bad.antialias = 0;
    EXPECT_THROW((void)rig.render(bad), Error);
}

TEST(Shader, NewCameraReusesPreparedStateWithoutChangingIt) {
    Rig rig(test::tiny_config());
    Camera other = test::fixture_camera(16);
    other.position = Vec3f(-0.3f, 0.0f, 0.4f);
    const RenderResult a1 = rig.render();
    const RenderResult b = rig.shader.render(rig.asset, rig.env, other);
    const RenderResult a2 = rig.render();
    expect_identical(a1.image, a2.image, "same camera after another");
    EXPECT_GT(b.stats.samples_shaded, 0);
}

TEST(Shader, LightingDependentVertexTermsAreHeldByThePreparedVertexTerms) {
    // B and Delta depend on the lighting, not on the camera: a frame computes its own, or reads
    // them from the PreparedVertexTerms passed, with the same image.
    Rig rig(test::tiny_config());
    RenderOptions exact;
    exact.vertex_cache = false;  // B and Delta only: the field stays per sample
    const RenderResult own = rig.shader.render(rig.asset, rig.env, test::fixture_camera(16), exact);
    EXPECT_FALSE(own.stats.vertex_lighting_prepared);
    const PreparedVertexTerms vt = rig.shader.prepare(rig.asset, rig.env, exact);
    EXPECT_EQ(vt.stats()["field_samples"], 0);  // no vertex cache was asked for
    const RenderResult read =
        rig.shader.render(rig.asset, rig.env, test::fixture_camera(16), exact, vt);
    EXPECT_TRUE(read.stats.vertex_lighting_prepared);
    EXPECT_FALSE(read.stats.vertex_cache);
    expect_identical(own.image, read.image, "prepared vertex lighting");
    // Terms of another environment are refused, not silently used.
    const PreparedEnvironment other = rig.shader.prepare(test::fixture_env(2.0f, 90.0f));
    EXPECT_THROW(rig.shader.render(rig.asset, other, test::fixture_camera(16), exact, vt), Error);
}

TEST(Shader, ConcurrentRendersEqualSerialOnes) {
    Rig rig(test::tiny_config());
    const RenderResult ref = rig.render();
    RenderResult r1, r2;
    std::thread t1([&] { r1 = rig.render(); });
    std::thread t2([&] { r2 = rig.render(); });
    t1.join();
    t2.join();
    expect_identical(ref.image, r1.image, "thread 1");
    expect_identical(ref.image, r2.image, "thread 2");
}

TEST(Shader, TileSizeDoesNotChangeTheImageBeyondRounding) {
    Rig rig(test::tiny_config());
    RenderOptions small;
    small.tile_rows = 7;
    const RenderResult a = rig.render(), b = rig.render(small);
    // Different GEMM row counts may pick different Eigen kernels: float rounding only.
    constexpr float kTileRelTol = 1e-5f;
    for (size_t i = 0; i < a.image.pixels.size(); ++i)
        EXPECT_NEAR(a.image.pixels[i], b.image.pixels[i],
                    kTileRelTol * std::abs(a.image.pixels[i]) + 1e-12f);
}

TEST(Shader, ExactVisibilityCastsOneRayPerSurvivingLight) {
    Rig rig(test::tiny_config());
    RenderOptions exact;
    exact.exact_visibility = true;
    const RenderResult e = rig.render(exact), c = rig.render();
    EXPECT_EQ(e.stats.shadow_rays, e.stats.light_evaluations + e.stats.lights_occluded);
    EXPECT_TRUE(all_finite(e.image));
    EXPECT_GT(e.stats.shadow_rays, 0);
    EXPECT_EQ(c.stats.shadow_rays, 0);
    // Lights that pass the horizon test through the scattering width (n . w_k in (-sigma, 0])
    // point into the sphere: their shadow rays hit it.
    EXPECT_GT(e.stats.lights_occluded, 0);
}

TEST(Shader, BlackEnvironmentGivesABlackImage) {
    Rig rig(test::tiny_config());
    const PreparedEnvironment black = rig.shader.prepare(EnvMap::constant(Vec3f::Zero()));
    const RenderResult r = rig.shader.render(rig.asset, black, test::fixture_camera(16));
    for (int64_t p = 0; p < r.image.pixel_count(); ++p)
        for (int c = 0; c < 3; ++c) EXPECT_EQ(r.image.pixels[size_t(p * 4 + c)], 0.0f);
    EXPECT_GT(r.stats.samples_shaded, 0);
}

TEST(Shader, ScaleEquivariance) {
    // render(k x HDRI) = k x render(HDRI) (DESIGN.md 4.2), through the whole runtime.
    Rig rig(test::tiny_config());
    constexpr float k = 1e3f;
    constexpr double kScaleRelTol = 1e-5;  // one float rounding of the normalised inputs, carried
    // A channel where terms of opposite sign (a signed field) nearly cancel keeps the rounding of
    // the terms, not of the result: allow that much relative to the image's largest value.
    constexpr double kScaleAbsTolOfMax = 1e-6;
    const PreparedEnvironment scaled = rig.shader.prepare(test::fixture_env(k));
    const RenderResult a = rig.render();
    const RenderResult b = rig.shader.render(rig.asset, scaled, test::fixture_camera(16));
    double max_a = 0.0;
    for (size_t i = 0; i < a.image.pixels.size(); i += 4)
        for (int c = 0; c < 3; ++c)
            max_a = std::max(max_a, double(std::abs(a.image.pixels[i + c])));
    for (size_t i = 0; i < a.image.pixels.size(); i += 4)
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(b.image.pixels[i + size_t(c)] / k, a.image.pixels[i + size_t(c)],
                        kScaleRelTol * std::abs(a.image.pixels[i + size_t(c)]) +
                            kScaleAbsTolOfMax * max_a + 1e-12);
}

TEST(Shader, SkyDomeOverrideChangesTheLightsButNotTheCandidates) {
    Rig rig(test::tiny_config());
    const SkyDomeSettings model = rig.shader.config().skydome;
    // The model's own settings through the override: the same image, bit for bit.
    const PreparedEnvironment same = rig.shader.prepare(test::fixture_env(), model);
    expect_identical(rig.shader.render(rig.asset, same, test::fixture_camera(16)).image,
                     rig.render().image, "override = the model's settings");
    // Every candidate explicit: more lights than the model keeps, and all of the energy in them.
    SkyDomeSettings all = model;
    all.tau_I = 0, all.tau_w = 0, all.K_max = all.candidates, all.min_energy_in_lights = 1;
    const PreparedEnvironment uniform = rig.shader.prepare(test::fixture_env(), all);
    EXPECT_GT(uniform.lighting().lights.size(), rig.env.lighting().lights.size());
    EXPECT_NEAR(uniform.lighting().lights.stats.kept_fraction, 1.0, 1e-6);
    const RenderResult r = rig.shader.render(rig.asset, uniform, test::fixture_camera(16));
    EXPECT_EQ(r.stats.lights, int(uniform.lighting().lights.size()));
    EXPECT_TRUE(all_finite(r.image));
    SkyDomeSettings few = model;
    few.K_max = 2;
    EXPECT_LE(rig.shader.prepare(test::fixture_env(), few).lighting().lights.size(), 2u);
    // The visibility cache has one bit per candidate: another N is an error naming it.
    SkyDomeSettings other = model;
    other.candidates = model.candidates + 1;
    try {
        (void)rig.shader.prepare(test::fixture_env(), other);
        ADD_FAILURE() << "another candidate count was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("candidates"), std::string::npos) << e.what();
    }
    SkyDomeSettings bad = model;
    bad.tau_w = 2;
    EXPECT_THROW((void)rig.shader.prepare(test::fixture_env(), bad), Error);
}

TEST(Shader, RejectsForeignStateAndBadCameras) {
    Rig rig(test::tiny_config());
    ModelConfig other_cfg = test::tiny_config();
    other_cfg.seed = 8;
    Rig other(other_cfg);
    EXPECT_THROW(rig.shader.render(other.asset, rig.env, test::fixture_camera(8)), Error);
    EXPECT_THROW(rig.shader.render(rig.asset, other.env, test::fixture_camera(8)), Error);
    Camera bad = test::fixture_camera(8);
    bad.fov_y_deg = 200.0f;
    EXPECT_THROW(rig.shader.render(rig.asset, rig.env, bad), Error);
    EXPECT_THROW(rig.shader.render(PreparedAsset(), rig.env, test::fixture_camera(8)), Error);
    RenderOptions o;
    o.tile_rows = 0;
    EXPECT_THROW(rig.render(o), Error);
}

TEST(Shader, StatsJsonNamesEveryPhase) {
    Rig rig(test::tiny_config());
    const nlohmann::json j = rig.render().stats.to_json();
    for (const char* k :
         {"primary", "tiles", "total", "features_cpu", "material_cpu", "field_cpu", "shading_cpu"})
        EXPECT_TRUE(j["ms"].contains(k)) << k;
    EXPECT_GT(j["lights"].get<int>(), 0);
    EXPECT_GT(j["network_flops"].get<int64_t>(), 0);
    EXPECT_TRUE(j["skipped"].is_array());
    EXPECT_EQ(rig.shader.describe()["runtime"]["folded_code_inputs"], 0);  // a transfer field
    ModelConfig code = test::tiny_config();
    code.terms.transfer_field = false;
    EXPECT_EQ(Rig(code).shader.describe()["runtime"]["folded_code_inputs"], 2 * code.code_width);
}

}  // namespace
}  // namespace lsf

namespace lsf {
namespace {

// The vertex cache with the built-in (trained) general model on a procedural head, against
// per-sample rendering, on a turntable's views: frontal, the back of the head, and the view
// that was worst when the field was cached seen along the normal only (37.9 dB on the bench's
// turntable; 44.3 dB with the six cos_o nodes). An untrained signed field is noise whose
// interpolation error says nothing about the cache (the bench's 23.8 dB of version 9), so only
// a trained model can hold this. Here, at 128^2: 48.9 / 49.8 / 43.8 dB; with one node (the field
// seen along the normal) 43.1 / 40.4 / 40.4 dB, which the bound catches.
TEST(Shader, VertexCacheMatchesPerSampleRenderingWithTheGeneralModel) {
    constexpr double kMinPsnrDb = 42.0;
    data::HeadOptions ho;
    ho.texture_size = 256;
    ho.cell_mm = 2.0f;
    ho.target_triangles = 20000;
    data::ProceduralHead head = data::make_procedural_head(ho);
    const Eigen::AlignedBox3f box = head.asset.bounds();
    data::HdriOptions hdri;
    hdri.kind = data::HdriKind::Sky;
    hdri.width = 256;
    const EnvMap env(data::make_procedural_hdri(hdri).image);
    const Shader shader = Shader::general();
    const PreparedAsset asset = shader.prepare(std::move(head.asset));
    const PreparedEnvironment lit = shader.prepare(env);
    RenderOptions per_sample;
    per_sample.vertex_cache = false;
    const PreparedVertexTerms exact = shader.prepare(asset, lit, per_sample);
    const PreparedVertexTerms cached = shader.prepare(asset, lit);
    for (const float yaw : {25.0f, 193.0f, 337.0f}) {
        const Camera cam = orbit_camera(box.center(), 0.65f, yaw, 5.0f, 30.0f, 128, 128);
        const RenderResult a = shader.render(asset, lit, cam, per_sample, exact);
        const RenderResult b = shader.render(asset, lit, cam, {}, cached);
        ASSERT_TRUE(b.stats.vertex_cache);
        ASSERT_FALSE(b.stats.field_network);
        const double psnr = compare_images(b.image, a.image, coverage_mask(a.image)).psnr;
        RecordProperty("vertex_cache_psnr_db_yaw_" + std::to_string(int(yaw)),
                       std::to_string(psnr));
        EXPECT_GT(psnr, kMinPsnrDb) << "yaw " << yaw;
    }
}

}  // namespace
}  // namespace lsf
