// `lsf bench stress [--json] [--out DIR]`: every numerical stress case (extreme, black, NaN /
// Inf, tiny and huge HDRIs; degenerate, open and non-manifold meshes; grazing cameras; extreme
// materials; training at 1000 x the learning rate) through every renderer, with the outcome and
// energy figures of each (bench/stress_bench.h). Exits 2 when a case FAILs (after the report).
#include "bench/stress_bench.h"
#include "cli/command.h"

#include <fmt/format.h>

#include <memory>

namespace bench_stress_cmd {

struct Opts {
    lsf::bench::StressBenchOptions bench;
    std::string out;
    bool json = false;
};

int run(Opts o) {
    o.bench.out = o.out;
    const lsf::bench::StressBenchResult r = lsf::bench::run_stress_bench(o.bench);
    if (o.json)
        fmt::print("{}\n", lsf::bench::to_json(r).dump());
    else
        fmt::print("{}", lsf::bench::to_text(r));
    return r.failures > 0 ? 2 : 0;
}

lsf::cli::Registrar reg(
    "bench stress",
    "Numerical stress: extreme / broken HDRIs, bad meshes, assets as other tools write them, "
    "grazing cameras, extreme materials, huge learning rate; outcome and energy figures per case "
    "(exit 2 if any FAIL)",
    [](CLI::App& app) {
        auto opts = std::make_shared<Opts>();
        app.add_flag("--json", opts->json, "Print one JSON object on stdout");
        app.add_option("--out", opts->out,
                       "Keep the written HDRIs, dataset and training run in this folder "
                       "(default: a temporary folder, removed)");
        app.add_option("--hdri-width", opts->bench.hdri_width, "Width of the stressed HDRIs")
            ->check(CLI::Range(8, 16384));
        app.add_option("--hdri-height", opts->bench.hdri_height, "Height of the stressed HDRIs")
            ->check(CLI::Range(4, 8192));
        app.add_option("--large-width", opts->bench.large_width,
                       "Width of the large sun map (0: skip it)")
            ->check(CLI::Range(0, 16384));
        app.add_option("--large-height", opts->bench.large_height, "Height of the large sun map")
            ->check(CLI::Range(0, 8192));
        app.add_option("--size", opts->bench.image_size, "Side of the rendered images")
            ->check(CLI::Range(1, 4096));
        app.add_option("--spp", opts->bench.spp, "Path tracer samples per pixel")
            ->check(CLI::PositiveNumber);
        app.add_option("--probe-samples", opts->bench.probe_samples,
                       "Normals of the Lambert / furnace probes")
            ->check(CLI::PositiveNumber);
        app.add_option("--asset-size", opts->bench.asset_size,
                       "Side of the asset-form renders (0: skip the asset group)")
            ->check(CLI::Range(0, 2048));
        app.add_option(
               "--asset-spp", opts->bench.asset_spp,
               "Path tracer samples per pixel of the asset forms' references (with --model)")
            ->check(CLI::PositiveNumber);
        app.add_option("--model", opts->bench.model,
                       "Trained weights file (.lsfw): the asset forms are also rendered against "
                       "the path tracer")
            ->check(CLI::ExistingFile);
        app.add_option("--train-steps", opts->bench.train_steps,
                       "Steps of the huge-learning-rate training (0: skip it)")
            ->check(CLI::NonNegativeNumber);
        return [opts]() { return run(*opts); };
    });

}  // namespace bench_stress_cmd
