#include "core/fs.h"

#include "core/error.h"
#include "core/limits.h"

#include <OpenImageIO/strutil.h>

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <utility>

namespace lsf {
namespace fs = std::filesystem;

namespace {

// A unique sibling of `path` that keeps its extension (OIIO picks the format by extension).
fs::path temp_sibling(const fs::path& path) {
    static std::atomic<uint64_t> counter{0};
    std::random_device rd;
    const std::string tag = fmt::format(".tmp-{}-{}-{:x}", ::getpid(), counter++, rd());
    return path.parent_path() / (path.stem().string() + tag + path.extension().string());
}

void fsync_path(const fs::path& path) {
    const int fd = ::open(path.c_str(), O_RDONLY);
    if (fd < 0) return;
    ::fsync(fd);
    ::close(fd);
}

}  // namespace

void atomic_write(const fs::path& path, const std::function<void(const fs::path&)>& write,
                  Durability durability) {
    const bool sync = durability == Durability::Synced;
    const fs::path parent = path.parent_path();
    if (!parent.empty()) {
        std::error_code ec;
        fs::create_directories(parent, ec);
        if (ec) fail(path.string(), "cannot create folder {}: {}", parent.string(), ec.message());
    }
    const fs::path tmp = temp_sibling(path);
    try {
        write(tmp);
        if (!fs::exists(tmp)) fail(path.string(), "writer produced no file");
        if (sync) fsync_path(tmp);
        std::error_code ec;
        fs::rename(tmp, path, ec);
        if (ec) fail(path.string(), "cannot rename temporary file: {}", ec.message());
        if (sync && !parent.empty()) fsync_path(parent);
    } catch (...) {
        std::error_code ec;
        fs::remove(tmp, ec);
        throw;
    }
}

void atomic_write_bytes(const fs::path& path, const void* data, size_t size,
                        Durability durability) {
    atomic_write(
        path,
        [&](const fs::path& tmp) {
            std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
            if (!out) fail(path.string(), "cannot open for writing");
            out.write(static_cast<const char*>(data), std::streamsize(size));
            out.flush();
            if (!out) fail(path.string(), "write failed (disk full?)");
        },
        durability);
}

void atomic_write_text(const fs::path& path, const std::string& text) {
    atomic_write_bytes(path, text.data(), text.size());
}

void append_text(const fs::path& path, const std::string& text) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) fail(path.string(), "cannot open for appending: {}", std::strerror(errno));
    const ssize_t n = ::write(fd, text.data(), text.size());
    const bool ok = n == ssize_t(text.size()) && ::fsync(fd) == 0;
    const int err = errno;
    ::close(fd);
    if (!ok) fail(path.string(), "append failed (disk full?): {}", std::strerror(err));
}

namespace {

// The size of a regular file within kMaxFileBytes. Only a regular file has a length to trust:
// a FIFO or a device (a path in a scene or a glTF URI can name one) would block or never end,
// and a folder's "length" is not its size.
uint64_t readable_file_size(const fs::path& path) {
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (!fs::exists(st)) fail(path.string(), "file not found");
    if (!fs::is_regular_file(st)) fail(path.string(), "not a regular file");
    const uint64_t size = fs::file_size(path, ec);
    if (ec) fail(path.string(), "cannot read: {}", ec.message());
    if (size > kMaxFileBytes)
        fail(path.string(), "{} bytes exceed the limit of {} bytes", size, kMaxFileBytes);
    return size;
}

}  // namespace

MappedFile::MappedFile(const fs::path& path) {
    const uint64_t size = readable_file_size(path);
    if (size == 0) return;  // mmap maps no empty range
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail(path.string(), "cannot open for reading: {}", std::strerror(errno));
    // MAP_POPULATE: the page tables filled in one call, not a fault per page.
    void* p = ::mmap(nullptr, size_t(size), PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
    const int err = errno;
    ::close(fd);
    if (p == MAP_FAILED) fail(path.string(), "cannot map for reading: {}", std::strerror(err));
    data_ = static_cast<const uint8_t*>(p);
    size_ = size_t(size);
}

MappedFile::MappedFile(MappedFile&& o) noexcept
    : data_(std::exchange(o.data_, nullptr)), size_(std::exchange(o.size_, 0)) {}

MappedFile::~MappedFile() {
    if (data_) ::munmap(const_cast<uint8_t*>(data_), size_);
}

std::vector<uint8_t> read_file_bytes(const fs::path& path) {
    const uint64_t size = readable_file_size(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(path.string(), "cannot open for reading");
    std::vector<uint8_t> bytes(static_cast<size_t>(size));
    if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(size)))
        fail(path.string(), "read failed");
    return bytes;
}

std::string read_file_text(const fs::path& path) {
    const auto b = read_file_bytes(path);
    const size_t n = b.size();
    if (n >= 3 && b[0] == 0xEF && b[1] == 0xBB && b[2] == 0xBF)  // a UTF-8 byte order mark
        return std::string(b.begin() + 3, b.end());
    const bool be = n >= 2 && b[0] == 0xFE && b[1] == 0xFF;
    const bool le = n >= 2 && b[0] == 0xFF && b[1] == 0xFE;
    if (!be && !le) return std::string(b.begin(), b.end());
    if (le && n >= 4 && b[2] == 0 && b[3] == 0)
        fail(path.string(), "UTF-32 text (byte order mark FF FE 00 00): expected UTF-8 or UTF-16");
    if (n % 2)
        fail(path.string(), "UTF-16 text ({} byte order mark) of an odd length, {} bytes",
             be ? "big-endian" : "little-endian", n);
    // The code units, checked for pairing here so that the error names where; OpenImageIO's
    // Strutil encodes them.
    std::u16string units((n - 2) / 2, u'\0');
    for (size_t k = 0; k < units.size(); ++k) {
        const uint8_t hi = b[2 + 2 * k + (be ? 0 : 1)], lo = b[2 + 2 * k + (be ? 1 : 0)];
        units[k] = char16_t(hi << 8 | lo);
    }
    for (size_t k = 0; k < units.size(); ++k) {
        const char16_t u = units[k];
        const bool high = u >= 0xD800 && u < 0xDC00, low = u >= 0xDC00 && u < 0xE000;
        const bool paired =
            high && k + 1 < units.size() && units[k + 1] >= 0xDC00 && units[k + 1] < 0xE000;
        if (low || (high && !paired))
            fail(path.string(), "UTF-16 text: an unpaired surrogate {:04X} at byte {}", unsigned(u),
                 2 + 2 * k);
        if (paired) ++k;
    }
    return OIIO::Strutil::utf16_to_utf8(units);
}

}  // namespace lsf
