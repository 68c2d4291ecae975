// Image metrics (DESIGN.md section 3): masked PSNR and SSIM on tone-mapped images, and relative
// MSE in linear HDR, of an image under test against a reference.
//
// Tone mapping for PSNR / SSIM: exposure k = 0.18 / (median luminance of the reference over
// the mask), applied unchanged to both images; then clamp to [0, 1]; then the sRGB curve
// (lsf::srgb_encode). If the masked median is 0 (more than half the masked reference is black)
// the masked mean luminance is used instead, and k = 1 if that is 0 too.
//
// PSNR = 10 log10(1 / MSE), MSE over masked pixels and the three channels of the tone-mapped
// images (peak 1); identical images give MSE = 0, reported as kPsnrCapDb so the figure stays a
// finite number in JSON, CSV and averages.
//
// SSIM (Wang et al. 2004): Gaussian window 11 x 11, sigma 1.5, K1 = 0.01, K2 = 0.03, dynamic
// range 1, per RGB channel, averaged over the channels and over the masked pixels. The local
// statistics use only masked pixels inside the window (mask-normalised Gaussian weights), and
// the window is truncated at the image border, so unmasked pixels never influence the result
// and images smaller than the window work (a 1x1 image compares means only).
//
// Relative MSE: mean over masked pixels and channels of (k x - k y)^2 / ((k y)^2 + eps) in
// linear HDR (no clamp, no curve), k the exposure above, eps = kRelMseEps. Taking it after the
// exposure makes it invariant to the overall scale of the lighting, and eps is then relative
// to mid-grey 0.18.
//
// Inputs: RGB images (the first three channels are used; one channel is taken as grey). The
// mask is an image whose first channel > 0.5 selects a pixel, or bytes != 0; an empty mask
// (nullptr, empty image or empty vector) selects every pixel. Non-finite pixels of the test
// image inside the mask are taken as 0 (black) and counted in nonfinite_pixels, so a NaN never
// turns into a NaN metric silently. Throws lsf::Error for size mismatches, a mask selecting no
// pixels, or a reference with non-finite pixels inside the mask (the reference defines the
// exposure; a broken one is bad input, not something to paper over).
#pragma once

#include "core/image.h"

#include <cstdint>
#include <vector>

namespace lsf {

// PSNR reported for identical images (MSE = 0): 100 dB is ~ 1e-5 RMS error, far below one
// 8-bit step (~ 48 dB), so no real comparison reaches it.
inline constexpr double kPsnrCapDb = 100.0;
// Relative MSE guard for black reference pixels, in exposed units (mid-grey = 0.18): 1e-2
// makes a dark pixel's error count like absolute error at ~0.1 (the usual relMSE guard of the
// adaptive-sampling literature, e.g. Rousselle et al. 2011).
inline constexpr double kRelMseEps = 1e-2;
inline constexpr double kMetricsMiddleGrey = 0.18;

struct ImageMetrics {
    double psnr = 0.0;             // dB, tone-mapped, capped at kPsnrCapDb
    double ssim = 0.0;             // tone-mapped, in [-1, 1], 1 = identical
    double rel_mse = 0.0;          // linear HDR after exposure
    int64_t pixels = 0;            // masked pixels compared
    int64_t nonfinite_pixels = 0;  // masked test pixels that were NaN/Inf (taken as 0)
    double exposure = 1.0;         // factor k applied to both images
    // Per channel sum(test) / sum(reference) over the mask, linear (1 where the reference's sum
    // is 0): a colour shift that tone-mapped PSNR hides.
    Vec3d mean_ratio = Vec3d::Ones();
};

ImageMetrics compare_images(const Image& test, const Image& reference, const Image* mask = nullptr);

// The covered pixels of an RGBA render (alpha > 0.5): a runtime image's own mask.
std::vector<uint8_t> coverage_mask(const Image& rgba);
ImageMetrics compare_images(const Image& test, const Image& reference,
                            const std::vector<uint8_t>& mask);

// Exposure k = 0.18 / masked median luminance of the reference (fallbacks as above).
double metrics_exposure(const Image& reference, const std::vector<uint8_t>& mask);

// k x, clamped to [0, 1], sRGB-encoded; RGB out. Non-finite pixels become 0.
Image tonemap_for_metrics(const Image& image, double exposure);

// One contact-sheet row, test | reference | error heatmap (3W x H, RGB), both images exposed by
// `exposure` and tone-mapped as the metrics are, so the halves compare directly; the error is
// the tone-mapped |difference| (max channel) over the mask, 0 .. 0.25 blue -> green -> red.
// Linear values: write_png's sRGB encode gives back the tone-mapped pixels.
Image comparison_strip(const Image& test, const Image& reference, const std::vector<uint8_t>& mask,
                       double exposure);

// SSIM of two tone-mapped RGB images over the mask, as described above (no exposure applied).
double masked_ssim(const Image& a, const Image& b, const std::vector<uint8_t>& mask);

}  // namespace lsf
