// material_heads_rows (the runtime's vectorised heads) against material_heads, the one
// definition the trainer differentiates.
#include "model/forward.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <random>
#include <vector>

namespace lsf {
namespace {

// Eigen's float exp, log and tanh against std's: within 2 ulp here (4 is the bound), relative
// to the value (or to 1 for values below 1, where a head's absolute error is what the shading
// sees).
constexpr float kHeadUlps = 4.0f;

void expect_rows_match(const ModelConfig& cfg, const std::vector<float>& raw, int rows) {
    const int mo = cfg.material_outputs();
    std::vector<float> got(size_t(rows) * kMaterialValues, -1.0f);
    material_heads_rows(cfg, raw.data(), rows, got.data());
    for (int r = 0; r < rows; ++r) {
        float want[kMaterialValues];
        material_heads(cfg, raw.data() + size_t(r) * mo).write(want);
        for (int k = 0; k < kMaterialValues; ++k) {
            const float g = got[size_t(r) * kMaterialValues + k];
            ASSERT_TRUE(std::isfinite(g)) << "row " << r << " value " << k;
            ASSERT_NEAR(g, want[k], kHeadUlps * FLT_EPSILON * std::max(1.0f, std::abs(want[k])))
                << "row " << r << " value " << k << " raw row starts " << raw[size_t(r) * mo];
        }
    }
}

TEST(MaterialHeadsRows, MatchTheOneRowDefinitionOverTheRawRange) {
    ModelConfig cfg;  // every head on
    const int mo = cfg.material_outputs();
    ASSERT_EQ(mo, 14);
    ASSERT_EQ(material_head_list(cfg).count, mo);
    // Every column its own values (a column read for another fails), over the range a net
    // emits and past the points where exp and tanh saturate.
    const std::vector<float> special = {0.0f,  -0.0f, 1e-6f, -1e-6f, 0.5f,   -0.5f,  9.5f,
                                        -9.5f, 20.0f, -20.f, 88.0f,  -88.0f, 200.0f, -200.0f};
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-30.0f, 30.0f);
    const int rows = 1000 + int(special.size());
    std::vector<float> raw(size_t(rows) * mo);
    for (int r = 0; r < rows; ++r)
        for (int k = 0; k < mo; ++k)
            raw[size_t(r) * mo + k] =
                r < int(special.size()) ? special[size_t((r + k) % special.size())] : u(rng);
    expect_rows_match(cfg, raw, rows);
}

// The runtime shades a sample from its tile's heads: where the sample sits in its tile, and the
// tile's length, must not change a bit of them (Shader.Antialiasing... compares pixels of two
// renders whose tiles differ).
TEST(MaterialHeadsRows, ARowsHeadsDoNotDependOnItsPlaceInTheTile) {
    ModelConfig cfg;
    const int mo = cfg.material_outputs();
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-12.0f, 12.0f);
    std::vector<float> row(static_cast<size_t>(mo));
    for (float& x : row) x = u(rng);
    float alone[kMaterialValues];
    material_heads_rows(cfg, row.data(), 1, alone);
    for (const int rows : {2, 5, 17, 37, 512}) {
        std::vector<float> raw(size_t(rows) * mo);
        for (float& x : raw) x = u(rng);
        const int at = rows - 1;
        std::copy(row.begin(), row.end(), raw.begin() + ptrdiff_t(at) * mo);
        std::vector<float> out(size_t(rows) * kMaterialValues);
        material_heads_rows(cfg, raw.data(), rows, out.data());
        for (int k = 0; k < kMaterialValues; ++k)
            ASSERT_EQ(out[size_t(at) * kMaterialValues + k], alone[k])
                << "value " << k << " of row " << at << " of " << rows;
    }
}

TEST(MaterialHeadsRows, DisabledHeadsKeepTheirDefaults) {
    ModelConfig cfg;
    cfg.terms.learned_specular = false;
    cfg.terms.learned_gain = false;
    cfg.terms.transmission = false;
    const int mo = cfg.material_outputs();
    ASSERT_EQ(mo, 3 + 1 + 3);
    ASSERT_EQ(material_head_list(cfg).count, mo);
    std::vector<float> raw(size_t(50) * mo);
    for (size_t i = 0; i < raw.size(); ++i) raw[i] = float(int(i % 17) - 8) * 0.7f;
    expect_rows_match(cfg, raw, 50);
    // No material net: every row is the defaults.
    std::vector<float> got(size_t(3) * kMaterialValues);
    material_heads_rows(cfg, nullptr, 3, got.data());
    float want[kMaterialValues];
    MaterialValues<float>{}.write(want);
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < kMaterialValues; ++k)
            EXPECT_EQ(got[size_t(r) * kMaterialValues + k], want[k]);
}

}  // namespace
}  // namespace lsf
