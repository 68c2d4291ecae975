// `lsf bench autodiff [--json]`: autodiff MLP forward + backward throughput against raw Eigen
// GEMMs of the same shapes (bench/autodiff_bench.h).
#include "bench/autodiff_bench.h"
#include "cli/command.h"

namespace bench_autodiff_cmd {

lsf::cli::Registrar reg(
    "bench autodiff", "Autodiff MLP forward+backward GFLOP/s vs raw Eigen GEMMs",
    lsf::cli::bench_command<lsf::bench::AutodiffBenchOptions>(
        lsf::bench::run_autodiff_bench, [](CLI::App& app, lsf::bench::AutodiffBenchOptions& o) {
            app.add_option("--batch", o.batch, "Rows per batch")->check(CLI::PositiveNumber);
            app.add_option("--width", o.width, "Layer width")->check(CLI::PositiveNumber);
            app.add_option("--layers", o.layers, "Linear layers")->check(CLI::PositiveNumber);
            app.add_option("--steps", o.steps, "Measured steps (the median is reported)")
                ->check(CLI::PositiveNumber);
            app.add_option("--warmup", o.warmup, "Unmeasured steps first")
                ->check(CLI::NonNegativeNumber);
        }));

}  // namespace bench_autodiff_cmd
