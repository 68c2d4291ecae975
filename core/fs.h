// File helpers: atomic writes and whole-file reads with clear errors.
#pragma once

#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace lsf {

// Whether an atomic write also reaches the disk before it returns. Unsynced skips the fsyncs
// (most of the time of writing tens of MB here: 35 ms to the page cache, 180 ms with fsync):
// for a cache whose every read is checksummed and rebuilt when it fails, so that a crash
// before the kernel writes it back costs a rebuild, not a wrong result.
enum class Durability { Synced, Unsynced };

// Calls write(tmp_path) with a temporary path in the target's folder that keeps the target's
// extension, fsyncs it (Synced), then renames it over `path` (and fsyncs the folder). On any
// exception the temporary file is removed and the target is untouched.
void atomic_write(const std::filesystem::path& path,
                  const std::function<void(const std::filesystem::path& tmp)>& write,
                  Durability durability = Durability::Synced);

// Atomically writes bytes / text.
void atomic_write_bytes(const std::filesystem::path& path, const void* data, size_t size,
                        Durability durability = Durability::Synced);
void atomic_write_text(const std::filesystem::path& path, const std::string& text);

// Appends text to a file (created if absent) with one write and fsyncs it: a log that grows by
// a record at a time. A kill mid-write can leave only the last record cut short.
void append_text(const std::filesystem::path& path, const std::string& text);

// Reads a whole regular file of at most kMaxFileBytes (core/limits.h); throws
// lsf::Error("<path>", ...) when it is missing, not a regular file, too large or unreadable.
std::vector<uint8_t> read_file_bytes(const std::filesystem::path& path);
// The same, as UTF-8 text: a UTF-8 byte order mark is dropped, and UTF-16 with its mark (either
// order: what Windows tools save as "Unicode") is converted, so the parsers see one encoding;
// UTF-32, odd-length UTF-16 and unpaired surrogates are errors naming the file.
std::string read_file_text(const std::filesystem::path& path);

// A whole regular file mapped read-only, with read_file_bytes' checks and errors: its bytes are
// the page cache's, not a copy. For files of tens of MB, where a copy costs more than its read:
// first touching fresh memory takes ~1 ms per MB on the VMs we run on (bench/RESULTS.md,
// "Neural runtime", the prepared-asset file). The file must not be truncated while mapped (the
// prepared-asset files are replaced by rename, which leaves a mapping intact).
class MappedFile {
public:
    explicit MappedFile(const std::filesystem::path& path);
    MappedFile(MappedFile&& o) noexcept;
    MappedFile& operator=(MappedFile&&) = delete;
    MappedFile(const MappedFile&) = delete;
    ~MappedFile();
    std::span<const uint8_t> bytes() const { return {data_, size_}; }

private:
    const uint8_t* data_ = nullptr;
    size_t size_ = 0;
};

}  // namespace lsf
