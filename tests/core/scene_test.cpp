#include "core/envmap.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/scene.h"
#include "test_util.h"

namespace lsf {
namespace {

const char* kScene = R"({
  "asset": {"procedural": "sphere", "radius": 0.05},
  "material": {"type": "lambert", "albedo": [1, 1, 1]},
  "hdri": {"constant": [0.5, 0.5, 0.5], "rotation_deg": 30, "scale": 2},
  "camera": {"position": [0, 0, 0.6], "look_at": [0, 0, 0], "up": [0, 1, 0],
             "fov_y_deg": 30, "width": 64, "height": 48}
})";

using test::error_of;

TEST(Scene, ParsesTheDesignSchema) {
    const auto dir = test::temp_dir();
    atomic_write_text(dir / "s.json", kScene);
    SceneDesc s = load_scene_file(dir / "s.json");
    EXPECT_EQ(s.asset.procedural, "sphere");
    EXPECT_FLOAT_EQ(s.asset.radius, 0.05f);
    EXPECT_EQ(*s.material.type, "lambert");
    EXPECT_FLOAT_EQ(s.hdri.rotation_deg, 30.0f);
    EXPECT_EQ(s.camera.width, 64);
    EXPECT_EQ(s.camera.height, 48);

    Asset asset = load_scene_asset(s);
    EXPECT_EQ(asset.material.type, "lambert");  // override applied
    EXPECT_GT(asset.mesh.triangle_count(), 100u);
    EnvMap env = load_scene_environment(s);
    // Scale 2 of a constant 0.5: radiance 1 from everywhere, energy 4 pi.
    EXPECT_NEAR(env.eval(Vec3f(0, 1, 0)).x(), 1.0f, 1e-6f);
    EXPECT_NEAR(env.energy().x(), 4.0 * kPi, 1e-4);
}

TEST(Scene, RelativePathsResolveAgainstTheSceneFolder) {
    const auto dir = test::temp_dir();
    std::filesystem::create_directories(dir / "sub");
    atomic_write_text(dir / "sub" / "s.json", R"({"asset": "head.glb", "hdri": "env.exr",
      "camera": {"position": [0,0,1], "look_at": [0,0,0], "fov_y_deg": 30, "width": 8, "height": 8}})");
    SceneDesc s = load_scene_file(dir / "sub" / "s.json");
    EXPECT_EQ(s.asset.path, dir / "sub" / "head.glb");
    EXPECT_EQ(s.hdri.path, dir / "sub" / "env.exr");
    // Missing files fail at load with the file named.
    EXPECT_NE(error_of([&] { load_scene_asset(s); }).find("head.glb"), std::string::npos);
    EXPECT_NE(error_of([&] { load_scene_environment(s); }).find("env.exr"), std::string::npos);
}

TEST(Scene, BadFieldsAreNamed) {
    const auto dir = test::temp_dir();
    auto check = [&](const std::string& text, const std::string& field) {
        atomic_write_text(dir / "bad.json", text);
        const std::string msg = error_of([&] {
            SceneDesc s = load_scene_file(dir / "bad.json");
            load_scene_asset(s);
        });
        EXPECT_NE(msg.find("bad.json"), std::string::npos) << msg;
        EXPECT_NE(msg.find(field), std::string::npos) << "expected '" << field << "' in: " << msg;
    };
    const std::string cam =
        R"("camera": {"position": [0,0,1], "look_at": [0,0,0], "fov_y_deg": 30, "width": 8, "height": 8})";
    check(
        R"({"asset": "a.glb", "hdri": "e.exr", "camera": {"position": [0,0,1], "look_at": [0,0,0], "fov_y_deg": 200, "width": 8, "height": 8}})",
        "camera.fov_y_deg");
    check(R"({"asset": "a.glb", "hdri": "e.exr", "camra": {}})", "camra");
    check(R"({"hdri": "e.exr", )" + cam + "}", "asset");
    check(R"({"asset": {"procedural": "cube"}, "hdri": "e.exr", )" + cam + "}", "asset.procedural");
    check(R"({"asset": {"procedural": "sphere", "radius": -1}, "hdri": "e.exr", )" + cam + "}",
          "asset.radius");
    check(R"({"asset": "a.glb", "hdri": {"constant": [1, 1]}, )" + cam + "}", "hdri.constant");
    check(R"({"asset": {"procedural": "sphere"}, "material": {"roughness": 2}, "hdri": "e.exr", )" +
              cam + "}",
          "material.roughness");
    check(
        R"({"asset": {"procedural": "sphere"}, "material": {"mfp_mm": [1, 0, 1]}, "hdri": "e.exr", )" +
            cam + "}",
        "material.mfp_mm");
    check("{ not json", "invalid JSON");
    // A number beyond double was a nlohmann::json::out_of_range that escaped as no lsf::Error.
    check(R"({"asset": "a.glb", "hdri": {"constant": [1, 1, 1e999]}, )" + cam + "}",
          "invalid JSON");
    check(R"({"asset": "a.glb", "hdri": )" + std::string(1000, '[') + std::string(1000, ']') +
              ", " + cam + "}",
          "nested deeper than");
}

TEST(Scene, JsonRoundTrip) {
    const auto dir = test::temp_dir();
    atomic_write_text(dir / "s.json", kScene);
    SceneDesc s = load_scene_file(dir / "s.json");
    SceneDesc t = parse_scene(scene_to_json(s), "roundtrip", dir);
    EXPECT_EQ(t.asset.procedural, s.asset.procedural);
    EXPECT_FLOAT_EQ(t.asset.radius, s.asset.radius);
    EXPECT_EQ(*t.material.type, *s.material.type);
    EXPECT_FLOAT_EQ(t.hdri.scale, s.hdri.scale);
    EXPECT_EQ(t.camera.width, s.camera.width);
    EXPECT_EQ(t.camera.position, s.camera.position);
}

}  // namespace
}  // namespace lsf
