// Ray casting throughput (`lsf bench raycast [--json]`).
//
// Scene: a bumpy sphere of ~100K triangles (a 320 x 157 UV sphere, radius 0.1 m, radially
// displaced by +-20% so rays leaving the surface are often blocked, like a face's
// self-shadowing). Rays: from random surface points (offset_ray_origin), cosine-distributed
// around the shading normal: the visibility-cache and shadow-ray workload.
//
// Figures, all in rays per second, best of `repeats`:
//   occlusion and closest hit through the batch API on one core (ThreadLimit(1)) and on all
//   cores (ratio all / one), plus one ray per Embree call (rtcOccluded1 / rtcIntersect1, the
//   single-ray API) on one core against the batch path's rtcOccluded1M / rtcIntersect1M
//   streams; optionally the visibility cache build (800 candidates per vertex). One-core
//   figures are also given per CPU second of the calling thread, which a busy machine does
//   not distort.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace lsf::bench {

struct RaycastBenchOptions {
    int segments = 320;  // 2 * 320 * 156 = 99,840 triangles
    int rings = 157;
    int64_t rays = 1'000'000;  // per measurement
    int repeats = 3;
    bool visibility = false;  // also time build_visibility_cache on the same mesh
    // An asset file (.gltf, .glb, .obj, .off; load_asset) instead of the procedural sphere: the
    // same figures on a user's mesh, its open edges, slivers and odd winding included.
    std::string mesh;
    uint32_t seed = 1;
};

struct RaycastBenchResult {
    std::string mesh;  // the file, or "procedural sphere"
    int64_t triangles = 0;
    int64_t vertices = 0;
    int64_t rays = 0;
    int threads = 0;                  // workers in the all-cores runs
    double build_ms = 0.0;            // Embree BVH build (high quality, robust)
    double occluded_fraction = 0.0;   // share of the occlusion rays that were blocked
    double occlusion_one_core = 0.0;  // rays/s, batch API
    double occlusion_all_cores = 0.0;
    double occlusion_single_ray_api = 0.0;  // rays/s, one rtcOccluded1 per ray, one core
    double closest_one_core = 0.0;
    double closest_all_cores = 0.0;
    double closest_single_ray_api = 0.0;
    // The one-core figures by the calling thread's CPU time instead of wall time.
    double occlusion_one_core_cpu = 0.0;
    double occlusion_single_ray_api_cpu = 0.0;
    double closest_one_core_cpu = 0.0;
    double closest_single_ray_api_cpu = 0.0;
    double visibility_seconds = 0.0;  // 0 when not measured; robust traversal
    int64_t visibility_rays = 0;
    // The same cache on a RayScene::Traversal::Fast scene, best of 3 interleaved runs each; the
    // bits in which the two caches differ, and of those the leaks (open through the fast scene,
    // blocked through the robust one): why prepare keeps the robust scene (core/raycast.h).
    double visibility_fast_seconds = 0.0;
    int64_t visibility_fast_bits_differ = 0;
    int64_t visibility_fast_leaks = 0;
};

RaycastBenchResult run_raycast_bench(const RaycastBenchOptions& options);
nlohmann::json to_json(const RaycastBenchResult& r);
std::string to_text(const RaycastBenchResult& r);

}  // namespace lsf::bench
