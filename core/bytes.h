// The byte codec of lsf's binary formats (the .lsfw weights file, the .lsfprep prepared-asset
// file, training checkpoints): little-endian fixed-size values and counted arrays, and the
// FNV-1a 64 checksum two of them close with.
//
// ByteReader never reads past its bytes: every read checks the bytes left first, and an array's
// count is checked against the bytes left (and a cap) before its vector is allocated, so a
// count a file gives can never allocate more than the file holds. A failure is
// lsf::Error(where, "<field>: ...") naming the field.
#pragma once

#include "core/error.h"

#include <bit>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace lsf {

static_assert(std::endian::native == std::endian::little,
              "lsf's binary formats are little-endian; add byte swapping for this platform");

// FNV-1a 64; fnv1a64("") = 0xcbf29ce484222325, fnv1a64("a") = 0xaf63dc4c8601ec8c.
uint64_t fnv1a64(const void* data, size_t size, uint64_t hash = 0xcbf29ce484222325ull);
// FNV-1a 64 over the little-endian u64 words of the data (then its last size % 8 bytes one at a
// time, as fnv1a64): eight times fewer multiplies in the serial chain, for checksums of files of
// tens of MB (fnv1a64 takes ~1.3 ns a byte). Each step is a bijection of the hash, so a file
// that differs in one word always has another checksum. Not fnv1a64's values past 7 bytes.
uint64_t fnv1a64_words(const void* data, size_t size, uint64_t hash = 0xcbf29ce484222325ull);

class ByteWriter {
public:
    template <typename T>
    void put(const T& v) {
        static_assert(std::is_standard_layout_v<T>);  // plain values: numbers, fixed-size vectors
        put_bytes(&v, sizeof(T));
    }
    void put_bytes(const void* data, size_t size) {
        bytes_.append(static_cast<const char*>(data), size);
    }
    // u64 count, then the elements' bytes.
    template <typename T>
    void put_array(std::span<const T> v) {
        put<uint64_t>(v.size());
        put_bytes(v.data(), v.size_bytes());
    }
    template <typename T>
    void put_array(const std::vector<T>& v) {
        put_array(std::span<const T>(v));
    }
    // Zero bytes up to a multiple of `alignment` from the start.
    void pad_to(size_t alignment) {
        bytes_.resize((bytes_.size() + alignment - 1) / alignment * alignment, '\0');
    }
    size_t size() const { return bytes_.size(); }
    std::string& bytes() { return bytes_; }

private:
    std::string bytes_;
};

class ByteReader {
public:
    ByteReader(std::span<const uint8_t> bytes, std::string where)
        : bytes_(bytes), where_(std::move(where)) {}
    ByteReader(std::string_view bytes, std::string where)
        : ByteReader(std::span(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()),
                     std::move(where)) {}

    template <typename T>
    T get(const char* field) {
        static_assert(std::is_standard_layout_v<T>);  // plain values: numbers, fixed-size vectors
        T v;
        std::memcpy(&v, get_bytes(sizeof(T), field).data(), sizeof(T));
        return v;
    }
    // The next n bytes (a view into the input).
    std::span<const uint8_t> get_bytes(uint64_t n, const char* field) {
        if (n > remaining())
            fail(where_, "{}: {} bytes at offset {}, only {} left (truncated?)", field, n, at_,
                 remaining());
        const std::span<const uint8_t> out = bytes_.subspan(at_, size_t(n));
        at_ += size_t(n);
        return out;
    }
    // A u64 count, checked against `max_count` and the bytes left, then that many elements.
    template <typename T>
    std::vector<T> get_array(const char* field, uint64_t max_count) {
        static_assert(std::is_standard_layout_v<T>);  // plain values: numbers, fixed-size vectors
        const uint64_t n = get<uint64_t>(field);
        check_count(n, sizeof(T), max_count, field);
        std::vector<T> v(static_cast<size_t>(n));
        if (n) std::memcpy(v.data(), get_bytes(n * sizeof(T), field).data(), size_t(n) * sizeof(T));
        return v;
    }
    // An array that must hold exactly `count` elements (one per vertex, ...).
    template <typename T>
    std::vector<T> get_array_exactly(const char* field, uint64_t count) {
        const uint64_t n = get<uint64_t>(field);
        if (n != count) fail(where_, "{}: {} entries, expected {}", field, n, count);
        at_ -= sizeof(uint64_t);
        return get_array<T>(field, count);
    }
    // Fails unless `count` records of `record_bytes` each fit in the bytes left and count <=
    // max_count: what a reader checks before it allocates for a count the file gave.
    void check_count(uint64_t count, uint64_t record_bytes, uint64_t max_count,
                     const char* field) const {
        if (count > max_count)
            fail(where_, "{}: {} entries exceed the limit of {}", field, count, max_count);
        if (record_bytes != 0 && count > remaining() / record_bytes)
            fail(where_, "{}: {} entries of {} bytes, only {} bytes left (truncated?)", field,
                 count, record_bytes, remaining());
    }
    // Moves to `offset` from the start (for tables of offsets); past the end fails.
    void seek(uint64_t offset, const char* field) {
        if (offset > bytes_.size())
            fail(where_, "{}: offset {} is past the end ({} bytes)", field, offset, bytes_.size());
        at_ = size_t(offset);
    }
    uint64_t offset() const { return at_; }
    uint64_t remaining() const { return bytes_.size() - at_; }
    bool done() const { return at_ == bytes_.size(); }
    const std::string& where() const { return where_; }

private:
    std::span<const uint8_t> bytes_;
    std::string where_;
    size_t at_ = 0;
};

}  // namespace lsf
