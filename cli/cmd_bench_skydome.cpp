// `lsf bench skydome [--json]`: SkyDome build time against one pass over the pixels
// (bench/skydome_bench.h).
#include "bench/skydome_bench.h"
#include "cli/command.h"

namespace bench_skydome_cmd {

lsf::cli::Registrar reg(
    "bench skydome", "SkyDome build time for an HDRI (vs one pixel pass)",
    lsf::cli::bench_command<lsf::bench::SkydomeBenchOptions>(
        lsf::bench::run_skydome_bench, [](CLI::App& app, lsf::bench::SkydomeBenchOptions& o) {
            app.add_option("--width", o.width, "HDRI width")->check(CLI::PositiveNumber);
            app.add_option("--height", o.height, "HDRI height")->check(CLI::PositiveNumber);
            app.add_option("--candidates", o.candidates, "SkyDome candidate directions")
                ->check(CLI::PositiveNumber);
            app.add_option("--repeats", o.repeats, "Runs per figure (the best is reported)")
                ->check(CLI::PositiveNumber);
            app.add_flag("--brute-force", o.brute_force,
                         "Also time the brute-force nearest-candidate scan");
        }));

}  // namespace bench_skydome_cmd
