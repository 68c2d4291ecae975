// Whole-file reads (core/fs.h): only regular files, so a path an untrusted file names (a
// scene's HDRI, a glTF URI) cannot block on a FIFO or read a device without end.
#include "core/fs.h"

#include "test_util.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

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

}  // namespace
}  // namespace lsf
