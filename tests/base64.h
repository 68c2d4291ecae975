// Base64 (RFC 4648, with padding), for tests and fuzz seeds that embed a buffer or an image in a
// glTF data URI.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace lsf::test {

inline std::string base64(const std::vector<uint8_t>& in) {
    static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < in.size(); i += 3) {
        const uint32_t b = (uint32_t(in[i]) << 16) |
                           (i + 1 < in.size() ? uint32_t(in[i + 1]) << 8 : 0) |
                           (i + 2 < in.size() ? uint32_t(in[i + 2]) : 0);
        out += k[(b >> 18) & 63];
        out += k[(b >> 12) & 63];
        out += i + 1 < in.size() ? k[(b >> 6) & 63] : '=';
        out += i + 2 < in.size() ? k[b & 63] : '=';
    }
    return out;
}

}  // namespace lsf::test
