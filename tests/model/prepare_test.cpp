// Prepared-asset files (model/prepare.h): a prepare read from the folder is the prepare it
// replaces, a changed asset gets its own file, and a damaged file is rebuilt with a warning,
// never trusted or fatal.
#include "model/prepare.h"

#include "core/bytes.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/procedural_mesh.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace lsf {
namespace {

namespace fs = std::filesystem;

std::shared_ptr<const Asset> skin_sphere(float radius = 0.05f) {
    auto a = std::make_shared<Asset>(make_procedural_asset("sphere", radius, Vec3f::Ones()));
    a->material.type = "skin";
    a->material.mfp_mm = Vec3f(3.67f, 1.37f, 0.68f);
    return a;
}

AssetPrepareSettings settings() {
    AssetPrepareSettings s;
    s.candidates = 96;
    s.back_visibility = true;
    s.diffusion = DiffusionConfig{};
    return s;
}

void expect_same(const ModelAsset& a, const ModelAsset& b) {
    ASSERT_EQ(a.cache.vertex_count(), b.cache.vertex_count());
    EXPECT_TRUE(std::ranges::equal(a.cache.words(), b.cache.words()));
    EXPECT_TRUE(std::ranges::equal(a.back.words(), b.back.words()));
    EXPECT_EQ(a.back.normals(), b.back.normals());
    EXPECT_EQ(a.features.curvature, b.features.curvature);
    EXPECT_EQ(a.features.thickness, b.features.thickness);
    EXPECT_EQ(a.features.ao, b.features.ao);
    EXPECT_EQ(a.features.vis_sh, b.features.vis_sh);
    EXPECT_EQ(a.features.visibility, &a.cache);
    EXPECT_EQ(a.diffusion.offsets, b.diffusion.offsets);
    EXPECT_EQ(a.diffusion.neighbours, b.diffusion.neighbours);
    EXPECT_EQ(a.diffusion.weights, b.diffusion.weights);
    EXPECT_EQ(a.diffusion.node_of, b.diffusion.node_of);
    EXPECT_EQ(a.diffusion.vertex_share, b.diffusion.vertex_share);
    EXPECT_EQ(a.diffusion.vertices, b.diffusion.vertices);
}

TEST(PreparedAssetFile, ASecondPrepareReadsTheFileAndEqualsAFreshOne) {
    const fs::path dir = test::temp_dir() / "cache";
    const auto asset = skin_sphere();
    const auto fresh = prepare_model_asset(asset, settings());
    const auto first = prepare_model_asset(asset, settings(), dir);
    EXPECT_FALSE(first->from_cache);
    ASSERT_TRUE(fs::exists(first->cache_file));
    EXPECT_EQ(first->cache_file.parent_path(), dir);
    const auto second = prepare_model_asset(asset, settings(), dir);
    EXPECT_TRUE(second->from_cache);
    EXPECT_EQ(second->ms.visibility, 0.0) << "nothing traced";
    expect_same(*fresh, *first);
    expect_same(*fresh, *second);
    EXPECT_FALSE(second->diffusion.empty());
}

TEST(PreparedAssetFile, AnotherAssetOrModelSettingGetsItsOwnFile) {
    const fs::path dir = test::temp_dir();
    const auto a = prepare_model_asset(skin_sphere(), settings(), dir);
    const auto moved = prepare_model_asset(skin_sphere(0.06f), settings(), dir);
    AssetPrepareSettings more = settings();
    more.candidates = 128;
    const auto other_model = prepare_model_asset(skin_sphere(), more, dir);
    EXPECT_FALSE(moved->from_cache);
    EXPECT_FALSE(other_model->from_cache);
    EXPECT_NE(a->cache_file, moved->cache_file);
    EXPECT_NE(a->cache_file, other_model->cache_file);
    EXPECT_EQ(other_model->cache.candidates(), 128);
    // An opaque material has no kernel and its own file.
    auto lambert = std::make_shared<Asset>(*skin_sphere());
    lambert->material.type = "lambert";
    const auto opaque = prepare_model_asset(lambert, settings(), dir);
    EXPECT_NE(opaque->cache_file, a->cache_file);
    EXPECT_TRUE(prepare_model_asset(lambert, settings(), dir)->diffusion.empty());
}

TEST(PreparedAssetFile, ADamagedFileIsRebuiltNotTrusted) {
    const fs::path dir = test::temp_dir();
    const auto asset = skin_sphere();
    const auto fresh = prepare_model_asset(asset, settings());
    const fs::path file = prepare_model_asset(asset, settings(), dir)->cache_file;
    const std::vector<uint8_t> good = read_file_bytes(file);
    std::vector<std::vector<uint8_t>> damaged;
    damaged.emplace_back(good.begin(), good.begin() + good.size() / 2);  // truncated
    damaged.push_back(good);
    damaged.back()[good.size() / 3] ^= 0x10;  // a flipped bit
    damaged.push_back(good);
    damaged.back()[0] = 'X';  // not a prepared-asset file
    damaged.emplace_back();   // empty
    for (const std::vector<uint8_t>& bytes : damaged) {
        atomic_write_bytes(file, bytes.data(), bytes.size());
        const auto again = prepare_model_asset(asset, settings(), dir);
        EXPECT_FALSE(again->from_cache);
        expect_same(*fresh, *again);
        EXPECT_EQ(read_file_bytes(file), good) << "rewritten";
    }
}

// A file an older lsf wrote (version 1, checksummed byte by byte) is rebuilt, and the warning
// says it is another version, not a damaged file.
TEST(PreparedAssetFile, AnotherVersionsFileIsNamedAsSuchAndRebuilt) {
    const fs::path dir = test::temp_dir();
    const auto asset = skin_sphere();
    const fs::path file = prepare_model_asset(asset, settings(), dir)->cache_file;
    const std::vector<uint8_t> good = read_file_bytes(file);
    std::vector<uint8_t> old = good;
    const uint32_t v1 = 1;
    std::memcpy(old.data() + 8, &v1, 4);
    const uint64_t sum = fnv1a64(old.data(), old.size() - 8);
    std::memcpy(old.data() + old.size() - 8, &sum, 8);
    atomic_write_bytes(file, old.data(), old.size());
    std::ostringstream log;
    const auto previous = spdlog::default_logger();
    spdlog::set_default_logger(std::make_shared<spdlog::logger>(
        "test", std::make_shared<spdlog::sinks::ostream_sink_mt>(log)));
    const auto again = prepare_model_asset(asset, settings(), dir);
    spdlog::set_default_logger(previous);
    EXPECT_FALSE(again->from_cache);
    EXPECT_NE(log.str().find("version 1, this lsf reads 2"), std::string::npos) << log.str();
    EXPECT_EQ(log.str().find("checksum"), std::string::npos) << log.str();
    EXPECT_EQ(read_file_bytes(file), good) << "rewritten";
}

TEST(PreparedAssetFile, AFolderThatCannotBeWrittenIsNotAFailedPrepare) {
    const fs::path dir = test::temp_dir();
    const fs::path not_a_folder = dir / "file";
    std::ofstream(not_a_folder) << "x";
    const auto a = prepare_model_asset(skin_sphere(), settings(), not_a_folder);
    EXPECT_FALSE(a->from_cache);
    EXPECT_TRUE(a->cache_file.empty());
    expect_same(*prepare_model_asset(skin_sphere(), settings()), *a);
}

}  // namespace
}  // namespace lsf
