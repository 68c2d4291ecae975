// Whole-file reads (core/fs.h): only regular files, so a path an untrusted file names (a
// scene's HDRI, a glTF URI) cannot block on a FIFO or read a device without end.
#include "core/fs.h"

#include "test_util.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>

namespace lsf {
namespace {

using test::error_of;

TEST(ReadFileBytes, ReadsRegularFilesOnly) {
    const auto dir = test::temp_dir();
    atomic_write_text(dir / "a.txt", "abc");
    EXPECT_EQ(read_file_text(dir / "a.txt"), "abc");
    EXPECT_NE(error_of([&] { read_file_bytes(dir / "missing"); }).find("file not found"),
              std::string::npos);
    EXPECT_NE(error_of([&] { read_file_bytes(dir); }).find("not a regular file"),
              std::string::npos);
    ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
    EXPECT_NE(error_of([&] { read_file_bytes(dir / "fifo"); }).find("not a regular file"),
              std::string::npos);
    EXPECT_NE(error_of([&] { read_file_bytes("/dev/zero"); }).find("not a regular file"),
              std::string::npos);
}

// Text as Windows tools save it (assimp-testmodels' box_UTF16BE.obj is one): UTF-8 with a byte
// order mark, UTF-16 in either order with one (a character beyond the BMP as a surrogate pair).
TEST(ReadFileText, ByteOrderMarksAndUtf16BecomeUtf8) {
    const auto dir = test::temp_dir();
    const auto write = [&](const char* name, const std::vector<uint8_t>& bytes) {
        atomic_write_bytes(dir / name, bytes.data(), bytes.size());
        return dir / name;
    };
    EXPECT_EQ(read_file_text(write("bom8", {0xEF, 0xBB, 0xBF, 'v', ' ', '1'})), "v 1");
    // "v é 😀": U+0076 U+0020 U+00E9 U+0020 U+1F600 (D83D DE00)
    const std::string want = "v \xC3\xA9 \xF0\x9F\x98\x80";
    EXPECT_EQ(read_file_text(write(
                  "be", {0xFE, 0xFF, 0, 'v', 0, ' ', 0, 0xE9, 0, ' ', 0xD8, 0x3D, 0xDE, 0x00})),
              want);
    EXPECT_EQ(read_file_text(write(
                  "le", {0xFF, 0xFE, 'v', 0, ' ', 0, 0xE9, 0, ' ', 0, 0x3D, 0xD8, 0x00, 0xDE})),
              want);
    EXPECT_EQ(read_file_text(write("plain", {'a', 0xE9})), std::string("a\xE9"));  // as it is
    EXPECT_NE(error_of([&] {
                  read_file_text(write("odd", {0xFE, 0xFF, 0}));
              }).find("odd length"),
              std::string::npos);
    EXPECT_NE(error_of([&] {
                  read_file_text(write("lone", {0xFE, 0xFF, 0xD8, 0x3D, 0, 'v'}));
              }).find("unpaired surrogate D83D at byte 2"),
              std::string::npos);
    EXPECT_NE(error_of([&] {
                  read_file_text(write("u32", {0xFF, 0xFE, 0, 0, 'v', 0, 0, 0}));
              }).find("UTF-32"),
              std::string::npos);
}

// The mapped read: the same bytes as read_file_bytes, the same refusals, an empty file as no
// bytes (mmap maps no empty range), and a mapping that outlives the file's replacement by rename
// (the prepared-asset files are rewritten that way while a reader may hold one).
TEST(MappedFile, MapsTheBytesOfRegularFilesOnly) {
    const auto dir = test::temp_dir();
    std::string text(100000, '\0');
    for (size_t i = 0; i < text.size(); ++i) text[i] = char(i * 131 % 251);
    atomic_write_text(dir / "a.bin", text);
    const std::vector<uint8_t> read = read_file_bytes(dir / "a.bin");
    {
        const MappedFile m(dir / "a.bin");
        ASSERT_EQ(m.bytes().size(), read.size());
        EXPECT_TRUE(std::equal(read.begin(), read.end(), m.bytes().begin()));
        atomic_write_bytes(dir / "a.bin", "replaced", 8, Durability::Unsynced);
        EXPECT_TRUE(std::equal(read.begin(), read.end(), m.bytes().begin()));
    }
    EXPECT_EQ(read_file_text(dir / "a.bin"), "replaced");
    atomic_write_text(dir / "empty", "");
    EXPECT_TRUE(MappedFile(dir / "empty").bytes().empty());
    EXPECT_NE(error_of([&] { MappedFile(dir / "missing"); }).find("file not found"),
              std::string::npos);
    EXPECT_NE(error_of([&] { MappedFile{dir}; }).find("not a regular file"), std::string::npos);
    ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
    EXPECT_NE(error_of([&] { MappedFile(dir / "fifo"); }).find("not a regular file"),
              std::string::npos);
}

}  // namespace
}  // namespace lsf
