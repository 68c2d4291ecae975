// `lsf datagen dataset --preset tiny|demo|general|full --out DIR [--shard K/N]`: procedural
// assets and HDRIs rendered by the reference path tracer into a dataset folder
// (datasets-synthetic/dataset.h). Under `mpirun -np N` each rank renders its shard and rank 0
// writes the manifest once every rank has finished; alone, `--shard K/N` renders one shard and
// `lsf datagen merge DIR` writes the manifest.
#include "cli/command.h"
#include "cli/mpi_world.h"
#include "core/error.h"
#include "datasets-synthetic/dataset.h"

#include <spdlog/spdlog.h>

#include <iostream>

namespace lsf::cli {
namespace datagen_dataset_cmd {

struct Options {
    std::string preset = "tiny";
    std::string out;
    std::string shard;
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
    Communicator& comm = world();
    if (!o.shard.empty() && comm.size() > 1)
        fail("--shard",
             "not under mpirun with {} ranks: there the rank is the shard (give one "
             "or the other)",
             comm.size());
    opts.shard = o.shard.empty() ? data::Shard{comm.rank(), comm.size()}
                                 : data::parse_shard(o.shard, "--shard");
    if (opts.shard.count == 1) {
        const data::Dataset d = data::generate_dataset(p, o.out, opts);
        if (o.json) std::cout << data::describe_dataset(d).dump(2) << "\n";
        return 0;
    }
    if (comm.size() == 1) {
        const data::ShardReport r = data::generate_dataset_shard(p, o.out, opts);
        spdlog::info(
            "shard {} is done; once all {} shards are, `lsf datagen merge {}` writes the "
            "manifest",
            r.shard.str(), r.shard.count, o.out);
        if (o.json)
            std::cout << nlohmann::json{{"shard", r.shard.str()},
                                        {"images", r.images},
                                        {"rendered", r.rendered},
                                        {"seconds", r.seconds}}
                             .dump(2)
                      << "\n";
        return 0;
    }
    // Under mpirun: every rank reports whether its shard finished, so that none waits for a
    // rank that gave up, and rank 0 merges only a complete dataset.
    uint8_t ok = 1;
    try {
        data::generate_dataset_shard(p, o.out, opts);
    } catch (const std::exception& e) {
        spdlog::error("shard {}: {}", opts.shard.str(), e.what());
        ok = 0;
    }
    const std::vector<uint8_t> done = allgather_values<uint8_t>(comm, std::span(&ok, 1));
    std::string failed;
    for (size_t k = 0; k < done.size(); ++k)
        if (!done[k]) failed += fmt::format("{}{}/{}", failed.empty() ? "" : ", ", k, done.size());
    if (!failed.empty()) {
        if (comm.rank() == 0)
            spdlog::error(
                "{}: shard(s) {} failed (the errors above); no manifest was written. "
                "Re-run each alone with `lsf datagen dataset ... --shard K/N` (it keeps "
                "the images its record holds), then `lsf datagen merge {}`",
                o.out, failed, o.out);
        return 1;
    }
    if (comm.rank() == 0) {
        const data::Dataset d = data::merge_dataset(o.out);
        if (o.json) std::cout << data::describe_dataset(d).dump(2) << "\n";
    }
    return 0;
}

Registrar reg(
    "datagen dataset", "Generate a synthetic dataset (assets, HDRIs, path-traced images)",
    [](CLI::App& app) {
        auto o = std::make_shared<Options>();
        app.add_option("--preset", o->preset,
                       "tiny (< 1 min), demo (< 10 min), general (the general model's, ~30 min), "
                       "full, or micro (seconds; tests)")
            ->check(CLI::IsMember({"tiny", "demo", "general", "full", "micro"}));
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
        app.add_option("--shard", o->shard,
                       "Render only shard K of N (K/N, 0 <= K < N), e.g. one Slurm array task; "
                       "`lsf datagen merge DIR` writes the manifest when all have finished. "
                       "Under mpirun the rank is the shard");
        app.add_flag("--overwrite", o->overwrite,
                     "Replace an existing dataset (and this folder's shard records)");
        app.add_flag("--json", o->json, "Print the dataset summary as JSON");
        return [o]() { return run(*o); };
    });

}  // namespace datagen_dataset_cmd
}  // namespace lsf::cli
