// `lsf bench simd [--json]`: the light sums and the frozen networks' GEMM per instruction set,
// in one process (bench/simd_bench.h).
#include "bench/simd_bench.h"
#include "cli/command.h"

namespace bench_simd_cmd {

lsf::cli::Registrar reg(
    "bench simd", "Light sums and GEMM per instruction set (AVX-512 vs AVX2 vs portable)",
    lsf::cli::bench_command<lsf::bench::SimdBenchOptions>(
        lsf::bench::run_simd_bench, [](CLI::App& app, lsf::bench::SimdBenchOptions& o) {
            app.add_option("--lights", o.lights, "Lights (uniform on the sphere)")
                ->capture_default_str()
                ->check(CLI::PositiveNumber);
            app.add_option("--samples", o.samples, "Shading samples per pass")
                ->capture_default_str()
                ->check(CLI::PositiveNumber);
            app.add_option("--sigma", o.sigma,
                           "Widest scattering width (the subsurface horizon is n . w > -sigma)")
                ->capture_default_str()
                ->check(CLI::Range(0.0f, 50.0f));
            app.add_option("--visible", o.visible, "Probability that a vertex sees a light")
                ->capture_default_str()
                ->check(CLI::Range(0.0f, 1.0f));
            app.add_option("--tile-rows", o.tile_rows, "Rows of a GEMM tile")
                ->capture_default_str()
                ->check(CLI::PositiveNumber);
            app.add_option("--repeats", o.repeats,
                           "Interleaved repeats per figure (the best is reported)")
                ->capture_default_str()
                ->check(CLI::PositiveNumber);
        }));

}  // namespace bench_simd_cmd
