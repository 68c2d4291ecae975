// Errors and invariant checks.
//
// Bad input (a file, a field, a value a user gave) throws lsf::Error carrying the file and
// the field; the CLI's main catches it once, prints it and exits non-zero. Library code never
// exits the process. Broken internal invariants use LSF_CHECK*, which print both operands.
#pragma once

#include <fmt/format.h>

#include <stdexcept>
#include <string>

namespace lsf {

class Error : public std::runtime_error {
public:
    // `where` is a file path (optionally with ":field" or ":line"); may be empty.
    Error(std::string where, const std::string& message)
        : std::runtime_error(where.empty() ? message : where + ": " + message),
          where_(std::move(where)) {}
    const std::string& where() const { return where_; }

private:
    std::string where_;
};

template <typename... Args>
[[noreturn]] void fail(const std::string& where, fmt::format_string<Args...> f, Args&&... args) {
    throw Error(where, fmt::format(f, std::forward<Args>(args)...));
}

}  // namespace lsf

#define LSF_CHECK(cond)                                                             \
    do {                                                                            \
        if (!(cond))                                                                \
            throw std::logic_error(                                                 \
                fmt::format("{}:{}: check failed: {}", __FILE__, __LINE__, #cond)); \
    } while (0)

#define LSF_CHECK_OP(a, op, b)                                                                    \
    do {                                                                                          \
        const auto& lsf_a_ = (a);                                                                 \
        const auto& lsf_b_ = (b);                                                                 \
        if (!(lsf_a_ op lsf_b_))                                                                  \
            throw std::logic_error(fmt::format("{}:{}: check failed: {} {} {} ({} vs {})",        \
                                               __FILE__, __LINE__, #a, #op, #b, lsf_a_, lsf_b_)); \
    } while (0)
#define LSF_CHECK_EQ(a, b) LSF_CHECK_OP(a, ==, b)
#define LSF_CHECK_LT(a, b) LSF_CHECK_OP(a, <, b)
#define LSF_CHECK_LE(a, b) LSF_CHECK_OP(a, <=, b)
#define LSF_CHECK_GT(a, b) LSF_CHECK_OP(a, >, b)
#define LSF_CHECK_GE(a, b) LSF_CHECK_OP(a, >=, b)

#ifdef NDEBUG
#define LSF_DCHECK(cond) ((void)0)
#else
#define LSF_DCHECK(cond) LSF_CHECK(cond)
#endif
