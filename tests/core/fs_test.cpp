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
