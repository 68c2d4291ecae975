// The diffusion term's blur (model/diffusion.h): rows are normalised, a uniform irradiance has no
// Delta, a lit / shadowed edge on a plane gives the Gaussian-blurred step of the analytic case,
// the widest channel carries light furthest, and the per-vertex irradiance is the cache's.
#include "model/diffusion.h"

#include "core/error.h"
#include "core/fibonacci.h"
#include "core/procedural_mesh.h"
#include "core/raycast.h"
#include "core/skydome.h"
#include "model/visibility.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lsf {
namespace {

Mesh finalize(Mesh m) {
    AssetReport report;
    finalize_mesh(m, report, "test");
    return m;
}

// 40 mm x 40 mm plane at 0.5 mm spacing: fine against the widths below (<= 2 mm, so the 6 mm
// support of a vertex within 8 mm of the centre never reaches the border).
Mesh fine_plane() { return finalize(make_plane(0.04f, 0.04f, 80)); }

// 1 for x < 0, 0 for x > 0, and 1/2 on the vertices at x = 0, so that the sampled step's edge
// sits at x = 0 on any grid with a vertex column there.
std::vector<Vec3f> step_irradiance(const Mesh& m) {
    std::vector<Vec3f> D(m.positions.size());
    for (size_t v = 0; v < D.size(); ++v) {
        const float x = m.positions[v].x();
        D[v] = Vec3f::Constant(std::abs(x) < 1e-6f ? 0.5f : x < 0.0f ? 1.0f : 0.0f);
    }
    return D;
}

TEST(Diffusion, WidthsFollowTheMeanFreePathCappedAndOnlyForSubsurface) {
    Material skin;
    skin.type = "skin";
    skin.mfp_mm = Vec3f(3.67f, 1.37f, 0.68f);
    const Vec3f s = diffusion_widths_m(skin);
    EXPECT_FLOAT_EQ(s[0], 3.67e-3f);
    EXPECT_FLOAT_EQ(s[2], 0.68e-3f);
    EXPECT_FLOAT_EQ(diffusion_widths_m(skin, 1.5f)[0], 1.5f * 3.67e-3f);
    Material jade = skin;
    jade.type = "jade";
    jade.mfp_mm = Vec3f(20.0f, 12.0f, 9.0f);
    EXPECT_FLOAT_EQ(diffusion_widths_m(jade).maxCoeff(), kDiffusionMaxWidthMm * 1e-3f);
    // A config's own cap (DiffusionConfig::max_width_mm; the general model's is 24 mm).
    const Vec3f wide = diffusion_widths_m(jade, 2.0f, nullptr, 24.0f);
    EXPECT_FLOAT_EQ(wide[0], 2.0f * 20.0f * 1e-3f);
    EXPECT_FLOAT_EQ(wide[2], 2.0f * 9.0f * 1e-3f);
    EXPECT_FLOAT_EQ(diffusion_widths_m(jade, 2.0f, nullptr, 10.0f)[1], 2.0f * 10.0f * 1e-3f);
    EXPECT_EQ(diffusion_widths_m(skin, 2.0f, nullptr, 24.0f), diffusion_widths_m(skin, 2.0f));
    Material lambert = skin;
    lambert.type = "lambert";
    EXPECT_EQ(diffusion_widths_m(lambert), Vec3f::Zero());
}

TEST(Diffusion, WidthsCanFollowTheAlbedoAsBurleysProfile) {
    // s(A) = 1.85 - A + 7 |A - 0.8|^3; the factor s(0.8) / s(A).
    EXPECT_FLOAT_EQ(burley_width_factor(0.8f), 1.0f);
    EXPECT_NEAR(burley_width_factor(0.57f), 1.05f / (1.85f - 0.57f + 7 * 0.23f * 0.23f * 0.23f),
                1e-6f);
    EXPECT_NEAR(burley_width_factor(0.2f), 0.332f, 0.001f);
    for (float A = 0.05f; A <= 0.8f; A += 0.05f)  // darker skin: light stays closer
        EXPECT_LT(burley_width_factor(A - 0.05f), burley_width_factor(A)) << A;
    EXPECT_EQ(burley_width_factor(-1.0f), burley_width_factor(0.0f));  // clamped

    Asset a;
    a.material.type = "skin";
    a.material.mfp_mm = Vec3f(3.67f, 1.37f, 0.68f);
    a.material.albedo = Vec3f(1.0f, 0.5f, 1.0f);
    Image map = Image::rgb(2, 1);
    map.set_rgb(0, 0, Vec3f(0.6f, 0.4f, 0.2f));
    map.set_rgb(1, 0, Vec3f(1.0f, 0.8f, 0.4f));
    a.albedo_map = map;
    const Vec3f A = asset_mean_albedo(a);  // material x the map's mean
    EXPECT_NEAR(A[0], 0.8f, 1e-6f);
    EXPECT_NEAR(A[1], 0.3f, 1e-6f);
    EXPECT_NEAR(A[2], 0.3f, 1e-6f);
    EXPECT_EQ(asset_diffusion_widths_m(a, 2.0f, false), diffusion_widths_m(a.material, 2.0f));
    const Vec3f w = asset_diffusion_widths_m(a, 2.0f, true);
    for (int c = 0; c < 3; ++c)
        EXPECT_FLOAT_EQ(w[c], diffusion_widths_m(a.material, 2.0f)[c] * burley_width_factor(A[c]));
    a.albedo_map.reset();
    EXPECT_EQ(asset_mean_albedo(a), a.material.albedo);
}

TEST(Diffusion, RowsAreNormalisedAndAUniformIrradianceHasNoDelta) {
    const Mesh m = fine_plane();
    const DiffusionKernel k = build_diffusion_kernel(m, Vec3f(2e-3f, 1e-3f, 0.5e-3f));
    ASSERT_EQ(k.vertex_count(), int(m.positions.size()));
    for (int v = 0; v < k.vertex_count(); v += 97) {
        Vec3f sum = Vec3f::Zero();
        bool self = false;
        for (int64_t i = k.offsets[size_t(v)]; i < k.offsets[size_t(v) + 1]; ++i) {
            sum += k.weights[size_t(i)];
            self = self || k.neighbours[size_t(i)] == v;
        }
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c], 1.0f, 1e-5f) << "vertex " << v;
        EXPECT_TRUE(self) << "vertex " << v;
    }
    const std::vector<Vec3f> D(m.positions.size(), Vec3f(2.0f, 1.0f, 0.5f));
    for (const Vec3f& d : diffusion_delta(k, D)) EXPECT_LT(d.cwiseAbs().maxCoeff(), 1e-5f);
}

TEST(Diffusion, ALitEdgeBleedsLikeTheBlurredStep) {
    // D = 1 for x < 0, 0 beyond (step_irradiance): the blur of width s is 0.5 erfc(x / (sqrt 2 s)),
    // so Delta(x) = 0.5 erfc(x / (sqrt 2 s)) - step(x): light leaves the lit side and enters the
    // shadow.
    const Mesh m = fine_plane();
    const Vec3f s(2e-3f, 1e-3f, 0.5e-3f);
    const DiffusionKernel k = build_diffusion_kernel(m, s);
    const std::vector<Vec3f> D = step_irradiance(m);
    const std::vector<Vec3f> delta = diffusion_delta(k, D);
    int checked = 0;
    for (size_t v = 0; v < D.size(); ++v) {
        const Vec3f p = m.positions[v];
        if (std::abs(p.z()) > 0.008f || std::abs(p.x()) > 0.008f) continue;  // far from the border
        for (int c = 0; c < 3; ++c) {
            const float blurred = 0.5f * std::erfc(p.x() / (std::sqrt(2.0f) * s[c]));
            // The kernel is cut at 3 s (0.3% of its mass) and sampled at 0.5 mm.
            EXPECT_NEAR(delta[v][c], blurred - D[v][c], 0.02f) << "x " << p.x() << " ch " << c;
        }
        ++checked;
    }
    EXPECT_GT(checked, 1000);
    // 1 mm into the shadow red (widest) gets far more light than blue.
    for (size_t v = 0; v < D.size(); ++v)
        if (std::abs(m.positions[v].x() - 1e-3f) < 1e-4f && std::abs(m.positions[v].z()) < 0.008f) {
            EXPECT_GT(delta[v][0], 0.25f);
            EXPECT_LT(delta[v][2], 0.05f);
            EXPECT_GT(delta[v][0], delta[v][1]);
        }
}

TEST(Diffusion, TheBlurDoesNotDependOnTheTessellation) {
    // The same edge on a plane twice as coarse: vertex areas keep the kernel a surface integral.
    const Mesh fine = fine_plane(), coarse = finalize(make_plane(0.04f, 0.04f, 40));
    const Vec3f s(2e-3f, 2e-3f, 2e-3f);
    auto delta_at = [&](const Mesh& m, float x) {
        const DiffusionKernel k = build_diffusion_kernel(m, s);
        const std::vector<Vec3f> D = step_irradiance(m);
        const std::vector<Vec3f> d = diffusion_delta(k, D);
        for (size_t v = 0; v < D.size(); ++v)
            if (std::abs(m.positions[v].x() - x) < 1e-5f && std::abs(m.positions[v].z()) < 1e-5f)
                return d[v][0];
        ADD_FAILURE() << "no vertex at x = " << x;
        return 0.0f;
    };
    EXPECT_NEAR(delta_at(fine, 2e-3f), delta_at(coarse, 2e-3f), 0.02f);
    EXPECT_NEAR(delta_at(fine, -3e-3f), delta_at(coarse, -3e-3f), 0.02f);
}

TEST(Diffusion, ADenseMeshBlursOverClustersWithinTheBudget) {
    // 0.2 mm spacing: every vertex would have ~2800 neighbours (115M rows), so the blur runs on
    // voxel clusters; the step still blurs like the analytic case, up to the clusters' size.
    const Mesh m = finalize(make_plane(0.04f, 0.04f, 200));
    const Vec3f s(2e-3f, 1e-3f, 0.5e-3f);
    const DiffusionKernel k = build_diffusion_kernel(m, s);
    ASSERT_TRUE(k.clustered());
    EXPECT_EQ(k.vertex_count(), int(m.positions.size()));
    EXPECT_LE(int64_t(k.neighbours.size()), kDiffusionMaxEntries * 5 / 4);
    EXPECT_LT(k.offsets.size() - 1, m.positions.size() / 4) << "clusters of several vertices";
    const std::vector<Vec3f> uniform(m.positions.size(), Vec3f(2.0f, 1.0f, 0.5f));
    for (const Vec3f& d : diffusion_delta(k, uniform)) EXPECT_LT(d.cwiseAbs().maxCoeff(), 1e-5f);
    const std::vector<Vec3f> D = step_irradiance(m);
    const std::vector<Vec3f> delta = diffusion_delta(k, D);
    int checked = 0;
    for (size_t v = 0; v < D.size(); ++v) {
        const Vec3f p = m.positions[v];
        if (std::abs(p.z()) > 0.008f || std::abs(p.x()) > 0.008f) continue;
        // Red and green only: blue's 0.5 mm is the clusters' size.
        for (int c = 0; c < 2; ++c) {
            const float blurred = 0.5f * std::erfc(p.x() / (std::sqrt(2.0f) * s[c]));
            // Piecewise constant per ~0.46 mm cluster: green's blurred edge has a slope of
            // 1 / (sqrt(2 pi) 1 mm) = 0.4 / mm, so up to ~0.09 off next to the edge.
            EXPECT_NEAR(delta[v][c], blurred - D[v][c], 0.1f) << "x " << p.x() << " ch " << c;
        }
        ++checked;
    }
    EXPECT_GT(checked, 5000);
}

TEST(Diffusion, CacheIrradianceIsTheVisibleCosineWeightedLight) {
    const Mesh m = finalize(make_plane(0.1f, 0.1f, 4));
    const RayScene scene(m);
    const VisibilityCache cache = build_visibility_cache(scene, m, 200);
    const std::vector<Vec3f> cand = fibonacci_sphere(200);
    // Two lights: one 60 degrees off the normal (+y), one below the horizon.
    int above = 0, below = 0;
    const Vec3f want_above(std::sin(1.047f), std::cos(1.047f), 0.0f);
    for (int c = 1; c < 200; ++c) {
        if (cand[size_t(c)].dot(want_above) > cand[size_t(above)].dot(want_above)) above = c;
        if (cand[size_t(c)].y() < cand[size_t(below)].y()) below = c;
    }
    LightSet ls;
    ls.directions = {cand[size_t(above)], cand[size_t(below)]};
    ls.L_Omega = {Vec3f(1.0f, 2.0f, 3.0f), Vec3f(5.0f, 5.0f, 5.0f)};
    ls.solid_angle = {0.01f, 0.01f};
    ls.candidate_index = {above, below};
    const std::vector<Vec3f> D = cache_irradiance(cache, ls);
    ASSERT_EQ(D.size(), m.positions.size());
    for (size_t v = 0; v < D.size(); ++v) {
        const float cosn = m.normals[v].dot(cand[size_t(above)]);
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(D[v][c], cosn * ls.L_Omega[0][c], 1e-5f) << "vertex " << v;
    }
    LightSet bad = ls;
    bad.candidate_index[0] = 200;
    EXPECT_THROW((void)cache_irradiance(cache, bad), Error);
    bad.candidate_index.pop_back();
    EXPECT_THROW((void)cache_irradiance(cache, bad), Error);
}

TEST(Diffusion, VerticesOutsideEveryTriangleWeighNothing) {
    // Zero area, so zero weight as a source. A lone one far away keeps its own irradiance (its row
    // holds itself); one lying on the plane receives the plane's blur; neither pulls the plane.
    Mesh m = finalize(make_plane(0.04f, 0.04f, 40));
    m.positions.push_back(Vec3f(0.5f, 0.5f, 0.5f));  // alone
    m.positions.push_back(Vec3f(0.0f, 0.0f, 0.0f));  // on the plane's centre vertex
    const DiffusionKernel k = build_diffusion_kernel(m, Vec3f(2e-3f, 1e-3f, 0.5e-3f));
    std::vector<Vec3f> D(m.positions.size(), Vec3f(1, 1, 1));
    const size_t lone = D.size() - 2, on_plane = D.size() - 1;
    D[lone] = D[on_plane] = Vec3f(50, 50, 50);
    const std::vector<Vec3f> delta = diffusion_delta(k, D);
    EXPECT_EQ(delta[lone], Vec3f::Zero());
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(delta[on_plane][c], 1.0f - 50.0f, 1e-4f);
    for (size_t v = 0; v < lone; ++v) EXPECT_LT(delta[v].cwiseAbs().maxCoeff(), 1e-5f);
}

TEST(Diffusion, RejectsBadInput) {
    const Mesh m = finalize(make_plane(0.1f, 0.1f, 4));
    EXPECT_THROW((void)build_diffusion_kernel(m, Vec3f(-1e-3f, 0, 0)), Error);
    EXPECT_THROW((void)build_diffusion_kernel(m, Vec3f(std::nanf(""), 0, 0)), Error);
    EXPECT_THROW((void)build_diffusion_kernel(Mesh{}, Vec3f(1e-3f, 0, 0)), Error);
    // No width: no kernel, and Delta is 0 whatever the irradiance.
    const DiffusionKernel none = build_diffusion_kernel(m, Vec3f::Zero());
    EXPECT_TRUE(none.empty());
    const std::vector<Vec3f> D(m.positions.size(), Vec3f(1, 2, 3));
    for (const Vec3f& d : diffusion_delta(none, D)) EXPECT_EQ(d, Vec3f::Zero());
    const DiffusionKernel k = build_diffusion_kernel(m, Vec3f(1e-3f, 1e-3f, 1e-3f));
    EXPECT_THROW((void)diffusion_delta(k, std::vector<Vec3f>(3)), Error);
}

}  // namespace
}  // namespace lsf
