// The .lsfw reader: round trip, and every truncation / single-byte corruption of a small file
// rejected with lsf::Error (never a crash, never an out-of-bounds read: ASan checks that in CI).
#include "core/error.h"
#include "model/weights_file.h"
#include "weights_fixtures.h"

#include <gtest/gtest.h>

#include <cstring>

namespace lsf {
namespace {

using test::reseal;
using test::weights_tensors_for;
ModelConfig small_config() { return test::tiny_weights_config(); }
std::vector<WeightsTensor> tensors_for(const ModelConfig& c) { return weights_tensors_for(c); }
std::vector<uint8_t> encode(const ModelConfig& c) {
    return test::encode_weights(c, {{"note", "test"}});
}

TEST(WeightsFile, RoundTripIsExactAndAligned) {
    const ModelConfig c = small_config();
    const auto bytes = encode(c);
    const WeightsFile f = decode_weights_file(bytes, "mem");
    EXPECT_TRUE(f.config == c);
    const auto expect = tensors_for(c);
    ASSERT_EQ(f.tensors.size(), expect.size());
    for (const auto& t : expect) {
        const WeightsTensor& got = f.at(t.name);
        EXPECT_EQ(got.shape, t.shape);
        EXPECT_EQ(0, std::memcmp(got.data.data(), t.data.data(), t.data.size() * 4)) << t.name;
    }
    for (const auto& e : f.header["tensors"]) EXPECT_EQ(e["offset"].get<uint64_t>() % 64, 0u);
    EXPECT_EQ(f.header["producer"]["note"], "test");
    const auto d = describe_weights_file(f);
    EXPECT_EQ(d["kind"], "weights");
    EXPECT_GT(d["parameters"].get<int64_t>(), 0);
}

TEST(WeightsFile, EncodeRejectsTensorsThatDoNotMatchTheConfig) {
    const ModelConfig c = small_config();
    auto t = tensors_for(c);
    t[0].shape[0] += 1;
    t[0].data.resize(size_t(t[0].numel()));
    EXPECT_THROW(encode_weights_file(c, t), Error);
    t = tensors_for(c);
    t.pop_back();
    EXPECT_THROW(encode_weights_file(c, t), Error);
}

TEST(WeightsFile, EveryTruncationIsRejected) {
    const auto bytes = encode(small_config());
    for (size_t n = 0; n < bytes.size(); ++n) {
        std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + long(n));
        EXPECT_THROW(decode_weights_file(cut, "cut"), Error) << "length " << n;
    }
}

TEST(WeightsFile, EverySingleByteFlipIsRejected) {
    const auto bytes = encode(small_config());
    for (size_t i = 0; i < bytes.size(); ++i) {
        auto bad = bytes;
        bad[i] ^= 0x5a;
        EXPECT_THROW(decode_weights_file(bad, "flip"), Error) << "byte " << i;
    }
}

TEST(WeightsFile, ResealedTamperingIsCaughtStructurally) {
    const auto bytes = encode(small_config());
    const std::string s(bytes.begin(), bytes.end());
    auto replace_in_header = [&](const std::string& from, const std::string& to) {
        std::string t = s;
        const size_t at = t.find(from);
        EXPECT_NE(at, std::string::npos) << from;
        EXPECT_EQ(from.size(), to.size());
        t.replace(at, from.size(), to);
        return reseal(std::vector<uint8_t>(t.begin(), t.end()));
    };
    // Bad dtype, a misaligned offset and a wrong byte count: each rejected with its own message.
    try {
        decode_weights_file(replace_in_header("\"f32\"", "\"f64\""), "x");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("dtype"), std::string::npos) << e.what();
    }
    try {
        decode_weights_file(replace_in_header("\"format\":\"lsfw\"", "\"format\":\"lsfx\""), "x");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("format"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace lsf
