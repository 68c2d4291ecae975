#include "core/image.h"

#include "core/error.h"
#include "core/fs.h"
#include "core/limits.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>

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

std::string oiio_error(const OIIO::ImageInput* in) {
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

namespace {

// The formats lsf reads (README "Formats"), told by their first bytes, as OIIO names their
// readers; nullptr for anything else. Only these readers ever see a file: OIIO on its own picks
// a reader by the file name and, when that one refuses the bytes, tries each of its ~20 others
// (RAW, PSD, DDS, video through FFmpeg, ...), every one a decoder an untrusted file could reach.
const char* sniff_image_format(std::span<const uint8_t> head) {
    auto starts = [&](const char* sig, size_t n) {
        return head.size() >= n && std::memcmp(head.data(), sig, n) == 0;
    };
    if (starts("\x89PNG", 4)) return "png";
    if (starts("\xFF\xD8\xFF", 3)) return "jpeg";
    if (starts("\x76\x2F\x31\x01", 4)) return "openexr";
    if (starts("#?", 2)) return "hdr";
    return nullptr;
}

// The bytes of an image, a file's or memory's: read_at(offset, n, out) copies up to n bytes at
// `offset` and returns how many there were.
using ReadAt = std::function<size_t(uint64_t offset, size_t n, uint8_t* out)>;

// The caps on an image's size (core/limits.h), and what a file of `file_bytes` can hold.
void check_image_size(int64_t w, int64_t h, int64_t c, uint64_t file_bytes,
                      const std::string& where) {
    if (w > kMaxImageSide || h > kMaxImageSide || w * h > kMaxImagePixels || c > kMaxImageChannels)
        fail(where,
             "image of {} x {} x {} channels exceeds the limits ({} per side, {} pixels, {} "
             "channels)",
             w, h, c, kMaxImageSide, kMaxImagePixels, kMaxImageChannels);
    const int64_t holdable = kImageSamplesAnyFile + kMaxImageSamplesPerByte * int64_t(file_bytes);
    if (w * h * c > holdable)
        fail(where, "a {}-byte file cannot hold a {} x {} x {} image (truncated or corrupt?)",
             file_bytes, w, h, c);
}

// OpenEXR allocates what an EXR header gives while it opens the file, before lsf sees a size:
// an attribute's byte count (an 800 MB allocation from a 700-byte file, found by fuzzing), a
// string vector's lengths, a preview's width x height, the offset tables of the data window.
// So the header is walked here first (openexr.com, "OpenEXR File Layout"): every attribute must
// fit in the file and hold exactly what its type reads (OpenEXR reads a box2i's 16 bytes or a
// channel list up to its end whatever the size says, so a size that disagrees would put the
// two walks out of step), and each part's data window and channels must pass check_image_size.
void check_exr_header(const ReadAt& read_at, uint64_t file_bytes, const std::string& where) {
    const std::string at_header = where + ": EXR header";
    uint8_t v[8];
    if (read_at(0, 8, v) != 8) fail(at_header, "truncated");
    const uint32_t flags = uint32_t(v[5]) << 8 | uint32_t(v[6]) << 16;
    constexpr uint32_t kDeep = 0x800, kMultipart = 0x1000;
    if (flags & kDeep) fail(where, "deep EXR data is not an image lsf reads");
    uint64_t at = 8;
    auto i32 = [](const uint8_t* p) {
        return int32_t(uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 |
                       uint32_t(p[3]) << 24);
    };
    auto name = [&](const char* what) {
        uint8_t buf[256];
        const size_t n = read_at(at, sizeof(buf), buf);
        const auto* nul = static_cast<const uint8_t*>(std::memchr(buf, 0, n));
        if (!nul) fail(at_header, "{} longer than 255 bytes or truncated", what);
        at += size_t(nul - buf) + 1;
        return std::string(reinterpret_cast<const char*>(buf), size_t(nul - buf));
    };
    // The types OpenEXR reads as a fixed number of bytes.
    static const std::pair<std::string_view, int32_t> kFixed[] = {
        {"box2i", 16},      {"box2f", 16},   {"chromaticities", 32},
        {"compression", 1}, {"double", 8},   {"envmap", 1},
        {"float", 4},       {"int", 4},      {"keycode", 28},
        {"lineOrder", 1},   {"m33f", 36},    {"m33d", 72},
        {"m44f", 64},       {"m44d", 128},   {"rational", 8},
        {"tiledesc", 9},    {"timecode", 8}, {"v2i", 8},
        {"v2f", 8},         {"v2d", 16},     {"v3i", 12},
        {"v3f", 12},        {"v3d", 24},     {"deepImageState", 1}};
    // Lists are read whole to be walked; none is longer than this in a real file.
    constexpr int32_t kMaxList = 1 << 20;
    constexpr int kMaxParts = 64;
    for (int part = 0; part < kMaxParts; ++part) {
        int64_t width = -1, height = -1, channels = 0;
        for (std::string attribute = name("attribute name"); !attribute.empty();
             attribute = name("attribute name")) {
            const std::string type = name("attribute type");
            uint8_t size_bytes[4];
            if (read_at(at, 4, size_bytes) != 4) fail(at_header, "truncated");
            at += 4;
            const int32_t size = i32(size_bytes);
            if (size < 0 || uint64_t(size) > file_bytes - std::min(at, file_bytes))
                fail(at_header, "attribute {} of {} bytes does not fit in the {}-byte file",
                     attribute, size, file_bytes);
            auto bad = [&](const char* why) {
                fail(at_header, "attribute {} ({}, {} bytes): {}", attribute, type, size, why);
            };
            for (const auto& [fixed, bytes] : kFixed)
                if (type == fixed && size != bytes) bad("the wrong size for its type");
            std::vector<uint8_t> value;
            const bool walked = type == "chlist" || type == "stringvector" || type == "preview" ||
                                (attribute == "dataWindow" && type == "box2i");
            if (walked) {
                if (size > kMaxList) bad("too long");
                value.resize(size_t(size));
                if (read_at(at, value.size(), value.data()) != value.size()) bad("truncated");
            }
            if (type == "chlist") {
                // Entries of a name and 16 bytes, then an empty name: the last byte.
                size_t i = 0;
                while (i < value.size() && value[i] != 0) {
                    const auto* nul = static_cast<const uint8_t*>(
                        std::memchr(value.data() + i, 0, value.size() - i));
                    if (!nul) bad("an unterminated channel name");
                    i = size_t(nul - value.data()) + 1 + 16;
                    ++channels;
                }
                if (i + 1 != value.size()) bad("a channel list that does not end at its size");
            } else if (type == "stringvector") {
                for (size_t i = 0; i < value.size();) {
                    if (value.size() - i < 4) bad("a truncated string length");
                    const int32_t n = i32(value.data() + i);
                    if (n < 0 || uint64_t(n) > value.size() - i - 4) bad("a string past its end");
                    i += 4 + size_t(n);
                }
            } else if (type == "preview") {
                if (size < 8) bad("too short");
                const uint64_t w = uint32_t(i32(value.data())), h = uint32_t(i32(value.data() + 4));
                if (w * h * 4 != uint64_t(size) - 8) bad("not the preview's width x height x 4");
            } else if (attribute == "dataWindow" && type == "box2i") {
                width = int64_t(i32(value.data() + 8)) - i32(value.data()) + 1;
                height = int64_t(i32(value.data() + 12)) - i32(value.data() + 4) + 1;
                if (width < 1 || height < 1) bad("an empty window");
            }
            at += uint64_t(size);
        }
        if (width > 0)
            check_image_size(width, height, std::max<int64_t>(channels, 1), file_bytes, where);
        if (!(flags & kMultipart)) return;
        uint8_t next = 0;
        if (read_at(at, 1, &next) != 1 || next == 0) return;  // the list of headers ends
    }
    fail(at_header, "more than {} parts", kMaxParts);
}

// Opens an image file or bytes (`proxy`) with its format's reader and checks the header's
// size against the caps (core/limits.h) and the file's length before anything is allocated for
// its pixels.
std::unique_ptr<OIIO::ImageInput> open_checked(const std::string& where, const ReadAt& read_at,
                                               uint64_t file_bytes,
                                               OIIO::Filesystem::IOProxy* proxy) {
    uint8_t head[4] = {};
    const char* format = sniff_image_format({head, read_at(0, sizeof(head), head)});
    if (!format) fail(where, "not an EXR, HDR, PNG or JPEG image ({} bytes)", file_bytes);
    if (std::strcmp(format, "openexr") == 0) check_exr_header(read_at, file_bytes, where);
    auto in = OIIO::ImageInput::create(format);
    if (!in) fail(where, "no {} reader: {}", format, OIIO::geterror());
    OIIO::ImageSpec config, spec;
    config.attribute("oiio:UnassociatedAlpha", 1);  // colour must not be multiplied by alpha
    if (proxy) {
        in->set_ioproxy(proxy);
        // OIIO 2.4's readers take the proxy from the config (set_ioproxy alone is not enough).
        config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    }
    if (!in->open(proxy ? std::string("image.") + format : where, spec, config))
        fail(where, "cannot read image: {}", oiio_error(in.get()));
    const OIIO::ImageSpec& s = in->spec();
    if (s.width <= 0 || s.height <= 0 || s.nchannels <= 0 || s.depth > 1 || s.deep)
        fail(where, "image has no pixels lsf reads ({} x {} x {} channels{}{})", s.width, s.height,
             s.nchannels, s.depth > 1 ? ", a volume" : "", s.deep ? ", deep data" : "");
    check_image_size(s.width, s.height, s.nchannels, file_bytes, where);
    return in;
}

// The pixels of an opened image in lsf's layout: RGB (or RGBA), grey expanded, 8/16-bit
// integer formats sRGB-decoded when asked; then the bad pixel policy.
Image read_pixels(OIIO::ImageInput& in, const std::string& where, const ImageLoadOptions& options,
                  ImageLoadReport* report) {
    const OIIO::ImageSpec spec = in.spec();
    const int src_channels = spec.nchannels;
    std::vector<float> raw(size_t(spec.width) * spec.height * src_channels);
    if (!in.read_image(0, 0, 0, src_channels, OIIO::TypeDesc::FLOAT, raw.data()))
        fail(where, "cannot decode pixels (truncated or corrupt file?): {}", oiio_error(&in));
    const OIIO::TypeDesc src_type = spec.format;
    const std::string format = in.format_name();
    // +Inf in a half channel is an overflow (values above 65504 do not fit), not garbage.
    bool half_source = false;
    for (int k = 0; k < std::min(src_channels, 3); ++k)
        half_source |= spec.channelformat(k).basetype == OIIO::TypeDesc::HALF;
    in.close();

    // 8/16-bit integer formats are display-encoded; float formats (EXR, HDR) are linear.
    const bool integer =
        src_type.basetype == OIIO::TypeDesc::UINT8 || src_type.basetype == OIIO::TypeDesc::UINT16 ||
        src_type.basetype == OIIO::TypeDesc::INT8 || src_type.basetype == OIIO::TypeDesc::INT16;
    const bool decode = integer && options.linearize_8bit;

    // Keep the first three colour channels (grey expanded to RGB) and optionally alpha.
    const bool has_alpha = spec.alpha_channel >= 0 || src_channels == 4 || src_channels == 2;
    const int alpha_src = spec.alpha_channel >= 0 && spec.alpha_channel < src_channels
                              ? spec.alpha_channel
                              : (src_channels == 4 ? 3 : (src_channels == 2 ? 1 : -1));
    const int out_channels = (options.keep_alpha && has_alpha && alpha_src >= 0) ? 4 : 3;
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

// Opens an image file: regular files only (a FIFO would block the decoder).
std::unique_ptr<OIIO::ImageInput> open_image_file(const fs::path& path, const std::string& where) {
    std::error_code ec;
    if (!fs::exists(path, ec)) fail(where, "file not found");
    if (fs::is_directory(path, ec)) fail(where, "is a folder, expected an image file");
    if (!fs::is_regular_file(path, ec)) fail(where, "not a regular file, expected an image file");
    const uint64_t size = fs::file_size(path, ec);
    if (ec) fail(where, "cannot read: {}", ec.message());
    std::ifstream in(path, std::ios::binary);
    const ReadAt read_at = [&](uint64_t offset, size_t n, uint8_t* out) -> size_t {
        if (offset >= size) return 0;
        in.clear();
        in.seekg(std::streamoff(offset));
        in.read(reinterpret_cast<char*>(out), std::streamsize(n));
        return size_t(in.gcount());
    };
    return open_checked(where, read_at, size, nullptr);
}

}  // namespace

Image load_image(const fs::path& path, const ImageLoadOptions& options, ImageLoadReport* report) {
    const std::string where = path.string();
    return read_pixels(*open_image_file(path, where), where, options, report);
}

Image decode_image(std::span<const uint8_t> bytes, const std::string& where,
                   const ImageLoadOptions& options, ImageLoadReport* report) {
    OIIO::Filesystem::IOMemReader reader(const_cast<uint8_t*>(bytes.data()), bytes.size());
    const ReadAt read_at = [&](uint64_t offset, size_t n, uint8_t* out) -> size_t {
        if (offset >= bytes.size()) return 0;
        n = std::min<size_t>(n, bytes.size() - size_t(offset));
        std::memcpy(out, bytes.data() + offset, n);
        return n;
    };
    auto in = open_checked(where, read_at, bytes.size(), &reader);
    return read_pixels(*in, where, options, report);
}

Image load_image_channels(const fs::path& path) {
    const std::string where = path.string();
    const auto in = open_image_file(path, where);
    const OIIO::ImageSpec& spec = in->spec();
    Image image(spec.width, spec.height, spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, image.pixels.data()))
        fail(where, "cannot decode pixels (truncated or corrupt file?): {}", oiio_error(in.get()));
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
