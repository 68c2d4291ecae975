#include "core/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <unistd.h>

#include <cstdio>

namespace lsf {
namespace {

LogLevel g_level = LogLevel::Normal;
int g_rank = 0;

// spdlog's default logger writes to stdout; ours goes to stderr so --json stays parseable.
void install_stderr_logger() {
    static bool done = false;
    if (done) return;
    done = true;
    auto logger = spdlog::stderr_color_mt("lsf");
    logger->set_pattern("[%^%l%$] %v");
    spdlog::set_default_logger(logger);
}

spdlog::level::level_enum spdlog_level() {
    if (g_level == LogLevel::Verbose) return spdlog::level::debug;
    return g_level == LogLevel::Quiet || g_rank != 0 ? spdlog::level::warn : spdlog::level::info;
}

}  // namespace

void set_log_level(LogLevel level) {
    install_stderr_logger();
    g_level = level;
    spdlog::set_level(spdlog_level());
}

void set_log_rank(int rank, int size) {
    install_stderr_logger();
    g_rank = rank;
    spdlog::default_logger()->set_pattern(size > 1 ? fmt::format("[%^%l%$] [rank {}] %v", rank)
                                                   : std::string("[%^%l%$] %v"));
    spdlog::set_level(spdlog_level());
}

LogLevel log_level() { return g_level; }

Progress::Progress(std::string label, int64_t total)
    : label_(std::move(label)),
      total_(std::max<int64_t>(total, 1)),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {
    enabled_ = g_level != LogLevel::Quiet && g_rank == 0 &&
               (::isatty(STDERR_FILENO) || g_level == LogLevel::Verbose);
}

Progress::~Progress() { finish(); }

void Progress::add(int64_t n) {
    done_ += n;
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_draw_ < std::chrono::milliseconds(100)) return;
    std::unique_lock lock(mutex_, std::try_to_lock);
    if (lock.owns_lock()) draw(false);
}

void Progress::set_suffix(const std::string& suffix) {
    std::lock_guard lock(mutex_);
    suffix_ = suffix;
}

void Progress::finish() {
    std::lock_guard lock(mutex_);
    if (finished_) return;
    finished_ = true;
    if (!enabled_) return;
    draw(true);
    std::fputc('\n', stderr);
}

void Progress::draw(bool force) {
    const auto now = std::chrono::steady_clock::now();
    if (!force && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    const int64_t done = std::min<int64_t>(done_.load(), total_);
    const double frac = double(done) / double(total_);
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double eta = frac > 0 ? elapsed * (1.0 - frac) / frac : 0.0;
    constexpr int kWidth = 30;
    const int filled = int(frac * kWidth);
    std::string bar(kWidth, ' ');
    for (int i = 0; i < filled; ++i) bar[i] = '=';
    if (filled < kWidth) bar[filled] = '>';
    // Verbose mode in a log file: one line per draw; on a terminal: redraw in place.
    const char* lead = ::isatty(STDERR_FILENO) ? "\r" : "";
    const char* tail = ::isatty(STDERR_FILENO) ? "" : "\n";
    std::fprintf(stderr, "%s%s [%s] %3d%% %.1fs eta %.1fs %s%s", lead, label_.c_str(), bar.c_str(),
                 int(frac * 100), elapsed, eta, suffix_.c_str(), tail);
    std::fflush(stderr);
}

}  // namespace lsf
