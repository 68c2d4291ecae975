// The autodiff engine's one exception type.
//
// Every misuse the engine can detect (shape or dtype mismatch, a tensor from a previous step,
// a missing VJP rule, a corrupt checkpoint) throws lsf::ad::Error with a message that names the
// op or the field and says what was expected. autodiff depends on nothing of ours, so this is
// not lsf::Error; callers that want the CLI's "bad input" exit code rethrow it as lsf::Error.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace lsf::ad {

class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

namespace detail {

// Streams every argument into one string (g++ 12 has no std::format).
template <typename... Args>
std::string cat(Args&&... args) {
    std::ostringstream os;
    (os << ... << std::forward<Args>(args));
    return os.str();
}

template <typename... Args>
[[noreturn]] void fail(Args&&... args) {
    throw Error(cat(std::forward<Args>(args)...));
}

}  // namespace detail
}  // namespace lsf::ad

// Throws lsf::ad::Error("<where>: <message...>") when cond is false.
#define LSF_AD_REQUIRE(cond, ...)                          \
    do {                                                   \
        if (!(cond)) ::lsf::ad::detail::fail(__VA_ARGS__); \
    } while (0)
