// `lsf render` and `lsf eval` end to end: outputs written and readable, --json figures, clear
// errors with a non-zero exit for bad input.
#include "core/fs.h"
#include "core/image.h"
#include "core/procedural_mesh.h"
#include "datasets-synthetic/dataset.h"
#include "runtime_fixtures.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>

namespace lsf {
namespace {

namespace fs = std::filesystem;

struct Files {
    fs::path dir, model, asset, env, camera, scene;
};

Files make_files() {
    Files f;
    f.dir = test::temp_dir();
    const test::ExportedModel em = test::export_tiny_model(test::tiny_config());
    f.model = f.dir / "model.lsfw";
    atomic_write_bytes(f.model, em.bytes.data(), em.bytes.size());
    Asset a;
    a.mesh = make_icosphere(0.1f, 2);
    finalize_mesh(a.mesh, a.report, "cli test");
    f.asset = f.dir / "sphere.glb";
    write_gltf(f.asset, a);
    f.env = f.dir / "env.exr";
    write_exr(f.env, test::fixture_env().image());
    f.camera = f.dir / "camera.json";
    atomic_write_text(f.camera, camera_to_json(test::fixture_camera(20)).dump());
    f.scene = f.dir / "scene.json";
    atomic_write_text(f.scene, nlohmann::json{{"asset", "sphere.glb"},
                                              {"hdri", {{"path", "env.exr"}}},
                                              {"camera", camera_to_json(test::fixture_camera(20))}}
                                   .dump());
    return f;
}

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

TEST(RuntimeCli, RenderSceneAndPartsGiveTheSameExr) {
    const Files f = make_files();
    const auto a = test::run_lsf("--quiet render --json --model " + q(f.model) + " --scene " +
                                     q(f.scene) + " --out " + q(f.dir / "a.exr"),
                                 /*stdout_only=*/true);
    ASSERT_EQ(a.exit_code, 0) << a.output;
    const auto j = nlohmann::json::parse(a.output);
    EXPECT_GT(j["render"]["samples_shaded"].get<int64_t>(), 50);
    EXPECT_TRUE(j["prepare"].contains("asset_ms"));
    const auto b = test::run_lsf("--quiet render --model " + q(f.model) + " --asset " + q(f.asset) +
                                 " --hdri " + q(f.env) + " --camera " + q(f.camera) + " --out " +
                                 q(f.dir / "b.exr") + " --stats");
    ASSERT_EQ(b.exit_code, 0) << b.output;
    const Image ia = load_image_channels(f.dir / "a.exr"),
                ib = load_image_channels(f.dir / "b.exr");
    ASSERT_EQ(ia.channels, 4);
    EXPECT_EQ(ia.pixels, ib.pixels);
    double sum = 0;
    for (float v : ia.pixels) {
        ASSERT_TRUE(std::isfinite(v));
        sum += v;
    }
    EXPECT_GT(sum, 0.0);
}

// Without --model, `lsf render` uses the built-in general model: the image is the one the
// committed models/general.lsfw renders, and it is not the tiny model's.
TEST(RuntimeCli, RenderWithoutModelUsesTheBuiltInGeneralModel) {
    const Files f = make_files();
    const fs::path file = fs::path(LSF_SOURCE_DIR) / "models" / "general.lsfw";
    const auto a = test::run_lsf("--quiet render --scene " + q(f.scene) + " --out " +
                                 q(f.dir / "builtin.exr"));
    ASSERT_EQ(a.exit_code, 0) << a.output;
    const auto b = test::run_lsf("--quiet render --model " + q(file) + " --scene " + q(f.scene) +
                                 " --out " + q(f.dir / "file.exr"));
    ASSERT_EQ(b.exit_code, 0) << b.output;
    const auto c = test::run_lsf("--quiet render --model " + q(f.model) + " --scene " + q(f.scene) +
                                 " --out " + q(f.dir / "tiny.exr"));
    ASSERT_EQ(c.exit_code, 0) << c.output;
    const Image builtin = load_image_channels(f.dir / "builtin.exr");
    EXPECT_EQ(builtin.pixels, load_image_channels(f.dir / "file.exr").pixels);
    EXPECT_NE(builtin.pixels, load_image_channels(f.dir / "tiny.exr").pixels);
    double sum = 0;
    for (float v : builtin.pixels) {
        ASSERT_TRUE(std::isfinite(v));
        sum += v;
    }
    EXPECT_GT(sum, 0.0);
}

TEST(RuntimeCli, RenderPngWithExposure) {
    const Files f = make_files();
    const auto r = test::run_lsf("--quiet render --model " + q(f.model) + " --scene " + q(f.scene) +
                                 " --out " + q(f.dir / "a.png") + " --exposure 1");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const Image img = load_image(f.dir / "a.png");
    EXPECT_EQ(img.width, 20);
}

TEST(RuntimeCli, RenderBackgroundAndAntialiasOptions) {
    const Files f = make_files();
    auto render = [&](const std::string& opts, const std::string& name) {
        const auto r = test::run_lsf("--quiet render --model " + q(f.model) + " --scene " +
                                     q(f.scene) + " --out " + q(f.dir / name) + " " + opts);
        EXPECT_EQ(r.exit_code, 0) << opts << ": " << r.output;
        return load_image_channels(f.dir / name);
    };
    const Image env = render("", "env.exr");  // defaults: 3 x 3 edges, the HDRI behind
    const Image none = render("--background none", "none.exr");
    const Image centre = render("--antialias 1 --background none", "centre.exr");
    int64_t background = 0, partial = 0;
    for (int64_t p = 0; p < env.pixel_count(); ++p) {
        const float* e = env.pixels.data() + p * 4;
        const float* n = none.pixels.data() + p * 4;
        const float* c = centre.pixels.data() + p * 4;
        EXPECT_EQ(e[3], n[3]) << "alpha is the coverage either way";
        if (n[3] == 0.0f) {
            EXPECT_EQ(n[0] + n[1] + n[2], 0.0f);
            background += e[0] + e[1] + e[2] > 0.0f;
        }
        partial += n[3] > 0.0f && n[3] < 1.0f;
        EXPECT_TRUE(c[3] == 0.0f || c[3] == 1.0f) << "centres only: alpha is the mask";
    }
    EXPECT_GT(background, 0) << "--background env shows the HDRI";
    EXPECT_GT(partial, 0) << "silhouette pixels are partly covered";
    const auto bad = test::run_lsf("render --model " + q(f.model) + " --scene " + q(f.scene) +
                                   " --out " + q(f.dir / "x.exr") + " --antialias 0");
    EXPECT_NE(bad.exit_code, 0);
    EXPECT_NE(bad.output.find("antialias"), std::string::npos) << bad.output;
}

TEST(RuntimeCli, RenderBadInputFailsNamingIt) {
    const Files f = make_files();
    // Both a scene and parts; parts without a camera; a bad extension; a corrupt model.
    for (const std::string& args : {"--scene " + q(f.scene) + " --asset " + q(f.asset),
                                    "--asset " + q(f.asset) + " --hdri " + q(f.env)}) {
        const auto r = test::run_lsf("render --model " + q(f.model) + " " + args + " --out " +
                                     q(f.dir / "x.exr"));
        EXPECT_EQ(r.exit_code, 1) << r.output;
        EXPECT_NE(r.output.find("--camera"), std::string::npos) << r.output;
    }
    const auto ext = test::run_lsf("render --model " + q(f.model) + " --scene " + q(f.scene) +
                                   " --out " + q(f.dir / "x.tif"));
    EXPECT_EQ(ext.exit_code, 1);
    EXPECT_NE(ext.output.find("x.tif"), std::string::npos) << ext.output;
    auto bytes = read_file_bytes(f.model);
    bytes.resize(bytes.size() / 2);
    atomic_write_bytes(f.dir / "cut.lsfw", bytes.data(), bytes.size());
    const auto cut = test::run_lsf("render --model " + q(f.dir / "cut.lsfw") + " --scene " +
                                   q(f.scene) + " --out " + q(f.dir / "x.exr"));
    EXPECT_EQ(cut.exit_code, 1);
    EXPECT_NE(cut.output.find("cut.lsfw"), std::string::npos) << cut.output;
    EXPECT_FALSE(fs::exists(f.dir / "x.exr"));
}

TEST(RuntimeCli, EvalReportsPerImageAndPerSplit) {
    const Files f = make_files();
    // A hand-made dataset whose "reference" for one image is the runtime's own render (PSNR at
    // the cap) and for the other the render dimmed by half (a finite PSNR).
    const fs::path root = f.dir / "data";
    fs::create_directories(root / "beauty");
    fs::copy_file(f.asset, root / "sphere.glb");
    fs::copy_file(f.env, root / "env.exr");
    const auto r = test::run_lsf("--quiet render --model " + q(f.model) + " --scene " + q(f.scene) +
                                 " --out " + q(root / "beauty/ref.exr"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    Image dim = load_image_channels(root / "beauty/ref.exr");
    for (float& v : dim.pixels) v *= 0.5f;
    write_exr(root / "beauty/dim.exr", dim);
    data::Dataset d;
    d.root = root;
    d.preset = "test";
    d.assets = {{"sphere", "sphere.glb", "external", 0, "train"}};
    d.hdris = {{"env", "env.exr", "external", 0, 0.0f, "test"}};
    Camera other = test::fixture_camera(20);
    d.views = {{"v0", test::fixture_camera(20), "train"}, {"v1", other, "test"}};
    d.images = {{"sphere", "env", "v0", "beauty/ref.exr", "test_hdri", 16, 0, 0.0},
                {"sphere", "env", "v1", "beauty/dim.exr", "test_view", 16, 0, 0.0}};
    atomic_write_text(root / "manifest.json", data::dataset_to_json(d).dump(1));

    const auto e = test::run_lsf(
        "--quiet eval --json --model " + q(f.model) + " --data " + q(root) + " --split test",
        /*stdout_only=*/true);
    ASSERT_EQ(e.exit_code, 0) << e.output;
    const auto j = nlohmann::json::parse(e.output);
    ASSERT_EQ(j["images"].size(), 2u);
    EXPECT_NEAR(j["by_split"]["test_hdri"]["psnr"].get<double>(), 100.0, 1e-9);
    EXPECT_NEAR(j["by_split"]["test_hdri"]["ssim"].get<double>(), 1.0, 1e-6);
    EXPECT_LT(j["by_split"]["test_view"]["psnr"].get<double>(), 40.0);
    EXPECT_GT(j["mean"]["ms_per_frame"].get<double>(), 0.0);
    const auto none =
        test::run_lsf("eval --model " + q(f.model) + " --data " + q(root) + " --split nothing");
    EXPECT_EQ(none.exit_code, 1);
    EXPECT_NE(none.output.find("nothing"), std::string::npos) << none.output;
}

}  // namespace
}  // namespace lsf
