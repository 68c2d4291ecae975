// Neural runtime throughput (`lsf bench runtime [--json]`).
//
// Workload: the procedural demo head (datasets-synthetic/procedural_head.h, seed 0) under a
// procedural HDRI, an untrained model of the default ModelConfig (the shipped network widths and
// SkyDome; the weights do not change the cost), rendered at width x height by lsf::Shader.
// Figures:
//   frame_ms        median wall time of `repeats` renders after `warmup` (prepare excluded);
//   frame_cpu_ms    median process CPU time of one render (both threads; steadier than wall
//                   time on a shared machine);
//   prepare_*_ms    asset (Embree scene, visibility cache, features) and environment (SkyDome,
//                   lighting codes) once, reported apart;
//   network GFLOP/s GEMM flops of the material + field inference over the CPU time the
//                   renderer spent in it (bias, activation and input assembly included), per
//                   core, against raw Eigen GEMMs of exactly the same shapes (same tiles, same
//                   folded widths) run in the same process on the same two-core TBB pool:
//                   ratio = network / raw (target >= 0.5);
//   vertex cache    frame time with the per-vertex field cache and its PSNR against the
//                   per-sample image (the cache is an approximation).
// Targets: frame_ms <= 100 at 512 x 512, ratio >= 0.5.
#pragma once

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
    // sigma = 0 (ModelTerms::learned_scattering off): the untrained net's softplus(~0) = 0.69
    // widens every scattering cosine 44 degrees past the horizon, which defeats horizon culling;
    // this shows the cost without that widening.
    bool no_learned_scattering = false;
};

struct RuntimeBenchResult {
    RuntimeBenchOptions options;
    int threads = 0;
    int64_t triangles = 0, vertices = 0;
    double head_build_ms = 0;
    double prepare_asset_ms = 0, prepare_environment_ms = 0, prepare_vertex_terms_ms = 0;
    double prepare_vertex_lighting_ms = 0;  // B and Delta, once per (asset, environment)
    double frame_ms = 0, frame_min_ms = 0;
    double frame_cpu_ms = 0;  // median process CPU time of a render (all threads)
    double vertex_cache_frame_ms = 0, vertex_cache_psnr = 0;
    nlohmann::json stats;  // RenderStats of one frame
    nlohmann::json vertex_cache_stats;
    double network_gflops = 0, gemm_gflops = 0, ratio = 0;
    double network_share = 0;  // network CPU time / tile-loop CPU time
};

RuntimeBenchResult run_runtime_bench(const RuntimeBenchOptions& options);
nlohmann::json to_json(const RuntimeBenchResult& r);
std::string to_text(const RuntimeBenchResult& r);

}  // namespace lsf::bench
