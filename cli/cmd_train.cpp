// `lsf train --data DIR --out RUN [--config cfg.json] [--steps N] [--resume]`: trains the model on
// a dataset folder into a run folder (checkpoints, metrics.csv, previews/, loss_plot.png); see
// train/trainer.h. Under `mpirun -np N` the ranks train one model data-parallel (train/trainer.h,
// "Data parallelism"); rank 0 writes the run folder, which every rank must see (shared storage)
// to --resume.
#include "cli/command.h"
#include "cli/mpi_world.h"
#include "core/fs.h"
#include "train/trainer.h"

namespace lsf::cli {
namespace train_cmd {

struct Options {
    std::string data, out, config;
    int64_t steps = 0;
    bool resume = false;
};

int run(const Options& o) {
    train::TrainConfig cfg;
    if (!o.config.empty()) cfg = train::TrainConfig::load(o.config);
    train::TrainOptions opts;
    opts.run_dir = o.out;
    opts.resume = o.resume;
    opts.comm = &world();
    train::run_training(o.data, cfg, opts, o.steps);
    return 0;
}

Registrar reg(
    "train", "Train the neural shader on a dataset (data-parallel under mpirun -np N)",
    [](CLI::App& app) {
        auto o = std::make_shared<Options>();
        app.add_option("--data", o->data, "Dataset folder (lsf datagen dataset)")->required();
        app.add_option("--out", o->out, "Run folder (checkpoints, metrics, previews)")->required();
        app.add_option("--config", o->config, "TrainConfig JSON (missing fields keep defaults)");
        app.add_option("--steps", o->steps,
                       "Total steps (overrides the config; extends a resumed run)");
        app.add_flag("--resume", o->resume, "Continue from the run's checkpoint");
        return [o]() { return run(*o); };
    });

}  // namespace train_cmd
}  // namespace lsf::cli
