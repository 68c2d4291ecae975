// Time against error and ablations on a dataset's test split (DESIGN.md section 9):
// `lsf bench time-vs-error` and `lsf bench ablations`.
//
// Both score methods on the same images against converged references:
//   - images: `images_per_split` of each held-out split (test_hdri, test_view, test_asset),
//     as different as possible (pick_diverse: so two held-out-HDRI images are two HDRIs);
//   - references: the path tracer at `reference.spp` (default 1024) with its own seed, cached
//     in <out>/references as EXR + a JSON sidecar written after the EXR (a sidecar means the
//     EXR is complete; another spp or seed renders again), with a PNG preview exposed like the
//     metrics (masked median luminance -> 0.18). The dataset's own test references
//     (128 spp in the demo preset) are too noisy to score a model that is closer to the
//     converged image than they are (bench/RESULTS.md, the trained model row);
//   - metrics: core/metrics.h compare_images (tone-mapped, masked by the dataset G-buffer),
//     averaged per split and over all images; ms per frame is the frame's wall time without
//     the per-asset / per-HDRI preparation, for every method alike (the path tracer's is its
//     sample passes, the runtime's RenderStats::total_ms median over `repeats` renders).
//
// Time vs error rows: the path tracer at each `path_tracer_spp` (seeds unlike the
// reference's), the neural runtime (the model), and the baselines: direct-only (a model
// trained without the field), uniform SkyDome (the model with every candidate an explicit
// light: no intensity or importance threshold), Lambert + order-2 SH irradiance, and the
// analytic GGX + Burley shader with Ceres-fitted parameters (bench/baselines.h). The headline
// is the runtime's speed-up over the path tracer at equal PSNR: the path tracer's time at the
// runtime's PSNR, interpolated linearly in (PSNR, log time) on its measured curve
// (path_tracer_time_at), over the runtime's time.
//
// Ablation rows, each a change of one component of the model:
//   thresholds     uniform SkyDome (as above)
//   paper_clip     the paper's intensity clip instead of energy keeping
//   k_max_64/128/256   at most this many explicit lights (the rest in the residual SH)
//   exact_visibility   per-sample shadow rays instead of the per-vertex visibility cache
//   no_field       trained without the light sampling field (and its direct code)
//   field_kind     trained with the other kind of field: code_field (lighting codes in, SH
//                  out) for a transfer-field model, transfer_field (model/model_config.h) for a
//                  code-field one
//   no_subsurface  trained without the subsurface branch: learned scattering off (sigma = 0,
//                  the Lambert cosine); the diffuse gain (a colour correction) and the
//                  (1 - F) albedo / pi bracket stay, since without the bracket the face is black
//   shell_3 (or shell_1)   trained with 3 shell samples along the ray (or 1, if the model has
//                  several)
// The runtime-only rows reuse the model; the trained rows retrain it with the same trainer
// settings (the weights file's producer.train_config, else the defaults; `train_steps`
// overrides the steps) under <out>/variants/<name>, reused when the config matches.
#pragma once

#include "core/image.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace lsf::data {
struct Dataset;
struct DatasetImage;
}  // namespace lsf::data

namespace lsf::bench {

struct ReferenceOptions {
    int spp = 1024;
    uint64_t seed = 0x5eed1024;  // mixed with the image's dataset seed
    std::filesystem::path dir;   // cache folder (created)
    bool progress = true;
};

struct EvalImage {
    const data::DatasetImage* image = nullptr;
    std::string name;  // <asset>_<hdri>_<view>
    Image reference;   // RGB at reference.spp
    std::vector<uint8_t> mask;
    double reference_seconds = 0;
    bool reference_cached = false;
};

// The selected test images with their converged references. A held-out split without images
// is left out (with a warning); throws lsf::Error when none has any, or images_per_split < 1.
std::vector<EvalImage> select_and_reference(const data::Dataset& d, int images_per_split,
                                            const ReferenceOptions& options);

// n images of `all` (or all of them), greedily: each next one has the most asset, HDRI and view
// values not picked yet (ties: the earliest). Deterministic.
std::vector<const data::DatasetImage*> pick_diverse(
    const std::vector<const data::DatasetImage*>& all, int n);

struct SplitScore {
    int images = 0;
    double psnr = 0, ssim = 0, ms = 0;  // means
};

struct MethodRow {
    std::string method;  // e.g. "path tracer 16 spp", "lsf neural runtime"
    std::string kind;    // path_tracer | neural | baseline | ablation
    std::string id;      // short key (CSV, JSON): pt_16, neural, direct_only, ...
    int spp = 0;         // path tracer rows
    SplitScore all;
    std::map<std::string, SplitScore> splits;         // test_hdri, test_view, test_asset
    nlohmann::json images = nlohmann::json::array();  // per image: name, split, psnr, ssim, ms
    nlohmann::json info = nlohmann::json::object();   // method-specific (fit, lights, steps...)
};

// The time at which a curve of (ms, psnr) points (sorted by ms or not) reaches `psnr`, linear in
// (psnr, log ms) between the two measured points around it (the first crossing from the
// fastest point). Outside the curve's range, ms is the curve's end and the flag says which side
// (so the speed-up is then a bound). Points must have ms > 0.
struct EqualPsnrTime {
    double ms = 0;
    bool below_range = false;  // psnr under the fastest point's: ms = fastest time (upper bound)
    bool above_range = false;  // psnr over every point's: ms = slowest time (lower bound)
};
EqualPsnrTime path_tracer_time_at(std::vector<std::pair<double, double>> ms_psnr, double psnr);

struct TimeVsErrorOptions {
    std::filesystem::path data, model, out;
    int images_per_split = 2;
    ReferenceOptions reference;  // dir defaults to <out>/references
    std::vector<int> path_tracer_spp = {1, 4, 16, 64, 256};
    int repeats = 3;  // timed runtime renders per image (median), after one warm-up
    // Direct-only baseline: this weights file, else a variant trained here (<out>/variants).
    std::filesystem::path direct_only_model;
    int64_t train_steps = 0;  // variants: 0 = the model's own training steps
    int fit_pixels = 20000;   // analytic baseline: Ceres fit on this many training pixels
    bool baselines = true;    // false: path tracer and runtime only (tests)
    bool progress = true;
};

struct TimeVsErrorResult {
    std::vector<MethodRow> rows;
    // The runtime's speed-up at equal PSNR, over all images and per split.
    double speedup = 0;
    EqualPsnrTime equal_psnr;
    std::map<std::string, double> split_speedup;
    nlohmann::json to_json() const;
};

// Runs everything and writes <out>/time_vs_error.{csv,md,json,png}.
TimeVsErrorResult run_time_vs_error(const TimeVsErrorOptions& options);

struct AblationOptions {
    std::filesystem::path data, model, out;
    int images_per_split = 2;
    ReferenceOptions reference;
    int repeats = 3;
    int64_t train_steps = 0;
    std::vector<std::string> only;  // row ids to run (empty: all)
    bool progress = true;
};

struct AblationResult {
    std::vector<MethodRow> rows;  // "full" first
    nlohmann::json to_json() const;
};

// Runs every ablation and writes <out>/ablations.{csv,md,json,png}.
AblationResult run_ablations(const AblationOptions& options);

// The ablation ids run_ablations knows, in order.
std::vector<std::string> ablation_ids();

// Markdown table of rows (method, ms per frame, PSNR, SSIM, and per split PSNR).
std::string rows_markdown(const std::vector<MethodRow>& rows);

}  // namespace lsf::bench
