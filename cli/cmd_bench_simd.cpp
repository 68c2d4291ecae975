// `lsf bench simd [--json]`: the light sums and the frozen networks' GEMM per instruction set,
// in one process (bench/simd_bench.h).
#include "bench/simd_bench.h"
#include "cli/command.h"

#include <fmt/format.h>

#include <memory>

namespace {

struct Opts {
    lsf::bench::SimdBenchOptions bench;
    bool json = false;
};

int run(const Opts& o) {
    const lsf::bench::SimdBenchResult r = lsf::bench::run_simd_bench(o.bench);
    if (o.json)
        fmt::print("{}\n", lsf::bench::to_json(r).dump());
    else
        fmt::print("{}", lsf::bench::to_text(r));
    return 0;
}

lsf::cli::Registrar reg(
    "bench simd", "Light sums and GEMM per instruction set (AVX-512 vs AVX2 vs portable)",
    [](CLI::App& app) {
        auto opts = std::make_shared<Opts>();
        app.add_flag("--json", opts->json, "Print one JSON object on stdout");
        app.add_option("--lights", opts->bench.lights, "Lights (uniform on the sphere)")
            ->capture_default_str()
            ->check(CLI::PositiveNumber);
        app.add_option("--samples", opts->bench.samples, "Shading samples per pass")
            ->capture_default_str()
            ->check(CLI::PositiveNumber);
        app.add_option("--sigma", opts->bench.sigma,
                       "Widest scattering width (the subsurface horizon is n . w > -sigma)")
            ->capture_default_str()
            ->check(CLI::Range(0.0f, 50.0f));
        app.add_option("--visible", opts->bench.visible, "Probability that a vertex sees a light")
            ->capture_default_str()
            ->check(CLI::Range(0.0f, 1.0f));
        app.add_option("--tile-rows", opts->bench.tile_rows, "Rows of a GEMM tile")
            ->capture_default_str()
            ->check(CLI::PositiveNumber);
        app.add_option("--repeats", opts->bench.repeats,
                       "Interleaved repeats per figure (the best is reported)")
            ->capture_default_str()
            ->check(CLI::PositiveNumber);
        return [opts]() { return run(*opts); };
    });

}  // namespace
