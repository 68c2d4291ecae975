// An asset prepared for a model, once: the one sequence the trainer, the runtime and the
// baselines run. It builds the Embree scene, the per-vertex visibility cache (the model's
// SkyDome candidates), the per-vertex features, and what the enabled terms read: the back cache
// of the transmission term (model/transmission.h) and the kernel of the diffusion term
// (model/diffusion.h). The result is immutable; the per-lighting vertex terms (B, Delta) are
// computed from it by vertex_lighting (model/diffusion.h) and held by whoever renders with them
// (the trainer per (asset, HDRI), the runtime in PreparedVertexTerms), never cached inside it.
#pragma once

#include "core/asset.h"
#include "core/raycast.h"
#include "model/diffusion.h"
#include "model/features.h"
#include "model/model_config.h"
#include "model/visibility.h"

#include <filesystem>
#include <memory>
#include <optional>

namespace lsf {

// What to build for an asset.
struct AssetPrepareSettings {
    int candidates = 0;            // visibility-cache bits per vertex (the SkyDome's N), >= 1
    FeatureSettings features;      // the feature columns
    bool back_visibility = false;  // the transmission term's back cache
    std::optional<DiffusionConfig> diffusion;  // the diffusion term's kernel, with its widths

    // What `config`'s terms read.
    static AssetPrepareSettings for_model(const ModelConfig& config);
};

struct ModelAsset {
    std::shared_ptr<const Asset> asset;
    std::unique_ptr<RayScene> scene;
    VisibilityCache cache;
    // Points at `cache`: a ModelAsset is built in place and never moved (prepare_model_asset
    // returns it behind a pointer).
    AssetFeatures features;
    VisibilityCache back;       // empty unless settings.back_visibility
    DiffusionKernel diffusion;  // empty without settings.diffusion or for an opaque material
    bool opaque = false;        // !material.has_subsurface()
    struct Timings {
        double scene = 0, visibility = 0, features = 0, back = 0, diffusion = 0;  // ms
        double cache_read = 0, cache_write = 0;  // ms, the prepared-asset file (below)
    } ms;
    std::filesystem::path cache_file;  // the prepared-asset file used, or empty
    bool from_cache = false;           // the traced parts were read from cache_file

    ModelAsset() = default;
    ModelAsset(const ModelAsset&) = delete;
    ModelAsset& operator=(const ModelAsset&) = delete;

    // B and Delta for one light set (model/diffusion.h vertex_lighting), each only when
    // wanted and built.
    VertexLighting lighting(const LightSet& lights, bool transmission, bool diffusion) const;
};

// Throws lsf::Error naming the asset's source for a null asset, no triangles or bad settings.
std::shared_ptr<const ModelAsset> prepare_model_asset(std::shared_ptr<const Asset> asset,
                                                      const AssetPrepareSettings& settings);

// The same, with a folder of prepared-asset files: what is traced or projected per vertex (the
// visibility and back caches, the per-vertex features, the diffusion kernel; ~95% of a cold
// prepare) is read from `cache_dir`/<key>.lsfprep when it exists and written there after a
// build otherwise. The key is a content hash (FNV-1a 64) of the mesh's positions, normals and
// triangles, the settings and the kernel's widths, so a changed asset or model gets its own
// file; the Embree scene and the texture mips are rebuilt (they are fast). A file that cannot
// be read (truncated, another version, a bad checksum, sizes that disagree with the mesh) is
// reported with a warning naming it, rebuilt and rewritten; a folder that cannot be written to
// is a warning too, never a failed prepare. Writes are atomic and unsynced (core/fs.h
// Durability: a file lost to a crash is rebuilt). An empty path is the overload above.
//
// File layout (little-endian): "LSFPREP\0", u32 version, u64 key, u64 vertices, u32
// candidates, then arrays as u64 count + raw elements: visibility words, back words, curvature,
// thickness, ao, vis_sh (9 per vertex), u8 has-kernel and the kernel's offsets, neighbours,
// weights (3 per entry), node_of, vertex_share, i64 vertices; last, u64 fnv1a64_words
// (core/bytes.h) of all before.
std::shared_ptr<const ModelAsset> prepare_model_asset(std::shared_ptr<const Asset> asset,
                                                      const AssetPrepareSettings& settings,
                                                      const std::filesystem::path& cache_dir);

}  // namespace lsf
