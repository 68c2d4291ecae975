// Per-asset features (model/features.h) and primary visibility (core/gbuffer.h).
#include "model/features.h"

#include "core/camera.h"
#include "core/error.h"
#include "core/fibonacci.h"
#include "core/gbuffer.h"
#include "core/procedural_mesh.h"
#include "core/raycast.h"
#include "core/sh.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <random>
#include <set>

namespace lsf {
namespace {

Asset asset_from(Mesh m) {
    Asset a;
    a.source = "test";
    finalize_mesh(a.mesh = std::move(m), a.report, "test");
    return a;
}

struct Prepared {
    Asset asset;
    std::unique_ptr<RayScene> scene;
    VisibilityCache cache;
    AssetFeatures features;
};

std::unique_ptr<Prepared> prepare(Mesh m, int candidates = 800, const FeatureSettings& s = {}) {
    auto p = std::make_unique<Prepared>();
    p->asset = asset_from(std::move(m));
    p->scene = std::make_unique<RayScene>(p->asset.mesh);
    p->cache = build_visibility_cache(*p->scene, p->asset.mesh, candidates);
    p->features = prepare_asset_features(p->asset, *p->scene, p->cache, s);
    return p;
}

// Icosphere vertices lie on the sphere with exact radial normals, for which the normal
// variation along every edge is exactly 1/r: only float rounding of p and n remains.
constexpr float kCurvatureRelTol = 1e-3f;

TEST(Features, CurvatureOfASphereIsOneOverRadius) {
    for (float r : {0.02f, 0.1f, 0.5f}) {
        auto p = prepare(make_icosphere(r, 3), 64);
        for (size_t v = 0; v < p->asset.mesh.vertex_count(); ++v)
            ASSERT_NEAR(p->features.curvature[v], 1.0f / r, kCurvatureRelTol / r) << "vertex " << v;
    }
    // The UV sphere too (its seam / pole duplicates have their own one-rings).
    auto uv = prepare(make_uv_sphere(0.1f, 48, 24), 64);
    for (size_t v = 0; v < uv->asset.mesh.vertex_count(); ++v)
        ASSERT_NEAR(uv->features.curvature[v], 10.0f, 10.0f * kCurvatureRelTol) << "vertex " << v;
}

TEST(Features, CurvatureSignIsNegativeInsideOut) {
    // Normals pointing into the sphere: the surface is concave seen from the normal's side.
    // (finalize_mesh would turn this closed mesh right side out, so the asset is built
    // without it: the features' sign convention is what is under test.)
    Mesh m = make_icosphere(0.1f, 2);
    for (Vec3f& n : m.normals) n = -n;
    for (Vec3i& t : m.triangles) std::swap(t[1], t[2]);
    Prepared p;
    p.asset.source = "inside-out sphere";
    p.asset.mesh = std::move(m);
    p.scene = std::make_unique<RayScene>(p.asset.mesh);
    p.cache = build_visibility_cache(*p.scene, p.asset.mesh, 64);
    p.features = prepare_asset_features(p.asset, *p.scene, p.cache, {});
    for (float H : p.features.curvature) ASSERT_NEAR(H, -10.0f, 10.0f * kCurvatureRelTol);
}

TEST(Features, CurvatureOfAPlaneIsZero) {
    auto p = prepare(make_plane(0.2f, 0.2f, 4), 64);
    for (float H : p->features.curvature) EXPECT_EQ(H, 0.0f);
}

// Two parallel gridded planes h apart facing away from each other (a slab without sides): the
// ray from each interior vertex along -n crosses exactly h to the other plane.
Mesh two_planes(float h, int subdiv) {
    Mesh top = make_plane(0.2f, 0.2f, subdiv);
    Mesh m = top;
    for (Vec3f& p : m.positions) p.y() += 0.5f * h;
    const int n = int(top.positions.size());
    for (size_t i = 0; i < top.positions.size(); ++i) {
        m.positions.push_back(top.positions[i] - Vec3f(0, 0.5f * h, 0));
        m.normals.push_back(Vec3f(0, -1, 0));
        m.uvs.push_back(top.uvs[i]);
        m.tangents.push_back(Vec4f(1, 0, 0, -1));
    }
    for (const Vec3i& t : top.triangles)
        m.triangles.push_back(Vec3i(t[0], t[2], t[1]) + Vec3i::Constant(n));
    return m;
}

// The ray starts offset_ray_origin() inside (a few hundred float ULPs of p ~ 1e-5 m).
constexpr float kThicknessTolM = 2e-5f;

TEST(Features, ThicknessOfASlabIsItsThickness) {
    for (float h : {0.003f, 0.02f}) {
        auto p = prepare(two_planes(h, 4), 64);
        const Mesh& m = p->asset.mesh;
        int checked = 0;
        for (size_t v = 0; v < m.vertex_count(); ++v) {
            const Vec3f& x = m.positions[v];
            if (std::abs(x.x()) > 0.09f || std::abs(x.z()) > 0.09f) continue;  // interior only
            EXPECT_NEAR(p->features.thickness[v], h, kThicknessTolM) << "vertex " << v;
            ++checked;
        }
        EXPECT_GT(checked, 8);
    }
    // Thicker than the clamp: the clamp (here 5 mm).
    FeatureSettings s;
    s.thickness_max_mm = 5.0f;
    auto p = prepare(two_planes(0.02f, 2), 64, s);
    for (float t : p->features.thickness) EXPECT_FLOAT_EQ(t, 0.005f);
}

TEST(Features, LayoutCountsAndNames) {
    const FeatureSettings def;
    const FeatureLayout L = FeatureLayout::make(def);
    // The documented default: 30 network columns (n_s 3, n_g 3, albedo 3, uv 2, curvature,
    // thickness, ao, vis_sh 9, log_mfp 3, roughness, ior, subsurface, cos_o), 7 auxiliary.
    EXPECT_EQ(L.network_count, 30);
    EXPECT_EQ(L.count, 37);
    EXPECT_EQ(feature_count(def), 37);
    const std::vector<std::string> names = feature_names(def);
    ASSERT_EQ(int(names.size()), L.count);
    EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
    for (const std::string& n : names) EXPECT_FALSE(n.empty());
    EXPECT_EQ(names[size_t(L.n_shading)], "n_shading.x");
    EXPECT_EQ(names[size_t(L.vis_sh + 8)], "vis_sh.8");
    EXPECT_EQ(names[size_t(L.cos_o)], "cos_o");
    EXPECT_EQ(names[size_t(L.wo + 2)], "wo.z");
    EXPECT_GE(L.wo, L.network_count);
    EXPECT_GE(L.position, L.network_count);

    FeatureSettings off;
    off.curvature = off.thickness = off.visibility = false;
    EXPECT_EQ(feature_count(off), 37 - 12);
    EXPECT_EQ(FeatureLayout::make(off).curvature, -1);
    EXPECT_EQ(FeatureLayout::make(off).vis_sh, -1);
    FeatureSettings order1;
    order1.vis_sh_order = 1;
    EXPECT_EQ(feature_count(order1), 37 - 5);
    FeatureSettings bad;
    bad.vis_sh_order = 3;
    EXPECT_THROW(bad.validate(), Error);
}

TEST(Features, SettingsJsonRoundTripAndRejectsUnknownFields) {
    FeatureSettings s;
    s.thickness_max_mm = 12.0f;
    s.visibility = false;
    s.vis_sh_order = 1;
    EXPECT_EQ(FeatureSettings::from_json(s.to_json()), s);
    nlohmann::json j = s.to_json();
    j["thicknes_max_mm"] = 3;
    try {
        FeatureSettings::from_json(j, "cfg.json:features");
        FAIL() << "unknown field accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("thicknes_max_mm"), std::string::npos) << e.what();
    }
    EXPECT_THROW(FeatureSettings::from_json({{"curvature", 1}}), Error);
}

// Fibonacci quadrature of the hemisphere indicator (a discontinuous function) with N = 800
// points: the candidates near the horizon decide the error, O(1 / sqrt(N)) of the values.
// Measured over these vertices: 1.3% on c_0, 1.8% on band 1, 0.025 absolute on band 2.
constexpr float kVisShTol = 0.035f;

TEST(Features, VisibilityShOfAnUnoccludedConvexVertexIsTheHemisphere) {
    auto p = prepare(make_icosphere(0.1f, 2), 800);
    const Mesh& m = p->asset.mesh;
    for (size_t v = 0; v < m.vertex_count(); v += 7) {
        const Vec3f& n = m.normals[v];
        const auto& c = p->features.vis_sh[v];
        EXPECT_NEAR(c[0], std::sqrt(kPi), kVisShTol * std::sqrt(kPi));  // 2 pi Y00
        const float a1 = float(kPi * kShY1);                            // pi Y1 n_m
        EXPECT_NEAR(c[1], a1 * n.y(), kVisShTol * a1);
        EXPECT_NEAR(c[2], a1 * n.z(), kVisShTol * a1);
        EXPECT_NEAR(c[3], a1 * n.x(), kVisShTol * a1);
        for (int k = 4; k < 9; ++k) EXPECT_NEAR(c[size_t(k)], 0.0f, kVisShTol) << "band 2, k " << k;
        EXPECT_GT(p->features.ao[v], 0.99f);
    }
}

// A 10 cm plane (grid 5 x 5) with a 1 m cover 1 cm above it: the lower plane's upper side is
// mostly covered.
Mesh covered_plane() {
    Mesh low = make_plane(0.1f, 0.1f, 4);
    Mesh high = make_plane(1.0f, 1.0f, 1);
    Mesh m = low;
    const int n = int(m.positions.size());
    for (size_t i = 0; i < high.positions.size(); ++i) {
        m.positions.push_back(high.positions[i] + Vec3f(0, 0.01f, 0));
        m.normals.push_back(high.normals[i]);
        m.uvs.push_back(high.uvs[i]);
        m.tangents.push_back(high.tangents[i]);
    }
    for (const Vec3i& t : high.triangles) m.triangles.push_back(t + Vec3i::Constant(n));
    return m;
}

TEST(Features, OccludedVertexHasLessVisibility) {
    // A plane with a second plane 1 cm above it: the lower plane's upper side is mostly covered.
    Mesh m = covered_plane();
    auto p = prepare(std::move(m), 800);
    // The centre vertex of the low plane (grid 5 x 5, index 12).
    EXPECT_LT(p->features.ao[12], 0.05f);
    EXPECT_LT(p->features.vis_sh[12][0], 0.1f * std::sqrt(kPi));
}

TEST(Features, SampleFeaturesOnASphere) {
    auto p = prepare(make_icosphere(0.1f, 3), 64);
    const FeatureLayout& L = p->features.layout;
    std::vector<float> row(static_cast<size_t>(L.count));
    const Mesh& m = p->asset.mesh;
    const int tri = 17;
    const Vec3f bary(0.2f, 0.3f, 0.5f);
    const Vec3i& t = m.triangles[tri];
    const Vec3f x =
        bary[0] * m.positions[t[0]] + bary[1] * m.positions[t[1]] + bary[2] * m.positions[t[2]];
    const Vec3f wo = (x.normalized() + Vec3f(0.2f, 0.1f, 0.0f)).normalized();
    sample_features(p->features, p->asset, tri, bary, wo, row.data());
    const ShadeGeometry<float> g = shade_geometry_from_row(L, row.data());
    EXPECT_NEAR(g.n.dot(x.normalized()), 1.0f, 1e-4f);  // smooth radial normal
    EXPECT_NEAR(g.n.norm(), 1.0f, 1e-6f);
    EXPECT_EQ(g.wo, wo);
    EXPECT_NEAR(row[size_t(L.cos_o)], g.n.dot(wo), 1e-6f);
    EXPECT_EQ(g.albedo, p->asset.material.albedo);
    EXPECT_EQ(g.roughness, p->asset.material.roughness);
    EXPECT_EQ(g.ior, p->asset.material.ior);
    EXPECT_EQ(row[size_t(L.subsurface)], 1.0f);  // default material is skin
    EXPECT_NEAR(row[size_t(L.log_mfp)], std::log(3.67f), 1e-6f);
    // Geometric normal: the facet's, pointing out.
    const Vec3f ng(row[size_t(L.n_geometric)], row[size_t(L.n_geometric + 1)],
                   row[size_t(L.n_geometric + 2)]);
    EXPECT_GT(ng.dot(x), 0.0f);
    // Curvature 1/r = 10 encoded as asinh(10 * 0.01).
    EXPECT_NEAR(row[size_t(L.curvature)], std::asinh(0.1f), 1e-4f);
    // Thickness: the chord through the centre, 2r = 200 mm > 50 mm max -> 1.
    EXPECT_NEAR(row[size_t(L.thickness)], 1.0f, 1e-6f);
    for (int c = 0; c < 3; ++c) {
        EXPECT_LE(std::abs(row[size_t(L.position + c)]), 1.0f + 1e-6f);
        EXPECT_NEAR(row[size_t(L.position + c)], x[c] / 0.1f, 1e-3f);
    }
    EXPECT_NEAR(row[size_t(L.inv_half_extent)], 10.0f, 1e-3f);
}

TEST(Features, MirrorVisibilityIsOneOnAnOpenSurfaceUpToItsHorizon) {
    // A convex sphere: nothing blocks any mirror direction above the vertices' horizons, and the
    // below-horizon bits (0 by convention) must not read as shadow near grazing.
    auto p = prepare(make_icosphere(0.1f, 3), 800);
    const MirrorLookup& lut = mirror_lookup(800);
    const Mesh& m = p->asset.mesh;
    for (int tri : {3, 17, 101}) {
        const Vec3f bary(0.2f, 0.3f, 0.5f);
        const Vec3i& t = m.triangles[size_t(tri)];
        const Vec3f n =
            (bary[0] * m.normals[t[0]] + bary[1] * m.normals[t[1]] + bary[2] * m.normals[t[2]])
                .normalized();
        Vec3f u, v;
        orthonormal_basis(n, u, v);
        for (float elev_deg : {90.0f, 45.0f, 15.0f, 6.0f}) {
            const float e = elev_deg * float(kPi) / 180.0f;
            const Vec3f r = (std::sin(e) * n + std::cos(e) * u).normalized();
            EXPECT_NEAR(mirror_visibility(p->cache, lut, t, bary, r), 1.0f, 1e-6f)
                << "triangle " << tri << " elevation " << elev_deg;
        }
        EXPECT_EQ(mirror_visibility(p->cache, lut, t, bary, -n), 0.0f);  // below every horizon
    }
}

TEST(Features, MirrorLookupFindsTheNearestCandidates) {
    const MirrorLookup& lut = mirror_lookup(800);
    const std::vector<Vec3f> dirs = fibonacci_sphere(800);
    std::mt19937 rng(5);
    std::normal_distribution<float> g;
    for (int k = 0; k < 200; ++k) {
        const Vec3f d = Vec3f(g(rng), g(rng), g(rng)).normalized();
        int idx[MirrorLookup::kNearest];
        float w[MirrorLookup::kNearest];
        lut.nearest(d, idx, w);
        float best = -2.0f;
        for (const Vec3f& c : dirs) best = std::max(best, c.dot(d));
        // The grid cell's nearest hold the query's nearest candidate.
        float got = -2.0f;
        for (int q = 0; q < MirrorLookup::kNearest; ++q)
            got = std::max(got, dirs[size_t(idx[q])].dot(d));
        EXPECT_EQ(got, best) << k;
        for (int q = 0; q < MirrorLookup::kNearest; ++q) {
            EXPECT_GT(w[q], 0.0f);
            EXPECT_LE(w[q], 1.0f);
        }
    }
}

TEST(Features, MirrorVisibilityFallsUnderACover) {
    // The low plane under a cover 1 cm above: its mirror direction looks into the cover.
    Mesh m = covered_plane();
    auto p = prepare(std::move(m), 800);
    // A triangle at the centre of the low plane, its mirror direction 60 degrees up.
    int tri = -1;
    for (size_t t = 0; t < p->asset.mesh.triangles.size() && tri < 0; ++t)
        for (int k = 0; k < 3; ++k)
            if (p->asset.mesh.triangles[t][k] == 12) tri = int(t);
    ASSERT_GE(tri, 0);
    const Vec3i t = p->asset.mesh.triangles[size_t(tri)];
    const Vec3f bary(0.34f, 0.33f, 0.33f);
    const Vec3f r = mirror_direction(Vec3f(0, 1, 0), Vec3f(-0.5f, 0.866f, 0.0f));
    EXPECT_NEAR(r.dot(Vec3f(0.5f, 0.866f, 0.0f)), 1.0f, 1e-4f);
    EXPECT_LT(mirror_visibility(p->cache, mirror_lookup(800), t, bary, r), 0.1f);
}

TEST(Features, NormalMapBendsTheShadingNormal) {
    // A plane (n = +Y, tangent +X, bitangent b = n x t = -Z... per the mesh's w) with a constant
    // normal map texel: flat (0.5, 0.5, 1) keeps n, (1, 0.5, 0.5) = tangent direction.
    Asset a = asset_from(make_plane(0.1f, 0.1f, 1));
    RayScene scene(a.mesh);
    VisibilityCache cache = build_visibility_cache(scene, a.mesh, 64);
    AssetFeatures f = prepare_asset_features(a, scene, cache);
    const FeatureLayout& L = f.layout;
    std::vector<float> row(static_cast<size_t>(L.count));
    const Vec3f wo = Vec3f(0.0f, 1.0f, 0.2f).normalized();
    auto normal_with = [&](const Vec3f& texel) {
        Image img(2, 2, 3);
        for (int y = 0; y < 2; ++y)
            for (int x = 0; x < 2; ++x) img.set_rgb(x, y, texel);
        a.normal_map = img;
        f = prepare_asset_features(a, scene, cache);  // the features hold the maps' texels
        sample_features(f, a, 0, Vec3f(0.3f, 0.3f, 0.4f), wo, row.data());
        return shade_geometry_from_row(L, row.data()).n;
    };
    EXPECT_LT((normal_with(Vec3f(0.5f, 0.5f, 1.0f)) - Vec3f(0, 1, 0)).norm(), 1e-5f);
    const Vec3f tilted = normal_with(Vec3f(0.75f, 0.5f, 0.5f + 0.5f * std::sqrt(0.75f)));
    // m = (0.5, 0, sqrt(0.75)): 30 degrees toward the tangent +X.
    // A constant texture is exact under bilinear filtering: only float rounding remains.
    EXPECT_NEAR(tilted.x(), 0.5f, 1e-5f);
    EXPECT_NEAR(tilted.y(), std::sqrt(0.75f), 1e-5f);
    EXPECT_NEAR(tilted.z(), 0.0f, 1e-5f);
}

TEST(Features, MipsHalveDownToOneTexelAndKeepTheMean) {
    for (const auto& [w, h] : {std::pair{16, 8}, std::pair{7, 5}, std::pair{1, 6}}) {
        Image img = Image::rgb(w, h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                img.set_rgb(x, y, Vec3f(float((x * 7 + y * 3) % 5), float(x), float(y)));
        const std::vector<Image> mips = build_mips(img);
        ASSERT_FALSE(mips.empty());
        EXPECT_EQ(mips.back().width, 1);
        EXPECT_EQ(mips.back().height, 1);
        for (size_t i = 0; i < mips.size(); ++i) {
            const Image& prev = i == 0 ? img : mips[i - 1];
            EXPECT_EQ(mips[i].width, std::max(1, prev.width / 2));
            EXPECT_EQ(mips[i].height, std::max(1, prev.height / 2));
        }
        if (w == 16) {  // power-of-two sides: every level keeps the mean exactly
            Vec3f mean = Vec3f::Zero();
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) mean += img.rgb_at(x, y) / float(w * h);
            EXPECT_LT((mips.back().rgb_at(0, 0) - mean).norm(), 1e-5f);
        }
    }
}

// The maps sample_features reads, grouped by size and interleaved per texel: each map's own
// texel values (the roughness map's green), at level 0 and at the mip levels, and the bilinear
// blend between texel centres.
TEST(Features, TextureGroupsInterleaveTheMapsOfOneSize) {
    auto image = [](int w, int h, float seed) {
        Image img = Image::rgb(w, h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                img.set_rgb(x, y, Vec3f(seed + float(x), seed * 2.0f + float(y), float(x * y)));
        return img;
    };
    const Image albedo = image(8, 4, 0.1f), normal = image(8, 4, 0.7f), rough = image(4, 2, 0.3f);
    const std::vector<TextureGroup> groups = group_textures(&albedo, &normal, &rough, true);
    ASSERT_EQ(groups.size(), 2u);
    const TextureGroup &g = groups[0], &r = groups[1];
    EXPECT_EQ(g.albedo, 0);
    EXPECT_EQ(g.normal, 3);
    EXPECT_EQ(g.roughness, -1);
    EXPECT_EQ(g.stride, 8);
    EXPECT_EQ(r.roughness, 0);
    EXPECT_EQ(r.stride, 4);
    ASSERT_EQ(g.levels.size(), 4u);  // 8x4, 4x2, 2x1, 1x1
    const std::vector<Image> albedo_mips = build_mips(albedo);
    float out[kMaxTexelFloats];
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 8; ++x) {
            const Vec2f uv((float(x) + 0.5f) / 8.0f, (float(y) + 0.5f) / 4.0f);
            sample_texture_group(g, uv, 0.0f, out);
            for (int c = 0; c < 3; ++c) {
                EXPECT_EQ(out[c], albedo.rgb_at(x, y)[c]);
                EXPECT_EQ(out[3 + c], normal.rgb_at(x, y)[c]);
            }
            sample_texture_group(r, uv, 0.0f, out);
            EXPECT_NEAR(out[0], rough.rgb_at(x / 2, y / 2)[1], 0.51f);  // between texels
        }
    for (int x = 0; x < 4; ++x) {  // level 1, read at lod 1: the albedo's first mip
        sample_texture_group(g, Vec2f((float(x) + 0.5f) / 4.0f, 0.25f), 1.0f, out);
        EXPECT_EQ(out[0], albedo_mips[0].rgb_at(x, 0)[0]);
    }
    sample_texture_group(r, Vec2f(0.125f, 0.25f), 0.0f, out);  // texel (0, 0)'s centre
    EXPECT_EQ(out[0], rough.rgb_at(0, 0)[1]);
    sample_texture_group(g, Vec2f(2.0f / 8.0f, 0.5f / 4.0f), 0.0f, out);  // between x = 1 and 2
    EXPECT_FLOAT_EQ(out[0], 0.5f * (albedo.rgb_at(1, 0)[0] + albedo.rgb_at(2, 0)[0]));
    const std::vector<TextureGroup> flat = group_textures(&albedo, nullptr, nullptr, false);
    ASSERT_EQ(flat.size(), 1u);
    EXPECT_EQ(flat[0].levels.size(), 1u);
    EXPECT_EQ(flat[0].stride, 4);
}

TEST(Features, TextureFilteringAveragesDetailFinerThanThePixel) {
    // A plane with a 64 x 64 checkerboard albedo (black / white texels): a bilinear tap at a
    // texel centre reads 0 or 1; a footprint of many texels reads the mean 0.5, and a footprint
    // below one texel reads the tap.
    Asset a = asset_from(make_plane(0.1f, 0.1f, 1));
    Image checker = Image::rgb(64, 64);
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) checker.set_rgb(x, y, Vec3f::Constant(float((x + y) % 2)));
    a.albedo_map = checker;
    RayScene scene(a.mesh);
    VisibilityCache cache = build_visibility_cache(scene, a.mesh, 64);
    const AssetFeatures f = prepare_asset_features(a, scene, cache);
    ASSERT_EQ(f.textures.size(), 1u);
    ASSERT_EQ(f.textures[0].levels.size(), 7u);  // 64^2 .. 1^2
    const FeatureLayout& L = f.layout;
    std::vector<float> row(static_cast<size_t>(L.count));
    const Vec3f wo(0.0f, 1.0f, 0.0f);
    // The point at texel (10, 20)'s centre of triangle 0 (the plane's UVs span [0, 1]).
    const Mesh& m = a.mesh;
    const Vec3i t = m.triangles[0];
    // A texel centre inside triangle 0: solve uv = sum bary_i uv_i.
    const Vec2f u0 = m.uvs[size_t(t[0])], u1 = m.uvs[size_t(t[1])], u2 = m.uvs[size_t(t[2])];
    Eigen::Matrix2f M;
    M << u1 - u0, u2 - u0;
    Vec3f bary(-1.0f, 0.0f, 0.0f);
    for (const Vec2f& texel : {Vec2f(10, 20), Vec2f(20, 10), Vec2f(40, 50), Vec2f(50, 40)}) {
        const Vec2f b12 = M.inverse() * ((texel + Vec2f(0.5f, 0.5f)) / 64.0f - u0);
        if (b12.minCoeff() >= 0.0f && b12.sum() <= 1.0f)
            bary = Vec3f(1.0f - b12.sum(), b12[0], b12[1]);
    }
    ASSERT_GE(bary.minCoeff(), 0.0f) << "no candidate texel lies in triangle 0";
    auto albedo_at = [&](float footprint_m, const AssetFeatures& af) {
        sample_features(af, a, 0, bary, wo, row.data(), footprint_m);
        return row[size_t(L.albedo)];
    };
    const float k = a.material.albedo[0];  // the material's albedo scales the map
    const float tap = albedo_at(0.0f, f);
    EXPECT_TRUE(tap == 0.0f || tap == k) << tap;
    EXPECT_NEAR(albedo_at(0.1f * 1e-3f, f), tap, 1e-6f) << "0.1 mm: below one texel (1.6 mm)";
    EXPECT_NEAR(albedo_at(0.05f, f), 0.5f * k, 1e-3f) << "5 cm: 32 texels";
    const float mid = albedo_at(0.1f / 64.0f * 3.0f, f);  // 3 texels: between levels 1 and 2
    EXPECT_GT(std::abs(mid - tap), 0.3f * k);
    FeatureSettings off;
    off.texture_filtering = false;
    const AssetFeatures g = prepare_asset_features(a, scene, cache, off);
    ASSERT_EQ(g.textures.size(), 1u);
    EXPECT_EQ(g.textures[0].levels.size(), 1u);
    EXPECT_EQ(albedo_at(0.05f, g), tap) << "without filtering the footprint is ignored";
}

TEST(Features, ShadingNormalIsBentTowardTheViewer) {
    auto p = prepare(make_icosphere(0.1f, 2), 64);
    std::vector<float> row(static_cast<size_t>(p->features.layout.count));
    const Mesh& m = p->asset.mesh;
    const Vec3f n = m.normals[m.triangles[3][0]];
    const Vec3f wo = (-n + Vec3f(0.01f, 0.0f, 0.0f)).normalized();  // from behind
    sample_features(p->features, p->asset, 3, Vec3f(1, 0, 0), wo, row.data());
    const ShadeGeometry<float> g = shade_geometry_from_row(p->features.layout, row.data());
    EXPECT_GE(g.n.dot(wo), 0.5f * kMinShadingCos);
    EXPECT_NEAR(g.n.norm(), 1.0f, 1e-5f);
}

TEST(Features, LightVisibilityInterpolatesTheCache) {
    auto p = prepare(make_icosphere(0.1f, 2), 128);
    const Vec3i tri = p->asset.mesh.triangles[5];
    const Vec3f bary(0.5f, 0.25f, 0.25f);
    const std::vector<int> cand = {0, 5, 64, 127, 90};
    std::vector<float> out(cand.size());
    sample_light_visibility(p->cache, tri, bary, cand, out.data());
    for (size_t k = 0; k < cand.size(); ++k)
        EXPECT_EQ(out[k], p->cache.interpolated(tri, bary, cand[k]));
}

TEST(Features, RejectsAMismatchedCache) {
    Asset a = asset_from(make_icosphere(0.1f, 1));
    Asset b = asset_from(make_icosphere(0.1f, 2));
    RayScene sa(a.mesh), sb(b.mesh);
    VisibilityCache cb = build_visibility_cache(sb, b.mesh, 32);
    try {
        prepare_asset_features(a, sa, cb);
        FAIL() << "a cache of another mesh was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("visibility cache"), std::string::npos) << e.what();
    }
}

TEST(GBuffer, PrimaryRaysHitTheSphere) {
    Asset a = asset_from(make_icosphere(0.1f, 4));
    RayScene scene(a.mesh);
    Camera cam;
    cam.position = Vec3f(0, 0, 0.6f);
    cam.width = cam.height = 32;
    const std::vector<GBufferSample> px = cast_primary(cam, scene);
    // The sphere's disc covers a fraction (r / (d tan(fov/2)))^2 pi / 4 of the image roughly.
    const float half = 0.6f * cam.tan_half_fov();
    const float expected = float(kPi) * 0.01f / (4 * half * half) * 32 * 32;
    EXPECT_NEAR(float(px.size()), expected, 0.15f * expected);
    int prev = -1;
    for (const GBufferSample& s : px) {
        EXPECT_GT(s.pixel, prev);  // row-major order
        prev = s.pixel;
        EXPECT_NEAR(s.position.norm(), 0.1f, 2e-3f);  // on the (faceted) sphere
        EXPECT_NEAR((cam.position - s.position).normalized().dot(s.wo), 1.0f, 1e-5f);
        EXPECT_NEAR(s.bary.sum(), 1.0f, 1e-5f);
        const Vec3i& t = a.mesh.triangles[size_t(s.tri)];
        const Vec3f x = s.bary[0] * a.mesh.positions[t[0]] + s.bary[1] * a.mesh.positions[t[1]] +
                        s.bary[2] * a.mesh.positions[t[2]];
        EXPECT_LT((x - s.position).norm(), 1e-5f);
    }
    // The centre pixel (16, 16) sees the point nearest the camera.
    bool centre = false;
    for (const GBufferSample& s : px)
        if (s.pixel == 16 * 32 + 16) centre = s.position.z() > 0.099f;
    EXPECT_TRUE(centre);
}

}  // namespace
}  // namespace lsf
