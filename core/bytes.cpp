#include "core/bytes.h"

#include <bit>
#include <cstring>

namespace lsf {

uint64_t fnv1a64(const void* data, size_t size, uint64_t hash) {
    const auto* p = static_cast<const uint8_t*>(data);
    for (size_t i = 0; i < size; ++i) {
        hash ^= p[i];
        hash *= 0x100000001b3ull;
    }
    return hash;
}

uint64_t fnv1a64_words(const void* data, size_t size, uint64_t hash) {
    const auto* p = static_cast<const uint8_t*>(data);
    const size_t words = size / 8;
    for (size_t i = 0; i < words; ++i) {
        uint64_t w;
        std::memcpy(&w, p + 8 * i, 8);
        if constexpr (std::endian::native == std::endian::big) w = __builtin_bswap64(w);
        hash ^= w;
        hash *= 0x100000001b3ull;
    }
    return fnv1a64(p + 8 * words, size - 8 * words, hash);
}

}  // namespace lsf
