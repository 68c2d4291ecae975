// End-to-end checks of the `lsf` binary: help everywhere, clear errors, --json output.
#include "core/image.h"
#include "test_util.h"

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

TEST(Cli, UnknownSubcommandFails) {
    EXPECT_NE(test::run_lsf("no-such-command").exit_code, 0);
}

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

TEST(Cli, StrictRejectsNonFinitePixels) {
    const auto dir = test::temp_dir();
    Image img = Image::rgb(8, 4, 1.0f);
    img.at(3, 2)[0] = std::nanf("");
    write_exr(dir / "nan.exr", img);
    auto r = test::run_lsf("--quiet info --json " + (dir / "nan.exr").string(), /*stdout_only=*/true);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(nlohmann::json::parse(r.output)["sanitized_pixels"], 1);
    r = test::run_lsf("info --strict " + (dir / "nan.exr").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("nan.exr"), std::string::npos);
}

}  // namespace
}  // namespace lsf
