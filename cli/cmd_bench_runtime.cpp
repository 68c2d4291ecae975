// `lsf bench runtime [--json]`: ms per frame of the demo head with the neural runtime, prepare
// apart, and the network's GFLOP/s against raw Eigen GEMM of the same shapes
// (bench/runtime_bench.h).
#include "bench/runtime_bench.h"
#include "cli/command.h"

#include <fmt/format.h>

#include <memory>

namespace {

struct Opts {
    lsf::bench::RuntimeBenchOptions bench;
    bool json = false;
};

int run(const Opts& o) {
    const lsf::bench::RuntimeBenchResult r = lsf::bench::run_runtime_bench(o.bench);
    if (o.json)
        fmt::print("{}\n", lsf::bench::to_json(r).dump());
    else
        fmt::print("{}", lsf::bench::to_text(r));
    return 0;
}

lsf::cli::Registrar reg(
    "bench runtime",
    "Neural runtime: ms per frame of the demo head against the machine's floor, turntable, 1024^2",
    [](CLI::App& app) {
        auto opts = std::make_shared<Opts>();
        app.add_flag("--json", opts->json, "Print one JSON object on stdout");
        app.add_option("--width", opts->bench.width, "Frame width")->check(CLI::PositiveNumber);
        app.add_option("--height", opts->bench.height, "Frame height")->check(CLI::PositiveNumber);
        app.add_option("--repeats", opts->bench.repeats, "Timed renders (the median is reported)")
            ->check(CLI::PositiveNumber);
        app.add_option("--warmup", opts->bench.warmup, "Untimed renders first")
            ->check(CLI::NonNegativeNumber);
        app.add_option("--hdri", opts->bench.hdri, "Procedural HDRI kind: sky | studio | random");
        app.add_option("--texture-size", opts->bench.texture_size, "Head texture size")
            ->check(CLI::PositiveNumber);
        app.add_option("--triangles", opts->bench.head_triangles, "Head triangle target")
            ->check(CLI::PositiveNumber);
        app.add_option("--tile-rows", opts->bench.tile_rows, "Samples per inference tile")
            ->check(CLI::PositiveNumber);
        app.add_option("--model", opts->bench.model,
                       "Weights file (.lsfw; default: the built-in general model)")
            ->check(CLI::ExistingFile);
        app.add_option("--frames", opts->bench.frames, "Turntable frames (0: none)")
            ->check(CLI::NonNegativeNumber);
        app.add_option("--large", opts->bench.large, "Side of the large frame (0: none)")
            ->check(CLI::NonNegativeNumber);
        return [opts]() { return run(*opts); };
    });

}  // namespace
