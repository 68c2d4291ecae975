// `lsf datagen dataset --preset tiny|demo|full --out DIR`: procedural assets and HDRIs rendered
// by the reference path tracer into a dataset folder (datasets-synthetic/dataset.h).
#include "cli/command.h"
#include "datasets-synthetic/dataset.h"

#include <iostream>

namespace lsf::cli {
namespace {

struct Options {
    std::string preset = "tiny";
    std::string out;
    bool overwrite = false;
    bool json = false;
    uint64_t seed = 0;  // 0: the preset's
    int train_spp = 0, test_spp = 0, size = 0;
    int train_hdris = 0, test_hdris = 0;
};

int run(const Options& o) {
    data::DatasetPreset p = data::dataset_preset(o.preset);
    if (o.seed != 0) p.seed = o.seed;
    if (o.train_spp > 0) p.train_spp = o.train_spp;
    if (o.test_spp > 0) p.test_spp = o.test_spp;
    if (o.size > 0) p.width = p.height = o.size;
    if (o.train_hdris > 0) p.train_hdris = o.train_hdris;
    if (o.test_hdris > 0) p.test_hdris = o.test_hdris;
    data::DatasetOptions opts;
    opts.overwrite = o.overwrite;
    const data::Dataset d = data::generate_dataset(p, o.out, opts);
    if (o.json) std::cout << data::describe_dataset(d).dump(2) << "\n";
    return 0;
}

Registrar reg(
    "datagen dataset", "Generate a synthetic dataset (assets, HDRIs, path-traced images)",
    [](CLI::App& app) {
        auto o = std::make_shared<Options>();
        app.add_option(
               "--preset", o->preset,
               "tiny (< 1 min), demo (< 10 min), general (the general model's, ~30 min) or full")
            ->check(CLI::IsMember({"tiny", "demo", "general", "full"}));
        app.add_option("--out", o->out, "Dataset folder")->required();
        app.add_option("--seed", o->seed,
                       "Dataset seed (default: the preset's; 1 but for general)");
        app.add_option("--train-spp", o->train_spp, "Override the preset's training spp");
        app.add_option("--test-spp", o->test_spp, "Override the preset's test spp");
        app.add_option("--train-hdris", o->train_hdris,
                       "Override the preset's training HDRIs (cycled sky / studio / random)")
            ->check(CLI::PositiveNumber);
        app.add_option("--test-hdris", o->test_hdris, "Override the preset's held-out HDRIs")
            ->check(CLI::PositiveNumber);
        app.add_option("--size", o->size, "Override the image size (square, pixels)")
            ->check(CLI::Range(8, 4096));
        app.add_flag("--overwrite", o->overwrite, "Replace an existing dataset");
        app.add_flag("--json", o->json, "Print the dataset summary as JSON");
        return [o]() { return run(*o); };
    });

}  // namespace
}  // namespace lsf::cli
