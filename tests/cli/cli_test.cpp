// End-to-end checks of the `lsf` binary: help everywhere, clear errors, --json output.
#include "core/fs.h"
#include "core/image.h"
#include "core/metrics.h"
#include "model/weights_file.h"
#include "test_util.h"
#include "weights_fixtures.h"

#include <nlohmann/json.hpp>

#include <fstream>
#include <regex>
#include <set>

namespace lsf {
namespace {

// Subcommand names listed under "Subcommands:" in a help text.
std::vector<std::string> subcommands_in(const std::string& help) {
    std::vector<std::string> names;
    const size_t at = help.find("Subcommands:");
    if (at == std::string::npos) return names;
    std::istringstream in(help.substr(at));
    std::string line;
    std::getline(in, line);
    const std::regex row(R"(^  ([a-z][a-z0-9-]*)\s)");
    while (std::getline(in, line)) {
        std::smatch m;
        if (std::regex_search(line, m, row)) names.push_back(m[1]);
    }
    return names;
}

TEST(Cli, EverySubcommandHasHelp) {
    std::vector<std::string> todo = {""};
    std::set<std::string> seen;
    while (!todo.empty()) {
        const std::string path = todo.back();
        todo.pop_back();
        const auto r = test::run_lsf(path + " --help");
        EXPECT_EQ(r.exit_code, 0) << "lsf " << path << " --help\n" << r.output;
        EXPECT_NE(r.output.find("Usage"), std::string::npos) << path;
        seen.insert(path);
        for (const auto& sub : subcommands_in(r.output)) todo.push_back(path + " " + sub);
    }
    EXPECT_TRUE(seen.count(" info")) << "info subcommand missing";
}

TEST(Cli, UnknownSubcommandFails) { EXPECT_NE(test::run_lsf("no-such-command").exit_code, 0); }

TEST(Cli, InfoMissingFileNamesIt) {
    const auto r = test::run_lsf("info /nonexistent/env.exr");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("/nonexistent/env.exr"), std::string::npos) << r.output;
}

TEST(Cli, InfoCorruptFileIsAnErrorNotACrash) {
    const auto dir = test::temp_dir();
    {
        std::ofstream(dir / "junk.exr") << "garbage";
        std::ofstream(dir / "junk.glb") << "garbage";
    }
    for (const char* f : {"junk.exr", "junk.glb"}) {
        const auto r = test::run_lsf("info " + (dir / f).string());
        EXPECT_EQ(r.exit_code, 1) << r.output;
        EXPECT_NE(r.output.find(f), std::string::npos) << r.output;
    }
}

TEST(Cli, InfoJsonDescribesAnHdri) {
    const auto dir = test::temp_dir();
    Image img = Image::rgb(64, 32, 1.0f);
    write_exr(dir / "white.exr", img);
    const auto r =
        test::run_lsf("--quiet info --json " + (dir / "white.exr").string(), /*stdout_only=*/true);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto j = nlohmann::json::parse(r.output);
    EXPECT_EQ(j["width"], 64);
    EXPECT_EQ(j["height"], 32);
    // A constant white map: energy 4 pi per channel.
    EXPECT_NEAR(j["energy"][0].get<double>(), 4.0 * 3.14159265358979, 1e-3);
    EXPECT_GT(j["skydome"]["kept_lights"].get<int>(), 0);
    const double kept = j["skydome"]["kept_energy_fraction"].get<double>();
    const double residual = j["skydome"]["residual_energy_fraction"].get<double>();
    EXPECT_NEAR(kept + residual, 1.0, 1e-4);
}

TEST(Cli, GlobalFlagsWorkAfterTheSubcommand) {
    // `lsf info X -q` must mean the same as `lsf -q info X`: no info-level log lines.
    const auto dir = test::temp_dir();
    write_exr(dir / "grey.exr", Image::rgb(16, 8, 0.5f));
    const auto before = test::run_lsf("-q info " + (dir / "grey.exr").string());
    const auto after = test::run_lsf("info " + (dir / "grey.exr").string() + " -q");
    ASSERT_EQ(before.exit_code, 0) << before.output;
    ASSERT_EQ(after.exit_code, 0) << after.output;
    EXPECT_EQ(after.output, before.output);
    const auto verbose = test::run_lsf("info " + (dir / "grey.exr").string() + " --verbose");
    EXPECT_EQ(verbose.exit_code, 0) << verbose.output;
}

TEST(Cli, CompareGivesTheProjectMetricsAndRejectsMismatches) {
    const auto dir = test::temp_dir();
    Image ref = Image::rgb(16, 16, 0.0f);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) ref.set_rgb(x, y, Vec3f(0.1f + 0.02f * x, 0.2f, 0.05f * y));
    Image off = ref;
    off.set_rgb(3, 4, Vec3f(5.0f, 0.0f, 0.0f));
    write_exr(dir / "ref.exr", ref);
    write_exr(dir / "off.exr", off);
    write_exr(dir / "small.exr", Image::rgb(8, 8, 0.5f));
    const auto same = test::run_lsf("compare --json --test " + (dir / "ref.exr").string() +
                                        " --reference " + (dir / "ref.exr").string(),
                                    /*stdout_only=*/true);
    ASSERT_EQ(same.exit_code, 0) << same.output;
    const auto js = nlohmann::json::parse(same.output);
    EXPECT_EQ(js["psnr"].get<double>(), kPsnrCapDb);  // identical images
    EXPECT_EQ(js["pixels"].get<int>(), 256);
    const auto diff = test::run_lsf("compare --json --test " + (dir / "off.exr").string() +
                                        " --reference " + (dir / "ref.exr").string(),
                                    /*stdout_only=*/true);
    ASSERT_EQ(diff.exit_code, 0) << diff.output;
    // The same figure as the library's compare_images on the same pixels.
    EXPECT_NEAR(nlohmann::json::parse(diff.output)["psnr"].get<double>(),
                compare_images(off, ref).psnr, 1e-9);
    const auto bad = test::run_lsf("compare --test " + (dir / "small.exr").string() +
                                   " --reference " + (dir / "ref.exr").string());
    EXPECT_NE(bad.exit_code, 0);
    EXPECT_NE(bad.output.find("small.exr"), std::string::npos) << bad.output;
}

TEST(Cli, InfoDescribesAWeightsFileAndRejectsACorruptOne) {
    const auto dir = test::temp_dir();
    const ModelConfig cfg;
    write_weights_file(dir / "m.lsfw", cfg, test::weights_tensors_for(cfg));
    const auto r = test::run_lsf("info --json " + (dir / "m.lsfw").string(), /*stdout_only=*/true);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto j = nlohmann::json::parse(r.output);
    EXPECT_EQ(j["kind"], "weights");
    EXPECT_EQ(j["networks"].size(), cfg.networks().size());
    const auto human = test::run_lsf("info " + (dir / "m.lsfw").string());
    EXPECT_EQ(human.exit_code, 0) << human.output;
    EXPECT_NE(human.output.find("parameters"), std::string::npos) << human.output;
    EXPECT_NE(human.output.find("model config version " + std::to_string(ModelConfig::kVersion)),
              std::string::npos)
        << human.output;
    EXPECT_NE(human.output.find("\"width_scale\""), std::string::npos) << human.output;
    // One flipped byte in the tensor data: the checksum names the damage.
    std::string bytes = read_file_text(dir / "m.lsfw");
    bytes[bytes.size() / 2] ^= 0x5a;
    atomic_write_text(dir / "bad.lsfw", bytes);
    const auto bad = test::run_lsf("info " + (dir / "bad.lsfw").string());
    EXPECT_EQ(bad.exit_code, 1) << bad.output;
    EXPECT_NE(bad.output.find("bad.lsfw"), std::string::npos) << bad.output;
}

TEST(Cli, CompareTellsWhetherTwoWeightsFilesAreBitIdentical) {
    const auto dir = test::temp_dir();
    const ModelConfig cfg;
    std::vector<WeightsTensor> tensors = test::weights_tensors_for(cfg);
    write_weights_file(dir / "a.lsfw", cfg, tensors);
    tensors[0].data[0] *= 1.0f + 1e-5f;  // one weight, relatively 1e-5 off
    write_weights_file(dir / "b.lsfw", cfg, tensors);
    auto compare = [&](const char* a, const char* b) {
        const auto r = test::run_lsf(
            "compare --json --test " + (dir / a).string() + " --reference " + (dir / b).string(),
            /*stdout_only=*/true);
        EXPECT_EQ(r.exit_code, 0) << r.output;
        return nlohmann::json::parse(r.output);
    };
    const auto same = compare("a.lsfw", "a.lsfw");
    EXPECT_TRUE(same["identical"].get<bool>());
    EXPECT_EQ(same["max_rel_diff"].get<double>(), 0.0);
    const auto diff = compare("b.lsfw", "a.lsfw");
    EXPECT_FALSE(diff["identical"].get<bool>());
    EXPECT_GT(diff["max_rel_diff"].get<double>(), 0.0);
    EXPECT_LE(diff["max_rel_diff"].get<double>(), 1e-5);
    EXPECT_EQ(diff["worst_tensor"], tensors[0].name);
    const auto mixed =
        test::run_lsf("compare --test " + (dir / "a.lsfw").string() + " --reference " +
                      (dir / "a.lsfw").string() + " --mask " + (dir / "a.lsfw").string());
    EXPECT_NE(mixed.exit_code, 0) << mixed.output;
}

// The cluster commands' input errors (the MPI runs themselves are scripts/test_mpi.sh's).
TEST(Cli, DatagenShardErrorsNameTheFlagAndMergeNamesTheFolder) {
    const auto dir = test::temp_dir();
    const auto bad = test::run_lsf("datagen dataset --preset micro --out " + (dir / "d").string() +
                                   " --shard 2/2");
    EXPECT_EQ(bad.exit_code, 1) << bad.output;
    EXPECT_NE(bad.output.find("--shard: expected K/N"), std::string::npos) << bad.output;
    EXPECT_FALSE(std::filesystem::exists(dir / "d")) << "nothing is written for a bad --shard";
    std::filesystem::create_directories(dir / "empty");
    const auto merge = test::run_lsf("datagen merge " + (dir / "empty").string());
    EXPECT_EQ(merge.exit_code, 1) << merge.output;
    EXPECT_NE(merge.output.find("no shard records"), std::string::npos) << merge.output;
}

TEST(Cli, StrictRejectsNonFinitePixels) {
    const auto dir = test::temp_dir();
    Image img = Image::rgb(8, 4, 1.0f);
    img.at(3, 2)[0] = std::nanf("");
    write_exr(dir / "nan.exr", img);
    auto r =
        test::run_lsf("--quiet info --json " + (dir / "nan.exr").string(), /*stdout_only=*/true);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(nlohmann::json::parse(r.output)["sanitized_pixels"], 1);
    r = test::run_lsf("info --strict " + (dir / "nan.exr").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("nan.exr"), std::string::npos);
}

}  // namespace
}  // namespace lsf
