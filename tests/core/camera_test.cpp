// Pinhole camera: conventions (-Z forward, +Y up, row 0 at the top), ray / projection round
// trips, JSON round trip and field-naming errors, orbit helper.
#include "core/camera.h"

#include "core/error.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <random>

namespace lsf {
namespace {

// Float directions built from a few normalisations and cross products: ~1e-6 rounding.
constexpr float kDirTol = 2e-6f;
// Projection round trip in pixels for images up to ~1000 px wide (float, ~1e-6 relative).
constexpr float kPixelTol = 2e-3f;

Camera test_camera() {
    Camera c;
    c.position = Vec3f(0.3f, 0.2f, 0.9f);
    c.look_at = Vec3f(-0.05f, 0.1f, 0.0f);
    c.up = Vec3f(0.1f, 1.0f, 0.2f);  // not orthogonal to the view: re-orthogonalised
    c.fov_y_deg = 35.0f;
    c.width = 320;
    c.height = 200;
    return c;
}

TEST(Camera, CentreRayHitsLookAt) {
    for (Camera c : {Camera(), test_camera()}) {
        const Ray ray = c.generate_ray(0.5f * c.width, 0.5f * c.height);
        const Vec3f to_target = c.look_at - c.position;
        EXPECT_NEAR((ray.d - to_target.normalized()).norm(), 0.0f, kDirTol);
        EXPECT_NEAR(ray.d.norm(), 1.0f, kDirTol);
        EXPECT_EQ(ray.o, c.position);
        EXPECT_NEAR((ray.at(to_target.norm()) - c.look_at).norm(), 0.0f, 1e-6f);
        Vec2f px;
        ASSERT_TRUE(c.project(c.look_at, &px));
        EXPECT_NEAR(px.x(), 0.5f * c.width, kPixelTol);
        EXPECT_NEAR(px.y(), 0.5f * c.height, kPixelTol);
    }
}

TEST(Camera, FollowsAxisConventions) {
    Camera c;  // at +Z looking at the origin: camera space = world space shifted
    c.position = Vec3f(0, 0, 1);
    c.width = 200;
    c.height = 100;
    Vec2f px;
    ASSERT_TRUE(c.project(Vec3f(0.05f, 0, 0), &px));
    EXPECT_GT(px.x(), 100.0f);  // +X is to the right
    ASSERT_TRUE(c.project(Vec3f(0, 0.05f, 0), &px));
    EXPECT_LT(px.y(), 50.0f);  // +Y is up, row 0 is the top
    const CameraBasis b = c.basis();
    EXPECT_NEAR((b.forward - Vec3f(0, 0, -1)).norm(), 0.0f, kDirTol);
    EXPECT_NEAR((b.right - Vec3f(1, 0, 0)).norm(), 0.0f, kDirTol);
    EXPECT_NEAR((b.up - Vec3f(0, 1, 0)).norm(), 0.0f, kDirTol);
    // Top-centre edge is fov / 2 above the axis; the side edge follows from the aspect ratio.
    const float half = 0.5f * c.fov_y_deg * float(kPi / 180.0);
    const Ray top = c.generate_ray(100.0f, 0.0f);
    EXPECT_NEAR(std::acos(top.d.dot(b.forward)), half, 1e-5f);
    EXPECT_GT(top.d.y(), 0.0f);
    const Ray left = c.generate_ray(0.0f, 50.0f);
    EXPECT_NEAR(std::atan2(-left.d.x(), -left.d.z()), std::atan(std::tan(half) * 2.0f), 1e-5f);
    // Behind the camera.
    EXPECT_FALSE(c.project(Vec3f(0, 0, 2), &px));
    // In front but outside the image.
    EXPECT_FALSE(c.project(Vec3f(5, 0, 0), &px));
    EXPECT_GT(px.x(), 200.0f);
}

TEST(Camera, ProjectInvertsGenerateRay) {
    const Camera c = test_camera();
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> U(0.0f, 1.0f);
    for (int i = 0; i < 200; ++i) {
        const float px = U(rng) * c.width, py = U(rng) * c.height;
        const Ray ray = c.generate_ray(px, py);
        Vec2f back;
        ASSERT_TRUE(c.project(ray.at(0.1f + 2.0f * U(rng)), &back));
        EXPECT_NEAR(back.x(), px, kPixelTol);
        EXPECT_NEAR(back.y(), py, kPixelTol);
    }
}

TEST(Camera, JsonRoundTrip) {
    const Camera c = test_camera();
    const Camera back = camera_from_json(camera_to_json(c), "test.json");
    EXPECT_EQ(back.position, c.position);
    EXPECT_EQ(back.look_at, c.look_at);
    EXPECT_EQ(back.up, c.up);
    EXPECT_EQ(back.fov_y_deg, c.fov_y_deg);
    EXPECT_EQ(back.width, c.width);
    EXPECT_EQ(back.height, c.height);
    // up is optional and defaults to +Y.
    const auto j = nlohmann::json::parse(
        R"({"position": [0, 0, 0.6], "look_at": [0, 0, 0], "fov_y_deg": 30, "width": 64,
            "height": 48.0})");
    const Camera d = camera_from_json(j, "scene.json");
    EXPECT_EQ(d.up, Vec3f(0, 1, 0));
    EXPECT_EQ(d.height, 48);
}

TEST(Camera, BadJsonFieldsAreRejectedWithTheFieldName) {
    const nlohmann::json good = camera_to_json(test_camera());
    struct Case {
        const char* patch;  // merged over the good camera (null deletes a key)
        const char* expected;
    };
    const Case cases[] = {
        {R"({"fov_y_deg": 200})", "scene.json:camera.fov_y_deg: expected a number in (0, 180)"},
        {R"({"fov_y_deg": 0})", "camera.fov_y_deg: expected a number in (0, 180)"},
        {R"({"fov_y_deg": "wide"})", "camera.fov_y_deg: expected a finite number"},
        {R"({"width": 0})", "camera.width: expected an integer in [1, 65536]"},
        {R"({"width": 12.5})", "camera.width: expected an integer"},
        {R"({"height": -4})", "camera.height: expected an integer"},
        {R"({"height": null})", "camera.height: missing"},
        {R"({"position": [0, 0]})", "camera.position: expected an array of 3 finite numbers"},
        {R"({"look_at": [0, "a", 0]})", "camera.look_at: expected an array of 3 finite numbers"},
        {R"({"look_at": [0.3, 0.2, 0.9]})", "camera.look_at: expected a point different"},
        {R"({"up": [-0.35, -0.1, -0.9]})", "camera.up: expected a vector not parallel"},
        {R"({"up": [0, 0, 0]})", "camera.up"},
        {R"({"fov": 30})", "camera.fov: unknown field"},
        // Each side fits, the image a renderer would allocate does not (core/limits.h).
        {R"({"width": 65536, "height": 65536})", "camera.width: expected width x height at most"},
    };
    for (const Case& c : cases) {
        nlohmann::json j = good;
        j.merge_patch(nlohmann::json::parse(c.patch));
        try {
            camera_from_json(j, "scene.json");
            ADD_FAILURE() << "accepted " << c.patch;
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(c.expected), std::string::npos)
                << "patch " << c.patch << " gave: " << e.what();
            // One path style (core/json.h): the file, then the field path inside it.
            EXPECT_EQ(e.where().rfind("scene.json:camera", 0), 0u) << e.where();
        }
    }
    EXPECT_THROW(camera_from_json(nlohmann::json::array({1, 2}), "scene.json"), Error);
    try {
        camera_from_json(good, "manifest.json", "views[3].camera");
    } catch (...) {
        ADD_FAILURE() << "a good camera must parse";
    }
    nlohmann::json bad = good;
    bad["width"] = 0;
    try {
        camera_from_json(bad, "manifest.json", "views[3].camera");
        ADD_FAILURE();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("manifest.json:views[3].camera.width"),
                  std::string::npos)
            << e.what();
    }
}

TEST(Camera, OrbitCameraLooksAtTheCenterFromTheGivenAngles) {
    const Vec3f center(0.01f, 0.12f, -0.03f);
    const Camera front = orbit_camera(center, 0.6f, 0.0f, 0.0f, 30.0f, 64, 64);
    EXPECT_NEAR((front.position - (center + Vec3f(0, 0, 0.6f))).norm(), 0.0f, 1e-6f);
    const Camera side = orbit_camera(center, 0.6f, 90.0f, 0.0f, 30.0f, 64, 64);
    EXPECT_NEAR((side.position - (center + Vec3f(0.6f, 0, 0))).norm(), 0.0f, 1e-6f);
    for (float pitch : {-90.0f, -30.0f, 45.0f, 90.0f}) {
        const Camera c = orbit_camera(center, 0.5f, 30.0f, pitch, 30.0f, 64, 48);
        EXPECT_NEAR((c.position - center).norm(), 0.5f, 1e-6f);
        EXPECT_EQ(pitch > 0, c.position.y() > center.y());
        const Ray ray = c.generate_ray(32.0f, 24.0f);
        EXPECT_NEAR((ray.d - (center - c.position).normalized()).norm(), 0.0f, kDirTol);
        EXPECT_GT(c.basis().up.y(), -1e-6f);  // never upside down
    }
    EXPECT_THROW(orbit_camera(center, 0.0f, 0, 0, 30, 64, 64), Error);
    EXPECT_THROW(orbit_camera(center, 1.0f, 0, 0, 180, 64, 64), Error);
}

}  // namespace
}  // namespace lsf
