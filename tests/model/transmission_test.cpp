// The transmission term's back-side irradiance (model/transmission.h): a thin slab lit from behind
// passes the light, a thick body and a shadowed slab do not, light from the front is not "back".
#include "model/transmission.h"

#include "core/error.h"
#include "core/fibonacci.h"
#include "core/procedural_mesh.h"
#include "core/raycast.h"
#include "core/skydome.h"

#include <gtest/gtest.h>

namespace lsf {
namespace {

constexpr int kCandidates = 200;

// make_slab of full extents `size`, moved to `centre`, appended to m.
void add_box(Mesh& m, const Vec3f& centre, const Vec3f& size) {
    Mesh b = make_slab(size);
    const int base = int(m.positions.size());
    for (const Vec3f& p : b.positions) m.positions.push_back(p + centre);
    m.normals.insert(m.normals.end(), b.normals.begin(), b.normals.end());
    m.uvs.insert(m.uvs.end(), b.uvs.begin(), b.uvs.end());
    m.tangents.insert(m.tangents.end(), b.tangents.begin(), b.tangents.end());
    for (const Vec3i& t : b.triangles) m.triangles.push_back(t + Vec3i::Constant(base));
}

Mesh finalize(Mesh m) {
    AssetReport report;
    finalize_mesh(m, report, "test");
    return m;
}

// One light of radiance x solid angle L toward `dir`, at the candidate nearest to it.
LightSet one_light(const Vec3f& dir, const Vec3f& L) {
    const std::vector<Vec3f> cand = fibonacci_sphere(kCandidates);
    int best = 0;
    for (int c = 1; c < kCandidates; ++c)
        if (cand[size_t(c)].dot(dir) > cand[size_t(best)].dot(dir)) best = c;
    LightSet s;
    s.directions = {dir.normalized()};
    s.L_Omega = {L};
    s.solid_angle = {0.01f};
    s.candidate_index = {best};
    return s;
}

// Vertices of the slab's +z face (normal +z).
std::vector<int> front_vertices(const Mesh& m, float z) {
    std::vector<int> out;
    for (size_t v = 0; v < m.positions.size(); ++v)
        if (std::abs(m.positions[v].z() - z) < 1e-6f && m.normals[v].z() > 0.99f)
            out.push_back(int(v));
    return out;
}

TEST(Transmission, ThinSlabPassesLightFromBehindOnly) {
    Mesh m;
    add_box(m, Vec3f::Zero(), Vec3f(0.1f, 0.1f, 0.004f));  // 4 mm thick
    m = finalize(m);
    const RayScene scene(m);
    const VisibilityCache back = build_back_visibility_cache(scene, m, kCandidates);
    const std::vector<int> front = front_vertices(m, 0.002f);
    ASSERT_EQ(front.size(), 4u);

    const Vec3f L(2.0f, 1.0f, 0.5f);
    const Vec3f behind = Vec3f(0.1f, 0.0f, -1.0f).normalized();
    const std::vector<Vec3f> B = back_irradiance(back, one_light(behind, L));
    for (int v : front)  // B = L (-n_v . w): the back face sees the light
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(B[size_t(v)][c], L[c] * -m.normals[size_t(v)].dot(behind), 1e-5f) << v;
    const std::vector<Vec3f> B_front = back_irradiance(back, one_light(Vec3f(0, 0, 1), L));
    for (int v : front)
        EXPECT_EQ(B_front[size_t(v)], Vec3f::Zero()) << "light in front is not back light";
}

TEST(Transmission, ThickBodiesAndShadowedBacksPassNothing) {
    const Vec3f L(1.0f, 1.0f, 1.0f);
    {  // A sphere 200 mm across is far thicker than the maximum.
        Mesh s = finalize(make_icosphere(0.1f, 2));
        const RayScene scene(s);
        const VisibilityCache back = build_back_visibility_cache(scene, s, kCandidates);
        for (const Vec3f& dir : {Vec3f(0, 0, -1), Vec3f(1, 0, 0), Vec3f(0, 1, 0)}) {
            const std::vector<Vec3f> B = back_irradiance(back, one_light(dir, L));
            for (const Vec3f& b : B) EXPECT_EQ(b, Vec3f::Zero());
        }
    }
    {  // The thin slab with a wall behind it: its back is in shadow.
        Mesh m;
        add_box(m, Vec3f::Zero(), Vec3f(0.1f, 0.1f, 0.004f));
        add_box(m, Vec3f(0.0f, 0.0f, -0.05f), Vec3f(0.6f, 0.6f, 0.02f));
        m = finalize(m);
        const RayScene scene(m);
        const VisibilityCache back = build_back_visibility_cache(scene, m, kCandidates);
        const std::vector<Vec3f> B = back_irradiance(back, one_light(Vec3f(0, 0, -1), L));
        for (int v : front_vertices(m, 0.002f)) EXPECT_EQ(B[size_t(v)], Vec3f::Zero()) << v;
    }
    {  // A slab thicker than the maximum thickness (20 mm): nothing.
        Mesh m;
        add_box(m, Vec3f::Zero(), Vec3f(0.1f, 0.1f, 0.03f));  // 30 mm
        m = finalize(m);
        const RayScene scene(m);
        const VisibilityCache back = build_back_visibility_cache(scene, m, kCandidates);
        const std::vector<Vec3f> B = back_irradiance(back, one_light(Vec3f(0, 0, -1), L));
        for (int v : front_vertices(m, 0.015f)) EXPECT_EQ(B[size_t(v)], Vec3f::Zero()) << v;
        // ... unless the maximum allows it.
        const VisibilityCache deep = build_back_visibility_cache(scene, m, kCandidates, 0.05f);
        const std::vector<Vec3f> Bd = back_irradiance(deep, one_light(Vec3f(0, 0, -1), L));
        for (int v : front_vertices(m, 0.015f))
            EXPECT_NEAR(Bd[size_t(v)][0], m.normals[size_t(v)].z(), 1e-5f) << v;
    }
}

TEST(Transmission, InterpolationAndBadInput) {
    const std::vector<Vec3f> B = {Vec3f(1, 0, 0), Vec3f(0, 2, 0), Vec3f(0, 0, 4)};
    const Vec3f b = interpolate_vertex(B, Vec3i(0, 1, 2), Vec3f(0.5f, 0.25f, 0.25f));
    EXPECT_FLOAT_EQ(b[0], 0.5f);
    EXPECT_FLOAT_EQ(b[1], 0.5f);
    EXPECT_FLOAT_EQ(b[2], 1.0f);
    Mesh m = finalize(make_icosphere(0.1f, 1));
    const RayScene scene(m);
    EXPECT_THROW((void)build_back_visibility_cache(scene, m, kCandidates, 0.0f), Error);
    const VisibilityCache back = build_back_visibility_cache(scene, m, kCandidates);
    LightSet bad = one_light(Vec3f(0, 0, 1), Vec3f(1, 1, 1));
    bad.candidate_index[0] = kCandidates;  // outside the cache
    EXPECT_THROW((void)back_irradiance(back, bad), Error);
    bad.candidate_index.clear();  // inconsistent light set
    EXPECT_THROW((void)back_irradiance(back, bad), Error);
}

}  // namespace
}  // namespace lsf
