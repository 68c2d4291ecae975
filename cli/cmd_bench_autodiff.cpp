// `lsf bench autodiff [--json]`: autodiff MLP forward + backward throughput against raw Eigen
// GEMMs of the same shapes (bench/autodiff_bench.h).
#include "bench/autodiff_bench.h"
#include "cli/command.h"

#include <fmt/format.h>

#include <memory>

namespace {

struct Opts {
    lsf::bench::AutodiffBenchOptions bench;
    bool json = false;
};

int run(const Opts& o) {
    const lsf::bench::AutodiffBenchResult r = lsf::bench::run_autodiff_bench(o.bench);
    if (o.json)
        fmt::print("{}\n", lsf::bench::to_json(r).dump());
    else
        fmt::print("{}", lsf::bench::to_text(r));
    return 0;
}

lsf::cli::Registrar reg(
    "bench autodiff", "Autodiff MLP forward+backward GFLOP/s vs raw Eigen GEMMs",
    [](CLI::App& app) {
        auto opts = std::make_shared<Opts>();
        app.add_flag("--json", opts->json, "Print one JSON object on stdout");
        app.add_option("--batch", opts->bench.batch, "Rows per batch")->check(CLI::PositiveNumber);
        app.add_option("--width", opts->bench.width, "Layer width")->check(CLI::PositiveNumber);
        app.add_option("--layers", opts->bench.layers, "Linear layers")->check(CLI::PositiveNumber);
        app.add_option("--steps", opts->bench.steps, "Measured steps (the median is reported)")
            ->check(CLI::PositiveNumber);
        app.add_option("--warmup", opts->bench.warmup, "Unmeasured steps first")
            ->check(CLI::NonNegativeNumber);
        return [opts]() { return run(*opts); };
    });

}  // namespace
