#include "core/metrics.h"

#include "core/error.h"
#include "core/parallel.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace lsf {

namespace {

constexpr const char* kWhere = "compare_images";
// SSIM constants (Wang et al. 2004), dynamic range L = 1 after tone mapping.
constexpr int kSsimRadius = 5;  // 11 x 11 window
constexpr double kSsimSigma = 1.5;
constexpr double kSsimC1 = (0.01 * 1.0) * (0.01 * 1.0);
constexpr double kSsimC2 = (0.03 * 1.0) * (0.03 * 1.0);
// Rows per parallel task; sums are reduced per row in row order, so results do not depend on
// the thread count.
constexpr int64_t kRowGrain = 8;

// Interleaved RGB copy of the first three channels (grey expanded); non-finite pixels -> 0.
std::vector<float> to_rgb(const Image& img, const std::vector<uint8_t>* mask, int64_t* nonfinite) {
    const int64_t n = img.pixel_count();
    std::vector<float> rgb(size_t(n) * 3);
    for (int64_t i = 0; i < n; ++i) {
        const float* p = img.pixels.data() + i * img.channels;
        float v[3];
        for (int k = 0; k < 3; ++k) v[k] = p[img.channels >= 3 ? k : 0];
        const bool finite = std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
        if (!finite) {
            v[0] = v[1] = v[2] = 0.0f;
            if (nonfinite && (!mask || (*mask)[size_t(i)])) ++*nonfinite;
        }
        for (int k = 0; k < 3; ++k) rgb[size_t(i) * 3 + k] = v[k];
    }
    return rgb;
}

void check_image(const Image& img, const char* name) {
    if (img.empty() || img.channels < 1 ||
        img.pixels.size() != size_t(img.pixel_count()) * size_t(img.channels))
        fail(kWhere,
             "{} image: expected a non-empty image with consistent pixel storage, got "
             "{}x{}x{} with {} values",
             name, img.width, img.height, img.channels, img.pixels.size());
}

// Full-size 0/1 mask from the caller's (possibly empty) one.
std::vector<uint8_t> resolve_mask(const std::vector<uint8_t>& mask, int w, int h) {
    const size_t n = size_t(w) * size_t(h);
    if (mask.empty()) return std::vector<uint8_t>(n, 1);
    if (mask.size() != n)
        fail(kWhere, "mask: expected {} entries ({}x{}), got {}", n, w, h, mask.size());
    std::vector<uint8_t> m(n);
    for (size_t i = 0; i < n; ++i) m[i] = mask[i] ? 1 : 0;
    return m;
}

std::vector<uint8_t> mask_from_image(const Image* mask, int w, int h) {
    if (!mask || mask->empty()) return {};
    if (mask->width != w || mask->height != h)
        fail(kWhere, "mask: expected a {}x{} image, got {}x{}", w, h, mask->width, mask->height);
    check_image(*mask, "mask");
    std::vector<uint8_t> m(size_t(w) * size_t(h));
    for (size_t i = 0; i < m.size(); ++i) m[i] = mask->pixels[i * mask->channels] > 0.5f ? 1 : 0;
    return m;
}

double exposure_from_rgb(const std::vector<float>& rgb, const std::vector<uint8_t>& m) {
    std::vector<float> lum;
    lum.reserve(m.size());
    double sum = 0.0;
    for (size_t i = 0; i < m.size(); ++i) {
        if (!m[i]) continue;
        const float* p = rgb.data() + i * 3;
        const float y = luminance(Vec3f(p[0], p[1], p[2]));
        lum.push_back(y);
        sum += y;
    }
    if (lum.empty()) return 1.0;
    const size_t mid = lum.size() / 2;
    std::nth_element(lum.begin(), lum.begin() + mid, lum.end());
    double median = lum[mid];
    if (lum.size() % 2 == 0)
        median = 0.5 * (median + *std::max_element(lum.begin(), lum.begin() + mid));
    if (median > 0.0) return kMetricsMiddleGrey / median;
    const double mean = sum / double(lum.size());
    return mean > 0.0 ? kMetricsMiddleGrey / mean : 1.0;
}

float tonemap_value(float x, double k) {
    return srgb_encode(std::clamp(float(k * double(x)), 0.0f, 1.0f));
}

// Mask-normalised Gaussian SSIM over interleaved RGB planes a, b in [0, 1].
double ssim_rgb(const std::vector<float>& a, const std::vector<float>& b,
                const std::vector<uint8_t>& m, int w, int h) {
    std::array<double, 2 * kSsimRadius + 1> g;
    for (int k = -kSsimRadius; k <= kSsimRadius; ++k)
        g[k + kSsimRadius] = std::exp(-double(k * k) / (2.0 * kSsimSigma * kSsimSigma));

    const size_t n = size_t(w) * size_t(h);
    // Six windowed moments per pixel: sum of weights, x, y, x^2, y^2, xy (weights = g * mask).
    constexpr int kMoments = 6;
    std::vector<double> horiz(n * kMoments), vert(n * kMoments);
    std::vector<double> row_sum(size_t(h), 0.0);
    double total = 0.0;
    for (int c = 0; c < 3; ++c) {
        parallel_for(0, h, kRowGrain, [&](int64_t y) {
            for (int x = 0; x < w; ++x) {
                double s[kMoments] = {0, 0, 0, 0, 0, 0};
                for (int k = -kSsimRadius; k <= kSsimRadius; ++k) {
                    const int xx = x + k;
                    if (xx < 0 || xx >= w) continue;
                    const size_t j = size_t(y) * w + xx;
                    if (!m[j]) continue;
                    const double wk = g[k + kSsimRadius];
                    const double va = a[j * 3 + c], vb = b[j * 3 + c];
                    s[0] += wk;
                    s[1] += wk * va;
                    s[2] += wk * vb;
                    s[3] += wk * va * va;
                    s[4] += wk * vb * vb;
                    s[5] += wk * va * vb;
                }
                std::copy(s, s + kMoments, horiz.begin() + (size_t(y) * w + x) * kMoments);
            }
        });
        parallel_for(0, h, kRowGrain, [&](int64_t y) {
            double acc = 0.0;
            for (int x = 0; x < w; ++x) {
                const size_t i = size_t(y) * w + x;
                if (!m[i]) continue;
                double s[kMoments] = {0, 0, 0, 0, 0, 0};
                for (int k = -kSsimRadius; k <= kSsimRadius; ++k) {
                    const int yy = int(y) + k;
                    if (yy < 0 || yy >= h) continue;
                    const double* hp = horiz.data() + (size_t(yy) * w + x) * kMoments;
                    const double wk = g[k + kSsimRadius];
                    for (int q = 0; q < kMoments; ++q) s[q] += wk * hp[q];
                }
                // s[0] > 0: the centre pixel is masked and carries weight g(0) = 1.
                const double inv = 1.0 / s[0];
                const double mu_a = s[1] * inv, mu_b = s[2] * inv;
                const double var_a = std::max(0.0, s[3] * inv - mu_a * mu_a);
                const double var_b = std::max(0.0, s[4] * inv - mu_b * mu_b);
                const double cov = s[5] * inv - mu_a * mu_b;
                acc += ((2.0 * mu_a * mu_b + kSsimC1) * (2.0 * cov + kSsimC2)) /
                       ((mu_a * mu_a + mu_b * mu_b + kSsimC1) * (var_a + var_b + kSsimC2));
            }
            row_sum[size_t(y)] = acc;
        });
        for (int y = 0; y < h; ++y) total += row_sum[size_t(y)];
    }
    int64_t count = 0;
    for (uint8_t v : m) count += v;
    return total / (3.0 * double(count));
}

ImageMetrics compare_impl(const Image& test, const Image& reference,
                          const std::vector<uint8_t>& caller_mask) {
    check_image(test, "test");
    check_image(reference, "reference");
    if (test.width != reference.width || test.height != reference.height)
        fail(kWhere, "test image: expected the reference size {}x{}, got {}x{}", reference.width,
             reference.height, test.width, test.height);
    const int w = reference.width, h = reference.height;
    const std::vector<uint8_t> m = resolve_mask(caller_mask, w, h);

    ImageMetrics out;
    for (uint8_t v : m) out.pixels += v;
    if (out.pixels == 0) fail(kWhere, "mask: selects no pixels");

    int64_t ref_nonfinite = 0;
    const std::vector<float> ref = to_rgb(reference, &m, &ref_nonfinite);
    if (ref_nonfinite > 0)
        fail(kWhere, "reference image: {} non-finite pixels inside the mask", ref_nonfinite);
    const std::vector<float> tst = to_rgb(test, &m, &out.nonfinite_pixels);

    out.exposure = exposure_from_rgb(ref, m);
    const double k = out.exposure;

    std::vector<float> ref_tm(ref.size()), tst_tm(tst.size());
    double se = 0.0, rel = 0.0;
    Vec3d sum_t = Vec3d::Zero(), sum_r = Vec3d::Zero();
    for (size_t i = 0; i < m.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const size_t j = i * 3 + c;
            ref_tm[j] = tonemap_value(ref[j], k);
            tst_tm[j] = tonemap_value(tst[j], k);
            if (!m[i]) continue;
            sum_t[c] += tst[j];
            sum_r[c] += ref[j];
            const double d = double(tst_tm[j]) - double(ref_tm[j]);
            se += d * d;
            const double ky = k * double(ref[j]), kx = k * double(tst[j]);
            rel += (kx - ky) * (kx - ky) / (ky * ky + kRelMseEps);
        }
    }
    const double samples = 3.0 * double(out.pixels);
    const double mse = se / samples;
    out.psnr = mse > 0.0 ? std::min(kPsnrCapDb, -10.0 * std::log10(mse)) : kPsnrCapDb;
    out.rel_mse = rel / samples;
    for (int c = 0; c < 3; ++c) out.mean_ratio[c] = sum_r[c] > 0.0 ? sum_t[c] / sum_r[c] : 1.0;
    out.ssim = ssim_rgb(tst_tm, ref_tm, m, w, h);
    return out;
}

}  // namespace

std::vector<uint8_t> coverage_mask(const Image& rgba) {
    if (rgba.channels < 4)
        fail("coverage_mask", "expected an RGBA image, got {} channels", rgba.channels);
    std::vector<uint8_t> m(size_t(rgba.pixel_count()));
    for (size_t i = 0; i < m.size(); ++i) m[i] = rgba.pixels[i * 4 + 3] > 0.5f;
    return m;
}

ImageMetrics compare_images(const Image& test, const Image& reference, const Image* mask) {
    return compare_impl(test, reference, mask_from_image(mask, reference.width, reference.height));
}

ImageMetrics compare_images(const Image& test, const Image& reference,
                            const std::vector<uint8_t>& mask) {
    return compare_impl(test, reference, mask);
}

double metrics_exposure(const Image& reference, const std::vector<uint8_t>& mask) {
    check_image(reference, "reference");
    const std::vector<uint8_t> m = resolve_mask(mask, reference.width, reference.height);
    return exposure_from_rgb(to_rgb(reference, nullptr, nullptr), m);
}

Image tonemap_for_metrics(const Image& image, double exposure) {
    check_image(image, "image");
    const std::vector<float> rgb = to_rgb(image, nullptr, nullptr);
    Image out = Image::rgb(image.width, image.height);
    for (size_t j = 0; j < rgb.size(); ++j) out.pixels[j] = tonemap_value(rgb[j], exposure);
    return out;
}

Image comparison_strip(const Image& test, const Image& reference, const std::vector<uint8_t>& mask,
                       double exposure) {
    if (test.width != reference.width || test.height != reference.height)
        fail("comparison_strip", "test is {} x {}, reference {} x {}: expected the same size",
             test.width, test.height, reference.width, reference.height);
    const int W = test.width, H = test.height;
    const std::vector<uint8_t> m = resolve_mask(mask, W, H);
    const Image tp = tonemap_for_metrics(test, exposure);
    const Image tr = tonemap_for_metrics(reference, exposure);
    // The strip is tone-mapped (sRGB) already: decode so write_png's encode restores it.
    auto lin = [](const Vec3f& c) {
        Vec3f o;
        for (int k = 0; k < 3; ++k)
            o[k] = c[k] <= 0.04045f ? c[k] / 12.92f : std::pow((c[k] + 0.055f) / 1.055f, 2.4f);
        return o;
    };
    Image strip = Image::rgb(3 * W, H);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const Vec3f p = tp.rgb_at(x, y), t = tr.rgb_at(x, y);
            strip.set_rgb(x, y, lin(p));
            strip.set_rgb(W + x, y, lin(t));
            if (!m[size_t(y) * W + x]) continue;
            const float e = std::min(1.0f, (p - t).cwiseAbs().maxCoeff() / 0.25f);
            const Vec3f c = e < 0.5f ? Vec3f(0, 2 * e, 1 - 2 * e) : Vec3f(2 * e - 1, 2 - 2 * e, 0);
            strip.set_rgb(2 * W + x, y, lin(c));
        }
    return strip;
}

double masked_ssim(const Image& a, const Image& b, const std::vector<uint8_t>& mask) {
    check_image(a, "a");
    check_image(b, "b");
    if (a.width != b.width || a.height != b.height)
        fail("masked_ssim", "b: expected size {}x{}, got {}x{}", a.width, a.height, b.width,
             b.height);
    const std::vector<uint8_t> m = resolve_mask(mask, a.width, a.height);
    int64_t count = 0;
    for (uint8_t v : m) count += v;
    if (count == 0) fail("masked_ssim", "mask: selects no pixels");
    return ssim_rgb(to_rgb(a, nullptr, nullptr), to_rgb(b, nullptr, nullptr), m, a.width, a.height);
}

}  // namespace lsf
