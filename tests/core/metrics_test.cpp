// Image metrics: PSNR / SSIM on tone-mapped images with the reference's exposure, relative MSE
// in linear HDR, masks, non-finite pixels, and bad input.
#include "core/metrics.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace lsf {
namespace {

// SSIM of identical inputs is 1 up to rounding of the double moment sums.
constexpr double kSsimExactTol = 1e-12;
// Tone mapping runs in float: a tone-mapped difference of 0.01 carries ~1e-7 absolute error,
// i.e. ~1e-4 dB of PSNR.
constexpr double kPsnrTolDb = 1e-3;

Image random_image(int w, int h, uint64_t seed, float lo, float hi) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> U(lo, hi);
    Image img = Image::rgb(w, h);
    for (float& v : img.pixels) v = U(rng);
    return img;
}

Image constant_image(int w, int h, float v) { return Image::rgb(w, h, v); }

double sqr(double x) { return x * x; }

// Obviously-correct SSIM: for every masked pixel, the 11 x 11 Gaussian window over masked
// pixels inside the image, moments in double, per channel, then the mean.
double slow_masked_ssim(const Image& a, const Image& b, const std::vector<uint8_t>& mask) {
    const double C1 = 1e-4, C2 = 9e-4;
    double total = 0.0;
    int64_t count = 0;
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x) {
            if (!mask[size_t(y) * a.width + x]) continue;
            ++count;
            for (int c = 0; c < 3; ++c) {
                double W = 0, ma = 0, mb = 0, aa = 0, bb = 0, ab = 0;
                for (int dy = -5; dy <= 5; ++dy)
                    for (int dx = -5; dx <= 5; ++dx) {
                        const int xx = x + dx, yy = y + dy;
                        if (xx < 0 || yy < 0 || xx >= a.width || yy >= a.height) continue;
                        if (!mask[size_t(yy) * a.width + xx]) continue;
                        const double g = std::exp(-(dx * dx + dy * dy) / (2 * 1.5 * 1.5));
                        const double va = a.at(xx, yy)[c], vb = b.at(xx, yy)[c];
                        W += g;
                        ma += g * va;
                        mb += g * vb;
                        aa += g * va * va;
                        bb += g * vb * vb;
                        ab += g * va * vb;
                    }
                ma /= W;
                mb /= W;
                const double va = aa / W - ma * ma, vb = bb / W - mb * mb, cov = ab / W - ma * mb;
                total += (2 * ma * mb + C1) * (2 * cov + C2) /
                         ((ma * ma + mb * mb + C1) * (va + vb + C2));
            }
        }
    return total / (3.0 * count);
}

TEST(Metrics, IdenticalImagesGiveCappedPsnrAndUnitSsim) {
    const Image ref = random_image(40, 30, 1, 0.0f, 2.0f);
    const ImageMetrics m = compare_images(ref, ref);
    EXPECT_EQ(m.psnr, kPsnrCapDb);
    EXPECT_NEAR(m.ssim, 1.0, kSsimExactTol);
    EXPECT_EQ(m.rel_mse, 0.0);
    EXPECT_EQ(m.pixels, 40 * 30);
    EXPECT_EQ(m.nonfinite_pixels, 0);
}

TEST(Metrics, KnownPsnrForConstantOffset) {
    // A mid-grey reference has exposure 1; the test is 0.01 brighter after tone mapping, so
    // MSE = 1e-4 and PSNR = 40 dB exactly.
    const Image ref = constant_image(16, 16, 0.18f);
    const float t = srgb_decode(srgb_encode(0.18f) + 0.01f);
    const ImageMetrics m = compare_images(constant_image(16, 16, t), ref);
    EXPECT_NEAR(m.exposure, 1.0, 1e-6);
    EXPECT_NEAR(m.psnr, 40.0, kPsnrTolDb);
    const double y = 0.18f;  // the reference as stored (float)
    const double expected_rel = sqr(double(t) - y) / (y * y + kRelMseEps);
    EXPECT_NEAR(m.rel_mse, expected_rel, 1e-5 * expected_rel);
    // Constant images: SSIM reduces to the luminance term (2ab + C1) / (a^2 + b^2 + C1).
    const double a = srgb_encode(t), b = srgb_encode(0.18f);
    EXPECT_NEAR(m.ssim, (2 * a * b + 1e-4) / (a * a + b * b + 1e-4), 1e-6);
}

TEST(Metrics, SsimOfConstantImagesIsTheLuminanceTerm) {
    const double a = 0.3, b = 0.5;
    const double s =
        masked_ssim(constant_image(20, 20, float(a)), constant_image(20, 20, float(b)), {});
    EXPECT_NEAR(s, (2 * a * b + 1e-4) / (a * a + b * b + 1e-4), 1e-6);
}

TEST(Metrics, SsimMatchesSlowReferenceWithMask) {
    constexpr double kTol = 1e-9;
    const Image a = random_image(23, 17, 2, 0.0f, 1.0f);
    Image b = a;
    std::mt19937_64 rng(3);
    std::normal_distribution<float> noise(0.0f, 0.1f);
    for (float& v : b.pixels) v = std::clamp(v + noise(rng), 0.0f, 1.0f);
    std::vector<uint8_t> mask(23 * 17);
    for (int y = 0; y < 17; ++y)
        for (int x = 0; x < 23; ++x)
            mask[size_t(y) * 23 + x] = (x - 11) * (x - 11) + (y - 8) * (y - 8) < 60;
    EXPECT_NEAR(masked_ssim(a, b, mask), slow_masked_ssim(a, b, mask), kTol);
    const std::vector<uint8_t> all(23 * 17, 1);
    EXPECT_NEAR(masked_ssim(a, b, {}), slow_masked_ssim(a, b, all), kTol);
}

TEST(Metrics, SsimAndPsnrFallAsNoiseGrows) {
    const Image ref = random_image(48, 48, 4, 0.05f, 0.5f);
    double prev_ssim = 1.0, prev_psnr = kPsnrCapDb;
    for (float sigma : {0.01f, 0.05f, 0.2f}) {
        Image test = ref;
        std::mt19937_64 rng(5);
        std::normal_distribution<float> noise(0.0f, sigma);
        for (float& v : test.pixels) v = std::max(0.0f, v * (1.0f + noise(rng)));
        const ImageMetrics m = compare_images(test, ref);
        EXPECT_LT(m.ssim, prev_ssim) << "sigma " << sigma;
        EXPECT_LT(m.psnr, prev_psnr) << "sigma " << sigma;
        prev_ssim = m.ssim;
        prev_psnr = m.psnr;
    }
}

TEST(Metrics, MaskExcludesPixels) {
    const int w = 32, h = 24;
    const Image ref = random_image(w, h, 6, 0.1f, 0.5f);
    Image mask_img(w, h, 1, 0.0f);
    std::vector<uint8_t> mask(size_t(w) * h, 0);
    int64_t inside = 0;
    for (int y = 6; y < 18; ++y)
        for (int x = 8; x < 26; ++x) {
            mask_img.at(x, y)[0] = 1.0f;
            mask[size_t(y) * w + x] = 1;
            ++inside;
        }
    // Garbage outside the mask, in the test and in the reference, must not matter.
    Image test = ref, ref_dirty = ref;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (!mask[size_t(y) * w + x]) {
                test.set_rgb(x, y, Vec3f(1e6f, nan, -5.0f));
                ref_dirty.set_rgb(x, y, Vec3f(100.0f, 100.0f, 100.0f));
            }
    const ImageMetrics m = compare_images(test, ref_dirty, &mask_img);
    EXPECT_EQ(m.pixels, inside);
    EXPECT_EQ(m.psnr, kPsnrCapDb);
    EXPECT_NEAR(m.ssim, 1.0, kSsimExactTol);
    EXPECT_EQ(m.rel_mse, 0.0);
    EXPECT_EQ(m.nonfinite_pixels, 0);
    EXPECT_DOUBLE_EQ(m.exposure, metrics_exposure(ref, mask));
    // The byte mask and the image mask are the same thing.
    Image test2 = ref;
    for (float& v : test2.pixels) v *= 1.1f;
    const ImageMetrics a = compare_images(test2, ref_dirty, &mask_img);
    const ImageMetrics b = compare_images(test2, ref_dirty, mask);
    EXPECT_EQ(a.psnr, b.psnr);
    EXPECT_EQ(a.ssim, b.ssim);
    EXPECT_EQ(a.rel_mse, b.rel_mse);
    // Without the mask the garbage counts.
    EXPECT_LT(compare_images(test2, ref_dirty).psnr, a.psnr);
}

TEST(Metrics, ExposureIsSetByTheReferenceMedian) {
    // Grey reference with luminances 0.05, 0.1, 0.2, 0.4, 50 (one hot outlier): median 0.2.
    Image ref = Image::rgb(5, 1);
    const float values[] = {0.4f, 0.05f, 50.0f, 0.2f, 0.1f};
    for (int x = 0; x < 5; ++x) ref.set_rgb(x, 0, Vec3f::Constant(values[x]));
    EXPECT_NEAR(metrics_exposure(ref, {}), 0.18 / 0.2, 1e-6);
    // Even count (0.05, 50, 0.2, 0.1): the mean of the two middle values, (0.1 + 0.2) / 2.
    Image ref4 = Image::rgb(4, 1);
    for (int x = 0; x < 4; ++x) ref4.set_rgb(x, 0, Vec3f::Constant(values[x + 1]));
    EXPECT_NEAR(metrics_exposure(ref4, {}), 0.18 / 0.15, 1e-6);
    // Mostly black reference: falls back to the mean; all black: exposure 1.
    Image dark = Image::rgb(3, 1);
    dark.set_rgb(2, 0, Vec3f::Constant(0.9f));
    EXPECT_NEAR(metrics_exposure(dark, {}), 0.18 / 0.3, 1e-6);
    EXPECT_EQ(metrics_exposure(Image::rgb(3, 1), {}), 1.0);

    // The same exposure goes to the test image: scaling both images changes nothing, scaling
    // only the test image is an error that PSNR sees.
    const Image r = random_image(24, 24, 7, 0.01f, 0.3f);
    Image t = r;
    std::mt19937_64 rng(8);
    std::normal_distribution<float> noise(0.0f, 0.05f);
    for (float& v : t.pixels) v = std::max(0.0f, v * (1.0f + noise(rng)));
    const ImageMetrics base = compare_images(t, r);
    Image r_big = r, t_big = t;
    for (float& v : r_big.pixels) v *= 1000.0f;
    for (float& v : t_big.pixels) v *= 1000.0f;
    const ImageMetrics big = compare_images(t_big, r_big);
    EXPECT_NEAR(big.psnr, base.psnr, 1e-3);
    EXPECT_NEAR(big.ssim, base.ssim, 1e-5);
    EXPECT_NEAR(big.rel_mse, base.rel_mse, 1e-5 * base.rel_mse);
    EXPECT_NEAR(big.exposure, base.exposure / 1000.0, 1e-6 * base.exposure);
    Image r_twice = r;
    for (float& v : r_twice.pixels) v *= 2.0f;
    EXPECT_LT(compare_images(r_twice, r).psnr, 30.0);
}

TEST(Metrics, NonFiniteTestPixelsAreCountedAndTakenAsBlack) {
    const Image ref = random_image(16, 16, 9, 0.1f, 0.6f);
    Image test = ref;
    test.at(3, 4)[1] = std::numeric_limits<float>::quiet_NaN();
    test.at(10, 2)[0] = std::numeric_limits<float>::infinity();
    const ImageMetrics m = compare_images(test, ref);
    EXPECT_EQ(m.nonfinite_pixels, 2);
    EXPECT_TRUE(std::isfinite(m.psnr));
    EXPECT_TRUE(std::isfinite(m.ssim));
    EXPECT_TRUE(std::isfinite(m.rel_mse));
    Image black = ref;
    black.set_rgb(3, 4, Vec3f::Zero());
    black.set_rgb(10, 2, Vec3f::Zero());
    const ImageMetrics z = compare_images(black, ref);
    EXPECT_EQ(m.psnr, z.psnr);
    EXPECT_EQ(m.ssim, z.ssim);
    EXPECT_EQ(m.rel_mse, z.rel_mse);
}

TEST(Metrics, ImagesSmallerThanTheWindowWork) {
    for (auto [w, h] : {std::pair{1, 1}, std::pair{3, 2}, std::pair{1, 20}}) {
        const Image ref = random_image(w, h, 10, 0.1f, 0.5f);
        EXPECT_NEAR(compare_images(ref, ref).ssim, 1.0, kSsimExactTol);
        Image test = ref;
        for (float& v : test.pixels) v *= 1.3f;
        const ImageMetrics m = compare_images(test, ref);
        EXPECT_TRUE(std::isfinite(m.ssim));
        EXPECT_LT(m.ssim, 1.0);
    }
}

TEST(Metrics, SingleChannelImagesAreGrey) {
    Image grey(8, 8, 1, 0.18f);
    const ImageMetrics m = compare_images(grey, constant_image(8, 8, 0.18f));
    EXPECT_EQ(m.psnr, kPsnrCapDb);
}

TEST(Metrics, RejectsBadInput) {
    const Image ref = constant_image(8, 8, 0.2f);
    auto expect_error = [](auto fn, const std::string& needle) {
        try {
            fn();
            ADD_FAILURE() << "no error, expected one mentioning '" << needle << "'";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        }
    };
    expect_error([&] { compare_images(constant_image(8, 7, 0.2f), ref); }, "reference size 8x8");
    expect_error([&] { compare_images(ref, ref, std::vector<uint8_t>(10, 1)); },
                 "mask: expected 64 entries");
    expect_error([&] { compare_images(ref, ref, std::vector<uint8_t>(64, 0)); },
                 "selects no pixels");
    Image small_mask(4, 4, 1, 1.0f);
    expect_error([&] { compare_images(ref, ref, &small_mask); }, "mask: expected a 8x8 image");
    Image bad_ref = ref;
    bad_ref.at(1, 1)[2] = std::numeric_limits<float>::quiet_NaN();
    expect_error([&] { compare_images(ref, bad_ref); }, "reference image: 1 non-finite");
    expect_error([&] { compare_images(Image(), ref); }, "test image");
}

// The per-channel mean ratio is over the mask only, linear, and 1 for a black channel.
TEST(Metrics, MeanRatioIsPerChannelOverTheMask) {
    Image ref = Image::rgb(2, 1), test = Image::rgb(2, 1);
    ref.set_rgb(0, 0, Vec3f(0.2f, 0.4f, 0.0f));
    test.set_rgb(0, 0, Vec3f(0.3f, 0.4f, 0.5f));
    ref.set_rgb(1, 0, Vec3f(1.0f, 1.0f, 1.0f));
    test.set_rgb(1, 0, Vec3f(9.0f, 9.0f, 9.0f));  // outside the mask
    const Vec3d r = compare_images(test, ref, std::vector<uint8_t>{1, 0}).mean_ratio;
    EXPECT_NEAR(r[0], 1.5, 1e-6);
    EXPECT_NEAR(r[1], 1.0, 1e-6);
    EXPECT_EQ(r[2], 1.0);
    const Vec3d all = compare_images(test, ref, std::vector<uint8_t>{1, 1}).mean_ratio;
    EXPECT_NEAR(all[1], 9.4 / 1.4, 1e-5);
}

// The contact-sheet row: test | reference | error. Equal halves show the same tone-mapped
// pixels; the error is blue where they agree, red where they differ by 0.25 or more, and black
// outside the mask.
TEST(Metrics, ComparisonStripShowsBothHalvesAndTheError) {
    Image ref = Image::rgb(4, 2), test = Image::rgb(4, 2);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 4; ++x) {
            ref.set_rgb(x, y, Vec3f(0.1f * float(x + 1), 0.2f, 0.05f));
            test.set_rgb(x, y, ref.rgb_at(x, y));
        }
    test.set_rgb(1, 1, Vec3f(10.0f, 10.0f, 10.0f));  // far off: saturated red error
    std::vector<uint8_t> mask(8, 1);
    mask[3] = 0;  // (3, 0) outside
    const Image s = comparison_strip(test, ref, mask, 1.0);
    ASSERT_EQ(s.width, 12);
    ASSERT_EQ(s.height, 2);
    for (int x = 0; x < 4; ++x) EXPECT_EQ(s.rgb_at(x, 0), s.rgb_at(4 + x, 0));
    EXPECT_GT(s.rgb_at(4 + 3, 0)[0], 0.0f);         // the reference half is not masked
    EXPECT_EQ(s.rgb_at(8, 0), Vec3f(0, 0, 1));      // agreement: blue
    EXPECT_EQ(s.rgb_at(8 + 1, 1), Vec3f(1, 0, 0));  // far off: red
    EXPECT_EQ(s.rgb_at(8 + 3, 0), Vec3f(0, 0, 0));  // outside the mask
    EXPECT_THROW(comparison_strip(Image::rgb(3, 2), ref, mask, 1.0), Error);
}

}  // namespace
}  // namespace lsf
