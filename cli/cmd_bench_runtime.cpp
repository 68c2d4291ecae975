// `lsf bench runtime [--json]`: ms per frame of the demo head with the neural runtime, prepare
// apart, and the network's GFLOP/s against raw Eigen GEMM of the same shapes
// (bench/runtime_bench.h).
#include "bench/runtime_bench.h"
#include "cli/command.h"

namespace bench_runtime_cmd {

lsf::cli::Registrar reg(
    "bench runtime",
    "Neural runtime: ms per frame of the demo head against the machine's floor, turntable, 1024^2",
    lsf::cli::bench_command<lsf::bench::RuntimeBenchOptions>(
        lsf::bench::run_runtime_bench, [](CLI::App& app, lsf::bench::RuntimeBenchOptions& o) {
            app.add_option("--width", o.width, "Frame width")->check(CLI::PositiveNumber);
            app.add_option("--height", o.height, "Frame height")->check(CLI::PositiveNumber);
            app.add_option("--repeats", o.repeats, "Timed renders (the median is reported)")
                ->check(CLI::PositiveNumber);
            app.add_option("--warmup", o.warmup, "Untimed renders first")
                ->check(CLI::NonNegativeNumber);
            app.add_option("--hdri", o.hdri, "Procedural HDRI kind: sky | studio | random");
            app.add_option("--texture-size", o.texture_size, "Head texture size")
                ->check(CLI::PositiveNumber);
            app.add_option("--triangles", o.head_triangles, "Head triangle target")
                ->check(CLI::PositiveNumber);
            app.add_option("--tile-rows", o.tile_rows, "Samples per inference tile")
                ->check(CLI::PositiveNumber);
            app.add_option("--model", o.model,
                           "Weights file (.lsfw; default: the built-in general model)")
                ->check(CLI::ExistingFile);
            app.add_option("--frames", o.frames, "Turntable frames (0: none)")
                ->check(CLI::NonNegativeNumber);
            app.add_option("--large", o.large, "Side of the large frame (0: none)")
                ->check(CLI::NonNegativeNumber);
            app.add_option("--view-nodes", o.view_nodes,
                           "The vertex cache's cos_o nodes (1: the field seen along the normal)")
                ->check(CLI::PositiveNumber);
        }));

}  // namespace bench_runtime_cmd
