// The GGX-prefiltered environment (core/specular_map.h): a constant map stays constant, every
// level keeps the map's energy, a level equals a brute-force lobe integral of the map, rotation
// follows the map, and the roughness derivative is the Jet's.
#include "core/specular_map.h"

#include "core/fibonacci.h"
#include "core/shading/ggx.h"
#include "env_fixtures.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cstdio>

namespace lsf {
namespace {

// A smooth sky with a bright disc of 8 degrees: detail at the scale the rough levels blur.
Vec3f disc_sky(const Vec3f& d) {
    const Vec3f s = Vec3f(0.3f, 0.6f, -0.74f).normalized();
    const float in = d.dot(s) > std::cos(8.0f * float(kPi) / 180.0f) ? 1.0f : 0.0f;
    return test::sky_radiance(d) + in * Vec3f(40.0f, 30.0f, 20.0f);
}

// The definition of level l at r, by brute force: GGX half-vectors (normal incidence) reading
// the full-resolution map, weighted by (r . w)+.
Vec3d lobe_mean(const EnvMap& env, const Vec3f& r, double alpha, int n) {
    Vec3f t, b;
    orthonormal_basis(r, t, b);
    Vec3d sum = Vec3d::Zero();
    double wsum = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const double u1 = (i + 0.5) / n, u2 = (j + 0.5) / n;
            const double c2 = (1 - u1) / (1 + (alpha * alpha - 1) * u1);
            const double ch = std::sqrt(c2), sh = std::sqrt(1 - c2), phi = kTwoPi * u2;
            const Vec3d h = sh * std::cos(phi) * t.cast<double>() +
                            sh * std::sin(phi) * b.cast<double>() + ch * r.cast<double>();
            const Vec3d w = 2 * ch * h - r.cast<double>();
            const double weight = w.dot(r.cast<double>());
            if (weight <= 0) continue;
            sum += weight * env.eval(w.normalized().cast<float>()).cast<double>();
            wsum += weight;
        }
    return sum / wsum;
}

TEST(SpecularMap, ConstantMapIsConstantAtEveryLevel) {
    const Vec3f L(0.7f, 1.3f, 2.0f);
    const SpecularMap m = SpecularMap::build(EnvMap::constant(L));
    ASSERT_FALSE(m.empty());
    for (int k = 0; k < 50; ++k) {
        const Vec3f r = fibonacci_direction(k, 50);
        for (double rough : {0.0, 0.13, 0.5, 0.77, 1.0}) {
            const Vec3d P = m.eval(r, rough);
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(P[c], L[c], 1e-5 * L[c]) << rough;
        }
    }
    EXPECT_TRUE(SpecularMap::build(EnvMap()).empty());
    EXPECT_EQ(SpecularMap().eval(Vec3f(0, 1, 0), 0.5), Vec3d::Zero());
}

// A normalised, nearly symmetric kernel moves light around the sphere but keeps its integral;
// measured within 0.6% at every level for this map (the estimator's and the bilinear reads').
constexpr double kEnergyRelTol = 0.02;

TEST(SpecularMap, EveryLevelKeepsTheMapsEnergy) {
    // A map larger than level 0 and one smaller (whose levels shrink with it).
    for (int W : {512, 64}) {
        const EnvMap env = test::map_from_function(W, W / 2, disc_sky);
        const SpecularMap m = SpecularMap::build(env);
        const Vec3d E = env.energy();
        EXPECT_EQ(m.level(0).height(), std::min(W / 2, 128));
        for (int l = 0; l < SpecularMap::kLevels; ++l) {
            const Vec3d El = m.level(l).energy();
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(El[c], E[c], kEnergyRelTol * E[c])
                    << "map " << W << " level " << l << " channel " << c;
        }
    }
}

// Against the brute-force lobe mean of the full map at directions on, at the edge of and away
// from the disc: the prefiltered reads (a texel per sample's share of the lobe) blur a little
// more than the lobe, and the lobe's tails 20 degrees from a disc 40x the sky are where the
// estimate is hardest (64 samples per texel were 14% low there). Measured worst 4.0% (5.7%
// with a frame per texel instead of one per row).
constexpr double kLobeRelTol = 0.08;

TEST(SpecularMap, LevelsAreTheLobeMeanOfTheMap) {
    const EnvMap env = test::map_from_function(1024, 512, disc_sky, 25.0f);
    const SpecularMap m = SpecularMap::build(env);
    const Vec3f s = rotate_y(Vec3f(0.3f, 0.6f, -0.74f).normalized(), 25.0f);  // the disc, world
    Vec3f t, b;
    orthonormal_basis(s, t, b);
    double worst = 0;
    for (int l = 1; l < SpecularMap::kLevels; ++l) {
        const double rough = SpecularMap::rough_of_level(l);
        for (double deg : {0.0, 8.0, 20.0, 45.0}) {
            const double a = deg * kPi / 180.0;
            const Vec3f r = (std::cos(float(a)) * s + std::sin(float(a)) * t).normalized();
            const Vec3d ref = lobe_mean(env, r, std::max(rough * rough, 1e-3), 400);
            const Vec3d P = m.eval(r, rough);
            for (int c = 0; c < 3; ++c) {
                EXPECT_NEAR(P[c], ref[c], kLobeRelTol * ref[c])
                    << "level " << l << " at " << deg << " deg, channel " << c;
                worst = std::max(worst, std::abs(P[c] - ref[c]) / ref[c]);
            }
        }
    }
    std::printf("SpecularMap vs lobe mean: worst relative error %.3f\n", worst);
}

TEST(SpecularMap, RotationFollowsTheMap) {
    // A smooth map without symmetry about +Y, so that a turn about it shows.
    auto f = [](const Vec3f& d) {
        return Vec3f(1.0f + 0.6f * d.x() + 0.3f * d.x() * d.z(), 1.0f + 0.5f * d.z(),
                     1.2f - 0.4f * d.x() + 0.3f * d.y());
    };
    const SpecularMap ma = SpecularMap::build(test::map_from_function(256, 128, f, 0.0f));
    const SpecularMap mb = SpecularMap::build(test::map_from_function(256, 128, f, 90.0f));
    for (int k = 0; k < 20; ++k) {
        const Vec3f r = fibonacci_direction(k, 20);
        const Vec3d pa = ma.eval(r, 0.6), pb = mb.eval(rotate_y(r, 90.0f), 0.6);
        // The sample patterns turn with the frame, not with the map: 0.1% apart at most here.
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(pa[c], pb[c], 2e-3 * pa[c]) << k;
        // and the turn is visible: the same direction in the two maps differs
        if (k == 3) EXPECT_GT((ma.eval(r, 0.6) - mb.eval(r, 0.6)).norm(), 0.05);
    }
}

TEST(SpecularMap, RoughnessDerivativeIsTheJets) {
    const SpecularMap m = SpecularMap::build(test::map_from_function(256, 128, disc_sky));
    using J = ceres::Jet<double, 1>;
    const Vec3f r = Vec3f(0.2f, 0.7f, -0.6f).normalized();
    for (double rough : {0.1, 0.33, 0.9}) {
        Vec3d d;
        const Vec3d v = m.eval(r, rough, &d);
        const Vec3<J> j = m.eval(r, J(rough, 0));
        for (int c = 0; c < 3; ++c) {
            EXPECT_DOUBLE_EQ(j[c].a, v[c]);
            EXPECT_NEAR(j[c].v[0], d[c], 1e-9 * std::max(1.0, std::abs(d[c])));
        }
    }
    // Clamped outside [0, 1]: no gradient.
    Vec3d d;
    m.eval(r, 1.2, &d);
    EXPECT_EQ(d, Vec3d::Zero());
}

}  // namespace
}  // namespace lsf
