#include "model/visibility.h"

#include "core/error.h"
#include "core/fibonacci.h"
#include "core/parallel.h"
#include "core/procedural_mesh.h"
#include "core/raycast.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lsf {
namespace {

constexpr int kCandidates = 800;

// Directions within this angle of a vertex's tangent plane are not asserted on a convex mesh:
// analytically they escape (the vertex normal of a convex inscribed mesh defines a supporting
// plane), but they pass within float round-off of the neighbouring facets.
constexpr float kTangentMarginDeg = 2.0f;

Mesh finalized(Mesh m) {
    AssetReport r;
    finalize_mesh(m, r, "test");
    return m;
}

Mesh merged(const Mesh& a, const Mesh& b, const Vec3f& b_offset) {
    Mesh m = a;
    const int n = int(a.positions.size());
    for (const Vec3f& p : b.positions) m.positions.push_back(p + b_offset);
    m.normals.insert(m.normals.end(), b.normals.begin(), b.normals.end());
    m.uvs.insert(m.uvs.end(), b.uvs.begin(), b.uvs.end());
    m.tangents.insert(m.tangents.end(), b.tangents.begin(), b.tangents.end());
    for (const Vec3i& t : b.triangles) m.triangles.push_back(t + Vec3i::Constant(n));
    return m;
}

// The faceted sphere lies in the shell [r_in, r]: r_in is the smallest distance from the
// centre to a facet's plane (a facet of an inscribed convex polyhedron).
float inner_radius(const Mesh& m) {
    float r_in = std::numeric_limits<float>::max();
    for (const Vec3i& t : m.triangles) {
        const Vec3f& p0 = m.positions[t[0]];
        const Vec3f n = (m.positions[t[1]] - p0).cross(m.positions[t[2]] - p0).normalized();
        r_in = std::min(r_in, std::abs(n.dot(p0)));
    }
    return r_in * (1.0f - 1e-5f);  // float round-off of the plane distance
}

// Does the ray o + t d (t > 0, unit d) hit the sphere (c, r)?
bool ray_hits_sphere(const Vec3f& o, const Vec3f& d, const Vec3f& c, float r) {
    const Vec3f oc = o - c;
    const float b = oc.dot(d);
    const float disc = b * b - (oc.squaredNorm() - r * r);
    return disc >= 0.0f && -b + std::sqrt(disc) > 0.0f;
}

TEST(VisibilityCache, ConvexMeshSeesItsWholeUpperHemisphere) {
    const float sin_margin = std::sin(kTangentMarginDeg * float(kPi) / 180.0f);
    for (const Mesh& mesh :
         {finalized(make_icosphere(0.1f, 3)), finalized(make_uv_sphere(0.1f, 32, 16)),
          finalized(make_slab(Vec3f(0.2f, 0.05f, 0.1f)))}) {
        const RayScene scene(mesh);
        const VisibilityCache cache = build_visibility_cache(scene, mesh, kCandidates);
        ASSERT_EQ(cache.vertex_count(), int(mesh.vertex_count()));
        ASSERT_EQ(cache.candidates(), kCandidates);
        const std::vector<Vec3f> dirs = fibonacci_sphere(kCandidates);
        int64_t checked = 0;
        for (int v = 0; v < cache.vertex_count(); ++v) {
            for (int c = 0; c < kCandidates; ++c) {
                const float cos_theta = mesh.normals[v].dot(dirs[c]);
                if (cos_theta <= 0.0f) {
                    ASSERT_FALSE(cache.visible(v, c)) << "below the horizon must be 0";
                } else if (cos_theta > sin_margin) {
                    ASSERT_TRUE(cache.visible(v, c))
                        << "vertex " << v << " candidate " << c << " cos " << cos_theta;
                    ++checked;
                }
            }
            EXPECT_FLOAT_EQ(cache.ambient_occlusion(v), 1.0f) << "vertex " << v;
        }
        // About half the candidates of every vertex were checked.
        EXPECT_GT(checked, int64_t(cache.vertex_count()) * kCandidates * 45 / 100);
    }
}

TEST(VisibilityCache, SecondSphereOccludesExactlyWhereItIs) {
    // Sphere A at the origin, sphere B of the same radius centred 3 r away on +x. A ray from a
    // vertex of A (above its horizon, so A itself never blocks) is blocked iff it hits B's
    // facets, which lie between B's inner radius and r. Rays passing inside that shell's
    // uncertainty band are skipped.
    const float r = 0.1f;
    const Vec3f cb(3.0f * r, 0.0f, 0.0f);
    const Mesh a = finalized(make_uv_sphere(r, 64, 32));
    const Mesh b = make_icosphere(r, 4);
    const Mesh mesh = finalized(merged(a, b, cb));
    const float r_in_b = inner_radius(b);
    const RayScene scene(mesh);
    const VisibilityCache cache = build_visibility_cache(scene, mesh, kCandidates);
    const std::vector<Vec3f> dirs = fibonacci_sphere(kCandidates);
    const float sin_margin = std::sin(kTangentMarginDeg * float(kPi) / 180.0f);
    int64_t blocked = 0, open = 0;
    for (int v = 0; v < int(a.vertex_count()); ++v) {
        const Vec3f& p = mesh.positions[v];
        const Vec3f& n = mesh.normals[v];
        for (int c = 0; c < kCandidates; ++c) {
            if (n.dot(dirs[c]) <= sin_margin) continue;
            const bool hits_outer = ray_hits_sphere(p, dirs[c], cb, r * 1.0001f);
            const bool hits_inner = ray_hits_sphere(p, dirs[c], cb, r_in_b);
            if (hits_inner) {
                EXPECT_FALSE(cache.visible(v, c)) << "vertex " << v << " candidate " << c;
                ++blocked;
            } else if (!hits_outer) {
                EXPECT_TRUE(cache.visible(v, c)) << "vertex " << v << " candidate " << c;
                ++open;
            }
        }
    }
    EXPECT_GT(blocked, 1000);
    EXPECT_GT(open, 100000);

    // Cosine-weighted accessibility at A's point facing B: B subtends a cap of half-angle
    // alpha = asin(r / 2r) = 30 degrees around the normal, which blocks sin^2(alpha) = 1/4 of
    // the cosine-weighted hemisphere. The 800-point quadrature resolves the cap to ~0.02.
    constexpr float kQuadratureTol = 0.03f;
    int facing = -1;
    for (int v = 0; v < int(a.vertex_count()); ++v)
        if ((mesh.positions[v] - Vec3f(r, 0, 0)).norm() < 1e-6f) facing = v;
    ASSERT_GE(facing, 0) << "a 64 x 32 UV sphere has a vertex at (r, 0, 0)";
    EXPECT_NEAR(cache.ambient_occlusion(facing), 0.75f, kQuadratureTol);
    // Its antipode sees nothing.
    int away = -1;
    for (int v = 0; v < int(a.vertex_count()); ++v)
        if ((mesh.positions[v] - Vec3f(-r, 0, 0)).norm() < 1e-6f) away = v;
    ASSERT_GE(away, 0);
    EXPECT_FLOAT_EQ(cache.ambient_occlusion(away), 1.0f);
}

TEST(VisibilityCache, InterpolatesBarycentricallyAndCountsBits) {
    VisibilityCache cache(std::vector<Vec3f>(3, Vec3f(0, 1, 0)), 130);
    EXPECT_EQ(cache.words_per_vertex(), 3);
    cache.set_visible(0, 129, true);
    cache.set_visible(1, 129, true);
    cache.set_visible(2, 5, true);
    const Vec3i tri(0, 1, 2);
    EXPECT_FLOAT_EQ(cache.interpolated(tri, Vec3f(0.2f, 0.3f, 0.5f), 129), 0.5f);
    EXPECT_FLOAT_EQ(cache.interpolated(tri, Vec3f(0.2f, 0.3f, 0.5f), 5), 0.5f);
    EXPECT_FLOAT_EQ(cache.interpolated(tri, Vec3f(1, 0, 0), 129), 1.0f);
    EXPECT_FLOAT_EQ(cache.interpolated(tri, Vec3f(0.2f, 0.3f, 0.5f), 64), 0.0f);
    EXPECT_EQ(cache.visible_count(0), 1);
    cache.set_visible(0, 129, false);
    EXPECT_EQ(cache.visible_count(0), 0);
    // Bit layout: candidate 129 of vertex 1 is bit 1 of the vertex's third word.
    EXPECT_EQ(cache.vertex_words(1)[2], uint64_t(1) << 1);
}

TEST(VisibilityCache, RawWordsRoundTripAndAreValidated) {
    const Mesh mesh =
        finalized(merged(make_icosphere(0.1f, 2), make_icosphere(0.1f, 2), Vec3f(0.25f, 0, 0)));
    const RayScene scene(mesh);
    const VisibilityCache cache = build_visibility_cache(scene, mesh, 100);
    const std::vector<uint64_t> words(cache.words().begin(), cache.words().end());
    const VisibilityCache back = VisibilityCache::from_words(mesh.normals, 100, words);
    for (int v = 0; v < cache.vertex_count(); ++v) {
        EXPECT_EQ(back.visible_count(v), cache.visible_count(v));
        EXPECT_FLOAT_EQ(back.ambient_occlusion(v), cache.ambient_occlusion(v));
    }
    std::vector<uint64_t> short_words(words.begin(), words.end() - 1);
    EXPECT_THROW(VisibilityCache::from_words(mesh.normals, 100, short_words, "cache.bin"), Error);
    std::vector<uint64_t> stray = words;
    stray[1] |= uint64_t(1) << 63;  // candidate 127 does not exist when N = 100
    EXPECT_THROW(VisibilityCache::from_words(mesh.normals, 100, stray, "cache.bin"), Error);
    EXPECT_THROW(VisibilityCache(mesh.normals, 0), Error);
}

TEST(VisibilityCache, BuildIsDeterministicAcrossThreadCounts) {
    const Mesh mesh = finalized(merged(make_uv_sphere(0.1f, 24, 12),
                                       make_slab(Vec3f(0.5f, 0.02f, 0.5f)), Vec3f(0, -0.12f, 0)));
    const RayScene scene(mesh);
    const VisibilityCache all = build_visibility_cache(scene, mesh, 256);
    VisibilityCache one;
    {
        ThreadLimit limit(1);
        one = build_visibility_cache(scene, mesh, 256);
    }
    ASSERT_EQ(all.words().size(), one.words().size());
    EXPECT_TRUE(std::equal(all.words().begin(), all.words().end(), one.words().begin()));
    // The slab under the sphere shadows the sphere's lower vertices.
    int shadowed = 0;
    for (int v = 0; v < int(mesh.vertex_count()); ++v) shadowed += all.ambient_occlusion(v) < 0.99f;
    EXPECT_GT(shadowed, 10);
}

}  // namespace
}  // namespace lsf
