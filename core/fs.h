// File helpers: atomic writes and whole-file reads with clear errors.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace lsf {

// Calls write(tmp_path) with a temporary path in the target's folder that keeps the target's
// extension, fsyncs it, then renames it over `path`. On any exception the temporary file is
// removed and the target is untouched.
void atomic_write(const std::filesystem::path& path,
                  const std::function<void(const std::filesystem::path& tmp)>& write);

// Atomically writes bytes / text.
void atomic_write_bytes(const std::filesystem::path& path, const void* data, size_t size);
void atomic_write_text(const std::filesystem::path& path, const std::string& text);

// Appends text to a file (created if absent) with one write and fsyncs it: a log that grows by
// a record at a time. A kill mid-write can leave only the last record cut short.
void append_text(const std::filesystem::path& path, const std::string& text);

// Reads a whole regular file of at most kMaxFileBytes (core/limits.h); throws
// lsf::Error("<path>", ...) when it is missing, not a regular file, too large or unreadable.
std::vector<uint8_t> read_file_bytes(const std::filesystem::path& path);
std::string read_file_text(const std::filesystem::path& path);

}  // namespace lsf
