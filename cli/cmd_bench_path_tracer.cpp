// `lsf bench path-tracer [--scene s.json] [--spp N] [--convergence [--reference-spp N]]
//                        [--json]`: reference path tracer throughput and convergence
// (bench/path_tracer_bench.h).
#include "bench/path_tracer_bench.h"
#include "cli/command.h"

#include <fmt/format.h>

#include <memory>

namespace bench_path_tracer_cmd {

struct Opts {
    lsf::bench::PathTracerBenchOptions bench;
    bool json = false;
};

int run(const Opts& o) {
    const lsf::bench::PathTracerBenchResult r = lsf::bench::run_path_tracer_bench(o.bench);
    if (o.json)
        fmt::print("{}\n", lsf::bench::to_json(r).dump());
    else
        fmt::print("{}", lsf::bench::to_text(r));
    return 0;
}

lsf::cli::Registrar reg(
    "bench path-tracer", "Reference path tracer: paths/s, rays/s, spp and time to 30 / 35 dB",
    [](CLI::App& app) {
        auto opts = std::make_shared<Opts>();
        app.add_option("--scene", opts->bench.scene,
                       "Scene file (e.g. the demo head); default: a procedural skin sphere")
            ->check(CLI::ExistingFile);
        app.add_option("--spp", opts->bench.spp, "Samples per pixel of the throughput render")
            ->check(CLI::PositiveNumber);
        app.add_option("--width", opts->bench.width, "Override the camera width")
            ->check(CLI::PositiveNumber);
        app.add_option("--height", opts->bench.height, "Override the camera height")
            ->check(CLI::PositiveNumber);
        app.add_flag("--convergence", opts->bench.convergence,
                     "Also measure spp and time to reach 30 and 35 dB PSNR");
        app.add_option("--reference-spp", opts->bench.reference_spp,
                       "Samples per pixel of the convergence reference (default 4096)")
            ->check(CLI::Range(4, 1 << 20));
        app.add_option("--seed", opts->bench.seed, "Seed");
        app.add_flag(
            "--glossy-boundary,--glossy-exit",
            [opts](int64_t) { opts->bench.diffuse_boundary = false; },
            "Subsurface: walks enter and leave through the rough dielectric");
        app.add_flag(
            "--channel-split", opts->bench.channel_split,
            "Subsurface: one path per channel per sample instead of one spectral-MIS path");
        app.add_flag("--json", opts->json, "Print one JSON object on stdout");
        return [opts]() { return run(*opts); };
    });

}  // namespace bench_path_tracer_cmd
