#include "datasets-synthetic/procedural_head.h"

#include "core/asset.h"
#include "core/error.h"
#include "datasets-synthetic/marching_cubes.h"
#include "datasets-synthetic/procedural_jade.h"
#include "datasets-synthetic/texture_bake.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <map>
#include <unordered_map>

namespace lsf::data {
namespace {

// Small maps keep the suite fast. Seed 1 is meshed with the defaults users get; other seeds
// use a coarser mesh (2 mm cells, 30K triangles): the properties tested hold at any resolution
// and the suite stays a few seconds.
constexpr int kTestTexture = 256;

HeadOptions test_options(uint64_t seed) {
    HeadOptions o;
    o.seed = seed;
    o.texture_size = kTestTexture;
    if (seed != 1) {
        o.cell_mm = 2.0f;
        o.target_triangles = 30000;
    }
    return o;
}

const ProceduralHead& head_seed(uint64_t seed) {
    static std::map<uint64_t, ProceduralHead> cache;
    auto it = cache.find(seed);
    if (it == cache.end()) it = cache.emplace(seed, make_procedural_head(test_options(seed))).first;
    return it->second;
}

// Triangles re-indexed onto exactly-equal positions (UV seams duplicate vertices).
std::vector<Vec3i> welded_triangles(const Mesh& mesh) {
    std::unordered_map<std::string, int> first;
    std::vector<int> weld(mesh.positions.size());
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
        std::string key(reinterpret_cast<const char*>(mesh.positions[i].data()), 12);
        weld[i] = first.emplace(key, int(i)).first->second;
    }
    std::vector<Vec3i> out = mesh.triangles;
    for (Vec3i& t : out)
        for (int k = 0; k < 3; ++k) t[k] = weld[t[k]];
    return out;
}

// Möller-Trumbore; returns all hit distances along the ray, sorted.
std::vector<float> ray_hits(const Mesh& mesh, const Vec3f& origin, const Vec3f& dir) {
    std::vector<float> hits;
    for (const Vec3i& t : mesh.triangles) {
        const Vec3f &p0 = mesh.positions[t[0]], e1 = mesh.positions[t[1]] - p0,
                    e2 = mesh.positions[t[2]] - p0;
        const Vec3f pv = dir.cross(e2);
        const float det = e1.dot(pv);
        if (std::abs(det) < 1e-14f) continue;
        const Vec3f tv = origin - p0;
        const float u = tv.dot(pv) / det;
        if (u < 0.0f || u > 1.0f) continue;
        const Vec3f qv = tv.cross(e1);
        const float v = dir.dot(qv) / det;
        if (v < 0.0f || u + v > 1.0f) continue;
        const float d = e2.dot(qv) / det;
        if (d > 0.0f) hits.push_back(d);
    }
    std::sort(hits.begin(), hits.end());
    return hits;
}

Vec3f sample_map(const Image& image, const Vec2f& uv) {
    const int x = std::clamp(int(uv.x() * float(image.width)), 0, image.width - 1);
    const int y = std::clamp(int(uv.y() * float(image.height)), 0, image.height - 1);
    return image.rgb_at(x, y);
}

// Mean albedo over vertices within `radius` of `centre`.
Vec3f mean_albedo_near(const Asset& asset, const Vec3f& centre, float radius, int* count) {
    Vec3f sum = Vec3f::Zero();
    int n = 0;
    for (size_t v = 0; v < asset.mesh.positions.size(); ++v)
        if ((asset.mesh.positions[v] - centre).norm() < radius) {
            sum += sample_map(*asset.albedo_map, asset.mesh.uvs[v]);
            ++n;
        }
    *count = n;
    return n > 0 ? Vec3f(sum / float(n)) : sum;
}

TEST(ProceduralHead, IsAClosedManifoldWithoutHandles) {
    for (uint64_t seed : {1u, 2u}) {
        SCOPED_TRACE(seed);
        const ProceduralHead& head = head_seed(seed);
        const Mesh& mesh = head.asset.mesh;
        EXPECT_EQ(head.asset.report.open_boundary_edges, 0);
        EXPECT_EQ(head.asset.report.non_manifold_edges, 0);
        EXPECT_EQ(head.asset.report.dropped_degenerate_triangles, 0);
        const MeshTopology topo = mesh_topology(mesh.positions, welded_triangles(mesh));
        EXPECT_EQ(topo.boundary_edges, 0);
        EXPECT_EQ(topo.non_manifold_edges, 0);
        EXPECT_EQ(topo.inconsistent_edges, 0) << "triangle winding must be consistent";
        EXPECT_EQ(topo.components, 1) << "no floating pieces";
        EXPECT_EQ(topo.euler_characteristic, 2) << "genus 0: no tunnels behind the ears";
        EXPECT_GT(topo.signed_volume, 0.0) << "outward (counter-clockwise) winding";
    }
}

TEST(ProceduralHead, IsLifeSizedCentredAndLooksTowardsPlusZ) {
    const ProceduralHead& head = head_seed(1);
    const Eigen::AlignedBox3f box = head.asset.bounds();
    const Vec3f size = box.sizes();
    EXPECT_GE(size.y(), 0.20f);
    EXPECT_LE(size.y(), 0.30f);
    EXPECT_GE(size.x(), 0.13f) << "head width with ears";
    EXPECT_LE(size.x(), 0.22f);
    EXPECT_GE(size.z(), 0.18f) << "nose tip to the back of the head";
    EXPECT_LE(size.z(), 0.27f);
    // Centred by construction; float round-off of the translation only.
    constexpr float kCentreTolerance = 1e-5f;
    EXPECT_LT(box.center().norm(), kCentreTolerance);
    // An adult head with neck holds 4-6 litres.
    const double litres =
        mesh_topology(head.asset.mesh.positions, head.asset.mesh.triangles).signed_volume * 1e3;
    EXPECT_GT(litres, 3.5);
    EXPECT_LT(litres, 7.0);
    // Eyes and nose in front, ears at the sides.
    const HeadLandmarks& l = head.landmarks;
    EXPECT_GT(l.nose_tip.z(), 0.08f);
    EXPECT_GT(l.eye[0].z(), 0.05f);
    EXPECT_GT(l.eye[0].x(), 0.0f);
    EXPECT_LT(l.eye[1].x(), 0.0f);
    EXPECT_GT(std::abs(l.ear_centre[0].x()), 0.06f);
}

TEST(ProceduralHead, FrontmostPointIsTheNoseOnTheMidline) {
    for (uint64_t seed : {1u, 2u}) {
        const ProceduralHead& head = head_seed(seed);
        const Mesh& mesh = head.asset.mesh;
        size_t front = 0;
        for (size_t v = 1; v < mesh.positions.size(); ++v)
            if (mesh.positions[v].z() > mesh.positions[front].z()) front = v;
        const Vec3f p = mesh.positions[front];
        SCOPED_TRACE(seed);
        // The nose is symmetric about x = 0 and its tip is a few mm wide.
        constexpr float kMidline = 0.004f;
        EXPECT_LT(std::abs(p.x()), kMidline);
        EXPECT_LT(p.y(), head.landmarks.eye[0].y()) << "below the eyes";
        EXPECT_GT(p.y(), head.landmarks.mouth.y()) << "above the mouth";
        EXPECT_LT((p - head.landmarks.nose_tip).norm(), 0.006f);
    }
}

TEST(ProceduralHead, EarsAreThinFlaps) {
    for (uint64_t seed : {1u, 2u}) {
        const ProceduralHead& head = head_seed(seed);
        const HeadLandmarks& l = head.landmarks;
        for (int k = 0; k < 2; ++k) {
            SCOPED_TRACE(fmt::format("seed {}, {} ear", seed, k == 0 ? "right" : "left"));
            // A ray along the ear's normal through its free upper-back part, from 3 cm outside.
            const Vec3f n = l.ear_normal[k];
            const std::vector<float> hits =
                ray_hits(head.asset.mesh, l.ear_flap[k] + 0.03f * n, -n);
            ASSERT_GE(hits.size(), 3u) << "ear front, ear back, then the head";
            // It enters the ear about 3 cm along (the flap is where the landmark says) ...
            EXPECT_NEAR(hits[0], 0.03f, l.ear_half_thickness + 0.001f);
            // ... leaves it a few mm later: thin enough for light to pass (skin mfp ~3.7 mm) ...
            const float thickness = hits[1] - hits[0];
            EXPECT_GT(thickness, 0.0015f);
            EXPECT_LT(thickness, 0.006f);
            // ... and crosses air before reaching the head: the flap is free, not fused.
            EXPECT_GT(hits[2] - hits[1], 0.003f);
        }
    }
}

TEST(ProceduralHead, LipsAreRedderThanTheForehead) {
    for (uint64_t seed : {1u, 2u}) {
        const ProceduralHead& head = head_seed(seed);
        int n_lips = 0, n_forehead = 0;
        const Vec3f lips = mean_albedo_near(head.asset, head.landmarks.mouth, 0.006f, &n_lips);
        const Vec3f forehead =
            mean_albedo_near(head.asset, head.landmarks.forehead, 0.012f, &n_forehead);
        SCOPED_TRACE(seed);
        ASSERT_GT(n_lips, 10);
        ASSERT_GT(n_forehead, 10);
        // Hemoglobin absorbs green far more than red: redness = R / G.
        constexpr float kRedderBy = 1.15f;
        EXPECT_GT(lips.x() / lips.y(), kRedderBy * forehead.x() / forehead.y())
            << "lips " << lips.transpose() << " forehead " << forehead.transpose();
    }
}

TEST(ProceduralHead, SameSeedIsIdentical) {
    const ProceduralHead again = make_procedural_head(test_options(2));
    const Asset& a = head_seed(2).asset;
    const Asset& b = again.asset;
    ASSERT_EQ(a.mesh.positions.size(), b.mesh.positions.size());
    ASSERT_EQ(a.mesh.triangles.size(), b.mesh.triangles.size());
    EXPECT_TRUE(a.mesh.positions == b.mesh.positions);
    EXPECT_TRUE(a.mesh.triangles == b.mesh.triangles);
    EXPECT_TRUE(a.mesh.uvs == b.mesh.uvs);
    EXPECT_TRUE(a.mesh.tangents == b.mesh.tangents);
    EXPECT_TRUE(a.albedo_map->pixels == b.albedo_map->pixels);
    EXPECT_TRUE(a.normal_map->pixels == b.normal_map->pixels);
    EXPECT_TRUE(a.metallic_roughness_map->pixels == b.metallic_roughness_map->pixels);
}

TEST(ProceduralHead, DifferentSeedsGiveDifferentHeads) {
    const Asset& a = head_seed(1).asset;
    const Asset& b = head_seed(2).asset;
    // Proportions: some extent differs by more than 2 mm.
    const Vec3f da = a.bounds().sizes(), db = b.bounds().sizes();
    EXPECT_GT((da - db).cwiseAbs().maxCoeff(), 0.002f)
        << da.transpose() << " vs " << db.transpose();
    // Skin tone: mean albedo differs visibly.
    auto mean = [](const Image& im) {
        Eigen::Vector3d s = Eigen::Vector3d::Zero();
        for (int y = 0; y < im.height; ++y)
            for (int x = 0; x < im.width; ++x) s += im.rgb_at(x, y).cast<double>();
        return Vec3f((s / double(im.pixel_count())).cast<float>());
    };
    EXPECT_GT((mean(*a.albedo_map) - mean(*b.albedo_map)).cwiseAbs().maxCoeff(), 0.01f);
    EXPECT_NE(head_seed(1).shape.nose_length, head_seed(2).shape.nose_length);
}

TEST(ProceduralHead, MapsHaveTheRequestedSizeAndValidValues) {
    const Asset& a = head_seed(1).asset;
    for (const Image* im : {&*a.albedo_map, &*a.normal_map, &*a.metallic_roughness_map}) {
        EXPECT_EQ(im->width, kTestTexture);
        EXPECT_EQ(im->height, kTestTexture);
        EXPECT_EQ(im->channels, 3);
        for (float v : im->pixels) {
            ASSERT_TRUE(std::isfinite(v));
            ASSERT_GE(v, 0.0f);
            ASSERT_LE(v, 1.0f);
        }
    }
    // Normal map: encodings of unit vectors facing out of the surface (the bake itself is
    // checked against an analytic height field in TextureBake.*).
    constexpr float kUnitTolerance = 1e-3f;
    for (int y = 0; y < kTestTexture; ++y)
        for (int x = 0; x < kTestTexture; ++x) {
            const Vec3f t = a.normal_map->rgb_at(x, y) * 2.0f - Vec3f::Ones();
            ASSERT_NEAR(t.norm(), 1.0f, kUnitTolerance);
            ASSERT_GT(t.z(), 0.5f);
        }
    // glTF metallicRoughness: G multiplies material.roughness, B = metallic = 0.
    for (int y = 0; y < kTestTexture; ++y)
        for (int x = 0; x < kTestTexture; ++x) {
            const Vec3f mr = a.metallic_roughness_map->rgb_at(x, y);
            ASSERT_GT(mr.y(), 0.0f);
            ASSERT_EQ(mr.z(), 0.0f);
        }
}

TEST(ProceduralHead, TangentFramesAreOrthonormalAndFollowTheUvs) {
    const Mesh& mesh = head_seed(1).asset.mesh;
    ASSERT_EQ(mesh.tangents.size(), mesh.positions.size());
    constexpr float kUnit = 1e-4f;
    for (size_t v = 0; v < mesh.positions.size(); ++v) {
        const Vec3f t = mesh.tangents[v].head<3>();
        ASSERT_NEAR(t.norm(), 1.0f, kUnit);
        ASSERT_NEAR(mesh.normals[v].norm(), 1.0f, kUnit);
        ASSERT_NEAR(t.dot(mesh.normals[v]), 0.0f, kUnit);
        ASSERT_TRUE(std::abs(mesh.tangents[v].w()) == 1.0f);
    }
    // Per triangle: t along +dP/du and b = w n x t along -dP/dv (glTF, OpenGL normal maps).
    double agree_t = 0.0, agree_b = 0.0;
    int counted = 0;
    for (const Vec3i& tri : mesh.triangles) {
        const Vec3f e1 = mesh.positions[tri[1]] - mesh.positions[tri[0]];
        const Vec3f e2 = mesh.positions[tri[2]] - mesh.positions[tri[0]];
        const Vec2f d1 = mesh.uvs[tri[1]] - mesh.uvs[tri[0]],
                    d2 = mesh.uvs[tri[2]] - mesh.uvs[tri[0]];
        const float det = d1.x() * d2.y() - d2.x() * d1.y();
        if (std::abs(det) < 1e-12f) continue;
        const Vec3f dpdu = ((e1 * d2.y() - e2 * d1.y()) / det).normalized();
        const Vec3f dpdv = ((e2 * d1.x() - e1 * d2.x()) / det).normalized();
        const Vec4f& t = mesh.tangents[tri[0]];
        const Vec3f b = t.w() * mesh.normals[tri[0]].cross(t.head<3>());
        agree_t += t.head<3>().dot(dpdu);
        agree_b += b.dot(-dpdv);
        ++counted;
    }
    ASSERT_GT(counted, 1000);
    // Vertex frames are averages of neighbouring triangles: close to each triangle's frame.
    constexpr double kMeanAgreement = 0.9;
    EXPECT_GT(agree_t / counted, kMeanAgreement);
    EXPECT_GT(agree_b / counted, kMeanAgreement);
}

TEST(ProceduralHead, UvChartsDoNotOverlapAndTheFaceGetsExtraTexels) {
    const ProceduralHead& head = head_seed(1);
    const Mesh& mesh = head.asset.mesh;
    for (const Vec2f& uv : mesh.uvs) {
        ASSERT_GT(uv.x(), 0.0f);
        ASSERT_LT(uv.x(), 1.0f);
        ASSERT_GT(uv.y(), 0.0f);
        ASSERT_LT(uv.y(), 1.0f);
    }
    // Rasterised at 1024, no texel centre lies strictly inside two triangles.
    const TexelCoverage cov = rasterize_uvs(mesh, 1024);
    EXPECT_EQ(cov.overlapped, 0);
    EXPECT_GT(cov.covered, int64_t(0.3 * 1024 * 1024)) << "charts use a fair share of the map";
    // The face (front-facing, in front of the ears) has 1.4^2 ~ 2x the texel density.
    double face_uv = 0, face_area = 0, all_uv = 0, all_area = 0;
    for (const Vec3i& t : mesh.triangles) {
        const Vec3f& p0 = mesh.positions[t[0]];
        const Vec3f c = (mesh.positions[t[1]] - p0).cross(mesh.positions[t[2]] - p0);
        const Vec2f e1 = mesh.uvs[t[1]] - mesh.uvs[t[0]], e2 = mesh.uvs[t[2]] - mesh.uvs[t[0]];
        const double uv_area = 0.5 * std::abs(double(e1.x()) * e2.y() - double(e1.y()) * e2.x());
        const double area = 0.5 * c.norm();
        all_uv += uv_area;
        all_area += area;
        if (c.normalized().z() > 0.8f && p0.z() > 0.03f) {
            face_uv += uv_area;
            face_area += area;
        }
    }
    const double density_ratio = (face_uv / face_area) / (all_uv / all_area);
    EXPECT_GT(density_ratio, 1.4) << "texels per m^2 on the face vs the whole head";
}

TEST(ProceduralHead, MaterialIsSkin) {
    const Material& m = head_seed(1).asset.material;
    EXPECT_EQ(m.type, "skin");
    EXPECT_FLOAT_EQ(m.ior, 1.4f);
    EXPECT_GE(m.roughness, 0.35f);
    EXPECT_LE(m.roughness, 0.45f);
    EXPECT_EQ(m.albedo, Vec3f::Ones()) << "the map carries the colour";
    const Vec3f skin(3.67f, 1.37f, 0.68f);  // Jensen et al. 2001
    for (int c = 0; c < 3; ++c) {
        EXPECT_GE(m.mfp_mm[c], 0.85f * skin[c] - 1e-6f);
        EXPECT_LE(m.mfp_mm[c], 1.15f * skin[c] + 1e-6f);
    }
    EXPECT_TRUE(m.has_subsurface());
}

TEST(ProceduralHead, RoundTripsThroughGlb) {
    const Asset& a = head_seed(1).asset;
    const auto path = test::temp_dir() / "head.glb";
    write_gltf(path, a);
    const Asset b = load_asset(path);
    EXPECT_EQ(b.mesh.triangle_count(), a.mesh.triangle_count());
    EXPECT_EQ(b.mesh.vertex_count(), a.mesh.vertex_count());
    EXPECT_TRUE(b.is_closed());
    EXPECT_FALSE(b.report.generated_normals);
    EXPECT_FALSE(b.report.generated_uvs);
    EXPECT_FALSE(b.report.generated_tangents);
    EXPECT_EQ(b.material.type, "skin");
    EXPECT_NEAR(b.material.roughness, a.material.roughness, 1e-6f);
    EXPECT_TRUE(b.material.mfp_mm.isApprox(a.material.mfp_mm, 1e-6f));
    ASSERT_TRUE(b.albedo_map && b.normal_map && b.metallic_roughness_map);
    EXPECT_EQ(b.albedo_map->width, kTestTexture);
    // 8-bit sRGB storage: the decoded albedo is within half a code step of the original.
    constexpr float kSrgbStep = 1.0f / 255.0f;
    for (int i = 0; i < 1000; ++i) {
        const int x = (i * 37) % kTestTexture, y = (i * 101) % kTestTexture;
        const Vec3f va = a.albedo_map->rgb_at(x, y), vb = b.albedo_map->rgb_at(x, y);
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(srgb_encode(vb[c]), srgb_encode(va[c]), kSrgbStep);
    }
}

TEST(ProceduralHead, RejectsBadOptions) {
    HeadOptions o;
    o.texture_size = 8;
    EXPECT_THROW(make_procedural_head(o), Error);
    o.texture_size = 64;
    o.cell_mm = 0.0f;
    EXPECT_THROW(make_procedural_head(o), Error);
    o.cell_mm = std::nanf("");
    EXPECT_THROW(make_procedural_head(o), Error);
}

TEST(ProceduralHead, MeshLiesOnItsSignedDistanceField) {
    // Vertices lie on the zero set of head_sdf (design frame) after the final projection, with
    // the inside (negative) behind the normals.
    const ProceduralHead& head = head_seed(1);
    const ScalarField sdf = head_sdf(head.shape);
    constexpr float kOnSurface = 2e-5f;  // 0.02 mm: two Newton steps from within 0.2 mm
    constexpr float kStep = 3e-4f;       // beyond kOnSurface, inside the 1.8 mm mouth crease
    const Mesh& mesh = head.asset.mesh;
    for (size_t v = 0; v < mesh.positions.size(); ++v) {
        const Vec3f p = mesh.positions[v] - head.translation;
        ASSERT_LT(std::abs(sdf(p)), kOnSurface) << "vertex " << v;
        if (v % 50 == 0) {
            ASSERT_LT(sdf(p - kStep * mesh.normals[v]), 0.0f) << "vertex " << v;
            ASSERT_GT(sdf(p + kStep * mesh.normals[v]), 0.0f) << "vertex " << v;
        }
    }
}

// Mean squared height differences along x and along y over a square patch in the x-y plane.
Vec2f height_slopes(const SurfaceFields& f, const Vec3f& centre, float footprint) {
    constexpr int kN = 60;
    constexpr float kStep = 0.00025f;
    double sx = 0.0, sy = 0.0;
    for (int j = 0; j < kN; ++j)
        for (int i = 0; i < kN; ++i) {
            const Vec3f p = centre + Vec3f((i - kN / 2) * kStep, (j - kN / 2) * kStep, 0.0f);
            const Vec3f n(0, 0, 1);
            const float h = f.height(p, n, footprint);
            sx += std::pow(f.height(p + Vec3f(kStep, 0, 0), n, footprint) - h, 2.0f);
            sy += std::pow(f.height(p + Vec3f(0, kStep, 0), n, footprint) - h, 2.0f);
        }
    return {float(sx), float(sy)};
}

TEST(ProceduralHead, ForeheadWrinklesAreHorizontalAndBandLimited) {
    // A seed with marked wrinkles (the depth is seeded in [0.2, 1]).
    uint64_t seed = 1;
    while (make_head_shape(seed).wrinkles < 0.6f) ++seed;
    const HeadShape shape = make_head_shape(seed);
    const SurfaceFields f = head_surface_fields(shape);
    const HeadLandmarks l = head_landmarks(shape);
    // Horizontal creases: the height changes far more along y than along x; pores alone
    // (on the cheek) are isotropic.
    constexpr float kFine = 1e-4f;  // 0.1 mm texels resolve everything
    const Vec2f forehead = height_slopes(f, l.forehead, kFine);
    const Vec2f cheek = height_slopes(f, l.cheek[0], kFine);
    EXPECT_GT(forehead.y(), 2.0f * forehead.x()) << forehead.transpose();
    EXPECT_GT(cheek.y(), 0.4f * cheek.x()) << cheek.transpose();
    EXPECT_LT(cheek.y(), 2.5f * cheek.x()) << cheek.transpose();
    EXPECT_GT(cheek.x(), 0.0f) << "pores";
    // Seen with 2 mm texels the 1 mm creases are faded out (no aliasing into the map).
    const Vec2f coarse = height_slopes(f, l.forehead, 0.002f);
    EXPECT_LT(coarse.y(), 1.5f * coarse.x()) << coarse.transpose();
}

TEST(TextureBake, TangentNormalEncodingFollowsTheHeightSlope) {
    TexelSample s;
    s.normal = Vec3f(0, 0, 1);
    s.tangent = Vec3f(1, 0, 0);
    s.bitangent = Vec3f(0, 1, 0);
    // Flat: (0, 0, 1) -> (0.5, 0.5, 1).
    EXPECT_TRUE(encode_tangent_normal(s, Vec3f::Zero()).isApprox(Vec3f(0.5f, 0.5f, 1.0f)));
    // Height rising along +t with slope 1: the normal leans 45 degrees towards -t.
    const Vec3f e = encode_tangent_normal(s, Vec3f(1, 0, 0)) * 2.0f - Vec3f::Ones();
    EXPECT_NEAR(e.x(), -std::sqrt(0.5f), 1e-6f);
    EXPECT_NEAR(e.y(), 0.0f, 1e-6f);
    EXPECT_NEAR(e.z(), std::sqrt(0.5f), 1e-6f);
    // Rising along +b (the image's up, OpenGL green): green below one half.
    EXPECT_LT(encode_tangent_normal(s, Vec3f(0, 0.2f, 0)).y(), 0.5f);
}

// The whole bake path (atlas, tangents, rasterisation, finite differences, encoding) against
// an analytic height field on a sphere: decoding a texel with the frame a renderer rebuilds
// gives the analytically displaced normal.
TEST(TextureBake, NormalMapReproducesAnAnalyticHeightField) {
    const float radius = 0.04f, A = 0.0005f, k = 500.0f;  // 0.5 mm ripples, 12.6 mm period
    SurfaceFields fields;
    fields.albedo = [](const Vec3f&, const Vec3f&, float) { return Vec3f(0.5f, 0.5f, 0.5f); };
    fields.height = [&](const Vec3f& p, const Vec3f&, float) { return A * std::sin(k * p.x()); };
    SdfAssetOptions o;
    o.bounds = Eigen::AlignedBox3f(Vec3f::Constant(-0.05f), Vec3f::Constant(0.05f));
    o.cell = 0.002f;
    o.texture_size = 256;
    o.centre_on_bounds = false;
    const SdfAsset built =
        build_sdf_asset([&](const Vec3f& p) { return (p.norm() - radius); }, fields, o);
    const Mesh& mesh = built.asset.mesh;
    const TexelCoverage cov = rasterize_uvs(mesh, 256);
    // Finite differences at half a texel (~0.2 mm): error ~ (k eps)^2 / 6 of the slope, and
    // interpolated frames differ from the exact ones by the mesh's facet angles: 1.5 degrees.
    const float kMaxAngleDeg = 1.5f;
    int checked = 0;
    for (int y = 0; y < 256; y += 3)
        for (int x = 0; x < 256; x += 3) {
            const int t = cov.triangle[size_t(y) * 256 + x];
            if (t < 0) continue;
            const Vec3f& w = cov.bary[size_t(y) * 256 + x];
            const Vec3i& tri = mesh.triangles[t];
            Vec3f p = Vec3f::Zero(), n = Vec3f::Zero(), tg = Vec3f::Zero();
            for (int c = 0; c < 3; ++c) {
                p += w[c] * mesh.positions[tri[c]];
                n += w[c] * mesh.normals[tri[c]];
                tg += w[c] * mesh.tangents[tri[c]].head<3>();
            }
            n.normalize();
            tg = (tg - n * n.dot(tg)).normalized();
            const Vec3f b = mesh.tangents[tri[0]].w() * n.cross(tg);
            const Vec3f e = built.asset.normal_map->rgb_at(x, y) * 2.0f - Vec3f::Ones();
            const Vec3f decoded = (e.x() * tg + e.y() * b + e.z() * n).normalized();
            const Vec3f grad(A * k * std::cos(k * p.x()), 0.0f, 0.0f);
            const Vec3f expected = (n - (grad - n * n.dot(grad))).normalized();
            const float angle =
                std::acos(std::min(1.0f, decoded.dot(expected))) * 180.0f / float(kPi);
            ASSERT_LT(angle, kMaxAngleDeg) << "texel " << x << "," << y;
            ++checked;
        }
    EXPECT_GT(checked, 1000);
}

TEST(ProceduralJade, IsAClosedTranslucentJadeCarving) {
    JadeOptions o;
    o.seed = 5;
    o.texture_size = 128;
    const ProceduralJade jade = make_procedural_jade(o);
    const Asset& a = jade.asset;
    EXPECT_EQ(a.report.open_boundary_edges, 0);
    const MeshTopology topo = mesh_topology(a.mesh.positions, welded_triangles(a.mesh));
    EXPECT_EQ(topo.boundary_edges, 0);
    EXPECT_EQ(topo.non_manifold_edges, 0);
    EXPECT_EQ(topo.inconsistent_edges, 0);
    EXPECT_GT(topo.signed_volume, 0.0);
    const float extent = a.bounds().sizes().maxCoeff();
    EXPECT_GT(extent, 0.05f);
    EXPECT_LT(extent, 0.15f);
    EXPECT_EQ(a.material.type, "jade");
    EXPECT_TRUE(a.material.has_subsurface());
    // Jade scatters much farther than skin, farthest in green.
    EXPECT_GT(a.material.mfp_mm.minCoeff(), 3.67f);
    EXPECT_GT(a.material.mfp_mm.y(), a.material.mfp_mm.x());
    EXPECT_GT(a.material.mfp_mm.y(), a.material.mfp_mm.z());
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    const Image& albedo = *a.albedo_map;
    for (int y = 0; y < albedo.height; ++y)
        for (int x = 0; x < albedo.width; ++x) s += albedo.rgb_at(x, y).cast<double>();
    EXPECT_GE(s.y(), s.x()) << "green-tinted";
    EXPECT_GT(s.y(), s.z()) << "green-tinted";
}

TEST(DatagenAssetCli, WritesALoadableGlbAndReportsJson) {
    const auto dir = test::temp_dir();
    const auto out = dir / "h.glb";
    const auto r = test::run_lsf(
        "--quiet datagen asset --seed 3 --texture-size 64 --triangles 20000 "
        "--json --out " +
        out.string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
    EXPECT_EQ(j["kind"], "head");
    EXPECT_LE(j["triangles"].get<int64_t>(), 20000);
    EXPECT_EQ(j["open_boundary_edges"].get<int64_t>(), 0);
    const Asset a = load_asset(out);
    EXPECT_TRUE(a.is_closed());
    EXPECT_EQ(a.albedo_map->width, 64);

    const auto bad = test::run_lsf("datagen asset --kind marble --out " + (dir / "x.glb").string());
    EXPECT_NE(bad.exit_code, 0);
    const auto bad_ext = test::run_lsf("datagen asset --out " + (dir / "x.obj").string());
    EXPECT_NE(bad_ext.exit_code, 0);
    EXPECT_NE(bad_ext.output.find("x.obj"), std::string::npos) << bad_ext.output;
}

}  // namespace
}  // namespace lsf::data
