// The installed package works for a user: `cmake --install` of this build tree into a temporary
// prefix, then examples/ configured with -DCMAKE_PREFIX_PATH=<prefix> (find_package(lsf), link
// lsf::runtime), built, and run on a tiny generated asset, HDRI and model. "Slow" in the name
// keeps it out of the sanitizer pass (ctest -E "Bench|Slow"): it compiles a program.
#include "core/fs.h"
#include "core/image.h"
#include "core/procedural_mesh.h"
#include "runtime_fixtures.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace lsf {
namespace {

namespace fs = std::filesystem;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

// Runs a shell command, output into `log`; returns the exit status.
int run(const std::string& cmd, const fs::path& log) {
    const int status = std::system((cmd + " > " + quote(log) + " 2>&1").c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

TEST(RuntimeInstallSlow, ExampleBuildsAgainstTheInstalledPackageAndRenders) {
    const fs::path dir = test::temp_dir();
    const fs::path prefix = dir / "prefix", log = dir / "log.txt";
    const std::string cmake = LSF_CMAKE_COMMAND;

    ASSERT_EQ(
        run(cmake + " --install " + quote(LSF_BINARY_DIR) + " --prefix " + quote(prefix), log), 0)
        << slurp(log);
    EXPECT_TRUE(fs::exists(prefix / "include/lsf/shader.h"));
    EXPECT_TRUE(fs::exists(prefix / "include/model/shading_model.h"));
    EXPECT_TRUE(fs::exists(prefix / "lib/cmake/lsf/lsfConfig.cmake"));
    // The lean package carries nothing of the trainer.
    EXPECT_FALSE(fs::exists(prefix / "include/autodiff"));
    EXPECT_FALSE(fs::exists(prefix / "include/train"));
    for (const auto& e : fs::recursive_directory_iterator(prefix)) {
        const std::string name = e.path().filename().string();
        EXPECT_EQ(name.find("autodiff"), std::string::npos) << e.path();
        EXPECT_EQ(name.find("lsf_train"), std::string::npos) << e.path();
    }

    const fs::path build = dir / "example-build";
    ASSERT_EQ(run(cmake + " -S " + quote(fs::path(LSF_SOURCE_DIR) / "examples") + " -B " +
                      quote(build) + " -G " + quote(LSF_CMAKE_GENERATOR) +
                      " -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=" +
                      quote(LSF_CXX_COMPILER) + " -DCMAKE_PREFIX_PATH=" + quote(prefix),
                  log),
              0)
        << slurp(log);
    ASSERT_EQ(run(cmake + " --build " + quote(build) + " -j 2", log), 0) << slurp(log);

    // Inputs: a tiny exported model, an icosphere asset (OBJ-free: glTF) and a small HDRI.
    const ModelConfig cfg = test::tiny_config();
    const test::ExportedModel em = test::export_tiny_model(cfg);
    atomic_write_bytes(dir / "model.lsfw", em.bytes.data(), em.bytes.size());
    Asset a;
    a.mesh = make_icosphere(0.1f, 2);
    finalize_mesh(a.mesh, a.report, "install test");
    write_gltf(dir / "sphere.glb", a);
    write_exr(dir / "env.exr", test::fixture_env().image());

    const fs::path out = dir / "out.exr";
    ASSERT_EQ(
        run(quote(build / "lsf_render_example") + " " + quote(dir / "model.lsfw") + " " +
                quote(dir / "sphere.glb") + " " + quote(dir / "env.exr") + " " + quote(out) + " 24",
            log),
        0)
        << slurp(log);
    // The example prints the render stats as one JSON line.
    std::istringstream lines(slurp(log));
    std::string line, json_line;
    while (std::getline(lines, line))
        if (!line.empty() && line[0] == '{') json_line = line;
    const nlohmann::json stats = nlohmann::json::parse(json_line);
    EXPECT_GT(stats["samples_shaded"].get<int64_t>(), 50);
    const Image img = load_image_channels(out);
    ASSERT_EQ(img.width, 24);
    ASSERT_EQ(img.channels, 4);
    double sum = 0.0;
    for (float v : img.pixels) {
        ASSERT_TRUE(std::isfinite(v));
        sum += v;
    }
    EXPECT_GT(sum, 0.0);
}

}  // namespace
}  // namespace lsf
