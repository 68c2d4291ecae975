// The byte codec of lsf's binary formats (core/bytes.h): round trips, and a count the bytes
// cannot hold rejected before anything is allocated for it.
#include "core/bytes.h"

#include "test_util.h"

#include <gtest/gtest.h>

#include <array>
#include <limits>

namespace lsf {
namespace {

using test::error_of;

std::span<const uint8_t> span_of(const std::string& s) {
    return {reinterpret_cast<const uint8_t*>(s.data()), s.size()};
}

TEST(Fnv1a, KnownValues) {
    EXPECT_EQ(fnv1a64("", 0), 0xcbf29ce484222325ull);
    EXPECT_EQ(fnv1a64("a", 1), 0xaf63dc4c8601ec8cull);
}

// Values from a separate implementation of the definition (Python: the "<Q" words, then bytes).
TEST(Fnv1aWords, KnownValues) {
    EXPECT_EQ(fnv1a64_words("", 0), 0xcbf29ce484222325ull);
    EXPECT_EQ(fnv1a64_words("a", 1), fnv1a64("a", 1));  // under a word: bytes, as fnv1a64
    EXPECT_EQ(fnv1a64_words("abcdefgh", 8), 0x3919eeb00ee1e68cull);
    EXPECT_EQ(fnv1a64_words("abcdefghij", 10), 0xb7dc09287fb59bcfull);
}

// A checksum must see every bit: one flipped bit anywhere, in a word or the tail, changes it.
TEST(Fnv1aWords, EveryBitFlipChangesTheHash) {
    std::vector<uint8_t> b(29);
    for (size_t i = 0; i < b.size(); ++i) b[i] = uint8_t(i * 37 + 11);
    const uint64_t h = fnv1a64_words(b.data(), b.size());
    for (size_t i = 0; i < b.size(); ++i)
        for (int bit = 0; bit < 8; ++bit) {
            b[i] ^= uint8_t(1u << bit);
            EXPECT_NE(fnv1a64_words(b.data(), b.size()), h) << "byte " << i << " bit " << bit;
            b[i] ^= uint8_t(1u << bit);
        }
}

TEST(ByteCodec, RoundTripsValuesAndArraysLittleEndian) {
    ByteWriter w;
    w.put<uint32_t>(0x01020304u);
    w.put<uint8_t>(7);
    w.put_array(std::vector<float>{1.5f, -2.0f});
    w.put_array(std::vector<std::array<int16_t, 3>>{{1, 2, 3}});
    w.pad_to(8);
    EXPECT_EQ(w.size() % 8, 0u);
    EXPECT_EQ(uint8_t(w.bytes()[0]), 0x04);  // little-endian

    ByteReader r(span_of(w.bytes()), "mem");
    EXPECT_EQ(r.get<uint32_t>("a"), 0x01020304u);
    EXPECT_EQ(r.get<uint8_t>("b"), 7);
    EXPECT_EQ(r.get_array<float>("c", 2), (std::vector<float>{1.5f, -2.0f}));
    EXPECT_EQ((r.get_array_exactly<std::array<int16_t, 3>>("d", 1)[0]),
              (std::array<int16_t, 3>{1, 2, 3}));
    EXPECT_FALSE(r.done());  // the padding
    r.seek(w.size(), "end");
    EXPECT_TRUE(r.done());
}

TEST(ByteCodec, ReadsPastTheEndFailNamingTheField) {
    ByteWriter w;
    w.put<uint16_t>(1);
    ByteReader r(span_of(w.bytes()), "x.bin");
    const std::string msg = error_of([&] { r.get<uint32_t>("version"); });
    EXPECT_NE(msg.find("x.bin"), std::string::npos) << msg;
    EXPECT_NE(msg.find("version"), std::string::npos) << msg;
    EXPECT_NE(error_of([&] { r.seek(3, "table"); }).find("past the end"), std::string::npos);
}

// A 16-byte input that claims 2^61 floats must fail on the count, not in the allocator.
TEST(ByteCodec, HugeCountsAreRejectedBeforeAllocating) {
    ByteWriter w;
    w.put<uint64_t>(uint64_t(1) << 61);
    w.put<uint64_t>(0);
    {
        ByteReader r(span_of(w.bytes()), "mem");
        EXPECT_NE(error_of([&] {
                      r.get_array<float>("weights", std::numeric_limits<uint64_t>::max());
                  }).find("only 8 bytes left"),
                  std::string::npos);
    }
    {
        ByteReader r(span_of(w.bytes()), "mem");
        EXPECT_NE(error_of([&] { r.get_array<float>("weights", 100); }).find("limit of 100"),
                  std::string::npos);
    }
    {
        ByteReader r(span_of(w.bytes()), "mem");
        EXPECT_NE(error_of([&] { r.get_array_exactly<float>("ao", 12); }).find("expected 12"),
                  std::string::npos);
    }
}

}  // namespace
}  // namespace lsf
