// `lsf bench generalization [--model M.lsfw] [--out DIR] [--json]`: the model on a held-out
// world (skin-tone bins, jade, held-out head shapes and a mesh from outside the generator, every
// HDRI kind; 96^2 and 256^2) against 1024-spp path-traced references: PSNR per bin and the worst
// bin, per-channel mean ratios, outlier pixels, the targets, and a 512^2 contact sheet
// (bench/generalization.h).
#include "bench/generalization.h"
#include "cli/command.h"

#include <fmt/format.h>

#include <memory>

namespace bench_generalization_cmd {

struct Opts {
    lsf::bench::GeneralizationOptions bench;
    std::string model, out = "generalization", external;
    bool json = false;
};

int run(Opts o) {
    o.bench.model = o.model;
    o.bench.out = o.out;
    if (!o.external.empty()) o.bench.external_mesh = o.external;
    const lsf::bench::GeneralizationResult r = lsf::bench::run_generalization(o.bench);
    if (o.json)
        fmt::print("{}\n", r.report.dump());
    else
        fmt::print("{}", lsf::bench::generalization_markdown(r.report));
    return 0;
}

lsf::cli::Registrar reg(
    "bench generalization",
    "A model on held-out skin tones, jade, head shapes, an external mesh and every HDRI kind, "
    "against 1024-spp references: PSNR per bin, channel ratios, outliers, a 512^2 contact sheet",
    [](CLI::App& app) {
        auto opts = std::make_shared<Opts>();
        app.add_option("--model", opts->model,
                       "Weights file (.lsfw; default: the built-in general model)")
            ->check(CLI::ExistingFile);
        app.add_option("--out", opts->out,
                       "Folder for the references (cached), renders, report and contact sheet");
        app.add_option("--sizes", opts->bench.sizes,
                       "Image sides: every case at the first, --large-images cases at the others")
            ->check(CLI::Range(8, 4096));
        app.add_option("--spp", opts->bench.spp, "Reference samples per pixel")
            ->check(CLI::PositiveNumber);
        app.add_option("--large-images", opts->bench.large_images,
                       "Cases rendered at each size after the first")
            ->check(CLI::Range(0, 5));
        app.add_option("--sheet-size", opts->bench.sheet_size,
                       "Side of the contact sheet's images (0: no sheet)")
            ->check(CLI::Range(0, 4096));
        app.add_option("--sheet-spp", opts->bench.sheet_spp,
                       "Reference samples per pixel of the contact sheet")
            ->check(CLI::PositiveNumber);
        app.add_option("--sheet-images", opts->bench.sheet_images, "Rows of the contact sheet")
            ->check(CLI::Range(1, 5));
        app.add_option("--external-mesh", opts->external,
                       "The held-out mesh from outside the generator (default: Wuson of Debian's "
                       "assimp-testmodels)")
            ->check(CLI::ExistingFile);
        app.add_option("--head-texture", opts->bench.head_texture,
                       "Texture size of the held-out heads")
            ->check(CLI::Range(64, 8192));
        app.add_flag("--same-head-shape", opts->bench.same_head_shape,
                     "The three skin heads share one shape and mesh: the tone bins differ in tone "
                     "alone");
        app.add_flag("--json", opts->json, "Print the report as one JSON object on stdout");
        return [opts]() { return run(*opts); };
    });

}  // namespace bench_generalization_cmd
