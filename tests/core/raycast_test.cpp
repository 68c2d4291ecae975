#include "core/raycast.h"

#include "core/error.h"
#include "core/procedural_mesh.h"

#include <gtest/gtest.h>

#include <random>

namespace lsf {
namespace {

// Float round-off of a ray-triangle distance at ~1 m scales: a few ULPs of t.
constexpr float kDistanceEps = 1e-5f;

Vec3f random_unit(std::mt19937& rng) {
    std::normal_distribution<float> g;
    Vec3f v;
    do v = Vec3f(g(rng), g(rng), g(rng));
    while (v.norm() < 1e-3f);
    return v.normalized();
}

// First intersection t of o + t d (unit d) with the sphere |x| = r, or -1 on a miss.
float sphere_t(const Vec3f& o, const Vec3f& d, float r) {
    const double b = o.cast<double>().dot(d.cast<double>());
    const double c = o.cast<double>().squaredNorm() - double(r) * r;
    const double disc = b * b - c;
    if (disc < 0) return -1.0f;
    return float(-b - std::sqrt(disc));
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
    return r_in;
}

struct SphereScene {
    float r = 0.5f;
    Mesh mesh = make_icosphere(0.5f, 5);
    RayScene scene{mesh};
    float r_in = inner_radius(mesh);
};

TEST(RayScene, HitsAgreeWithAnalyticSphere) {
    const SphereScene s;
    ASSERT_GT(s.r_in, 0.999f * s.r);  // 20480 facets: the shell is thin
    std::mt19937 rng(7);
    int hits = 0, misses = 0;
    for (int i = 0; i < 4000; ++i) {
        // From a random point at distance 2 r aimed near the sphere (some rays miss).
        Ray ray;
        ray.o = 2.0f * s.r * random_unit(rng);
        const Vec3f target = 1.2f * s.r * random_unit(rng);
        ray.d = (target - ray.o).normalized();
        const Hit h = s.scene.intersect(ray);
        const float t_outer = sphere_t(ray.o, ray.d, s.r);
        const float t_inner = sphere_t(ray.o, ray.d, s.r_in);
        if (t_inner > 0.0f) {
            // Must hit, between the two spheres.
            ASSERT_TRUE(h.valid()) << "ray " << i;
            EXPECT_GE(h.t, t_outer - kDistanceEps) << "ray " << i;
            EXPECT_LE(h.t, t_inner + kDistanceEps) << "ray " << i;
            const Vec3f p = hit_position(s.mesh, h);
            EXPECT_LT((p - ray.at(h.t)).norm(), kDistanceEps) << "ray " << i;
            EXPECT_GE(p.norm(), s.r_in - kDistanceEps);
            EXPECT_LE(p.norm(), s.r + kDistanceEps);
            // Outward geometric normal, facing the ray; the shading normal is radial.
            EXPECT_GT(h.ng.dot(p.normalized()), 0.999f);
            EXPECT_LT(h.ng.dot(ray.d), 0.0f);
            EXPECT_GT(hit_shading_normal(s.mesh, h).dot(p.normalized()), 0.99999f);
            EXPECT_GE(h.u, 0.0f);
            EXPECT_GE(h.v, 0.0f);
            EXPECT_LE(h.u + h.v, 1.0f + 1e-6f);
            ++hits;
        } else if (t_outer < 0.0f) {
            EXPECT_FALSE(h.valid()) << "ray " << i << " misses the sphere but hit the mesh";
            ++misses;
        }
    }
    EXPECT_GT(hits, 1000);
    EXPECT_GT(misses, 200);
}

TEST(RayScene, UvAtHitMatchesTheSphereParametrisation) {
    const Mesh mesh = make_uv_sphere(1.0f, 64, 32);
    const RayScene scene(mesh);
    std::mt19937 rng(3);
    for (int i = 0; i < 500; ++i) {
        const Vec3f dir = random_unit(rng);
        if (std::abs(dir.y()) > 0.95f) continue;  // longitude ill-conditioned at the poles
        Ray ray{3.0f * dir, -dir};
        const Hit h = scene.intersect(ray);
        ASSERT_TRUE(h.valid());
        const Vec2f uv = hit_uv(mesh, h);
        // v is linear in latitude across a facet to within the facet size (1/32).
        EXPECT_NEAR(uv.y(), std::acos(dir.y()) / float(kPi), 1.0f / 32.0f);
        float u = 0.5f - std::atan2(dir.x(), -dir.z()) / float(kTwoPi);
        u -= std::floor(u);
        const float du = std::abs(uv.x() - u);
        EXPECT_LT(std::min(du, 1.0f - du), 1.0f / 64.0f);
        const Vec4f t = hit_tangent(mesh, h);
        EXPECT_NEAR(t.head<3>().norm(), 1.0f, 1e-5f);
    }
}

TEST(RayScene, OcclusionAgreesWithIntersectAndRespectsTmax) {
    const SphereScene s;
    std::mt19937 rng(11);
    for (int i = 0; i < 2000; ++i) {
        Ray ray;
        ray.o = 2.0f * s.r * random_unit(rng);
        ray.d = (0.8f * s.r * random_unit(rng) - ray.o).normalized();
        const Hit h = s.scene.intersect(ray);
        EXPECT_EQ(s.scene.occluded(ray), h.valid()) << "ray " << i;
        if (!h.valid()) continue;
        Ray shorter = ray;
        shorter.tmax = h.t * 0.999f;
        EXPECT_FALSE(s.scene.occluded(shorter));
        EXPECT_FALSE(s.scene.intersect(shorter).valid());
        Ray later = ray;
        later.tmin = h.t * 1.001f;  // skips the near side, finds the far side
        const Hit far = s.scene.intersect(later);
        ASSERT_TRUE(far.valid());
        EXPECT_GT(far.t, h.t);
        EXPECT_GT(far.ng.dot(ray.d), 0.0f);  // leaving through the back face
    }
    // From inside, every direction is blocked.
    for (int i = 0; i < 200; ++i)
        EXPECT_TRUE(s.scene.occluded(Ray{Vec3f(0.1f, 0, 0), random_unit(rng)}));
}

TEST(RayScene, BatchesMatchSingleRays) {
    const SphereScene s;
    std::mt19937 rng(5);
    std::vector<Ray> rays(3001);  // not a multiple of the chunk or stream size
    for (Ray& r : rays) {
        r.o = 2.0f * s.r * random_unit(rng);
        r.d = (1.2f * s.r * random_unit(rng) - r.o).normalized();
    }
    rays[17].tmax = -1.0f;  // ill-formed: a miss, not an Embree error
    std::vector<Hit> hits(rays.size()), hits_serial(rays.size());
    std::vector<uint8_t> occ(rays.size()), occ_serial(rays.size());
    s.scene.intersect(rays, hits);
    s.scene.intersect_serial(rays, hits_serial);
    s.scene.occluded(rays, occ);
    s.scene.occluded_serial(rays, occ_serial);
    int n_hit = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
        const Hit h = s.scene.intersect(rays[i]);
        EXPECT_EQ(hits[i].prim, h.prim) << i;
        EXPECT_EQ(hits[i].t, h.t) << i;
        EXPECT_EQ(hits_serial[i].prim, h.prim) << i;
        EXPECT_EQ(occ[i], uint8_t(h.valid())) << i;
        EXPECT_EQ(occ_serial[i], uint8_t(h.valid())) << i;
        n_hit += h.valid();
    }
    EXPECT_FALSE(hits[17].valid());
    EXPECT_GT(n_hit, 500);
}

TEST(RayScene, OffsetOriginsAvoidSelfIntersection) {
    // Leaving a convex surface outwards must never hit it again; going inwards must reach the
    // far side, not the facet the ray started on. Exercised at the scale of a face asset and
    // far from the origin, where float spacing is coarse.
    const float kGrazingCos = 0.1f;  // ~5.7 degrees, above the facets' ~4 degree size
    for (const Vec3f& centre : {Vec3f(0, 0, 0), Vec3f(30.0f, -20.0f, 10.0f)}) {
        const float r = 0.1f;
        Mesh mesh = make_icosphere(r, 4);
        for (Vec3f& p : mesh.positions) p += centre;
        const RayScene scene(mesh);
        std::mt19937 rng(13);
        int self_hits = 0, wrong_inward = 0, tested = 0;
        for (int i = 0; i < 3000; ++i) {
            Ray probe{centre + 3.0f * r * random_unit(rng), Vec3f::Zero()};
            probe.d = (centre + 0.5f * r * random_unit(rng) - probe.o).normalized();
            const Hit h = scene.intersect(probe);
            if (!h.valid()) continue;
            ++tested;
            const Vec3f p = hit_position(mesh, h);
            Vec3f d = random_unit(rng);
            if (d.dot(h.ng) < 0) d = -d;
            if (scene.occluded(Ray{offset_ray_origin(p, h.ng, d), d})) ++self_hits;
            const Vec3f din = -d;
            // Inward rays within a facet's angular size (~4 degrees here) of the tangent plane
            // legitimately exit through a neighbouring facet; beyond it they must cross the
            // sphere: the chord from p along din has length 2 r |din . n|.
            if (std::abs(din.dot(h.ng)) < kGrazingCos) continue;
            const Hit back = scene.intersect(Ray{offset_ray_origin(p, h.ng, din), din});
            const float chord = 2.0f * r * std::abs(din.dot(h.ng));
            if (!back.valid() || back.t < 0.5f * chord) ++wrong_inward;
        }
        EXPECT_GT(tested, 2000);
        EXPECT_EQ(self_hits, 0) << "centre " << centre.transpose();
        EXPECT_EQ(wrong_inward, 0) << "centre " << centre.transpose();
    }
}

TEST(OffsetRayOrigin, MovesAlongNormalByAFewUlps) {
    const Vec3f n = Vec3f(1, -2, 0.5f).normalized();
    for (const Vec3f& p : {Vec3f(0, 0, 0), Vec3f(0.01f, -0.02f, 0.0f), Vec3f(0.2f, -0.1f, 0.05f),
                           Vec3f(-50.0f, 120.0f, -3.0f)}) {
        const Vec3f o = offset_ray_origin(p, n);
        const Vec3f delta = o - p;
        EXPECT_GT(delta.dot(n), 0.0f) << p.transpose();
        for (int k = 0; k < 3; ++k)
            if (n[k] != 0.0f) EXPECT_EQ(delta[k] > 0, n[k] > 0) << p.transpose() << " axis " << k;
        // Small against millimetre geometry at the face scale; proportional to |p| far away.
        EXPECT_LT(delta.norm(), 1e-4f * std::max(1.0f, p.norm())) << p.transpose();
    }
    // The 3-argument form flips to the side the direction leaves towards.
    const Vec3f p(0.1f, 0.2f, 0.3f);
    EXPECT_LT((offset_ray_origin(p, n, -n) - p).dot(n), 0.0f);
}

TEST(RayScene, EmptyMeshMissesEverything) {
    const RayScene scene{Mesh{}};
    EXPECT_FALSE(scene.intersect(Ray{Vec3f::Zero(), Vec3f(0, 0, 1)}).valid());
    EXPECT_FALSE(scene.occluded(Ray{Vec3f::Zero(), Vec3f(0, 0, 1)}));
    EXPECT_EQ(scene.triangle_count(), 0u);
}

TEST(RayScene, RejectsOutOfRangeIndices) {
    Mesh m = make_slab(Vec3f(1, 1, 1));
    m.triangles[3][1] = 99;
    EXPECT_THROW(RayScene{m}, Error);
}

TEST(RayScene, MovedSceneStillAnswers) {
    RayScene a(make_slab(Vec3f(1, 1, 1)));
    RayScene b = std::move(a);
    const Hit h = b.intersect(Ray{Vec3f(0, 0, 5), Vec3f(0, 0, -1)});
    ASSERT_TRUE(h.valid());
    EXPECT_NEAR(h.t, 4.5f, kDistanceEps);
    EXPECT_NEAR(h.ng.z(), 1.0f, 1e-6f);
}

}  // namespace
}  // namespace lsf
