// The training config (README "Formats", "Training config"): every hyper-parameter of a run,
// read from `lsf train --config` and kept in a run's config.json and in its checkpoints. The
// losses, the optimizer and the schedule it names are described in train/trainer.h.
#pragma once

#include "autodiff/optimizer.h"
#include "autodiff/schedule.h"
#include "model/model_config.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

namespace lsf::train {

struct TrainConfig {
    int64_t steps = 2000;              // total trainer iterations of the run
    int batch_rows = 8192;             // pixels per step
    uint64_t seed = 1;                 // batch sampling (the model's init seed is model.seed)
    std::string loss = "relative_l2";  // relative_l2 | log_l2 | l2
    double loss_eps = 1e-2;            // relative_l2 guard
    ad::OptimizerConfig optimizer{
        .type = "adam", .lr = 5e-3, .beta1 = 0.9, .beta2 = 0.99, .eps = 1e-8, .clip_norm = 1.0};
    std::string schedule = "cosine";  // constant | cosine | step
    double min_lr = 5e-5;             // cosine
    int64_t warmup_steps = 50;
    int64_t step_size = 1000;           // step schedule
    double gamma = 0.5;                 // step schedule
    int64_t val_interval = 200;         // validation + metrics row every this many steps (0 off)
    int64_t checkpoint_interval = 200;  // checkpoint every this many steps (and at the end)
    int64_t preview_interval = 0;       // preview PNGs (0: at each validation)
    int val_images = 4;                 // validation images rendered per validation (0 = all)
    // Transfer field (ModelTerms::transfer_field): loss += transfer_l2 x mean(t^2) over its
    // outputs. A few training HDRIs span only a few directions of the environment SH; ridge
    // regression keeps the transfer small along the others, so a new HDRI's unseen components
    // get no correction instead of an arbitrary one. 1.0 measured best (bench/RESULTS.md).
    double transfer_l2 = 1.0;
    // Leave silhouette pixels (a neighbour's centre ray misses) out of the training batches:
    // their reference averages the surface with the background, which a pixel-centre sample
    // cannot explain (the runtime antialiases them, RenderOptions::antialias). Off by default:
    // it lost PSNR on the demo dataset (bench/RESULTS.md, "Antialiasing").
    bool skip_silhouettes = false;
    // Parts of the batch differentiated separately and added in order (train/trainer.h,
    // "Data parallelism"); a multiple of the data-parallel ranks. 1: one tape per step.
    int batch_parts = 1;
    ModelConfig model;

    void validate(const std::string& where = "TrainConfig") const;
    nlohmann::json to_json() const;
    // Missing fields keep defaults; unknown fields / wrong types throw naming `where` + field.
    static TrainConfig from_json(const nlohmann::json& j, const std::string& where = "TrainConfig");
    // from_json of a JSON file (`lsf train --config`); errors name the file and the field.
    static TrainConfig load(const std::filesystem::path& path);
    std::unique_ptr<ad::Schedule> make_schedule() const;
};

}  // namespace lsf::train
