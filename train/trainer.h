// The trainer (DESIGN.md section 8): pixel batches across the training images of a dataset,
// an HDR-robust loss, Adam with a schedule and global-norm clipping, non-finite steps skipped
// and counted, validation PSNR / SSIM every interval, previews, metrics CSV + plot, and atomic
// bit-exact resumable checkpoints (train/checkpoint.h).
//
// Sample cache. Built once per run (not checkpointed: it is a pure function of dataset +
// config): per asset RayScene + visibility cache + AssetFeatures; per HDRI prepare_lighting;
// per (asset, view) cast_primary and one sample_features row per masked pixel; per training
// image the reference radiance of those pixels.
//
// One step: draw batch_rows (image, pixel) pairs uniformly over all training pixels with the
// trainer's ad::Rng (its state is checkpointed), make_batch, fill_shell_jitter (same Rng),
// forward, loss, backward, lr from the schedule, optimizer step (the optimizer's non-finite
// guard skips NaN / Inf steps and counts them; they never reach the weights).
//
// Loss on rgb prediction p vs reference y (mean over rows and channels):
//   "relative_l2"  (p - y)^2 / (sg(p)^2 + eps)  (Instant-NGP / Noise2Noise HDR loss; eps 1e-2
//                  in units of the image's exposure-normalised radiance)          default
//   "log_l2"       (log1p(p) - log1p(y))^2      L2 in a log tone-mapped space
//   "l2"           (p - y)^2                    plain (for comparison)
// Radiances are first multiplied by the image's exposure k = 0.18 / masked median luminance
// (core/metrics.h), so the loss weighs bright and dark HDRIs alike.
//
// Determinism: a fixed seed gives identical weights for any thread count (the autodiff ops are
// deterministic; batches come from one sequential Rng). train 2N == train N, resume, train N.
//
// Data parallelism (TrainOptions::comm, `mpirun -np R lsf train`): the batch of batch_rows is
// cut into batch_parts contiguous parts; every rank draws the whole batch from the same Rng (so
// the Rng, like the weights and the optimizer state, is the same on every rank), shades and
// differentiates only its batch_parts / R parts, each on its own tape with its loss weighted by
// its share of the rows, and the parts' gradients (and losses) are gathered and added in part
// order, in double, before the optimizer step. So a run is the same bits for any rank count
// that divides batch_parts, a 1-process run included. batch_parts = 1 is the one-tape step
// (the only form before issue 20); with 1 under R > 1 ranks a new run takes R parts, and
// parts = 2 differs from parts = 1 by rounding only (the sums run in another order), measured
// in bench/RESULTS.md ("Data-parallel training"). Rank 0 alone validates and writes
// checkpoints, metrics, plots and previews.
#pragma once

#include "autodiff/optimizer.h"
#include "autodiff/schedule.h"
#include "core/image.h"
#include "model/model_config.h"
#include "train/model.h"
#include "train/train_config.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace lsf {
class Communicator;
}
namespace lsf::data {
struct Dataset;
}

namespace lsf::train {

// Per-channel HDR loss of the header comment on tape tensors [N, 3] (pred, target exposed).
ad::Tensor hdr_loss(const std::string& name, const ad::Tensor& pred, const ad::Tensor& target,
                    double eps);

struct ValidationResult {
    double loss = 0.0;  // mean training loss over the validation pixels
    double psnr = 0.0;  // mean over the images (dB)
    double ssim = 0.0;
    int images = 0;
};

struct MetricsRow {
    int64_t step = 0;
    double loss = 0.0;  // mean training loss since the previous row
    double lr = 0.0;
    double val_loss = 0.0, val_psnr = 0.0, val_ssim = 0.0;
    double seconds = 0.0;
    int64_t skipped_steps = 0;
};

struct TrainOptions {
    std::filesystem::path run_dir;  // checkpoints, metrics.csv, previews/, loss_plot.png
    bool resume = false;            // continue from the run's checkpoint (config from it)
    bool progress = true;
    bool write_previews = true;
    // Stop after this many iterations in this call (0 = run to config.steps), for tests that
    // simulate a kill between checkpoints.
    int64_t max_steps_this_call = 0;
    // The data-parallel ranks (core/communicator.h); every rank calls train() alike. Null: this
    // process alone.
    Communicator* comm = nullptr;
};

// Step timing of the last train() call, for the logs and `bench/RESULTS.md`.
struct TrainTiming {
    int64_t steps = 0;
    double step_seconds = 0.0;      // train steps only (no validation or checkpoints)
    double wait_seconds = 0.0;      // waiting for the slowest rank (a barrier) before
    double exchange_seconds = 0.0;  // gathering and adding the parts' gradients
    int64_t exchange_bytes = 0;     // per step, received by each rank
};

class Trainer {
public:
    // Loads the dataset's training and validation images and builds the sample cache.
    Trainer(const data::Dataset& dataset, const TrainConfig& config);
    ~Trainer();

    const TrainConfig& config() const;
    Model& model();
    int64_t step() const;

    // Runs until config.steps (or max_steps_this_call); checkpoints every interval and at the
    // end. With options.resume, first loads the run's checkpoint (weights, optimizer, RNG, step).
    void train(const TrainOptions& options);

    // Validation on the val split (all val images when config.val_images == 0).
    ValidationResult validate();
    const std::vector<MetricsRow>& metrics() const;
    const TrainTiming& timing() const;

    // Renders one (asset, hdri, view) of the dataset with the current model: masked pixels
    // shaded, others 0. `image_index` indexes dataset.images.
    Image render_image(size_t image_index);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Convenience for the CLI: loads the dataset, the config (or the run's when resuming), trains.
// `steps` > 0 sets the run's total steps (`--steps`); a resumed run is only ever extended by it,
// and keeps its own count without it.
void run_training(const std::filesystem::path& data_dir, const TrainConfig& config,
                  const TrainOptions& options, int64_t steps = 0);

// Plot of loss (log scale, left) and validation PSNR (right) over steps into an RGB image.
Image plot_metrics(const std::vector<MetricsRow>& rows, int width = 640, int height = 360);

}  // namespace lsf::train
