#include "core/envmap.h"

#include "core/error.h"
#include "core/image.h"
#include "env_fixtures.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <random>

namespace lsf {
namespace {

// Float radiance through float trig and bilinear weights: a few ulps of 1.
constexpr float kFloatRel = 1e-5f;
// Energies summed in double from float pixels: only the sin() rounding remains.
constexpr double kDoubleRel = 1e-9;
// Downsampled pixels are rounded to float once; energy over ~1e4 of them.
constexpr double kResampleRel = 1e-6;
// Midpoint rule over rows of a smooth integrand: O((pi / H)^2) / 24 ~ 1e-5 at H = 256.
constexpr double kQuadratureRel = 1e-4;

Image random_image(int W, int H, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 4.0f);
    Image image = Image::rgb(W, H);
    for (float& p : image.pixels) p = u(rng);
    return image;
}

void expect_near_rel(const Vec3f& actual, const Vec3f& expected, float rel, const char* what) {
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(actual[c], expected[c], rel * std::max(1.0f, std::abs(expected[c])))
            << what << " channel " << c;
}

Vec3f random_direction(std::mt19937& rng) {
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const float z = 2.0f * u(rng) - 1.0f, phi = float(kTwoPi) * u(rng);
    const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    return Vec3f(r * std::cos(phi), r * std::sin(phi), z);
}

TEST(EnvMap, EvalAtPixelCentreReturnsThePixel) {
    const EnvMap env(random_image(8, 4, 1));
    for (int j = 0; j < env.height(); ++j)
        for (int i = 0; i < env.width(); ++i)
            expect_near_rel(env.eval(env.pixel_direction(i, j)), env.pixel(i, j), kFloatRel,
                            "pixel centre");
}

TEST(EnvMap, EvalInterpolatesBilinearlyBetweenCentres) {
    const EnvMap env(random_image(8, 4, 2));
    // Halfway between the centres of (2, 1) and (3, 1), and of (2, 1) and (2, 2).
    const Vec3f du = env.eval(equirect_to_direction(3.0f / 8.0f, 1.5f / 4.0f));
    expect_near_rel(du, 0.5f * (env.pixel(2, 1) + env.pixel(3, 1)), kFloatRel, "u midpoint");
    const Vec3f dv = env.eval(equirect_to_direction(2.5f / 8.0f, 2.0f / 4.0f));
    expect_near_rel(dv, 0.5f * (env.pixel(2, 1) + env.pixel(2, 2)), kFloatRel, "v midpoint");
}

TEST(EnvMap, EvalWrapsInU) {
    const EnvMap env(random_image(8, 4, 3));
    // u = 0 is the seam (direction +Z at the horizon row boundary): half first, half last column.
    const Vec3f seam = env.eval(equirect_to_direction(0.0f, 1.5f / 4.0f));
    expect_near_rel(seam, 0.5f * (env.pixel(0, 1) + env.pixel(7, 1)), kFloatRel, "seam");
    // A uv a whole turn (or several) off reads the same texels: one turn each way takes the
    // step of eval_row, more the general wrap; at a column centre there is no blend to round.
    const Vec2f uv(2.5f / 8.0f, 1.5f / 4.0f);
    const Vec3f want = env.eval_uv(uv);
    EXPECT_EQ(want, env.pixel(2, 1));
    for (float turns : {-3.0f, -1.0f, 1.0f, 4.0f})
        EXPECT_EQ(env.eval_uv(Vec2f(uv.x() + turns, uv.y())), want) << turns << " turns";
    EXPECT_EQ(env.eval_row(env.row_of(uv.y()), uv.x()), want);
}

TEST(EnvMap, EvalClampsInVAtThePoles) {
    Image image = Image::rgb(4, 3);
    for (int i = 0; i < 4; ++i) {
        image.set_rgb(i, 0, Vec3f(1, 2, 3));
        image.set_rgb(i, 1, Vec3f(7, 7, 7));
        image.set_rgb(i, 2, Vec3f(4, 5, 6));
    }
    const EnvMap env(std::move(image));
    expect_near_rel(env.eval(Vec3f(0, 1, 0)), Vec3f(1, 2, 3), kFloatRel, "zenith");
    expect_near_rel(env.eval(Vec3f(0, -1, 0)), Vec3f(4, 5, 6), kFloatRel, "nadir");
}

TEST(EnvMap, NonFiniteDirectionGivesZero) {
    const EnvMap env = EnvMap::constant(Vec3f(1, 1, 1));
    const float nan = std::numeric_limits<float>::quiet_NaN();
    EXPECT_EQ(env.eval(Vec3f(nan, 0, 1)), Vec3f::Zero());
}

TEST(EnvMap, ConstantMapIsConstantWithEnergyFourPiL) {
    const Vec3f L(0.5f, 1.0f, 2.0f);
    const EnvMap env = EnvMap::constant(L);
    std::mt19937 rng(4);
    for (int n = 0; n < 100; ++n) expect_near_rel(env.eval(random_direction(rng)), L, 0, "eval");
    const Vec3d E = env.energy();
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(E[c], 4.0 * kPi * L[c], kDoubleRel * E[c]);
}

TEST(EnvMap, RotationMovesFeaturesAboutPlusY) {
    const float deg = 37.0f;
    const EnvMap map = test::random_lobes(256, 128, 5);
    const EnvMap rotated = test::random_lobes(256, 128, 5, 6, deg);
    std::mt19937 rng(6);
    for (int n = 0; n < 200; ++n) {
        const Vec3f d = random_direction(rng);
        // A feature at map direction d appears in the world at rotate_y(d, +deg).
        expect_near_rel(rotated.eval(rotate_y(d, deg)), map.eval(d), 1e-4f, "rotated lookup");
    }
    // A quarter turn takes the map's -Z (u = 0.5) to world -X.
    EXPECT_NEAR((rotate_y(Vec3f(0, 0, -1), 90.0f) - Vec3f(-1, 0, 0)).norm(), 0.0f, 1e-6f);
    const Vec3d a = map.energy(), b = rotated.energy();
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(a[c], b[c], kDoubleRel * a[c]);
}

TEST(EnvMap, ScaleMultipliesRadianceAndEnergy) {
    const EnvMap a(random_image(16, 8, 7));
    const EnvMap b(random_image(16, 8, 7), 0.0f, 3.0f);
    const Vec3f d = Vec3f(0.3f, 0.4f, -0.866f).normalized();
    expect_near_rel(b.eval(d), 3.0f * a.eval(d), kFloatRel, "scaled eval");
    EXPECT_NEAR(b.energy()[1], 3.0 * a.energy()[1], kDoubleRel * b.energy()[1]);
}

TEST(EnvMap, PixelSolidAnglesSumToFourPiAndMatchTheDesignFormula) {
    for (int H : {1, 2, 7, 1024}) {
        const int W = 2 * H;
        double sum = 0.0;
        for (int j = 0; j < H; ++j) sum += W * EnvMap::pixel_solid_angle(j, W, H);
        EXPECT_NEAR(sum, 4.0 * kPi, 1e-12) << "H = " << H;
        // DESIGN.md's (2 pi / W)(pi / H) sin(theta_j), times the constant factor sinc(pi / 2H).
        const double x = kPi / (2.0 * H), sinc = std::sin(x) / x;
        for (int j = 0; j < H; ++j) {
            const double design = (kTwoPi / W) * (kPi / H) * std::sin(kPi * (j + 0.5) / H);
            EXPECT_NEAR(EnvMap::pixel_solid_angle(j, W, H), design * sinc, 1e-14);
        }
    }
}

TEST(EnvMap, EnergyOfConstantIsFourPiAtAnySize) {
    for (auto [W, H] :
         std::vector<std::pair<int, int>>{{1, 1}, {2, 1}, {3, 2}, {64, 32}, {2048, 1024}}) {
        const EnvMap env(Image::rgb(W, H, 0.75f));
        EXPECT_NEAR(env.energy()[0], 4.0 * kPi * 0.75, kDoubleRel * 4.0 * kPi) << W << " x " << H;
    }
}

TEST(EnvMap, EnergyMatchesAnalyticIntegrals) {
    // Per channel: y^2 (integral 4 pi / 3), 1 + x (4 pi), 1 + x z (4 pi).
    const EnvMap env = test::map_from_function(512, 256, [](const Vec3f& d) {
        return Vec3f(d.y() * d.y(), 1.0f + d.x(), 1.0f + d.x() * d.z());
    });
    const Vec3d E = env.energy();
    const Vec3d expected(4.0 * kPi / 3.0, 4.0 * kPi, 4.0 * kPi);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(E[c], expected[c], kQuadratureRel * expected[c]);
}

TEST(EnvMap, DownsampleConservesEnergy) {
    const EnvMap src = test::random_lobes(256, 128, 8, 8, 20.0f);
    for (auto [h, w] :
         std::vector<std::pair<int, int>>{{100, 150}, {64, 128}, {37, 19}, {1, 1}, {301, 517}}) {
        const EnvMap dst = src.downsample(h, w);
        ASSERT_EQ(dst.height(), h);
        ASSERT_EQ(dst.width(), w);
        EXPECT_EQ(dst.rotation_deg(), src.rotation_deg());
        const Vec3d a = src.energy(), b = dst.energy();
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(b[c], a[c], kResampleRel * a[c]) << h << " x " << w << " channel " << c;
    }
}

TEST(EnvMap, DownsampleOfConstantIsConstant) {
    const EnvMap dst = EnvMap(Image::rgb(300, 150, 2.5f)).downsample(100, 150);
    for (int j = 0; j < dst.height(); ++j)
        for (int i = 0; i < dst.width(); ++i)
            ASSERT_NEAR(dst.pixel(i, j)[0], 2.5f, 2.5f * kFloatRel) << i << ", " << j;
}

TEST(EnvMap, DownsampleWeightsFractionalOverlapsByExactArea) {
    // 3 columns x 2 rows -> 2 columns x 3 rows. Column 0 of the target covers source columns
    // [0, 1.5): weights 1 and 0.5. Target rows span theta [0, 60], [60, 120], [120, 180] deg;
    // source rows [0, 90], [90, 180]. Target row 1 takes equal areas of both source rows
    // (cos 60 - cos 90 = cos 90 - cos 120).
    Image image = Image::rgb(3, 2);
    const float a[2][3] = {{1, 2, 4}, {8, 16, 32}};
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 3; ++i) image.set_rgb(i, j, Vec3f::Constant(a[j][i]));
    const EnvMap dst = EnvMap(std::move(image)).downsample(3, 2);
    const float col0_row0 = (1.0f * 1 + 0.5f * 2) / 1.5f, col0_row1 = (1.0f * 8 + 0.5f * 16) / 1.5f;
    EXPECT_NEAR(dst.pixel(0, 0)[0], col0_row0, 1e-5f);
    EXPECT_NEAR(dst.pixel(0, 1)[0], 0.5f * (col0_row0 + col0_row1), 1e-5f);
    EXPECT_NEAR(dst.pixel(0, 2)[0], col0_row1, 1e-5f);
    const float col1_row0 = (0.5f * 2 + 1.0f * 4) / 1.5f;
    EXPECT_NEAR(dst.pixel(1, 0)[0], col1_row0, 1e-5f);
}

TEST(EnvMap, DownsampleKeepsTheSunInItsPixel) {
    const Vec3f sun = Vec3f(0.3f, 0.6f, -0.5f).normalized();
    const EnvMap src = test::sun_map(1024, 512, sun, 1e5f, true);
    const EnvMap dst = src.downsample(100, 150);
    EXPECT_NEAR(dst.energy()[0], src.energy()[0], kResampleRel * src.energy()[0]);
    // The brightest target pixel is the one whose area contains the sun direction.
    const Vec2f uv = direction_to_equirect(sun);
    int bi = 0, bj = 0;
    for (int j = 0; j < dst.height(); ++j)
        for (int i = 0; i < dst.width(); ++i)
            if (dst.pixel(i, j)[0] > dst.pixel(bi, bj)[0]) bi = i, bj = j;
    EXPECT_EQ(bi, int(uv.x() * 150));
    EXPECT_EQ(bj, int(uv.y() * 100));
}

TEST(EnvMap, RejectsBadPixelsChannelsAndSettings) {
    Image nan_image = Image::rgb(4, 2, 1.0f);
    nan_image.at(1, 1)[2] = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW(EnvMap{nan_image}, Error);
    Image negative = Image::rgb(4, 2, 1.0f);
    negative.at(3, 0)[0] = -1.0f;
    try {
        EnvMap env(negative);
        FAIL() << "negative pixel accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("pixel (3, 0)"), std::string::npos) << e.what();
    }
    EXPECT_THROW(EnvMap(Image(4, 2, 2, 1.0f)), Error);
    EXPECT_THROW(EnvMap(Image::rgb(4, 2, 1.0f), 0.0f, -1.0f), Error);
    EXPECT_THROW(EnvMap(Image::rgb(4, 2, 1.0f), std::numeric_limits<float>::infinity()), Error);
    EXPECT_THROW(EnvMap(Image::rgb(4, 2, 1.0f)).downsample(0, 5), Error);
    // Grey and RGBA inputs become RGB.
    EXPECT_EQ(EnvMap(Image(4, 2, 1, 2.0f)).pixel(1, 1), Vec3f(2, 2, 2));
    EXPECT_EQ(EnvMap(Image(4, 2, 4, 3.0f)).image().channels, 3);
}

TEST(EnvMap, LoadRoundTripsAnExrAndRejectsMissingFiles) {
    const auto dir = test::temp_dir();
    const EnvMap src = test::random_lobes(64, 32, 9);
    write_exr(dir / "env.exr", src.image());
    const EnvMap loaded = EnvMap::load(dir / "env.exr", 45.0f, 2.0f);
    EXPECT_EQ(loaded.rotation_deg(), 45.0f);
    for (int j = 0; j < 32; j += 5)
        for (int i = 0; i < 64; i += 7)
            expect_near_rel(loaded.pixel(i, j), 2.0f * src.pixel(i, j), kFloatRel, "loaded");
    EXPECT_NEAR(loaded.energy()[2], 2.0 * src.energy()[2], kDoubleRel * loaded.energy()[2]);

    try {
        EnvMap::load(dir / "missing.exr");
        FAIL() << "missing file accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("missing.exr"), std::string::npos) << e.what();
    }
    EXPECT_THROW(EnvMap::load(dir / "env.exr", 0.0f, -2.0f), Error);
}

}  // namespace
}  // namespace lsf
