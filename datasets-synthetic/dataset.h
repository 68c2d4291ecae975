// Synthetic datasets on disk (DESIGN.md section 7): procedural assets and HDRIs rendered by the
// reference path tracer, with a manifest that records everything needed to reproduce them.
//
// Layout of a dataset folder:
//   manifest.json                      this file's schema (below), written last and atomically
//   assets/<asset>.glb                 glTF 2.0 assets
//   hdris/<hdri>.exr                   float EXR equirect maps
//   gbuffer/<asset>_<view>.exr         AOVs per (asset, view): position, normals, uv, albedo,
//                                      mask, depth (path_tracer.h channel names)
//   beauty/<asset>_<hdri>_<view>.exr   path-traced radiance per (asset, HDRI, view), + .png preview
//   scenes/<asset>_<hdri>_<view>.json  the same image as a scene file (core/scene.h), so any
//                                      renderer can render it for comparison
//
// Splits. Each asset, HDRI and view is "train" or "test"; an image is
//   train       asset, HDRI and view all train (low spp: Noise2Noise targets),
//   val         train asset and HDRI, a validation view (high spp; monitoring only),
//   test_hdri   train asset and view, a held-out HDRI          (high spp),
//   test_view   train asset and HDRI, a held-out view          (high spp),
//   test_asset  the held-out asset under train HDRIs and views (high spp).
// A manifest is valid only if every file it names exists; `manifest.json` is written after all
// images, so an interrupted generation never looks complete. A sharded generation keeps its
// progress in shards/ until it is merged (Shard, below).
#pragma once

#include "core/asset.h"
#include "core/camera.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace lsf::data {

inline constexpr int kDatasetFormatVersion = 1;

struct DatasetAssetEntry {
    std::string id;
    std::filesystem::path path;  // relative to the dataset folder
    std::string kind;            // head | jade | external
    uint64_t seed = 0;
    std::string split;  // train | test
    float monk = 0.0f;  // heads: the Monk Skin Tone level (skin_tones.h); 0 = not a head
};

struct DatasetHdriEntry {
    std::string id;
    std::filesystem::path path;
    std::string kind;  // sky | studio | random | external
    uint64_t seed = 0;
    float rotation_deg = 0.0f;
    std::string split;
};

struct DatasetView {
    std::string id;
    Camera camera;
    std::string split;  // train | val | test
};

struct DatasetImage {
    std::string asset, hdri, view;
    std::filesystem::path path;  // beauty EXR
    std::string split;           // train | val | test_hdri | test_view | test_asset
    int spp = 0;
    uint64_t seed = 0;
    double render_seconds = 0.0;
};

struct DatasetGBuffer {
    std::string asset, view;
    std::filesystem::path path;
};

struct Dataset {
    std::filesystem::path root;
    std::string preset;
    nlohmann::json renderer;  // path tracer settings used
    std::vector<DatasetAssetEntry> assets;
    std::vector<DatasetHdriEntry> hdris;
    std::vector<DatasetView> views;
    std::vector<DatasetGBuffer> gbuffers;
    std::vector<DatasetImage> images;
    double total_render_seconds = 0.0;

    const DatasetAssetEntry& asset(const std::string& id) const;
    const DatasetHdriEntry& hdri(const std::string& id) const;
    const DatasetView& view(const std::string& id) const;
    const DatasetGBuffer* gbuffer(const std::string& asset, const std::string& view) const;
    std::vector<const DatasetImage*> images_in(const std::string& split_prefix) const;
    std::filesystem::path resolve(const std::filesystem::path& rel) const { return root / rel; }
};

struct DatasetPreset {
    std::string name;
    int train_assets = 1, test_assets = 0;  // procedural heads
    int jade_assets = 0;                    // translucent objects (train)
    int train_hdris = 2, test_hdris = 1;    // cycled over sky / studio / random
    int train_views = 3, val_views = 1, test_views = 1;
    int width = 64, height = 64;  // image size
    int train_spp = 16, test_spp = 128;
    int hdri_width = 512;  // equirect width (height = width / 2)
    int texture_size = 256;
    int64_t head_triangles = 20000;
    float head_cell_mm = 2.0f;
    // Head i is simplified to head_triangles x {1/4, 1, 2}[i % 3] (general), so the training
    // world holds coarse meshes (triangles wider than the mean free path) and dense ones.
    bool vary_density = false;
    // Seeded HDRI rotations (demo, general, full). The test presets keep their maps unrotated: the
    // trainer's acceptance figure (5x lower validation loss in a minute) was set on them.
    bool rotate_hdris = true;
    uint64_t seed = 1;
};

// "tiny" (tests: under a minute), "demo" (under 10 minutes), "general" (the committed general
// model's, models/README.md: ~30 minutes), "full" (hours); "micro" (seconds: the trainer
// tests and the stress bench, which check weights, not quality). Throws lsf::Error for an
// unknown name.
DatasetPreset dataset_preset(const std::string& name);

// The Monk Skin Tone levels of a preset's heads, train heads first: spread evenly over MST 1-10,
// the held-out ones at interior levels.
std::vector<float> head_tones(int train, int test);

// The preset as JSON (every field), and back; a shard record names its dataset by it.
nlohmann::json preset_to_json(const DatasetPreset& p);
DatasetPreset preset_from_json(const nlohmann::json& j, const std::string& where);

// Shards (a cluster's view of one dataset): shard K of N renders a fixed subset of the images,
// so N processes (`mpirun -np N`, a Slurm array of N tasks) make the dataset together, and the
// files are byte for byte those of the unsharded run: every image has its own seed, and an
// image is rendered by one shard whatever the others do.
//   - Images are dealt in manifest order (asset by asset) in contiguous runs of nearly equal
//     cost (pixels x spp), each within one image's cost of its share (shard_assignment), so a
//     shard makes only the one or two assets its run covers once shards outnumber assets.
//   - An asset or HDRI file is written by the shard of the first image that uses it, a G-buffer
//     by the shard of the first image of its (asset, view); a shard makes in memory only the
//     assets and HDRIs its images need, and traces the mask a preview's exposure needs itself.
//   - Shard K records the preset and then each finished image in shards/K-of-N.jsonl, a line
//     appended per image; a shard run again with the same preset skips the images its record
//     holds, so a killed shard loses at most the image it was rendering.
//   - merge_dataset (`lsf datagen merge DIR`, or rank 0 once every rank has finished) checks that
//     every shard's every image is there, then writes manifest.json as the unsharded run does
//     and removes shards/.
// The manifest's per-image render_seconds (and their total) are measured times, which differ
// from run to run, sharded or not; every other byte of the folder is the unsharded run's.
struct Shard {
    int index = 0, count = 1;  // 0 <= index < count
    std::string str() const { return std::to_string(index) + "/" + std::to_string(count); }
};

// Parses "K/N" (0 <= K < N). Throws lsf::Error naming `flag` and what it expects.
Shard parse_shard(const std::string& text, const std::string& flag = "--shard");

// The shard of each item of `costs` (> 0) when they are dealt onto `count` shards as above:
// non-decreasing, each shard's total within max(costs) of sum(costs) / count.
std::vector<int> shard_assignment(const std::vector<int64_t>& costs, int count);

struct DatasetOptions {
    bool progress = true;
    bool overwrite = false;  // replace an existing dataset folder's manifest (and shard records)
    Shard shard;             // generate_dataset_shard: the shard to render
};

// Generates the whole dataset into `root`. Throws lsf::Error if `root` already holds a
// manifest.json and !overwrite.
Dataset generate_dataset(const DatasetPreset& preset, const std::filesystem::path& root,
                         const DatasetOptions& options = {});

struct ShardReport {
    Shard shard;
    int images = 0;        // the shard's images
    int rendered = 0;      // rendered by this call (the others were in its record already)
    double seconds = 0.0;  // wall time of this call
};

// Renders options.shard of the dataset into `root` and records it (above); writes no manifest.
// Throws lsf::Error as generate_dataset does, or when shards/ holds records of another preset
// or shard count (unless options.overwrite, which discards them and this shard's own record).
ShardReport generate_dataset_shard(const DatasetPreset& preset, const std::filesystem::path& root,
                                   const DatasetOptions& options);

// Writes the manifest of a sharded dataset once every shard has finished, and removes shards/.
// Throws lsf::Error naming each missing shard and its first missing images otherwise (with the
// command that re-runs it). A folder that already has its manifest and no records is returned
// as it is.
Dataset merge_dataset(const std::filesystem::path& root);

// Reads and validates manifest.json: version, required fields, ids referenced by images, every
// file present. Throws lsf::Error naming the manifest and the field.
Dataset load_dataset(const std::filesystem::path& root);

// The pixel-centre hit mask (1 = the asset) of the (asset, view) G-buffer, which every metric
// against the dataset's references uses; empty when the dataset has no G-buffer for the pair.
// Throws lsf::Error naming the file when it has no mask.Y channel or is not width x height.
std::vector<uint8_t> load_gbuffer_mask(const Dataset& d, const std::string& asset,
                                       const std::string& view, int width, int height);

nlohmann::json dataset_to_json(const Dataset& d);
// Summary for `lsf info DIR`: counts per split, spp, render time, sizes.
nlohmann::json describe_dataset(const Dataset& d);

}  // namespace lsf::data
