#include "core/image.h"

#include "core/error.h"
#include "core/fs.h"

#include <OpenImageIO/imageio.h>
#include <spdlog/spdlog.h>

#include <cmath>

namespace lsf {
namespace fs = std::filesystem;

namespace {

std::vector<std::string> default_channel_names(int channels) {
    switch (channels) {
        case 1: return {"Y"};
        case 2: return {"Y", "A"};
        case 3: return {"R", "G", "B"};
        case 4: return {"R", "G", "B", "A"};
        default: {
            std::vector<std::string> names;
            for (int c = 0; c < channels; ++c) names.push_back(fmt::format("C{}", c));
            return names;
        }
    }
}

std::string oiio_error(const std::unique_ptr<OIIO::ImageInput>& in) {
    std::string msg = in ? in->geterror() : OIIO::geterror();
    if (msg.empty()) msg = OIIO::geterror();
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
    return msg.empty() ? "unknown error" : msg;
}

}  // namespace

Image::Image(int w, int h, int c, float fill)
    : width(w),
      height(h),
      channels(c),
      pixels(size_t(std::max(w, 0)) * size_t(std::max(h, 0)) * size_t(std::max(c, 0)), fill),
      channel_names(default_channel_names(c)) {}

void Image::set_rgb(int x, int y, const Vec3f& c) {
    float* p = at(x, y);
    for (int k = 0; k < std::min(channels, 3); ++k) p[k] = c[k];
}

int Image::channel_index(const std::string& name) const {
    for (int c = 0; c < int(channel_names.size()); ++c)
        if (channel_names[c] == name) return c;
    return -1;
}

float srgb_encode(float x) {
    if (!(x > 0.0f)) return 0.0f;
    if (x >= 1.0f) return 1.0f;
    return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1.0f / 2.4f) - 0.055f;
}

float srgb_decode(float x) {
    if (!(x > 0.0f)) return 0.0f;
    return x <= 0.04045f ? x / 12.92f : std::pow((x + 0.055f) / 1.055f, 2.4f);
}

ImageLoadReport sanitize_pixels(Image& image, bool half_source) {
    ImageLoadReport report;
    report.pixels = image.pixel_count();
    const int c = image.channels;
    for (int64_t i = 0; i < image.pixel_count(); ++i) {
        float* p = image.pixels.data() + i * c;
        bool broken = false, saturated = false, negative = false;
        for (int k = 0; k < c; ++k) {
            const float x = p[k];
            if (std::isnan(x) || x == -INFINITY || (x == INFINITY && !half_source)) {
                broken = true;
            } else if (x == INFINITY) {
                p[k] = kHalfMax;
                saturated = true;
            } else if (x > kMaxImageValue) {
                p[k] = kMaxImageValue;
                saturated = true;
            } else if (x < 0.0f) {
                p[k] = 0.0f;
                negative = true;
            }
        }
        if (broken) std::fill(p, p + c, 0.0f);
        if (!(broken || saturated || negative)) continue;
        if (report.first_bad_x < 0) {
            report.first_bad_x = int(i % image.width);
            report.first_bad_y = int(i / image.width);
        }
        ++(broken      ? report.nonfinite_pixels
           : saturated ? report.saturated_pixels
                       : report.negative_pixels);
    }
    return report;
}

std::string ImageLoadReport::summary() const {
    if (sanitized_pixels() == 0) return {};
    std::string s;
    auto add = [&](int64_t n, const char* what) {
        if (n == 0) return;
        if (!s.empty()) s += ", ";
        s += fmt::format("{} {}", n, what);
    };
    add(nonfinite_pixels, "NaN/Inf pixels set to 0");
    add(saturated_pixels, "overflowing pixels clamped (+Inf in half to 65504, > 1e18 to 1e18)");
    add(negative_pixels, "pixels with negative channels clamped to 0");
    return s + fmt::format(", first at ({}, {})", first_bad_x, first_bad_y);
}

Image load_image(const fs::path& path, const ImageLoadOptions& options, ImageLoadReport* report) {
    const std::string where = path.string();
    if (!fs::exists(path)) fail(where, "file not found");
    if (fs::is_directory(path)) fail(where, "is a folder, expected an image file");
    auto in = OIIO::ImageInput::open(where);
    if (!in) fail(where, "cannot read image: {}", oiio_error(in));
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
        fail(where, "image has no pixels ({} x {} x {})", spec.width, spec.height, spec.nchannels);
    if (int64_t(spec.width) * spec.height > (int64_t(1) << 31))
        fail(where, "image is too large ({} x {})", spec.width, spec.height);
    const int src_channels = spec.nchannels;
    std::vector<float> raw(size_t(spec.width) * spec.height * src_channels);
    if (!in->read_image(0, 0, 0, src_channels, OIIO::TypeDesc::FLOAT, raw.data()))
        fail(where, "cannot decode pixels (truncated or corrupt file?): {}", oiio_error(in));
    const OIIO::TypeDesc src_type = spec.format;
    const std::string format = in->format_name();
    // +Inf in a half channel is an overflow (values above 65504 do not fit), not garbage.
    bool half_source = false;
    for (int k = 0; k < std::min(src_channels, 3); ++k)
        half_source |= spec.channelformat(k).basetype == OIIO::TypeDesc::HALF;
    in->close();

    // 8/16-bit integer formats are display-encoded; float formats (EXR, HDR) are linear.
    const bool integer =
        src_type.basetype == OIIO::TypeDesc::UINT8 || src_type.basetype == OIIO::TypeDesc::UINT16 ||
        src_type.basetype == OIIO::TypeDesc::INT8 || src_type.basetype == OIIO::TypeDesc::INT16;
    const bool decode = integer && options.linearize_8bit;

    // Keep the first three colour channels (grey expanded to RGB) and optionally alpha.
    const bool has_alpha = spec.alpha_channel >= 0 || src_channels == 4 || src_channels == 2;
    const int alpha_src = spec.alpha_channel >= 0
                              ? spec.alpha_channel
                              : (src_channels == 4 ? 3 : (src_channels == 2 ? 1 : -1));
    const int out_channels = (options.keep_alpha && has_alpha) ? 4 : 3;
    Image image(spec.width, spec.height, out_channels);
    const int colour_channels = src_channels >= 3 ? 3 : 1;
    for (int64_t i = 0; i < image.pixel_count(); ++i) {
        const float* s = raw.data() + i * src_channels;
        float* d = image.pixels.data() + i * out_channels;
        for (int k = 0; k < 3; ++k) {
            const float v = s[colour_channels == 3 ? k : 0];
            d[k] = decode ? srgb_decode(v) : v;
        }
        if (out_channels == 4) d[3] = s[alpha_src];
    }

    ImageLoadReport r = sanitize_pixels(image, half_source);
    r.source_format = format;
    r.source_type = src_type.c_str();
    r.source_channels = src_channels;
    if (r.nonfinite_pixels == r.pixels)
        fail(where, "every pixel is NaN or infinite ({} x {}); nothing usable remains", spec.width,
             spec.height);
    if (r.sanitized_pixels() > 0) {
        if (options.strict) fail(where, "{} (rejected by --strict)", r.summary());
        spdlog::warn("{}: {}", where, r.summary());
    }
    if (report) *report = r;
    return image;
}

Image load_image_channels(const fs::path& path) {
    const std::string where = path.string();
    if (!fs::exists(path)) fail(where, "file not found");
    auto in = OIIO::ImageInput::open(where);
    if (!in) fail(where, "cannot read image: {}", oiio_error(in));
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
        fail(where, "image has no pixels");
    Image image(spec.width, spec.height, spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, image.pixels.data()))
        fail(where, "cannot decode pixels (truncated or corrupt file?): {}", oiio_error(in));
    image.channel_names = spec.channelnames;
    image.channel_names.resize(size_t(spec.nchannels));
    return image;
}

void write_exr(const fs::path& path, const Image& image, bool half) {
    const std::string where = path.string();
    if (image.empty()) fail(where, "refusing to write an empty image");
    LSF_CHECK_EQ(image.pixels.size(), size_t(image.pixel_count()) * image.channels);
    atomic_write(path, [&](const fs::path& tmp) {
        auto out = OIIO::ImageOutput::create(tmp.string());
        if (!out) fail(where, "cannot create EXR writer: {}", OIIO::geterror());
        OIIO::ImageSpec spec(image.width, image.height, image.channels,
                             half ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::FLOAT);
        spec.channelnames = image.channel_names.size() == size_t(image.channels)
                                ? image.channel_names
                                : default_channel_names(image.channels);
        const int alpha = image.channel_index("A");
        spec.alpha_channel = alpha;
        spec.attribute("compression", "zip");
        // OpenImageIO stamps the wall-clock time unless DateTime is set; empty, it writes none,
        // so an image gives the same bytes in every run (sharded datasets are compared so).
        spec.attribute("DateTime", "");
        if (!out->open(tmp.string(), spec))
            fail(where, "cannot open for writing: {}", out->geterror());
        if (!out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data()))
            fail(where, "write failed: {}", out->geterror());
        if (!out->close()) fail(where, "close failed: {}", out->geterror());
    });
}

void write_hdr(const fs::path& path, const Image& image) {
    const std::string where = path.string();
    if (image.empty()) fail(where, "refusing to write an empty image");
    // RGBE holds three non-negative channels: grey is expanded, alpha and extras dropped.
    std::vector<float> rgb(size_t(image.pixel_count()) * 3);
    for (int64_t i = 0; i < image.pixel_count(); ++i)
        for (int k = 0; k < 3; ++k) {
            const float v =
                image.pixels[size_t(i) * image.channels + (image.channels >= 3 ? k : 0)];
            rgb[size_t(i) * 3 + k] = std::isfinite(v) ? std::max(v, 0.0f) : 0.0f;
        }
    atomic_write(path, [&](const fs::path& tmp) {
        auto out = OIIO::ImageOutput::create(tmp.string());
        if (!out) fail(where, "cannot create HDR writer: {}", OIIO::geterror());
        OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::FLOAT);
        if (!out->open(tmp.string(), spec))
            fail(where, "cannot open for writing: {}", out->geterror());
        if (!out->write_image(OIIO::TypeDesc::FLOAT, rgb.data()))
            fail(where, "write failed: {}", out->geterror());
        if (!out->close()) fail(where, "close failed: {}", out->geterror());
    });
}

void write_png(const fs::path& path, const Image& image, float exposure_stops) {
    const std::string where = path.string();
    if (image.empty()) fail(where, "refusing to write an empty image");
    const int out_channels = image.channels >= 4 ? 4 : (image.channels >= 3 ? 3 : 1);
    const float scale = std::exp2(exposure_stops);
    std::vector<uint8_t> bytes(size_t(image.pixel_count()) * out_channels);
    for (int64_t i = 0; i < image.pixel_count(); ++i) {
        const float* s = image.pixels.data() + i * image.channels;
        for (int k = 0; k < out_channels; ++k) {
            float v = s[k];
            if (!std::isfinite(v)) v = 0.0f;
            // Alpha is coverage, not radiance: no exposure, no transfer curve.
            const float e = (k == 3) ? std::clamp(v, 0.0f, 1.0f) : srgb_encode(v * scale);
            bytes[size_t(i) * out_channels + k] = uint8_t(std::lround(e * 255.0f));
        }
    }
    atomic_write(path, [&](const fs::path& tmp) {
        auto out = OIIO::ImageOutput::create(tmp.string());
        if (!out) fail(where, "cannot create image writer: {}", OIIO::geterror());
        OIIO::ImageSpec spec(image.width, image.height, out_channels, OIIO::TypeDesc::UINT8);
        if (!out->open(tmp.string(), spec))
            fail(where, "cannot open for writing: {}", out->geterror());
        if (!out->write_image(OIIO::TypeDesc::UINT8, bytes.data()))
            fail(where, "write failed: {}", out->geterror());
        if (!out->close()) fail(where, "close failed: {}", out->geterror());
    });
}

void write_image(const fs::path& path, const Image& image, float exposure_stops) {
    std::string ext = path.extension().string();
    for (char& ch : ext) ch = char(std::tolower(ch));
    if (ext == ".exr") return write_exr(path, image);
    if (ext == ".hdr") return write_hdr(path, image);
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg")
        return write_png(path, image, exposure_stops);
    fail(path.string(), "unsupported output extension '{}' (expected .exr, .hdr or .png)", ext);
}

}  // namespace lsf
