// Logging through spdlog (stderr, so --json output on stdout stays clean) and a progress bar.
#pragma once

#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace lsf {

enum class LogLevel { Quiet, Normal, Verbose };
void set_log_level(LogLevel level);
LogLevel log_level();

// One rank of a job of `size` > 1 processes (core/communicator.h): its lines start with
// "[rank K]"; ranks other than 0 log only warnings and errors unless verbose, and draw no
// progress bar, so a job's log reads like one process's.
void set_log_rank(int rank, int size);

// A thread-safe progress bar on stderr: "label [=====>    ] 42% 1.2s eta 1.6s extra".
// Redraws at most 10 times a second and only when stderr is a terminal or in verbose mode;
// silent with --quiet and on ranks other than 0. add() may be called from any thread.
class Progress {
public:
    Progress(std::string label, int64_t total);
    ~Progress();
    void add(int64_t n = 1);
    void set_suffix(const std::string& suffix);  // e.g. "loss 0.012 3.1 it/s"
    void finish();

private:
    void draw(bool force);
    std::string label_;
    int64_t total_;
    std::atomic<int64_t> done_{0};
    std::chrono::steady_clock::time_point start_, last_draw_;
    std::mutex mutex_;
    std::string suffix_;
    bool enabled_ = false;
    bool finished_ = false;
};

}  // namespace lsf
