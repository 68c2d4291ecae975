// HDRIs at the edges of the number line (bench/stress_cases.h) through the loader's bad pixel
// policy (core/image.h), the SkyDome and the lighting tokens: every usable map loads finite and
// keeps its energy; every unusable one is a clear error naming the file.
#include "bench/stress_cases.h"
#include "core/distribution.h"
#include "core/error.h"
#include "core/fibonacci.h"
#include "model/lighting.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

namespace lsf::stress {
namespace {

constexpr int kW = 32, kH = 16;

// Half rounds a float to +Inf from this value up (65504 + half an ulp of 32).
constexpr float kHalfOverflow = 65520.0f;

EnvMap load(const HdriCase& c, ImageLoadReport* report = nullptr) {
    return load_hdri_case(c, test::temp_dir() / "maps", report);
}

float max_pixel(const EnvMap& env) {
    float m = 0.0f;
    for (float v : env.image().pixels) m = std::max(m, v);
    return m;
}

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

TEST(HdriStress, UsableMapsLoadFiniteAndUnusableOnesAreClearErrors) {
    for (const HdriCase& c : hdri_cases(kW, kH)) {
        SCOPED_TRACE(c.name);
        if (c.unusable) {
            const std::string msg = error_of([&] { load(c); });
            EXPECT_NE(msg.find(c.name + ".exr"), std::string::npos) << msg;
            EXPECT_NE(msg.find("nothing usable"), std::string::npos) << msg;
            continue;
        }
        const EnvMap env = load(c);
        for (float v : env.image().pixels) {
            ASSERT_TRUE(std::isfinite(v));
            ASSERT_GE(v, 0.0f);
            ASSERT_LE(v, kMaxImageValue);
        }
        const Vec3d e = env.energy();
        EXPECT_TRUE(e.allFinite());
    }
}

TEST(HdriStress, BadPixelsAreZeroedOrClampedAndCounted) {
    const HdriCase c = hdri_case("bad_pixels", kW, kH);
    // The case's pattern: NaN, +Inf, -Inf in one channel (whole pixel zeroed in a float file),
    // then a negative channel, then a pixel negative in every channel (channels clamped).
    int64_t nonfinite = 0, negative = 0;
    for (int64_t p = 0; p < c.image.pixel_count(); ++p) {
        if (p % 37 == 5 || p % 41 == 7 || p % 43 == 11)
            ++nonfinite;
        else if (p % 47 == 13 || p % 53 == 17)
            ++negative;
    }
    ImageLoadReport report;
    const EnvMap env = load(c, &report);
    EXPECT_EQ(report.nonfinite_pixels, nonfinite);
    EXPECT_EQ(report.negative_pixels, negative);
    EXPECT_EQ(report.saturated_pixels, 0);
    EXPECT_EQ(report.first_bad_x, 5);
    EXPECT_EQ(report.first_bad_y, 0);
    for (int64_t p = 0; p < c.image.pixel_count(); ++p) {
        const int x = int(p % kW), y = int(p / kW);
        const Vec3f got = env.image().rgb_at(x, y), raw = c.image.rgb_at(x, y);
        if (p % 37 == 5 || p % 41 == 7 || p % 43 == 11) {
            EXPECT_EQ(got, Vec3f::Zero()) << "pixel " << p;
        } else {
            for (int k = 0; k < 3; ++k) EXPECT_EQ(got[k], std::max(raw[k], 0.0f)) << "pixel " << p;
        }
    }
}

TEST(HdriStress, HalfOverflowSaturatesAt65504InsteadOfLosingTheSun) {
    // 256 x 128: a pixel of 1.4 degrees is 11% sun, 1.1e5, past what half holds.
    constexpr int W = 256, H = 128;
    for (const char* name : {"sun_1e6_half", "range_half"}) {
        SCOPED_TRACE(name);
        const HdriCase c = hdri_case(name, W, H);
        int64_t overflowing = 0;
        for (int64_t p = 0; p < c.image.pixel_count(); ++p)
            overflowing += c.image.pixels[size_t(p * 3)] >= kHalfOverflow ||
                           c.image.pixels[size_t(p * 3 + 1)] >= kHalfOverflow ||
                           c.image.pixels[size_t(p * 3 + 2)] >= kHalfOverflow;
        ASSERT_GT(overflowing, 0);
        ImageLoadReport report;
        const EnvMap env = load(c, &report);
        EXPECT_EQ(report.saturated_pixels, overflowing);
        EXPECT_EQ(report.nonfinite_pixels, 0);
        EXPECT_EQ(max_pixel(env), kHalfMax);
    }
    // The saturated sun is still the brightest light, where the sun is.
    const EnvMap sun = load(hdri_case("sun_1e6_half", W, H));
    const EnvMap reference = load(hdri_case("sun_1e6", W, H));
    const LightSet a = build_skydome(sun), b = build_skydome(reference);
    ASSERT_GT(a.size(), 0u);
    ASSERT_GT(b.size(), 0u);
    EXPECT_GT(a.directions[0].dot(b.directions[0]), std::cos(kPi / H));
}

TEST(HdriStress, ValuesBeyondTheLimitAreClampedTo1e18) {
    const HdriCase c = hdri_case("float_max", kW, kH);
    ImageLoadReport report;
    const EnvMap env = load(c, &report);
    EXPECT_EQ(report.saturated_pixels, (c.image.pixel_count() + 9) / 10);
    EXPECT_EQ(max_pixel(env), kMaxImageValue);
    EXPECT_TRUE(env.energy().allFinite());
    // The limit holds for the scale too: a scale that would push a pixel past it is an error.
    EnvMap scaled = env;
    EXPECT_THROW(scaled.set_scale(10.0f), Error);
    EXPECT_NO_THROW(scaled.set_scale(0.5f));
}

TEST(HdriStress, StrictRejectsEverySanitisedMap) {
    ImageLoadOptions strict;
    strict.strict = true;
    for (const char* name : {"bad_pixels", "range_half", "float_max"}) {
        const HdriCase c = hdri_case(name, kW, kH);
        const auto dir = test::temp_dir();
        load_hdri_case(c, dir);  // writes the file
        const auto path = dir / (c.name + ".exr");
        const std::string msg = error_of([&] { EnvMap::load(path, 0.0f, 1.0f, strict); });
        EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
        EXPECT_NE(msg.find("--strict"), std::string::npos) << msg;
    }
}

TEST(HdriStress, HdrAndFloatExrGiveTheSameEnergy) {
    // Radiance RGBE keeps ~1% per pixel; the 1e6 sun must survive it.
    const EnvMap hdr = load(hdri_case("sun_1e6_hdr", kW, kH));
    const EnvMap exr = load(hdri_case("sun_1e6", kW, kH));
    constexpr double kRgbeRelTol = 1.0 / 128.0;  // one step of an 8-bit mantissa
    for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(hdr.energy()[k], exr.energy()[k], kRgbeRelTol * exr.energy()[k]) << k;
}

TEST(SkyDomeStress, FiniteAndKeepsTheEnergyOnEveryMapInBothModes) {
    for (const HdriCase& c : hdri_cases(kW, kH)) {
        if (c.unusable) continue;
        const EnvMap env = load(c);
        for (const IntensityMode mode : {IntensityMode::EnergyKeeping, IntensityMode::PaperClip}) {
            SCOPED_TRACE(c.name + (mode == IntensityMode::PaperClip ? " paper clip" : ""));
            SkyDomeSettings s;
            s.intensity_mode = mode;
            const LightSet lights = build_skydome(env, s);
            const LightSetCheck check = check_light_set(env, lights);
            EXPECT_TRUE(check.finite) << check.problem;
            EXPECT_LE(check.energy_rel_error, kSkyDomeEnergyRelTol)
                << "map " << luminance(check.map_energy) << " lights "
                << luminance(check.light_energy) << " residual " << luminance(check.residual_energy)
                << " clipped " << check.clipped_fraction;
            EXPECT_EQ(lights.stats.empty_cells, 0);
        }
    }
}

TEST(SkyDomeStress, BlackMapHasNoLightsAndZeroResidual) {
    const LightSet lights = build_skydome(load(hdri_case("black", kW, kH)));
    EXPECT_EQ(lights.size(), 0u);
    EXPECT_EQ(lights.residual_energy(), Vec3d::Zero());
}

TEST(SkyDomeStress, ASinglePixelBecomesLightsThatCarryAllItsEnergy) {
    // The 11 x 11 degree pixel spans a few Voronoi cells (~7 degrees). The cells holding a large
    // part of it are hot: centroid lights inside the pixel. The others are kept at their
    // candidate direction. Together they carry all its energy.
    const HdriCase c = hdri_case("single_pixel_1e8", kW, kH);
    const EnvMap env = load(c);
    const LightSet lights = build_skydome(env);
    ASSERT_GE(lights.size(), 1u);
    EXPECT_GE(lights.stats.centroid_lights, 1);
    EXPECT_NEAR(luminance(lights.light_energy()), luminance(env.energy()),
                kSkyDomeEnergyRelTol * luminance(env.energy()));
    const Vec3f centre = env.pixel_direction(kW / 3, kH / 3);
    const double half_diagonal =
        0.5 * std::hypot(kTwoPi / kW * std::sin(kPi * (kH / 3 + 1) / kH), kPi / kH);
    int centroids = 0;
    for (size_t k = 0; k < lights.size(); ++k) {
        const Vec3f candidate = fibonacci_direction(lights.candidate_index[k], 800);
        if (lights.directions[k] == candidate) continue;
        ++centroids;
        EXPECT_GT(lights.directions[k].dot(centre), std::cos(half_diagonal)) << "light " << k;
    }
    EXPECT_EQ(centroids, lights.stats.centroid_lights);
}

TEST(LightingStress, TokensAndEnergyNormaliserFiniteOnEveryMap) {
    for (const HdriCase& c : hdri_cases(kW, kH)) {
        if (c.unusable) continue;
        SCOPED_TRACE(c.name);
        const EnvMap env = load(c);
        const PreparedLighting P = prepare_lighting(env);
        EXPECT_DOUBLE_EQ(P.energy, luminance(env.energy()));
        EXPECT_TRUE(std::isfinite(P.inv_energy));
        EXPECT_TRUE(std::isfinite(P.field_scale()));
        for (const auto* v : {&P.env_tokens, &P.light_tokens, &P.env_weights, &P.light_weights})
            for (float x : *v) ASSERT_TRUE(std::isfinite(x));
    }
}

TEST(EnvSamplerStress, SamplesCarryFinitePositivePdfsOnEveryMap) {
    for (const HdriCase& c : hdri_cases(kW, kH)) {
        if (c.unusable) continue;
        SCOPED_TRACE(c.name);
        const EnvMap env = load(c);
        const EnvSampler sampler(env);
        for (int i = 0; i < 256; ++i) {
            const Vec2f u((i + 0.5f) / 256.0f, std::fmod(0.618034f * i, 1.0f));
            const EnvSampler::Sample s = sampler.sample(u);
            ASSERT_TRUE(s.wi.allFinite());
            ASSERT_TRUE(std::isfinite(s.pdf));
            ASSERT_TRUE(s.radiance.allFinite());
            if (s.pdf > 0.0f) {
                // pdf(wi) re-derives sin(theta) from wi: float rounding of the direction only.
                EXPECT_NEAR(sampler.pdf(s.wi) / s.pdf, 1.0f, 1e-3f) << i;
            }
        }
    }
}

TEST(EvalEnergy, MatchesThePixelSumOnSmoothMapsAndIsExactOnConstantOnes) {
    // The probe's reference integral: on a constant map eval is the constant.
    const EnvMap one = EnvMap::constant(Vec3f(1.0f, 2.0f, 3.0f));
    for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(eval_energy(one)[k], 4.0 * kPi * (k + 1), 1e-6 * 4.0 * kPi * (k + 1));
    // A smooth map: bilinear and piecewise constant agree to the map's curvature.
    // The map is linear in v, so the two differ only by the midpoint rule of each row and the
    // clamped polar half-rows (~3e-3 of the sphere).
    constexpr double kSmoothRelTol = 1e-3;
    const EnvMap sky(hdri_case("column_1x16", kW, kH).image);
    for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(eval_energy(sky)[k], sky.energy()[k], kSmoothRelTol * sky.energy()[k]) << k;
}

}  // namespace
}  // namespace lsf::stress
