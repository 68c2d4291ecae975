// Prepared lighting (model/lighting.h): the energy normaliser, the token arrays and their
// invariance to the HDRI's scale.
#include "model/lighting.h"

#include "core/error.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>

namespace lsf {
namespace {

EnvMap sky_with_sun(float scale = 1.0f, float rotation = 0.0f) {
    Image img = Image::rgb(64, 32);
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 64; ++x)
            img.set_rgb(x, y, Vec3f(0.3f, 0.4f, 0.6f) * (1.0f - float(y) / 40.0f));
    img.set_rgb(40, 6, Vec3f(5e4f, 4.8e4f, 4.5e4f));
    return EnvMap(img, rotation, scale);
}

TEST(Lighting, TokensOfAUniformGreyEnvironment) {
    const PreparedLighting P = prepare_lighting(EnvMap::constant(Vec3f(2, 2, 2)));
    EXPECT_NEAR(P.energy, 4.0 * kPi * 2.0, 1e-9 * P.energy);  // luminance of 2 over 4 pi sr
    ASSERT_EQ(P.env_token_count(), 100 * 150);
    ASSERT_EQ(P.env_tokens.size(), size_t(100 * 150 * kTokenWidth));
    double weight_sum = 0.0;
    for (int t = 0; t < P.env_token_count(); ++t) {
        const float* row = P.env_tokens.data() + size_t(t) * kTokenWidth;
        EXPECT_NEAR(Vec3f(row[0], row[1], row[2]).norm(), 1.0f, 1e-5f);
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(row[3 + c], std::log1p(1.0f), 1e-5f);  // c = 1
        weight_sum += P.env_weights[size_t(t)];
        EXPECT_NEAR(row[6], P.env_weights[size_t(t)] * P.env_token_count(), 1e-3f);
    }
    EXPECT_NEAR(weight_sum, 1.0, 1e-5);
    // Kept lights: radiance 2 each, so colour 4 pi 2 / E = 1 as well.
    ASSERT_GT(P.light_token_count(), 0);
    for (int k = 0; k < P.light_token_count(); ++k)
        EXPECT_NEAR(P.light_tokens[size_t(k) * kTokenWidth + 3], std::log1p(1.0f), 1e-4f);
}

TEST(Lighting, LinearColourEncoding) {
    LightingSettings s;
    s.colour_encoding = ColourEncoding::Linear;
    s.token_height = 8;
    s.token_width = 12;
    const PreparedLighting P = prepare_lighting(EnvMap::constant(Vec3f(1, 2, 3)), {}, s);
    EXPECT_EQ(P.env_token_count(), 96);
    const double E = luminance(Vec3d(1, 2, 3)) * 4 * kPi;
    EXPECT_NEAR(P.energy, E, 1e-9 * E);
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(P.env_tokens[size_t(3 + c)], 4 * kPi * (c + 1) / E, 1e-5);
}

// Scaling the map scales E exactly (power of two) or to one rounding; the normalised tokens are
// then equal to float rounding (~1e-7 relative; log1p compresses further).
constexpr float kTokenRelTol = 1e-6f;

TEST(Lighting, TokensAreInvariantToTheHdriScale) {
    const PreparedLighting a = prepare_lighting(sky_with_sun(1.0f, 40.0f));
    for (float k : {1e-6f, 0.37f, 8.0f, 1e5f}) {
        const PreparedLighting b = prepare_lighting(sky_with_sun(k, 40.0f));
        EXPECT_NEAR(b.energy / a.energy, double(k), 1e-6 * k);
        ASSERT_EQ(a.env_tokens.size(), b.env_tokens.size());
        ASSERT_EQ(a.light_tokens.size(), b.light_tokens.size());
        for (size_t i = 0; i < a.env_tokens.size(); ++i)
            ASSERT_NEAR(a.env_tokens[i], b.env_tokens[i],
                        kTokenRelTol * (1 + std::abs(a.env_tokens[i])))
                << "k " << k << " env " << i;
        for (size_t i = 0; i < a.light_tokens.size(); ++i)
            ASSERT_NEAR(a.light_tokens[i], b.light_tokens[i],
                        kTokenRelTol * (1 + std::abs(a.light_tokens[i])))
                << "k " << k << " light " << i;
        EXPECT_EQ(a.env_weights, b.env_weights);
    }
}

TEST(Lighting, SunTokenIsCompressedAndDirectional) {
    const PreparedLighting P = prepare_lighting(sky_with_sun());
    // The brightest light is the sun (hot cell, energy keeping), pointing up-ish (row 6 of 32).
    ASSERT_GT(P.light_token_count(), 0);
    const float* sun = P.light_tokens.data();
    EXPECT_GT(sun[1], 0.5f);
    float max_env = 0.0f;
    for (int t = 0; t < P.env_token_count(); ++t)
        max_env = std::max(max_env, P.env_tokens[size_t(t) * kTokenWidth + 3]);
    // log1p keeps it in a range an MLP can use (a linear token would be ~1e4).
    EXPECT_GT(max_env, 2.0f);
    EXPECT_LT(max_env, 20.0f);
    for (float v : P.env_tokens) ASSERT_TRUE(std::isfinite(v));
}

TEST(Lighting, BlackHdriHasZeroEnergyAndNoNaN) {
    const PreparedLighting P = prepare_lighting(EnvMap::constant(Vec3f::Zero()));
    EXPECT_EQ(P.energy, 0.0);
    EXPECT_EQ(P.inv_energy, 0.0f);
    EXPECT_EQ(P.field_scale(), 0.0f);
    EXPECT_EQ(P.lights.size(), 0u);
    for (int t = 0; t < P.env_token_count(); ++t)
        for (int c = 0; c < 3; ++c) ASSERT_EQ(P.env_tokens[size_t(t) * kTokenWidth + 3 + c], 0.0f);
    for (float v : P.env_tokens) ASSERT_TRUE(std::isfinite(v));
}

TEST(Lighting, RotationTurnsTheTokenDirections) {
    LightingSettings s;
    s.token_height = 4;
    s.token_width = 8;
    const PreparedLighting a = prepare_lighting(sky_with_sun(1.0f, 0.0f), {}, s);
    const PreparedLighting b = prepare_lighting(sky_with_sun(1.0f, 90.0f), {}, s);
    for (int t = 0; t < a.env_token_count(); ++t) {
        const float* ra = a.env_tokens.data() + size_t(t) * kTokenWidth;
        const float* rb = b.env_tokens.data() + size_t(t) * kTokenWidth;
        const Vec3f expected = rotate_y(Vec3f(ra[0], ra[1], ra[2]), 90.0f);
        EXPECT_LT((expected - Vec3f(rb[0], rb[1], rb[2])).norm(), 1e-5f);
        EXPECT_EQ(ra[3], rb[3]);  // same pixel colours, rotated frame
    }
}

TEST(Lighting, SettingsJsonAndValidation) {
    LightingSettings s;
    s.token_height = 50;
    s.colour_encoding = ColourEncoding::Linear;
    EXPECT_EQ(LightingSettings::from_json(s.to_json()), s);
    EXPECT_THROW(LightingSettings::from_json({{"token_height", 0}}), Error);
    EXPECT_THROW(LightingSettings::from_json({{"colour_encoding", "log"}}), Error);
    EXPECT_THROW(LightingSettings::from_json({{"tokens", 3}}), Error);
}

}  // namespace
}  // namespace lsf
