// The runtime's SIMD kernels per instruction set (`lsf bench simd [--json]`): the light sums
// (model/shading_light_sums.h) and the frozen networks' GEMM (lsf/frozen_network.h), each ISA
// the machine runs (model/simd_isa.h) timed in one process on one thread, interleaved (every
// repeat times each ISA once, the best repeat is kept), so the ratios survive a noisy machine.
//
// Light sums: `lights` (default 256) lights uniform on the sphere in the runtime's spatial block
// order, `samples` shading samples with random n and wo, skin-like material (roughness 0.4,
// eta 1.4, scattering width `sigma`, default 0.1: with it about 55% of the lights are above the
// subsurface horizon), visibility from three vertices' cache bits (each light visible from a
// vertex with probability `visible`, default 0.9), culling on, as the renderer calls it.
// Figures: ns per sample, lights contributing and lanes evaluated per sample, and per ISA the
// speedup over AVX2; `identical` says whether every ISA gave the AVX2 sums bit for bit.
//
// GEMM: FrozenMlp::forward of the material [30, 32, 32, 12] and field [30, 64, 64, 64, 36] networks
// (ReLU, random weights) on tiles of `tile_rows` rows. Figures: GFLOP/s (the GEMMs' multiply-adds
// x 2 over the forward's time, bias and activation included) and the speedup over AVX2.
// Portable is Eigen's GEMM and the SSE2 light sums.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace lsf::bench {

struct SimdBenchOptions {
    int lights = 256;
    int samples = 4096;
    float sigma = 0.1f;
    float visible = 0.9f;
    int tile_rows = 512;
    int repeats = 7;
    uint32_t seed = 1;
};

struct SimdIsaFigures {
    std::string isa;  // simd_isa_name
    double light_ns_per_sample = 0;
    double light_speedup_vs_avx2 = 0;
    bool light_sums_identical_to_avx2 = false;
    double material_gflops = 0, field_gflops = 0;
    double material_speedup_vs_avx2 = 0, field_speedup_vs_avx2 = 0;
    bool gemm_identical_to_avx2 = false;
    double lanes_per_sample = 0;
};

struct SimdBenchResult {
    SimdBenchOptions options;
    std::string best_light_sums, best_gemm;  // what SimdIsa::Best picks for each kernel
    double contributing_per_sample = 0;      // the same for every ISA
    std::vector<SimdIsaFigures> isas;        // the ISAs this machine runs, narrowest first
};

SimdBenchResult run_simd_bench(const SimdBenchOptions& options);
nlohmann::json to_json(const SimdBenchResult& r);
std::string to_text(const SimdBenchResult& r);

}  // namespace lsf::bench
