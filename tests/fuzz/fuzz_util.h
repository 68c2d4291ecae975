// What every fuzz harness shares (tests/fuzz/CMakeLists.txt): a scratch folder of the process's
// own for the entry points that take a path, silent logging, and the one rule of what a harness
// lets pass.
//
// The rule: a malformed file must end in lsf::Error (the library's "bad input", naming the
// file). Anything else that escapes (a std::logic_error from a broken invariant, a
// nlohmann::json or std::filesystem exception, std::bad_alloc) reaches libFuzzer as a crash,
// as do ASan and UBSan reports, a hang and an allocation above the run's limit: each is a
// bug to fix in the library, never in the harness.
#pragma once

#include "core/error.h"

#include <spdlog/spdlog.h>

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace lsf::fuzz {

// A folder of this process's own (two runs side by side must not share files), created on
// first use and removed at exit; in memory where /dev/shm exists, since a harness writes a
// file per input (and lsf's atomic writes fsync).
inline const std::filesystem::path& scratch_dir() {
    static const std::filesystem::path dir = [] {
        std::error_code ec;
        const std::filesystem::path base = std::filesystem::is_directory("/dev/shm", ec)
                                               ? std::filesystem::path("/dev/shm")
                                               : std::filesystem::temp_directory_path();
        std::filesystem::path d = base / ("lsf-fuzz-" + std::to_string(::getpid()));
        std::filesystem::create_directories(d);
        std::atexit([] {
            std::error_code ec;
            std::filesystem::remove_all(scratch_dir(), ec);
        });
        return d;
    }();
    return dir;
}

// Writes the bytes to `name` in the scratch folder (no fsync, unlike lsf's atomic writes: a
// fuzz run writes a file per input) and returns its path.
inline std::filesystem::path write_scratch(const std::string& name, const void* data, size_t size) {
    const std::filesystem::path path = scratch_dir() / name;
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) std::abort();
    return path;
}

// Runs one input through an entry point: a success and lsf::Error are the two outcomes a file
// may have.
template <typename F>
void load_or_reject(F&& load) {
    try {
        load();
    } catch (const Error&) {
    }
}

// The little-endian bytes of v at `at` (checksum fix-ups: a forged checksum is the easiest
// part of a hostile file, so the harnesses reseal what they mutate and reach the structural
// checks behind it).
template <typename T>
void store_le(uint8_t* at, T v) {
    for (size_t i = 0; i < sizeof(T); ++i) at[i] = uint8_t(uint64_t(v) >> (8 * i));
}

}  // namespace lsf::fuzz

// libFuzzer's hook, called once before the first input (replay_main.cpp calls it too); each
// harness is one translation unit, so this header is included once per program.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
    // Warnings on malformed input come by the thousand; they would only slow the run.
    spdlog::set_level(spdlog::level::off);
    return 0;
}
