// The walk's albedo inversion (datasets-synthetic/slab_albedo.h): the committed table is our
// walk's, it agrees with van de Hulst's closed form for the same quantity, the renewal law for
// the diffuse exit holds against the whole walk, and the inversion round-trips. The path
// tracer's slab and sphere tests (path_tracer_test.cpp) check the same law on the renderer.
#include "datasets-synthetic/slab_albedo.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/shading/fresnel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace lsf::data {
namespace {

// Van de Hulst's approximation of the same quantity (a semi-infinite, isotropically scattering
// medium under diffuse light, no boundary), the inversion the path tracer used before.
double van_de_hulst(double alpha) {
    const double s = std::sqrt(1.0 - alpha);
    return (1.0 - s) * (1.0 - 0.139 * s) / (1.0 + 1.17 * s);
}

// Nodes spread over the table: s = i / 128 for these i from `first` on (the walks' length, and
// so the cost, grows as 1 / s of the smallest).
std::vector<double> spread_nodes(int first = 1) {
    std::vector<double> alpha;
    for (int i : {1, 4, 8, 16, 24, 32, 48, 64, 80, 96, 112, 124, 127}) {
        if (i < first) continue;
        const double s = i / 128.0;
        alpha.push_back(1.0 - s * s);
    }
    return alpha;
}

// A walk's estimate alpha^n lies in [0, 1]: its variance is at most G (1 - G).
double standard_error(double G, int64_t walks) { return std::sqrt(G * (1.0 - G) / walks); }

TEST(SlabAlbedo, KnownValues) {
    EXPECT_EQ(excursion_albedo(1.0), 1.0);  // nothing absorbed: the white furnace
    EXPECT_EQ(excursion_albedo(0.0), 0.0);  // a cosine entry cannot come back unscattered
    EXPECT_EQ(single_scattering_albedo(1.0, 1.4f), 1.0);
    EXPECT_EQ(single_scattering_albedo(0.0, 1.4f), 0.0);
    EXPECT_EQ(walk_exit_reflectance(1.0f), 0.0f);  // index-matched: crossed straight
    EXPECT_FLOAT_EQ(walk_exit_reflectance(1.4f), shading::internal_diffuse_reflectance(1.4f));
    for (double G : {0.1, 0.5, 0.9}) {
        EXPECT_DOUBLE_EQ(slab_albedo_from_excursion(G, 0.0), G);  // no boundary, no change
        EXPECT_NEAR(excursion_albedo_from_slab(slab_albedo_from_excursion(G, 0.53), 0.53), G,
                    1e-12);
    }
    // The boundary keeps half the light inside at ior 1.4, so a mid-grey surface needs a
    // medium that returns 68% per excursion (alpha ~ 0.972, not van de Hulst's 0.933).
    EXPECT_NEAR(excursion_albedo_from_slab(0.5, walk_exit_reflectance(1.4f)), 0.680, 0.001);
    EXPECT_NEAR(single_scattering_albedo(0.5, 1.4f), 0.972, 0.001);
}

TEST(SlabAlbedo, CommittedTableIsOurWalk) {
    // A fresh walk with another seed reproduces the committed table: a stale table (the walk's
    // entry or phase changed without `lsf datagen albedo-table`) moves by far more.
    const std::vector<double> alpha = spread_nodes();
    constexpr int64_t kWalks = 200000;
    const std::vector<double> G = simulate_excursion_albedo(alpha, kWalks, 12345);
    for (size_t i = 0; i < alpha.size(); ++i) {
        const double table = excursion_albedo(alpha[i]);
        // 4.5 standard errors of this run (the table's own, at 16M walks, is 11x smaller).
        EXPECT_NEAR(G[i], table, 4.5 * standard_error(table, kWalks) + 1e-4)
            << "alpha " << alpha[i];
    }
}

TEST(SlabAlbedo, TableAgreesWithVanDeHulst) {
    // The closed form is a fit accurate to a few 1e-3 [slab_albedo.h ref. 2]; measured: at most
    // 0.0021 apart over the whole table (largest near alpha ~ 0.5).
    constexpr double kVanDeHulstTol = 0.003;
    const std::vector<double> alpha = slab_albedo_nodes();
    for (double a : alpha) EXPECT_NEAR(excursion_albedo(a), van_de_hulst(a), kVanDeHulstTol) << a;
}

TEST(SlabAlbedo, TableIsMonotoneFromOneToZero) {
    const std::vector<double>& G = slab_albedo_table();
    ASSERT_EQ(G.size(), size_t(kSlabAlbedoSteps) + 1);
    EXPECT_EQ(G.front(), 1.0);
    EXPECT_EQ(G.back(), 0.0);
    for (size_t i = 1; i < G.size(); ++i) EXPECT_LT(G[i], G[i - 1]) << "node " << i;
}

TEST(SlabAlbedo, RenewalLawMatchesTheWholeWalk) {
    // The whole walk, its internal reflections sampled, against (1 - F) G / (1 - F G) with G
    // from the table: the law is exact for the diffuse exit, so only noise separates them.
    const std::vector<double> alpha = spread_nodes(4);
    constexpr int64_t kWalks = 100000;
    for (double F :
         {double(walk_exit_reflectance(1.4f)), double(walk_exit_reflectance(1.7f)), 0.8}) {
        const std::vector<double> A = simulate_slab_albedo(alpha, F, kWalks, 777);
        for (size_t i = 0; i < alpha.size(); ++i) {
            const double law = slab_albedo_from_excursion(excursion_albedo(alpha[i]), F);
            EXPECT_NEAR(A[i], law, 4.5 * standard_error(law, kWalks) + 2e-4)
                << "F " << F << " alpha " << alpha[i];
        }
    }
}

TEST(SlabAlbedo, InversionRoundTrips) {
    // Invert, then forward, returns A within 0.2% (the bound; measured ~1e-15: the
    // forward map is the table's interpolant, inverted exactly).
    constexpr double kRoundTripRel = 0.002;
    for (float ior : {1.0f, 1.33f, 1.4f, 1.55f, 1.7f, 2.0f}) {
        double prev = -1.0;
        for (int k = 0; k <= 200; ++k) {
            const double A = k / 200.0;
            const double alpha = single_scattering_albedo(A, ior);
            EXPECT_NEAR(slab_albedo(alpha, ior), A, kRoundTripRel * A + 1e-12)
                << "ior " << ior << " A " << A;
            EXPECT_GT(alpha, prev) << "ior " << ior << " A " << A;  // monotone
            prev = alpha;
        }
    }
    // A stronger boundary keeps more light inside: the same A needs less absorption.
    EXPECT_GT(single_scattering_albedo(0.5, 1.55f), single_scattering_albedo(0.5, 1.33f));
}

TEST(SlabAlbedo, WalkIsDeterministicAtAnyThreadCount) {
    const std::vector<double> alpha = {0.5, 0.9, 0.99};
    std::vector<double> one, two;
    {
        ThreadLimit limit(1);
        one = simulate_excursion_albedo(alpha, 20000, 3);
    }
    {
        ThreadLimit limit(2);
        two = simulate_excursion_albedo(alpha, 20000, 3);
    }
    EXPECT_EQ(one, two);
}

TEST(SlabAlbedo, RejectsBadInput) {
    EXPECT_THROW(simulate_excursion_albedo({0.5}, 0, 1), Error);
    EXPECT_THROW(simulate_excursion_albedo({1.5}, 10, 1), Error);
    EXPECT_THROW(simulate_excursion_albedo({std::nan("")}, 10, 1), Error);
    EXPECT_THROW(simulate_slab_albedo({0.5}, 1.0, 10, 1), Error);
    EXPECT_THROW(write_slab_albedo_table("/tmp/x.inc", {0.5, 0.2}, 1, 1), Error);
    // Out-of-range albedos clamp instead of failing inside a render.
    EXPECT_EQ(single_scattering_albedo(1.7, 1.4f), 1.0);
    EXPECT_EQ(single_scattering_albedo(-0.2, 1.4f), 0.0);
}

}  // namespace
}  // namespace lsf::data
