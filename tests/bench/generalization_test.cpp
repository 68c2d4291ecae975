// `lsf bench generalization` (bench/generalization.h): the per-image checks it adds to PSNR
// (channel ratios, outlier pixels with silhouettes apart), and a whole run at toy sizes: every
// bin and target of the issue is reported, the contact sheet is written, and a second run reuses
// the cached references and scores the same.
#include "bench/generalization.h"
#include "core/asset.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/image.h"
#include "core/metrics.h"
#include "core/procedural_mesh.h"
#include "core/scene.h"
#include "runtime/runtime_fixtures.h"
#include "test_util.h"
#include "train/model_fixtures.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <set>

namespace lsf {
namespace {

namespace fs = std::filesystem;
using bench::outlier_pixels;

// A 32 x 32 reference with a gradient over a centred 20 x 20 square (the mask).
struct Scene {
    Image ref = Image::rgb(32, 32);
    std::vector<uint8_t> mask = std::vector<uint8_t>(32 * 32, 0);
    Scene() {
        for (int y = 6; y < 26; ++y)
            for (int x = 6; x < 26; ++x) {
                mask[size_t(y) * 32 + x] = 1;
                ref.set_rgb(x, y, Vec3f(0.2f + 0.01f * x, 0.3f, 0.1f + 0.01f * y));
            }
    }
};

TEST(Generalization, OutliersOfIdenticalAndScaledImages) {
    const Scene s;
    const auto same = outlier_pixels(s.ref, s.ref, s.mask);
    EXPECT_EQ(same.outliers, 0);
    EXPECT_EQ(same.checked, 16 * 16);  // the square less its 2-pixel silhouette band

    Image bright = s.ref;
    for (float& v : bright.pixels) v *= 4.0f;
    const auto b = outlier_pixels(bright, s.ref, s.mask);
    EXPECT_EQ(b.outliers, b.checked);
    EXPECT_NEAR(compare_images(bright, s.ref, s.mask).mean_ratio[1], 4.0, 1e-6);

    Image blue = s.ref;  // a blue shift PSNR after tone mapping can hide: no outlier, in the ratio
    for (int64_t p = 0; p < blue.pixel_count(); ++p) blue.pixels[size_t(p) * 3 + 2] *= 1.17f;
    EXPECT_EQ(outlier_pixels(blue, s.ref, s.mask).outliers, 0);
    const Vec3d ratio = compare_images(blue, s.ref, s.mask).mean_ratio;
    EXPECT_NEAR(ratio[0], 1.0, 1e-12);
    EXPECT_NEAR(ratio[2], 1.17, 1e-5);
}

TEST(Generalization, OneBlackPixelInsideIsAnOutlierOnTheSilhouetteItIsNot) {
    const Scene s;
    Image inside = s.ref;
    inside.set_rgb(15, 15, Vec3f::Zero());  // like the black pixels on an ear's back rim
    EXPECT_EQ(outlier_pixels(inside, s.ref, s.mask).outliers, 1);
    Image spike = s.ref;
    spike.set_rgb(15, 15, s.ref.rgb_at(15, 15) * 5.0f);  // 3.9x its blurred neighbourhood
    EXPECT_EQ(outlier_pixels(spike, s.ref, s.mask).outliers, 1);
    Image rim = s.ref;
    rim.set_rgb(6, 15, Vec3f::Zero());  // a silhouette pixel: averaged with the background
    rim.set_rgb(7, 15, Vec3f::Zero());
    EXPECT_EQ(outlier_pixels(rim, s.ref, s.mask).outliers, 0);
}

TEST(Generalization, OutliersRejectMismatchedSizes) {
    const Scene s;
    EXPECT_THROW(outlier_pixels(Image::rgb(16, 16), s.ref, s.mask), Error);
    EXPECT_THROW(outlier_pixels(s.ref, s.ref, std::vector<uint8_t>(10, 1)), Error);
}

// "Slow": out of the ASan run (scripts/test.sh), which would spend minutes generating the heads.
TEST(Generalization, SlowToyRunReportsEveryBinAndTargetAndReusesItsReferences) {
    const fs::path dir = test::temp_dir();
    const test::ExportedModel em = test::export_tiny_model(test::tiny_config());
    const fs::path model = dir / "model.lsfw";
    atomic_write_bytes(model, em.bytes.data(), em.bytes.size());
    Asset ext;  // the "mesh from outside the generator": here an icosphere in centimetres
    ext.mesh = make_icosphere(9.0f, 2);
    finalize_mesh(ext.mesh, ext.report, "generalization test");
    write_gltf(dir / "external.glb", ext);

    bench::GeneralizationOptions o;
    o.model = model;
    o.out = dir / "out";
    o.sizes = {12, 16};
    o.spp = 2;
    o.large_images = 1;
    o.sheet_size = 20;
    o.sheet_spp = 2;
    o.sheet_images = 2;
    o.head_texture = 64;
    o.external_mesh = dir / "external.glb";
    o.progress = false;
    const nlohmann::json r = bench::run_generalization(o).report;

    ASSERT_EQ(r["images"].size(), 25u + 1u + 2u);  // 5 assets x 5 HDRIs, one at 16^2, two sheets
    std::set<std::string> bins;
    for (const auto& b : r["bins"]) {
        bins.insert(b["bin"].get<std::string>());
        EXPECT_TRUE(std::isfinite(b["psnr_db"].get<double>())) << b.dump();
        EXPECT_LE(b["worst_psnr_db"].get<double>(), b["psnr_db"].get<double>() + 1e-9);
    }
    for (const char* want :
         {"MST 1-3", "MST 4-6", "MST 7-10", "jade", "held-out procedural heads", "external mesh",
          "studio", "sky", "interior", "overcast", "random", "12^2", "16^2", "20^2 sheet (2 spp)"})
        EXPECT_TRUE(bins.count(want)) << want;
    EXPECT_EQ(r["targets"].size(), 14u);
    EXPECT_TRUE(r["worst_bin"]["psnr_db"].is_number());
    // The external mesh is the given file (an icosphere in centimetres).
    for (const auto& a : r["assets"])
        if (a["id"] == "external") EXPECT_EQ(a["triangles"], ext.mesh.triangle_count());
    for (const char* f : {"generalization.json", "generalization.md", "generalization_sheet.png"})
        EXPECT_TRUE(fs::exists(o.out / f)) << f;
    const Image sheet = load_image(o.out / "generalization_sheet.png");
    EXPECT_EQ(sheet.width, 3 * 20);
    EXPECT_EQ(sheet.height, 2 * 20);

    const nlohmann::json again = bench::run_generalization(o).report;
    ASSERT_EQ(again["images"].size(), r["images"].size());
    for (size_t i = 0; i < r["images"].size(); ++i) {
        EXPECT_FALSE(r["images"][i]["reference_cached"].get<bool>());
        EXPECT_TRUE(again["images"][i]["reference_cached"].get<bool>());
        EXPECT_DOUBLE_EQ(again["images"][i]["psnr_db"].get<double>(),
                         r["images"][i]["psnr_db"].get<double>());
    }

    // Every case is written as a scene: rendered from its files, it is the bench's image (up to
    // the 8-bit PNG textures of the written asset).
    {
        const std::string name = "head_mst5_sky_12";
        const SceneDesc scene = load_scene_file(o.out / "scenes" / (name + ".json"));
        const Shader shader = Shader::load(model);
        const EnvMap env = load_scene_environment(scene);
        RenderOptions ro;
        ro.background = &env;
        const Image again_img =
            shader
                .render(shader.prepare(std::make_shared<const Asset>(load_scene_asset(scene))),
                        shader.prepare(env), scene.camera, ro)
                .image;
        const Image bench_img = load_image(o.out / "renders" / (name + ".exr"));
        ASSERT_EQ(again_img.width, 12);
        EXPECT_GT(compare_images(again_img, bench_img).psnr, 40.0) << name;
    }

    // The tone control: the three heads are the first one (shape and mesh) at three tones.
    o.same_head_shape = true;
    o.out = dir / "same";
    o.sizes = {12};
    o.sheet_size = 0;
    const nlohmann::json same = bench::run_generalization(o).report;
    for (int h = 0; h < 3; ++h)
        EXPECT_EQ(same["assets"][h]["triangles"], r["assets"][0]["triangles"]) << h;
    EXPECT_NE(r["assets"][1]["triangles"], r["assets"][0]["triangles"]);
    for (int k = 0; k < 5; ++k)  // the first head's images are the same images
        EXPECT_DOUBLE_EQ(same["images"][k]["psnr_db"].get<double>(),
                         r["images"][k]["psnr_db"].get<double>());
}

TEST(Generalization, BadOptionsAndAMissingMeshAreClearErrors) {
    bench::GeneralizationOptions o;
    o.out = test::temp_dir() / "bad";
    o.sizes = {};
    EXPECT_THROW(bench::run_generalization(o), Error);
    o.sizes = {16};
    o.spp = 0;
    EXPECT_THROW(bench::run_generalization(o), Error);
    o.spp = 2;
    o.external_mesh = "/nonexistent/head.obj";
    o.head_texture = 64;
    try {
        bench::run_generalization(o);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/head.obj"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("assimp-testmodels"), std::string::npos);
    }
}

}  // namespace
}  // namespace lsf
