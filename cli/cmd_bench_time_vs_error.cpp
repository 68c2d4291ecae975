// `lsf bench time-vs-error --data DIR --model M.lsfw --out OUT [--json]` and
// `lsf bench ablations --data DIR --model M.lsfw --out OUT [--json]`: the neural runtime against
// the path tracer and the baselines, and against ablations of its own components, on the test
// split against converged references (bench/evaluation.h). Both write CSV, a markdown table,
// JSON and a PNG plot into OUT; give both the same OUT to share the references and the trained
// variants.
#include "bench/evaluation.h"
#include "cli/command.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <memory>

namespace bench_time_vs_error_cmd {

void add_common(CLI::App& app, std::string& data, std::string& model, std::string& out,
                int& per_split, lsf::bench::ReferenceOptions& ref, int& repeats,
                int64_t& train_steps, bool& json) {
    app.add_option("--data", data, "Dataset folder (manifest.json)")
        ->required()
        ->check(CLI::ExistingDirectory);
    app.add_option("--model", model, "Weights file (.lsfw)")->required()->check(CLI::ExistingFile);
    app.add_option("--out", out, "Output folder (tables, plot; references/ and variants/ cached)")
        ->required();
    app.add_option("--images-per-split", per_split,
                   "Images of each held-out split (HDRIs, views, asset)")
        ->default_val(2)
        ->check(CLI::PositiveNumber);
    app.add_option("--reference-spp", ref.spp, "Samples per pixel of the converged references")
        ->default_val(1024)
        ->check(CLI::PositiveNumber);
    app.add_option("--repeats", repeats, "Timed renders per image for neural rows (median)")
        ->default_val(3)
        ->check(CLI::PositiveNumber);
    app.add_option("--train-steps", train_steps,
                   "Steps of the trained variants (0: the model's own training steps)")
        ->default_val(0)
        ->check(CLI::NonNegativeNumber);
    app.add_flag("--json", json, "Print one JSON object on stdout");
}

struct TveOpts {
    lsf::bench::TimeVsErrorOptions o;
    std::string data, model, out, direct_only;
    bool json = false;
};

lsf::cli::Registrar tve(
    "bench time-vs-error",
    "PSNR / SSIM against ms per frame: path tracer at 1..256 spp, the neural runtime and the "
    "baselines, vs converged references; speed-up at equal PSNR",
    [](CLI::App& app) {
        auto p = std::make_shared<TveOpts>();
        add_common(app, p->data, p->model, p->out, p->o.images_per_split, p->o.reference,
                   p->o.repeats, p->o.train_steps, p->json);
        app.add_option("--spp", p->o.path_tracer_spp, "Path tracer samples per pixel of the curve")
            ->default_str("1 4 16 64 256");
        app.add_option("--direct-only", p->direct_only,
                       "Weights file of the direct-only baseline (default: trained here, "
                       "OUT/variants/no_field)")
            ->check(CLI::ExistingFile);
        app.add_option("--fit-pixels", p->o.fit_pixels,
                       "Training pixels of the analytic shader's Ceres fit")
            ->default_val(20000)
            ->check(CLI::PositiveNumber);
        return [p]() {
            p->o.data = p->data, p->o.model = p->model, p->o.out = p->out;
            p->o.direct_only_model = p->direct_only;
            const lsf::bench::TimeVsErrorResult r = lsf::bench::run_time_vs_error(p->o);
            if (p->json) {
                fmt::print("{}\n", r.to_json().dump());
            } else {
                fmt::print("{}", lsf::bench::rows_markdown(r.rows));
                fmt::print("\nspeed-up at equal PSNR: {}{:.0f}x  (tables and plot in {})\n",
                           r.equal_psnr.above_range ? ">= " : "", r.speedup, p->out);
            }
            return 0;
        };
    });

struct AblOpts {
    lsf::bench::AblationOptions o;
    std::string data, model, out;
    bool json = false;
};

lsf::cli::Registrar abl(
    "bench ablations",
    "Time and PSNR of the model with one component changed: thresholds, clip mode, K_max, "
    "visibility, field, subsurface, shell samples",
    [](CLI::App& app) {
        auto p = std::make_shared<AblOpts>();
        add_common(app, p->data, p->model, p->out, p->o.images_per_split, p->o.reference,
                   p->o.repeats, p->o.train_steps, p->json);
        app.add_option("--only", p->o.only,
                       fmt::format("Run only these ablations ({})",
                                   fmt::join(lsf::bench::ablation_ids(), ", ")));
        return [p]() {
            p->o.data = p->data, p->o.model = p->model, p->o.out = p->out;
            const lsf::bench::AblationResult r = lsf::bench::run_ablations(p->o);
            if (p->json)
                fmt::print("{}\n", r.to_json().dump());
            else
                fmt::print("{}\n(tables and plot in {})\n", lsf::bench::rows_markdown(r.rows),
                           p->out);
            return 0;
        };
    });

}  // namespace bench_time_vs_error_cmd
