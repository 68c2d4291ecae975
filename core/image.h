// Float images and image files (OpenImageIO behind this seam; no OIIO type leaks out).
//
// Pixels are linear float, interleaved, row-major, row 0 at the top. Loading decodes 8/16-bit
// formats from sRGB (PNG, JPG) to linear; EXR and HDR are taken as linear.
//
// Bad pixel policy (sanitize_pixels; every loader applies it, so every renderer sees the same
// map), per channel value x of a pixel:
//   NaN or -Inf        the whole pixel is set to 0 (its other channels are not trusted either);
//   +Inf               stored as half: 65504 (kHalfMax; a half overflows to +Inf above it, so
//                      the true value, typically a sun, was at least that); stored as 32-bit
//                      float or anything else: the whole pixel is set to 0, as NaN;
//   x < 0              that channel is set to 0 (out-of-gamut colour conversions produce small
//                      negatives next to valid channels);
//   x > kMaxImageValue that channel is set to kMaxImageValue.
// Every change is counted in ImageLoadReport and logged once per file with the counts and the
// first pixel, or rejected with `strict`. A file in which no pixel is finite in every channel
// is an error: nothing usable remains.
// Writes are atomic: a temporary file beside the target is renamed over it, so a failed or
// interrupted write never leaves a partial image under the final name.
#pragma once

#include "core/math.h"

#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace lsf {

// Largest half-float value; +Inf in a half channel is read as this.
inline constexpr float kHalfMax = 65504.0f;

// Largest pixel value lsf accepts (larger ones are clamped to it on load and rejected by EnvMap):
// its square and sums of a few thousand squares (variances, MSE, power-heuristic weights) stay
// finite in float, and so do radiance x solid angle x any BSDF value a renderer forms.
inline constexpr float kMaxImageValue = 1e18f;

struct Image {
    int width = 0;
    int height = 0;
    int channels = 0;
    std::vector<float> pixels;               // width * height * channels
    std::vector<std::string> channel_names;  // size == channels, e.g. R,G,B or albedo.R ...

    Image() = default;
    Image(int w, int h, int c, float fill = 0.0f);
    static Image rgb(int w, int h, float fill = 0.0f) { return Image(w, h, 3, fill); }

    bool empty() const { return width == 0 || height == 0; }
    int64_t pixel_count() const { return int64_t(width) * height; }
    float* at(int x, int y) { return pixels.data() + (int64_t(y) * width + x) * channels; }
    const float* at(int x, int y) const {
        return pixels.data() + (int64_t(y) * width + x) * channels;
    }
    Vec3f rgb_at(int x, int y) const {
        const float* p = at(x, y);
        return channels >= 3 ? Vec3f(p[0], p[1], p[2]) : Vec3f(p[0], p[0], p[0]);
    }
    void set_rgb(int x, int y, const Vec3f& c);
    // Index of a named channel or -1.
    int channel_index(const std::string& name) const;
};

struct ImageLoadOptions {
    bool strict = false;         // any sanitised pixel (see the policy above) is an error
    bool keep_alpha = false;     // keep a 4th channel if present (else RGB only)
    bool linearize_8bit = true;  // sRGB-decode 8/16-bit integer formats
};

struct ImageLoadReport {
    // Each sanitised pixel is counted once, in the first of these that applies to it.
    int64_t pixels = 0;            // width x height of the file
    int64_t nonfinite_pixels = 0;  // NaN / -Inf (or +Inf outside half) in a channel: set to 0
    int64_t saturated_pixels = 0;  // +Inf in half (-> kHalfMax) or > kMaxImageValue (-> it)
    int64_t negative_pixels = 0;   // a negative channel, clamped to 0
    int first_bad_x = -1, first_bad_y = -1;  // the first sanitised pixel in row-major order
    int64_t sanitized_pixels() const {
        return nonfinite_pixels + negative_pixels + saturated_pixels;
    }
    // "2 NaN/Inf pixels set to 0, 1 pixel with negative channels clamped to 0, first at (3, 1)"
    // (empty when nothing was sanitised).
    std::string summary() const;
    std::string source_format;  // e.g. "openexr", "hdr", "png"
    std::string source_type;    // e.g. "half", "float", "uint8"
    int source_channels = 0;
};

// Loads EXR, HDR, PNG or JPEG to RGB (or RGBA) float. Grey images are expanded to RGB. The
// format is told by the file's first bytes, whatever its name, and only those four decoders
// (OpenImageIO's) ever see a file. Before any pixel is allocated the header is checked against
// the caps of core/limits.h (side, pixels, channels) and against the file's length (at most
// kMaxImageSamplesPerByte samples per byte). Throws lsf::Error naming the file for a missing,
// non-regular, truncated, corrupt, oversized or other-format file.
Image load_image(const std::filesystem::path& path, const ImageLoadOptions& options = {},
                 ImageLoadReport* report = nullptr);
// The same for an encoded image in memory (a glTF's embedded texture); `where` names it.
Image decode_image(std::span<const uint8_t> bytes, const std::string& where,
                   const ImageLoadOptions& options = {}, ImageLoadReport* report = nullptr);

// Loads every channel of a file with its stored names (e.g. an AOV EXR: "position.X", ...), as
// float, no colour decoding and no sanitising; the formats and checks of load_image. Throws
// lsf::Error naming the file.
Image load_image_channels(const std::filesystem::path& path);

// Applies the bad pixel policy above in place; returns the counts (no throw, no log).
// `half_source`: the values were stored as half floats (+Inf means an overflow, not garbage).
ImageLoadReport sanitize_pixels(Image& image, bool half_source = false);

// EXR with the image's channel names (defaults R,G,B,A / Y); any number of named channels,
// e.g. AOVs "position.X", "normal.X", ... `half` stores 16-bit floats.
void write_exr(const std::filesystem::path& path, const Image& image, bool half = false);

// Radiance RGBE (.hdr): 8-bit mantissas with a shared exponent (~1% precision, no negatives).
void write_hdr(const std::filesystem::path& path, const Image& image);

// 8-bit PNG (or JPG by extension): multiply by 2^exposure_stops, clamp to [0,1], sRGB encode.
// Non-finite values are written as 0. One or three/four channels.
void write_png(const std::filesystem::path& path, const Image& image, float exposure_stops = 0.0f);

// Writes by extension: .exr -> write_exr, .hdr -> write_hdr, .png/.jpg -> write_png.
void write_image(const std::filesystem::path& path, const Image& image,
                 float exposure_stops = 0.0f);

// sRGB transfer curve (IEC 61966-2-1), scalar.
float srgb_encode(float linear);
float srgb_decode(float encoded);

}  // namespace lsf
