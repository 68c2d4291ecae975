// `lsf bench raycast [--json]`: Embree occlusion / closest-hit throughput (bench/raycast_bench.h).
#include "bench/raycast_bench.h"
#include "cli/command.h"

namespace bench_raycast_cmd {

lsf::cli::Registrar reg(
    "bench raycast", "Embree ray casting throughput (occlusion, closest hit)",
    lsf::cli::bench_command<lsf::bench::RaycastBenchOptions>(
        lsf::bench::run_raycast_bench, [](CLI::App& app, lsf::bench::RaycastBenchOptions& o) {
            app.add_option("--rays", o.rays, "Rays per measurement")->check(CLI::PositiveNumber);
            app.add_option("--repeats", o.repeats, "Runs per figure (the best is reported)")
                ->check(CLI::PositiveNumber);
            app.add_flag("--visibility", o.visibility,
                         "Also time the 800-candidate visibility cache build");
            app.add_option("--mesh", o.mesh,
                           "Asset file (.gltf/.glb/.obj/.off, positions in metres) to trace "
                           "instead of the procedural sphere")
                ->check(CLI::ExistingFile);
        }));

}  // namespace bench_raycast_cmd
