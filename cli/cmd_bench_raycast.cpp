// `lsf bench raycast [--json]`: Embree occlusion / closest-hit throughput (bench/raycast_bench.h).
#include "bench/raycast_bench.h"
#include "cli/command.h"

#include <fmt/format.h>

#include <memory>

namespace {

struct Opts {
    lsf::bench::RaycastBenchOptions bench;
    bool json = false;
};

int run(const Opts& o) {
    const lsf::bench::RaycastBenchResult r = lsf::bench::run_raycast_bench(o.bench);
    if (o.json)
        fmt::print("{}\n", lsf::bench::to_json(r).dump());
    else
        fmt::print("{}", lsf::bench::to_text(r));
    return 0;
}

lsf::cli::Registrar reg("bench raycast", "Embree ray casting throughput (occlusion, closest hit)",
                        [](CLI::App& app) {
                            auto opts = std::make_shared<Opts>();
                            app.add_flag("--json", opts->json, "Print one JSON object on stdout");
                            app.add_option("--rays", opts->bench.rays, "Rays per measurement")
                                ->check(CLI::PositiveNumber);
                            app.add_option("--repeats", opts->bench.repeats,
                                           "Runs per figure (the best is reported)")
                                ->check(CLI::PositiveNumber);
                            app.add_flag("--visibility", opts->bench.visibility,
                                         "Also time the 800-candidate visibility cache build");
                            return [opts]() { return run(*opts); };
                        });

}  // namespace
