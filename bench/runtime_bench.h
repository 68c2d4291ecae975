// Neural runtime throughput (`lsf bench runtime [--json]`).
//
// Workload: the procedural demo head (datasets-synthetic/procedural_head.h, seed 0) under a
// procedural HDRI, rendered at width x height by lsf::Shader with the built-in general model
// (models/general.lsfw; or --model), whose weights set what is culled and what the vertex
// cache's error is.
// Figures:
//   frame_ms        median wall time of `repeats` renders after `warmup` (prepare excluded);
//   frame_cpu_ms    median process CPU time of one render (both threads; steadier than wall
//                   time on a shared machine);
//   prepare_*_ms    asset (Embree scene, visibility cache, features, diffusion kernel; each part
//                   in prepare_asset; and again from the prepared-asset file of a first prepare
//                   with a cache folder, as a second `lsf render --cache DIR` does), environment
//                   (SkyDome, prefiltered map, lighting codes), the vertex lighting (B, Delta) and
//                   the vertex cache, once, reported apart;
//   floors          what the frame would cost at the machine's FMA peak, measured in the same
//                   process (bench/machine_peak.h): the networks' GEMM flops, and the light sums'
//                   SIMD lanes x their flops per lane (model/shading_light_sums.h); each phase's
//                   CPU time is reported as a multiple of its floor;
//   network GFLOP/s GEMM flops of the material + field inference over the CPU time the
//                   renderer spent in it, per core, against raw Eigen GEMMs of the same shapes in
//                   the same process (Eigen as the project builds it: baseline x86-64);
//   vertex cache    the frame with the per-vertex cache of the view-independent terms, and its
//                   PSNR against the per-sample image (the cache is an approximation);
//   large           one frame of each mode at large x large;
//   turntable       `frames` frames of a full orbit with everything prepared once: the mean frame
//                   and the cost per frame with the prepares amortised, per mode.
// Targets (issue 19): frame <= 30 ms at 512^2, prepare asset <= 300 ms, vertex cache >= 40 dB.
#pragma once

#include "bench/machine_peak.h"
#include "lsf/shader.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace lsf::bench {

struct RuntimeBenchOptions {
    int width = 512, height = 512;
    int repeats = 10;
    int warmup = 2;
    std::string hdri = "sky";  // sky | studio | random
    int hdri_width = 1024;
    int texture_size = 1024;
    int64_t head_triangles = 60000;
    int tile_rows = 512;
    std::string model;  // .lsfw; empty: the built-in general model
    int frames = 30;    // turntable frames (0: none)
    int large = 1024;   // side of the large frame (0: none)
    int view_nodes = RenderOptions{}.vertex_cache_view_nodes;  // the vertex cache's cos_o nodes
};

// One rendering mode's frames.
struct RuntimeModeFigures {
    double frame_ms = 0, frame_min_ms = 0, frame_cpu_ms = 0;
    nlohmann::json stats;  // RenderStats of the last frame
};

struct RuntimeBenchResult {
    RuntimeBenchOptions options;
    int threads = 0;
    int64_t triangles = 0, vertices = 0;
    double head_build_ms = 0;
    double prepare_asset_ms = 0, prepare_environment_ms = 0, prepare_vertex_terms_ms = 0;
    double prepare_vertex_lighting_ms = 0;  // B and Delta, once per (asset, environment)
    nlohmann::json prepare_asset;           // PreparedAsset::stats(): its parts
    // A second prepare from the prepared-asset file a first one wrote (Shader::prepare with a
    // cache folder), and that write.
    double prepare_asset_cached_ms = 0, prepare_cache_write_ms = 0;
    bool prepare_asset_from_cache = false;
    RuntimeModeFigures exact, cached;  // per-sample, and the vertex cache
    double vertex_cache_psnr = 0;
    MachinePeak peak;
    // Floors (CPU ms at the FMA peak) and each phase's CPU time over its floor.
    double network_floor_cpu_ms = 0, light_floor_cpu_ms = 0;
    double network_over_floor = 0, shading_over_floor = 0, frame_over_floor = 0;
    double network_gflops = 0, gemm_gflops = 0, ratio = 0;
    double network_share = 0;  // network CPU time / tile-loop CPU time
    // The large frame.
    double large_exact_ms = 0, large_cached_ms = 0, large_cached_psnr = 0;
    // The turntable.
    double turntable_exact_ms = 0, turntable_cached_ms = 0;  // mean frame
    double turntable_exact_amortised_ms = 0, turntable_cached_amortised_ms = 0;
    double turntable_cached_min_psnr = 0;
};

RuntimeBenchResult run_runtime_bench(const RuntimeBenchOptions& options);
nlohmann::json to_json(const RuntimeBenchResult& r);
std::string to_text(const RuntimeBenchResult& r);

}  // namespace lsf::bench
