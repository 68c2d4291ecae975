#include "core/camera.h"

#include "core/json.h"

#include "core/error.h"
#include "core/limits.h"

#include <nlohmann/json.hpp>

#include <cmath>

namespace lsf {

namespace {

// |forward x up| below this (sine of the angle between them) leaves the camera's roll
// undefined to float precision.
constexpr float kMinUpSine = 1e-4f;

bool finite3(const Vec3f& v) { return v.allFinite(); }

// An image side: an integer, or a number with no fraction (96.0); its range: validate_camera.
int read_side(JsonObject& r, std::string_view key) {
    const nlohmann::json& v = r.require(key);
    const bool integral =
        v.is_number_integer() || (v.is_number_float() && std::isfinite(v.get<double>()) &&
                                  std::floor(v.get<double>()) == v.get<double>());
    if (!integral || std::abs(v.get<double>()) > 1e9)
        fail(r.field(key), "expected an integer in [1, {}], got {}", kMaxImageSide,
             json_excerpt(v));
    return int(v.get<double>());
}

}  // namespace

CameraBasis Camera::basis() const {
    const Vec3f view = look_at - position;
    const float dist = view.norm();
    LSF_CHECK(dist > 0.0f && std::isfinite(dist));
    CameraBasis b;
    b.forward = view / dist;
    const Vec3f r = b.forward.cross(up);
    const float r_norm = r.norm();
    LSF_CHECK(r_norm > kMinUpSine * up.norm());
    b.right = r / r_norm;
    b.up = b.right.cross(b.forward);
    b.tan_half_fov = tan_half_fov();
    b.aspect = aspect();
    return b;
}

float Camera::tan_half_fov() const { return std::tan(0.5f * fov_y_deg * float(kPi / 180.0)); }

Ray Camera::generate_ray(float px, float py) const { return generate_ray(basis(), px, py); }

Ray Camera::generate_ray(const CameraBasis& b, float px, float py) const {
    const float t = b.tan_half_fov;
    // Image-plane coordinates at unit distance: x right, y up (pixel y grows downwards).
    const float x = (2.0f * px / float(width) - 1.0f) * t * b.aspect;
    const float y = (1.0f - 2.0f * py / float(height)) * t;
    Ray ray;
    ray.o = position;
    ray.d = (x * b.right + y * b.up + b.forward).normalized();
    return ray;
}

bool Camera::project(const Vec3f& p, Vec2f* pixel) const {
    const CameraBasis b = basis();
    const Vec3f v = p - position;
    const float depth = v.dot(b.forward);
    if (!(depth > 0.0f)) return false;
    const float t = tan_half_fov();
    const float x = v.dot(b.right) / (depth * t * aspect());
    const float y = v.dot(b.up) / (depth * t);
    const Vec2f q(0.5f * (x + 1.0f) * float(width), 0.5f * (1.0f - y) * float(height));
    if (pixel) *pixel = q;
    return q.x() >= 0.0f && q.x() <= float(width) && q.y() >= 0.0f && q.y() <= float(height);
}

void validate_camera(const Camera& c, const std::string& where, const std::string& prefix) {
    const std::string at = where + ":" + prefix;
    require_field(finite3(c.position), at, "position", "3 finite numbers", "a non-finite value");
    require_field(finite3(c.look_at), at, "look_at", "3 finite numbers", "a non-finite value");
    require_field(finite3(c.up), at, "up", "3 finite numbers", "a non-finite value");
    const Vec3f view = c.look_at - c.position;
    require_field(view.norm() > 0.0f, at, "look_at", "a point different from position",
                  "the same point");
    require_field(
        c.up.norm() > 0.0f && view.normalized().cross(c.up.normalized()).norm() > kMinUpSine, at,
        "up", "a vector not parallel to look_at - position", "a parallel or zero vector");
    require_field(c.fov_y_deg > 0.0f && c.fov_y_deg < 180.0f, at, "fov_y_deg",
                  "a number in (0, 180)", c.fov_y_deg);
    require_field(c.width >= 1 && c.width <= kMaxImageSide, at, "width",
                  fmt::format("an integer in [1, {}]", kMaxImageSide), c.width);
    require_field(c.height >= 1 && c.height <= kMaxImageSide, at, "height",
                  fmt::format("an integer in [1, {}]", kMaxImageSide), c.height);
    // The image a renderer allocates for it: the cap on every image (core/limits.h).
    require_field(int64_t(c.width) * c.height <= kMaxImagePixels, at, "width",
                  fmt::format("width x height at most {} pixels", kMaxImagePixels),
                  fmt::format("{} x {}", c.width, c.height));
}

Camera camera_from_json(const nlohmann::json& j, const std::string& where,
                        const std::string& prefix) {
    JsonObject r(j, where + ":" + prefix, "a camera object");
    r.known_keys({"position", "look_at", "up", "fov_y_deg", "width", "height"});
    Camera c;
    r.vec3("position", c.position, kRequired);
    r.vec3("look_at", c.look_at, kRequired);
    r.vec3("up", c.up);
    r.number("fov_y_deg", c.fov_y_deg, kRequired);
    c.width = read_side(r, "width");
    c.height = read_side(r, "height");
    r.finish();
    validate_camera(c, where, prefix);
    return c;
}

nlohmann::json camera_to_json(const Camera& c) {
    auto arr = [](const Vec3f& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
    return {{"position", arr(c.position)}, {"look_at", arr(c.look_at)}, {"up", arr(c.up)},
            {"fov_y_deg", c.fov_y_deg},    {"width", c.width},          {"height", c.height}};
}

Camera orbit_camera(const Vec3f& center, float distance, float yaw_deg, float pitch_deg,
                    float fov_y_deg, int width, int height) {
    if (!(distance > 0.0f) || !std::isfinite(distance))
        fail("orbit_camera", "distance: expected a finite number > 0, got {}", distance);
    const float yaw = yaw_deg * float(kPi / 180.0);
    const float pitch = pitch_deg * float(kPi / 180.0);
    const float cp = std::cos(pitch), sp = std::sin(pitch);
    const float cy = std::cos(yaw), sy = std::sin(yaw);
    Camera c;
    c.position = center + distance * Vec3f(cp * sy, sp, cp * cy);
    c.look_at = center;
    // d(offset)/d(pitch): the meridian tangent, orthogonal to the view direction.
    c.up = Vec3f(-sp * sy, cp, -sp * cy);
    c.fov_y_deg = fov_y_deg;
    c.width = width;
    c.height = height;
    validate_camera(c, "orbit_camera", "camera");
    return c;
}

}  // namespace lsf
