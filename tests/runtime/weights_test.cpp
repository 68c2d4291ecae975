// Shader::load on bad weights files: every truncation and every single-byte flip of a small file
// is an lsf::Error (never a crash or an out-of-bounds read: the ASan pass runs this), and each
// kind of damage names itself.
#include "core/error.h"
#include "core/fs.h"
#include "lsf/shader.h"
#include "test_util.h"
#include "weights_fixtures.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>

namespace lsf {
namespace {

using test::reseal;
ModelConfig small_config() { return test::tiny_weights_config(); }
std::vector<uint8_t> small_file() { return test::encode_weights(small_config()); }

std::string load_error(const std::vector<uint8_t>& bytes) {
    try {
        Shader::from_bytes(bytes, "bad.lsfw");
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

TEST(RuntimeWeights, LoadsAValidFileFromDisk) {
    const auto path = test::temp_dir() / "small.lsfw";
    const auto bytes = small_file();
    atomic_write_bytes(path, bytes.data(), bytes.size());
    const Shader s = Shader::load(path);
    EXPECT_TRUE(s.config() == small_config());
    EXPECT_EQ(s.describe()["kind"], "weights");
}

TEST(RuntimeWeights, EveryTruncationIsRejected) {
    const auto bytes = small_file();
    for (size_t n = 0; n < bytes.size(); ++n) {
        const std::string msg =
            load_error(std::vector<uint8_t>(bytes.begin(), bytes.begin() + long(n)));
        EXPECT_NE(msg.find("bad.lsfw"), std::string::npos) << "length " << n << ": " << msg;
    }
}

TEST(RuntimeWeights, EverySingleByteFlipIsRejected) {
    const auto bytes = small_file();
    for (size_t i = 0; i < bytes.size(); ++i)
        for (uint8_t mask : {uint8_t(0x01), uint8_t(0x80)}) {
            auto bad = bytes;
            bad[i] ^= mask;
            EXPECT_NE(load_error(bad), "") << "byte " << i << " mask " << int(mask);
        }
}

TEST(RuntimeWeights, EachKindOfDamageNamesItself) {
    const auto good = small_file();
    auto with = [&](auto&& edit) {
        auto b = good;
        edit(b);
        return load_error(b);
    };
    EXPECT_NE(with([](auto& b) { b[0] = 'X'; }).find("magic"), std::string::npos);
    EXPECT_NE(with([](auto& b) { b[4] = 9; }).find("version 9"), std::string::npos);
    EXPECT_NE(with([](auto& b) { b.resize(b.size() - 100); }).find("truncated"), std::string::npos);
    EXPECT_NE(with([](auto& b) { b[b.size() - 20] ^= 1; }).find("checksum"), std::string::npos);
    EXPECT_NE(load_error({}).find("too short"), std::string::npos);
    // A shape changed in the header (checksum recomputed): the structural checks catch it.
    const std::string s(good.begin(), good.end());
    const std::string from = "\"shape\":[2,7]", to = "\"shape\":[7,2]";
    ASSERT_NE(s.find(from), std::string::npos) << "encoder.0.weight is [code_width, 7]";
    std::string t = s;
    t.replace(t.find(from), from.size(), to);
    const std::string msg = load_error(reseal(std::vector<uint8_t>(t.begin(), t.end())));
    EXPECT_NE(msg.find("shape"), std::string::npos) << msg;
}

TEST(RuntimeWeights, MissingFileNamesIt) {
    try {
        Shader::load("/nonexistent/model.lsfw");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/model.lsfw"), std::string::npos);
    }
}

}  // namespace
}  // namespace lsf

namespace lsf {
namespace {

// The built-in general model is models/general.lsfw (same checksum and description), trained by
// `lsf train` with the committed models/general.train.json.
TEST(RuntimeWeights, BuiltInGeneralModelIsTheCommittedFile) {
    const Shader builtin = Shader::general();
    const Shader file = Shader::load(std::filesystem::path(LSF_SOURCE_DIR) / "models/general.lsfw");
    EXPECT_EQ(builtin.checksum(), file.checksum());
    EXPECT_EQ(builtin.describe().dump(), file.describe().dump());
    const auto d = builtin.describe();
    ASSERT_TRUE(d.contains("producer")) << d.dump();
    EXPECT_EQ(d["producer"].value("producer", std::string()), "lsf train");
    const auto committed = nlohmann::json::parse(
        read_file_text(std::filesystem::path(LSF_SOURCE_DIR) / "models/general.train.json"));
    EXPECT_EQ(d["producer"]["train_config"], committed);
}

}  // namespace
}  // namespace lsf
