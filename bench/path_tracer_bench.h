// Reference path tracer benchmark (`lsf bench path-tracer [--scene s.json] [--convergence]`).
//
// Throughput: paths/s and rays/s (closest hit + occlusion queries) of one render of the scene
// at `spp` samples per pixel, on all cores and on one core (ratio all / one), same process;
// also paths per CPU-second (process user + system time), which stays meaningful on a shared,
// oversubscribed machine where wall-clock rates and the all / one ratio do not.
// Scene: the given scene file (e.g. the demo head), else a skin sphere (r = 0.1 m, 128 x 64
// UV sphere, Jensen skin) under a procedural sky with a small bright sun-like lobe, 128 x 128.
//
// Convergence (--convergence): a reference at `reference_spp` (the issue asks for 4096; it is
// an option because it is expensive), then renders with another seed at 1, 2, 4, ... spp up
// to reference_spp / 4, each timed, each compared with the reference by masked PSNR / SSIM
// (core/metrics.h, the DESIGN.md tone mapping). The spp and seconds to reach 30 dB and 35 dB
// are interpolated between ladder steps in log(spp) (PSNR rises ~3 dB per doubling); -1 when
// the ladder never reaches the target. The reference's own noise caps the measurable PSNR:
// with the ladder stopping at reference_spp / 4 its error adds at most 1 dB at the top step.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace lsf::bench {

struct PathTracerBenchOptions {
    std::string scene;        // scene file; empty = procedural skin sphere
    int spp = 16;             // throughput render
    int width = 0;            // > 0 overrides the scene camera's size (keeps the aspect if
    int height = 0;           //   only one is given)
    bool single_core = true;  // also measure on one core
    bool convergence = false;
    int reference_spp = 4096;
    uint64_t seed = 1;
    bool channel_split = false;    // RenderSettings::channel_split (subsurface)
    bool diffuse_boundary = true;  // RenderSettings::diffuse_boundary (subsurface)
};

struct ConvergenceStep {
    int spp = 0;
    double seconds = 0.0;
    double psnr = 0.0;
    double ssim = 0.0;
};

struct PathTracerBenchResult {
    std::string scene;
    std::string material;
    int width = 0, height = 0;
    int64_t triangles = 0;
    int threads = 0;
    int spp = 0;
    bool channel_split = false;
    bool diffuse_boundary = true;
    double seconds = 0.0;
    double paths_per_second = 0.0;  // all cores
    double rays_per_second = 0.0;
    double rays_per_path = 0.0;
    double cpu_seconds = 0.0;           // process CPU time of the all-cores render (user + sys)
    double paths_per_cpu_second = 0.0;  // machine-load independent: paths / cpu_seconds
    double paths_per_second_one_core = 0.0;  // 0 when not measured
    double rays_per_second_one_core = 0.0;
    // Convergence (empty ladder when not measured).
    int reference_spp = 0;
    double reference_seconds = 0.0;
    std::vector<ConvergenceStep> ladder;
    double spp_30db = -1.0, seconds_30db = -1.0;
    double spp_35db = -1.0, seconds_35db = -1.0;
};

PathTracerBenchResult run_path_tracer_bench(const PathTracerBenchOptions& options);
nlohmann::json to_json(const PathTracerBenchResult& r);
std::string to_text(const PathTracerBenchResult& r);

}  // namespace lsf::bench
