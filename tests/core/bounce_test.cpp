// The bounce cache and the incoming bounce radiance (core/bounce.h): nothing on a convex body,
// the analytic quarter sphere at the foot of a wall, linearity, thread independence, bad input.
#include "core/bounce.h"

#include "core/error.h"
#include "core/parallel.h"
#include "core/procedural_mesh.h"
#include "core/raycast.h"
#include "core/sh.h"
#include "core/visibility.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

namespace lsf {
namespace {

Mesh finalize(Mesh m) {
    AssetReport report;
    finalize_mesh(m, report, "test");
    return m;
}

// A 1 m floor (y = 0, normal +y) with a 1 m wall along its x = -0.5 edge (normal +x).
Mesh floor_and_wall() {
    Mesh floor = make_plane(1.0f, 1.0f, 50);
    const Mesh wall = make_plane(1.0f, 1.0f, 50);
    const int base = int(floor.positions.size());
    for (size_t i = 0; i < wall.positions.size(); ++i) {
        const Vec3f p = wall.positions[i];  // (x, 0, z) in [-0.5, 0.5]^2 -> (-0.5, x + 0.5, z)
        floor.positions.emplace_back(-0.5f, p.x() + 0.5f, p.z());
        floor.normals.emplace_back(1.0f, 0.0f, 0.0f);
        floor.uvs.push_back(wall.uvs[i]);
    }
    for (const Vec3i& t : wall.triangles) {
        // The rotation maps +y to +x but flips the winding's side: swap two corners.
        floor.triangles.emplace_back(t[0] + base, t[2] + base, t[1] + base);
    }
    floor.tangents.clear();
    return finalize(std::move(floor));
}

TEST(Bounce, AConvexBodyReceivesNothing) {
    const Mesh m = finalize(make_icosphere(0.1f, 3));
    const RayScene scene(m);
    const VisibilityCache cache = build_visibility_cache(scene, m, 400);
    const BounceCache b = build_bounce_cache(scene, m, cache, 1);
    EXPECT_EQ(b.vertex_count(), int(m.positions.size()));
    EXPECT_EQ(b.hits(), 0);
    const std::vector<Vec3f> L(m.positions.size(), Vec3f::Ones());
    for (const BounceSh& s : bounce_radiance_sh(b, m, cache.directions(), L))
        for (float c : s) EXPECT_EQ(c, 0.0f);
}

// The SH of L arriving at p from the wall (x = -0.5, y in [0, 1], z in [-0.5, 0.5]) by
// integration over the wall's area: dw = |d . n_w| dA / r^2, on a 400 x 400 grid.
std::array<double, 4> wall_sh(const Vec3f& p) {
    std::array<double, 4> c{};
    constexpr int kCells = 400;
    const double dA = 1.0 / (double(kCells) * kCells);
    for (int i = 0; i < kCells; ++i)
        for (int j = 0; j < kCells; ++j) {
            const Vec3d q(-0.5, (i + 0.5) / kCells, -0.5 + (j + 0.5) / kCells);
            const Vec3d r = q - p.cast<double>();
            const double r2 = r.squaredNorm();
            const Vec3d d = r / std::sqrt(r2);
            const double dw = std::abs(d.x()) * dA / r2;
            const std::array<double, 4> Y = sh_basis<4>(d);
            for (int k = 0; k < 4; ++k) c[size_t(k)] += Y[size_t(k)] * dw;
        }
    return c;
}

TEST(Bounce, TheFootOfAWallSeesTheWall) {
    const Mesh m = floor_and_wall();
    const RayScene scene(m);
    const VisibilityCache cache = build_visibility_cache(scene, m, 800);
    const BounceCache b = build_bounce_cache(scene, m, cache, 1);
    // Every surface sends L = (1, 2, 3). A floor point next to the wall sees it over nearly the
    // quarter sphere x < 0, y > 0: c_00 -> Y00 pi L, c_x -> -Y1 (pi / 2) L, c_y -> Y1 (pi / 2) L,
    // less what lies beyond the wall's edges (wall_sh integrates that exactly).
    const Vec3f L(1.0f, 2.0f, 3.0f);
    const std::vector<Vec3f> out(m.positions.size(), L);
    const std::vector<BounceSh> sh = bounce_radiance_sh(b, m, cache.directions(), out);
    int checked = 0;
    for (size_t v = 0; v < m.positions.size(); ++v) {
        const Vec3f p = m.positions[v];
        // Floor vertices 2-4 cm from the wall, away from its ends.
        if (std::abs(p.y()) > 1e-6f || p.x() < -0.48f || p.x() > -0.46f || std::abs(p.z()) > 0.2f)
            continue;
        const std::array<double, 4> w = wall_sh(p);
        EXPECT_GT(w[0], 0.9 * kShY00 * kPi);  // nearly the quarter sphere
        for (int ch = 0; ch < 3; ++ch)
            for (int k = 0; k < 4; ++k) {
                // ~200 of the 800 Fibonacci directions fall on the wall: a few percent of the
                // quarter sphere's coefficients.
                EXPECT_NEAR(sh[v][size_t(k * 3 + ch)], w[size_t(k)] * L[ch],
                            0.03 * kShY00 * kPi * L[ch])
                    << "k " << k << " at " << p.transpose();
            }
        ++checked;
    }
    EXPECT_GT(checked, 10);
    // A stride casts fewer rays for the same estimate, up to the coarser quadrature.
    const BounceCache b4 = build_bounce_cache(scene, m, cache, 4);
    EXPECT_LT(b4.hits() * 3, b.hits());
    const std::vector<BounceSh> sh4 = bounce_radiance_sh(b4, m, cache.directions(), out);
    double sum = 0.0, sum4 = 0.0;
    for (size_t v = 0; v < sh.size(); ++v) sum += sh[v][0], sum4 += sh4[v][0];
    EXPECT_NEAR(sum4 / sum, 1.0, 0.05);
}

TEST(Bounce, IsLinearAndTheSameForAnyThreadCount) {
    const Mesh m = floor_and_wall();
    const RayScene scene(m);
    const VisibilityCache cache = build_visibility_cache(scene, m, 200);
    BounceCache one, two;
    {
        ThreadLimit limit(1);
        one = build_bounce_cache(scene, m, cache, 2);
    }
    {
        ThreadLimit limit(2);
        two = build_bounce_cache(scene, m, cache, 2);
    }
    EXPECT_EQ(one.offsets, two.offsets);
    EXPECT_EQ(one.candidate, two.candidate);
    EXPECT_EQ(one.triangle, two.triangle);
    std::vector<Vec3f> L(m.positions.size());
    for (size_t v = 0; v < L.size(); ++v) L[v] = Vec3f(0.5f + m.positions[v].y(), 1.0f, 0.2f);
    std::vector<Vec3f> L3 = L;
    for (Vec3f& x : L3) x *= 3.0f;
    const std::vector<BounceSh> a = bounce_radiance_sh(one, m, cache.directions(), L);
    const std::vector<BounceSh> a3 = bounce_radiance_sh(one, m, cache.directions(), L3);
    for (size_t v = 0; v < a.size(); ++v)
        for (int k = 0; k < kBounceShCount; ++k)
            EXPECT_NEAR(a3[v][size_t(k)], 3.0f * a[v][size_t(k)],
                        1e-5f + 1e-5f * std::abs(a3[v][size_t(k)]));
}

TEST(Bounce, RejectsBadInput) {
    const Mesh m = finalize(make_plane(0.1f, 0.1f, 2));
    const RayScene scene(m);
    const VisibilityCache cache = build_visibility_cache(scene, m, 64);
    EXPECT_THROW(build_bounce_cache(scene, m, cache, 0), Error);
    const Mesh other = finalize(make_plane(0.1f, 0.1f, 3));
    EXPECT_THROW(build_bounce_cache(scene, other, cache, 1), Error);
    const BounceCache b = build_bounce_cache(scene, m, cache, 1);
    const std::vector<Vec3f> short_L(2, Vec3f::Ones());
    EXPECT_THROW(bounce_radiance_sh(b, m, cache.directions(), short_L), Error);
}

}  // namespace
}  // namespace lsf
