// Pinhole cameras (DESIGN.md section 3).
//
// A camera is position, look-at point, up hint, vertical field of view (degrees) and image size
// in pixels. Camera space looks down -Z with +Y up and +X to the right (right-handed). Pixel
// coordinates: (0, 0) is the top-left corner of the image, x grows to the right, y grows
// downwards, and (i + 0.5, j + 0.5) is the centre of pixel (i, j); so (width/2, height/2) is
// the image centre, which looks exactly at look_at. Pixels are square: the horizontal fov
// follows from the aspect ratio width / height.
//
// A camera is valid when position != look_at, up is not parallel to the view direction,
// 0 < fov_y_deg < 180 and width, height >= 1; validate_camera and camera_from_json throw
// lsf::Error naming the field otherwise.
#pragma once

#include "core/math.h"
#include "core/ray.h"

#include <nlohmann/json_fwd.hpp>

#include <string>

namespace lsf {

// World-space axes of camera space: right = +X, up = +Y, forward = -Z (all unit, orthogonal).
struct CameraBasis {
    Vec3f right, up, forward;
    float tan_half_fov = 0.0f, aspect = 1.0f;  // taken once, not per ray
};

struct Camera {
    Vec3f position = Vec3f(0.0f, 0.0f, 0.6f);
    Vec3f look_at = Vec3f::Zero();
    Vec3f up = Vec3f(0.0f, 1.0f, 0.0f);  // a hint; re-orthogonalised against the view direction
    float fov_y_deg = 30.0f;
    int width = 256;
    int height = 256;

    // Throws std::logic_error (LSF_CHECK) for a degenerate camera; see validate_camera.
    CameraBasis basis() const;
    float aspect() const { return float(width) / float(height); }
    // tan(fov_y / 2): half-height of the image plane at unit distance.
    float tan_half_fov() const;

    // Primary ray through pixel coordinates (px, py): origin = position, unit direction,
    // tmin = 0, tmax = inf.
    Ray generate_ray(float px, float py) const;
    // Same, with the basis computed once by the caller (per-pixel loops).
    Ray generate_ray(const CameraBasis& basis, float px, float py) const;

    // Projects a world point to pixel coordinates. Returns false if p is not in front of the
    // camera (view depth <= 0; *pixel untouched) or lands outside [0, width] x [0, height]
    // (*pixel still written). Inverse of generate_ray for points in front of the camera.
    bool project(const Vec3f& p, Vec2f* pixel) const;
};

// Throws lsf::Error(where, "<prefix>.<field>: expected ...") for an invalid camera.
void validate_camera(const Camera& camera, const std::string& where,
                     const std::string& prefix = "camera");

// Parses {"position": [x,y,z], "look_at": [x,y,z], "up": [x,y,z], "fov_y_deg": f,
// "width": w, "height": h}. position, look_at, fov_y_deg, width and height are required; up
// defaults to [0, 1, 0]. Unknown keys are an error (a typo must not silently keep a default).
// Errors read "<where>: <prefix>.<field>: expected ..., got ...", e.g.
// "scene.json: camera.fov_y_deg: expected a number in (0, 180), got 200".
Camera camera_from_json(const nlohmann::json& j, const std::string& where,
                        const std::string& prefix = "camera");
nlohmann::json camera_to_json(const Camera& camera);

// A camera on a sphere around `center` looking at it, for datasets: yaw_deg rotates about +Y
// (0 puts the camera on the +Z side of the center, 90 on the +X side), pitch_deg lifts it
// towards +Y (positive = above, looking down). The up vector is the sphere's meridian
// tangent, so it is never parallel to the view direction, even at pitch = +-90.
// Throws lsf::Error for distance <= 0 or an invalid fov / size.
Camera orbit_camera(const Vec3f& center, float distance, float yaw_deg, float pitch_deg,
                    float fov_y_deg, int width, int height);

}  // namespace lsf
