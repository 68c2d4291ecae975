#include "core/error.h"
#include "core/image.h"
#include "test_util.h"

#include <cmath>
#include <fstream>

namespace lsf {
namespace {

// Half floats keep 11 significant bits.
constexpr float kHalfRelTol = 1e-3f;
// One 8-bit sRGB step near mid-grey is ~0.2% in encoded value, ~0.5% in linear.
constexpr float kSrgb8Tol = 0.01f;

Image ramp(int w, int h, int c) {
    Image img(w, h, c);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int k = 0; k < c; ++k) img.at(x, y)[k] = 0.01f * (x + 2 * y) + 0.3f * k;
    return img;
}

TEST(Image, ExrRoundTripFloatIsExact) {
    const auto dir = test::temp_dir();
    Image img = ramp(7, 5, 3);
    write_exr(dir / "a.exr", img);
    ImageLoadReport report;
    Image back = load_image(dir / "a.exr", {}, &report);
    ASSERT_EQ(back.width, 7);
    ASSERT_EQ(back.height, 5);
    ASSERT_EQ(back.channels, 3);
    EXPECT_EQ(back.pixels, img.pixels);
    EXPECT_EQ(report.sanitized_pixels(), 0);
}

TEST(Image, ExrHalfRoundTripWithinHalfPrecision) {
    const auto dir = test::temp_dir();
    Image img = ramp(4, 4, 3);
    write_exr(dir / "h.exr", img, /*half=*/true);
    ImageLoadReport report;
    Image back = load_image(dir / "h.exr", {}, &report);
    EXPECT_EQ(report.source_type, "half");
    for (size_t i = 0; i < img.pixels.size(); ++i)
        EXPECT_NEAR(back.pixels[i], img.pixels[i], kHalfRelTol * std::abs(img.pixels[i]) + 1e-6f);
}

TEST(Image, MultiChannelAovNamesSurvive) {
    const auto dir = test::temp_dir();
    Image img(3, 2, 5);
    img.channel_names = {"R", "G", "B", "depth.Z", "mask.Y"};
    for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = float(i);
    write_exr(dir / "aov.exr", img);
    Image back = load_image(dir / "aov.exr");  // the colour loader keeps RGB only
    EXPECT_EQ(back.channels, 3);
    EXPECT_FLOAT_EQ(back.at(1, 1)[2], img.at(1, 1)[2]);
    Image all = load_image_channels(dir / "aov.exr");
    ASSERT_EQ(all.channels, 5);
    // Every named channel comes back with its own values, whatever order the file stores.
    for (const std::string name : {"R", "G", "B", "depth.Z", "mask.Y"}) {
        const int a = all.channel_index(name), b = img.channel_index(name);
        ASSERT_GE(a, 0) << name;
        EXPECT_FLOAT_EQ(all.at(2, 1)[a], img.at(2, 1)[b]) << name;
    }
}

TEST(Image, PngIsSrgbEncodedAndDecodedBack) {
    const auto dir = test::temp_dir();
    Image img(2, 1, 3);
    img.set_rgb(0, 0, Vec3f(0.18f, 0.5f, 1.0f));
    img.set_rgb(1, 0, Vec3f(0.0f, 0.02f, 4.0f));  // 4.0 clips to white
    write_png(dir / "p.png", img);
    Image back = load_image(dir / "p.png");
    EXPECT_NEAR(back.at(0, 0)[0], 0.18f, kSrgb8Tol);
    EXPECT_NEAR(back.at(0, 0)[1], 0.5f, kSrgb8Tol);
    EXPECT_NEAR(back.at(1, 0)[2], 1.0f, kSrgb8Tol);
    // Exposure +1 stop doubles linear values before encoding.
    write_png(dir / "e.png", img, 1.0f);
    EXPECT_NEAR(load_image(dir / "e.png").at(0, 0)[0], 0.36f, kSrgb8Tol);
}

TEST(Image, NonFinitePixelsAreZeroedAndCounted) {
    const auto dir = test::temp_dir();
    Image img = Image::rgb(3, 1, 1.0f);
    img.at(0, 0)[1] = std::nanf("");
    img.at(1, 0)[0] = INFINITY;  // a float file: +Inf is garbage, like NaN
    img.at(2, 0)[2] = -2.0f;
    write_exr(dir / "bad.exr", img);
    ImageLoadReport report;
    Image back = load_image(dir / "bad.exr", {}, &report);
    EXPECT_EQ(report.nonfinite_pixels, 2);
    EXPECT_EQ(report.negative_pixels, 1);
    EXPECT_EQ(report.first_bad_x, 0);
    // NaN / Inf pixels are zeroed whole; a negative channel alone is clamped.
    for (int x = 0; x < 2; ++x)
        for (int k = 0; k < 3; ++k) EXPECT_EQ(back.at(x, 0)[k], 0.0f) << x << " " << k;
    EXPECT_EQ(back.rgb_at(2, 0), Vec3f(1.0f, 1.0f, 0.0f));
    ImageLoadOptions strict;
    strict.strict = true;
    EXPECT_THROW(load_image(dir / "bad.exr", strict), Error);
}

TEST(Image, TruncatedExrIsAClearError) {
    const auto dir = test::temp_dir();
    write_exr(dir / "full.exr", ramp(64, 64, 3));
    std::ifstream in(dir / "full.exr", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    {
        std::ofstream out(dir / "cut.exr", std::ios::binary);
        out.write(bytes.data(), std::streamsize(bytes.size() / 2));
    }
    try {
        load_image(dir / "cut.exr");
        FAIL() << "truncated EXR was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("cut.exr"), std::string::npos) << e.what();
    }
}

TEST(Image, MissingAndGarbageFilesAreClearErrors) {
    const auto dir = test::temp_dir();
    EXPECT_THROW(load_image(dir / "nope.exr"), Error);
    {
        std::ofstream out(dir / "junk.exr");
        out << "this is not an image";
    }
    try {
        load_image(dir / "junk.exr");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("junk.exr"), std::string::npos);
    }
}

// lsf tells the format by the bytes and lets only its four decoders see a file: OpenImageIO on
// its own would try each of its readers on bytes its extension's reader refuses.
TEST(Image, OnlyExrHdrPngAndJpegAreReadWhateverTheName) {
    const auto dir = test::temp_dir();
    write_png(dir / "a.png", ramp(4, 2, 3));
    std::filesystem::copy_file(dir / "a.png", dir / "named.exr");
    EXPECT_EQ(load_image(dir / "named.exr").width, 4);
    {
        std::ofstream out(dir / "bmp.exr", std::ios::binary);
        out << "BM" << std::string(60, '\0');
    }
    EXPECT_NE(test::error_of([&] { load_image(dir / "bmp.exr"); }).find("not an EXR, HDR, PNG"),
              std::string::npos);
    std::filesystem::create_directories(dir / "dir.exr");
    EXPECT_NE(test::error_of([&] { load_image(dir / "dir.exr"); }).find("folder"),
              std::string::npos);
}

// A 60-byte Radiance header can claim any size: the size is checked against the caps and the
// file's length before the pixels are allocated (a 30000^2 float image is 10 GB).
TEST(Image, HeaderSizesBeyondTheCapsOrTheFileAreRejected) {
    const auto dir = test::temp_dir();
    auto hdr = [&](const std::string& size) {
        std::ofstream out(dir / "big.hdr", std::ios::binary);
        out << "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" << size << "\n" << std::string(16, '\1');
        out.close();
        return test::error_of([&] { load_image(dir / "big.hdr"); });
    };
    EXPECT_NE(hdr("-Y 30000 +X 30000").find("exceeds the limits"), std::string::npos);
    EXPECT_NE(hdr("-Y 8000 +X 8000").find("cannot hold"), std::string::npos);
}

// OpenEXR allocates an attribute's size as the header gives it while it opens the file: a
// 700-byte EXR asked for 800 MB (fuzzing, tests/fuzz/corpus/image/crash-exr-*). lsf walks the
// header first, so both crash inputs and a string vector with a huge inner length fail on it.
TEST(Image, ExrHeadersAreCheckedBeforeOpenExrReadsThem) {
    const auto dir = test::temp_dir();
    for (const char* name : {"crash-exr-attribute-size", "crash-exr-chlist-desync"}) {
        const std::string msg = test::error_of([&] {
            load_image(std::filesystem::path(LSF_SOURCE_DIR) / "tests/fuzz/corpus/image" / name);
        });
        EXPECT_NE(msg.find("EXR header"), std::string::npos) << name << ": " << msg;
    }
    write_exr(dir / "ok.exr", ramp(4, 2, 3));
    std::ifstream in(dir / "ok.exr", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    // A stringvector attribute holding one string that claims 2^30 bytes.
    std::string attribute = std::string("note") + '\0' + "stringvector" + '\0';
    const int32_t size = 8, inner = 1 << 30;
    attribute.append(reinterpret_cast<const char*>(&size), 4);
    attribute.append(reinterpret_cast<const char*>(&inner), 4);
    attribute.append("abcd");
    bytes.insert(8, attribute);
    {
        std::ofstream out(dir / "bad.exr", std::ios::binary);
        out << bytes;
    }
    EXPECT_NE(test::error_of([&] { load_image(dir / "bad.exr"); }).find("a string past its end"),
              std::string::npos);
    EXPECT_EQ(load_image(dir / "ok.exr").width, 4);
}

TEST(Image, FailedWriteLeavesNoFile) {
    const auto dir = test::temp_dir();
    EXPECT_THROW(write_image(dir / "x.tiff2", Image::rgb(2, 2)), Error);
    EXPECT_THROW(write_exr(dir / "empty.exr", Image()), Error);
    EXPECT_FALSE(std::filesystem::exists(dir / "empty.exr"));
    for (auto& entry : std::filesystem::directory_iterator(dir)) ADD_FAILURE() << entry.path();
}

}  // namespace
}  // namespace lsf
