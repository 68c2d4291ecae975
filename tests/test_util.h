// Shared test helpers: a fresh temporary folder per test, the lsf binary path, running it, and
// the message of a call that should fail.
#pragma once

#include "core/error.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>

namespace lsf::test {

// The lsf::Error message f throws, or "" when it does not throw.
inline std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

// A new empty folder under the build tree's test-tmp, named after the running test.
inline std::filesystem::path temp_dir() {
    const char* base = std::getenv("LSF_TEST_TMP");
    std::filesystem::path root = base ? base : std::filesystem::temp_directory_path();
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::filesystem::path dir = root / (std::string(info->test_suite_name()) + "." + info->name());
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir;
}

struct CommandResult {
    int exit_code = 0;
    std::string output;  // stdout + stderr
};

// Runs `lsf <args>` and captures stdout (+ stderr unless stdout_only, for --json output).
inline CommandResult run_lsf(const std::string& args, bool stdout_only = false) {
#ifdef LSF_CLI_PATH
    const std::string exe = LSF_CLI_PATH;
#else
    const std::string exe = "lsf";
#endif
    const std::string cmd = exe + " " + args + (stdout_only ? " 2>/dev/null" : " 2>&1");
    CommandResult r;
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) return {-1, "popen failed"};
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) r.output.append(buf, n);
    const int status = pclose(pipe);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

}  // namespace lsf::test
