// Primary visibility: which surface point every pixel of a camera sees (one centre ray per pixel),
// the shared first step of the trainer (per training image) and the runtime (per frame).
//
// A pixel is masked (shaded) when its centre ray (Camera::generate_ray(x + 0.5, y + 0.5)) hits the
// mesh; only masked pixels are returned, in row-major pixel order (deterministic for any thread
// count). wo = -ray direction (unit, toward the camera).
#pragma once

#include "core/camera.h"
#include "core/math.h"

#include <cstdint>
#include <vector>

namespace lsf {

class RayScene;

struct GBufferSample {
    int pixel = 0;                         // y * width + x
    int tri = -1;                          // triangle index in the mesh the RayScene was built from
    Vec3f bary = Vec3f(1.0f, 0.0f, 0.0f);  // weights of the triangle's three vertices
    Vec3f position = Vec3f::Zero();        // world hit point (m)
    Vec3f wo = Vec3f(0.0f, 0.0f, 1.0f);    // unit, toward the camera
    // Width (m) of the pixel, or of the sub-pixel a sample stands for, at the hit distance,
    // facing the camera: the texture filter's footprint (sample_features).
    float footprint_m = 0.0f;
};

// The angle (radians) one pixel of `camera` subtends at the image centre: footprint_m = hit
// distance x this (/ n for an n x n sub-pixel).
float pixel_angle(const Camera& camera);

// Casts camera.width x camera.height centre rays through `scene` in parallel.
std::vector<GBufferSample> cast_primary(const Camera& camera, const RayScene& scene);

// Antialiased primary visibility. A path tracer averages each pixel's area, so a silhouette pixel
// mixes the surface with the background and a depth-edge pixel mixes two surfaces; shading the
// centre alone misses both (bench/RESULTS.md, "Antialiasing"). Edge pixels are those whose
// centre hit status differs from one of their 8 neighbours', or whose centre distance differs from
// a neighbour's by more than kDepthEdgeRelative of it. Each is re-cast as n x n stratified
// sub-pixel rays (offsets (i + 0.5) / n); every other pixel keeps its one centre ray.
inline constexpr float kDepthEdgeRelative = 0.02f;

struct PrimarySamples {
    // The hits, in pixel order; an edge pixel's sub-pixel hits are consecutive.
    std::vector<GBufferSample> hits;
    std::vector<float> weight;  // per hit: its share of the pixel (1, or 1 / n^2)
    struct Miss {
        int pixel = 0;
        Vec3f direction = Vec3f::Zero();  // unit ray direction (toward the scene)
        float weight = 0.0f;
    };
    std::vector<Miss> misses;   // the sub-pixel rays of edge pixels that hit nothing
    int64_t masked_pixels = 0;  // pixels whose centre ray hits (cast_primary's count)
    int64_t edge_pixels = 0;    // pixels split into n x n rays (edges, or all with all_pixels)
};

// Per pixel (row-major), 1 where the pixel is an edge pixel of cast_primary's `centre` samples:
// silhouettes always, depth edges too when `depth_edges`.
std::vector<uint8_t> edge_pixels(const Camera& camera, const std::vector<GBufferSample>& centre,
                                 bool depth_edges);

// n >= 1; n = 1 returns cast_primary's samples, all of weight 1. `all_pixels` splits every
// masked pixel too (full supersampling: it also averages the shading variation inside a pixel,
// as the path tracer does). Deterministic for any thread count.
PrimarySamples cast_primary_antialiased(const Camera& camera, const RayScene& scene, int n,
                                        bool all_pixels = false);

}  // namespace lsf
