// Per-asset features of the lsf model (DESIGN.md section 5, "Network inputs"): computed once per
// asset (per vertex), then evaluated per shading sample into the networks' input row.
//
// Per vertex (prepare_asset_features):
//   curvature  mean curvature H (1/m) from normal variation along the one-ring edges,
//                H_v = mean over edges (v, u) of (n_v - n_u) . (p_v - p_u) / |p_v - p_u|^2,
//              which is exactly 1/r on a sphere of radius r sampled with radial normals.
//              Sign: positive where the surface is convex seen from outside (a sphere: +1/r),
//              negative in concavities; 0 on a plane and on isolated vertices.
//   thickness  distance (m) to the closest hit along -n_v from just inside the surface
//              (offset_ray_origin(p, -n_v)), clamped to thickness_max_mm (a miss counts as the
//              max).
//   ao         the visibility cache's cosine-weighted accessibility (1 = fully open).
//   vis_sh     order-2 SH (9 numbers) of the vertex's visibility function V(d) over the Fibonacci
//              candidates, plain (not cosine-weighted): c_k = (4 pi / N) sum_c V_c Y_k(d_c), world
//              frame. Below-horizon candidates are 0 in the cache, so an unoccluded convex vertex
//              has the hemisphere's projection: c_0 = 2 pi Y00 = sqrt(pi), c_{1m} = pi Y1 n_m
//              (m = y, z, x), band 2 = 0.
// Asset bounds give the position normalisation p_hat = (p - center) / half_extent, half_extent =
// max half side of the AABB (so p_hat in [-1, 1]^3, aspect preserved).
//
// Per sample (sample_features): the interpolated / textured values at (tri, bary) seen from wo,
// written into `out` following FeatureLayout. Columns [0, network_count) are network inputs
// (geometry-invariant); [network_count, count) are auxiliary values the model needs but the
// networks never see raw (wo; p_hat, which the model's optional Fourier encoding reads; and
// 1 / half_extent, which moves p_hat for the shell samples).
// Feature encodings (so values are O(1)):
//   curvature   asinh(H * curvature_scale_m)   (sign kept, ~linear for |H| < 1 / scale)
//   thickness   log1p(t_mm) / log1p(thickness_max_mm), in [0, 1] (resolution where it is thin)
//   mfp         log(mfp_mm) per channel
// The shading normal: interpolated vertex normal with the normal map applied (tangent frame of
// the mesh, OpenGL green unless material.normal_map_directx), then bent toward wo if needed so
// n . wo >= kMinShadingCos (normal maps at silhouettes must not face away from the viewer).
// The geometric normal is the face normal oriented to agree with the interpolated vertex normal
// (the vertex normals define the outside, as in the visibility cache).
// Albedo: albedo map (linear, bilinear, wrapped UV) x material.albedo; roughness:
// material.roughness x the roughness map's G channel (glTF metallicRoughness) if present.
//
// Errors: prepare_asset_features throws lsf::Error when the cache does not match the mesh.
#pragma once

#include "core/asset.h"
#include "core/first_touch.h"
#include "core/math.h"
#include "core/shading/effective_albedo.h"
#include "model/visibility.h"

#include <nlohmann/json_fwd.hpp>

#include <array>
#include <span>
#include <string>
#include <vector>

namespace lsf {

class RayScene;

inline constexpr float kMinShadingCos = 1e-3f;

struct FeatureSettings {
    float thickness_max_mm = 50.0f;   // clamp of the thickness ray (a head is ~200 mm)
    float curvature_scale_m = 0.01f;  // H is multiplied by this before asinh (1 cm radius -> 1)
    bool curvature = true;            // include the curvature column
    bool thickness = true;            // include the thickness column
    bool visibility = true;           // include AO + vis SH columns
    int vis_sh_order = 2;             // 0 (none), 1 (4 numbers) or 2 (9 numbers)
    // Texture lookups filtered over the pixel's footprint (mip-mapped, trilinear): a path
    // tracer averages the albedo and normal-map detail inside a pixel, a single bilinear tap at
    // the pixel centre aliases it into noise.
    bool texture_filtering = true;

    void validate(const std::string& where = "FeatureSettings") const;
    nlohmann::json to_json() const;
    // Missing fields keep `defaults` (a model config version's); unknown fields / wrong types
    // throw naming `where` + field.
    static FeatureSettings from_json(const nlohmann::json& j, const std::string& where,
                                     const FeatureSettings& defaults);
    static FeatureSettings from_json(const nlohmann::json& j,
                                     const std::string& where = "FeatureSettings");
    bool operator==(const FeatureSettings&) const = default;
};

// Column offsets of a feature row; -1 when a group is switched off.
struct FeatureLayout {
    int n_shading = 0;    // 3, unit, world
    int n_geometric = 3;  // 3, unit, world
    int albedo = 6;       // 3, linear
    int uv = 9;           // 2
    int curvature = -1;   // 1
    int thickness = -1;   // 1
    int ao = -1;          // 1
    int vis_sh = -1;      // vis_sh_count
    int vis_sh_count = 0;
    int log_mfp = -1;       // 3, log(mfp_mm)
    int roughness = -1;     // 1, perceptual (material x map)
    int ior = -1;           // 1
    int subsurface = -1;    // 1, 1 for skin / jade, 0 for opaque materials
    int cos_o = -1;         // 1, n_shading . wo
    int network_count = 0;  // columns [0, network_count) are network inputs
    // Auxiliary columns (after network_count):
    int wo = -1;               // 3, unit, toward the viewer
    int position = -1;         // 3, p_hat in [-1, 1]^3
    int inv_half_extent = -1;  // 1, 1 / half_extent (1/m): p_hat per metre, for shell offsets
    int count = 0;             // total row width

    static FeatureLayout make(const FeatureSettings& settings);
    // One name per column, e.g. "n_shading.x", "vis_sh.4", "wo.z".
    std::vector<std::string> names() const;
};

inline int feature_count(const FeatureSettings& s) { return FeatureLayout::make(s).count; }
inline int feature_network_count(const FeatureSettings& s) {
    return FeatureLayout::make(s).network_count;
}
inline std::vector<std::string> feature_names(const FeatureSettings& s) {
    return FeatureLayout::make(s).names();
}

// Per vertex, everything sample_features interpolates, in one 96-byte record: a sample reads its
// three vertices' records (two cache lines each) instead of entries of eight arrays, which at
// about one sample per triangle miss the cache apiece. Copies of the mesh's and the feature
// arrays' values, made by assemble_asset_features.
struct VertexRecord {
    Vec3f position, normal;  // normal: zero when the mesh has none
    Vec2f uv;                // zero without UVs
    Vec4f tangent;           // zero without a full set of tangents
    float curvature, thickness, ao;
    std::array<float, 9> vis_sh;
};

// The asset's texture maps as sample_features reads them: the maps of one size interleaved per
// texel (albedo rgb, normal rgb, the roughness map's green; the stride rounded up to four floats),
// so a bilinear tap reads one record of four texels for all of them instead of four texels per
// map; each level the maps' own values (level 0) or their build_mips levels, interleaved alike.
struct TextureGroup {
    struct Level {
        int width = 0, height = 0;
        // stride floats per texel, row-major (filled row by row in parallel)
        std::vector<float, FirstTouchAllocator<float>> texels;
    };
    int stride = 0;
    int albedo = -1, normal = -1, roughness = -1;  // a map's first float in a texel, -1: absent
    std::vector<Level> levels;  // [0] the maps, then mips 1, 2, ... with texture filtering
};
inline constexpr int kMaxTexelFloats = 8;  // 3 + 3 + 1, rounded up

struct AssetFeatures {
    FeatureSettings settings;
    FeatureLayout layout;
    std::vector<float> curvature;              // per vertex, 1/m
    std::vector<float> thickness;              // per vertex, m, in [0, thickness_max]
    std::vector<float> ao;                     // per vertex, [0, 1]
    std::vector<std::array<float, 9>> vis_sh;  // per vertex (all 9 kept; the layout may use fewer)
    Vec3f center = Vec3f::Zero();              // AABB centre (m)
    float half_extent = 1.0f;                  // max AABB half side (m), > 0
    const VisibilityCache* visibility = nullptr;  // the cache it was built from (not owned)
    // The asset's albedo, normal and metallic-roughness maps by size (TextureGroup), with their
    // mip levels (2x2 box means) when settings.texture_filtering.
    std::vector<TextureGroup> textures;
    // Per-sample constants taken once: log(mfp_mm) of the material, log1p of the thickness cap,
    // and per triangle its texels per metre squared for a 1 x 1 texture (UV area / world area;
    // 0 without UVs, filtering or area).
    std::array<float, 3> log_mfp{};
    float log1p_thickness_max = 1.0f;
    std::vector<float> texels_per_m2;
    std::vector<VertexRecord> records;  // per vertex (see VertexRecord)

    Vec3f normalize_position(const Vec3f& p) const { return (p - center) / half_extent; }
};

// Per-vertex precompute. `scene` must be built from asset.mesh and `cache` from the same mesh
// (vertex counts are checked). The cache is referenced, not copied: keep it alive.
AssetFeatures prepare_asset_features(const Asset& asset, const RayScene& scene,
                                     const VisibilityCache& cache,
                                     const FeatureSettings& settings = {});

// The per-vertex arrays of AssetFeatures (what prepare_asset_features traces and projects; a
// prepared-asset file holds them, model/prepare.h).
struct VertexFeatures {
    std::vector<float> curvature, thickness, ao;
    std::vector<std::array<float, 9>> vis_sh;
};

// The per-vertex arrays alone (the traced and projected part of prepare_asset_features).
VertexFeatures compute_vertex_features(const Asset& asset, const RayScene& scene,
                                       const VisibilityCache& cache,
                                       const FeatureSettings& settings = {});

// AssetFeatures from its per-vertex arrays: the texture mips and the bounds are built here.
// Throws lsf::Error naming the asset when the arrays do not have one entry per vertex.
AssetFeatures assemble_asset_features(const Asset& asset, const VisibilityCache& cache,
                                      const FeatureSettings& settings, VertexFeatures vertex);

// The feature row of one sample on triangle `tri` at barycentrics `bary` (weights of the three
// vertices, summing to 1) seen from unit direction wo. Writes features.layout.count floats.
// footprint_m: the width (m) of the pixel (or sub-pixel) the sample stands for, at the hit
// distance and facing the camera (GBufferSample::footprint_m); with texture filtering the
// textures are read at the mip level of that footprint on the surface. 0: a bilinear tap.
void sample_features(const AssetFeatures& features, const Asset& asset, int tri, const Vec3f& bary,
                     const Vec3f& wo, float* out, float footprint_m = 0.0f);

// Mip levels 1, 2, ... of `image` (2 x 2 box means; an odd side keeps its last texel row or
// column in the last output texel's mean), down to 1 x 1.
std::vector<Image> build_mips(const Image& image);

// The maps of `textures` by size, interleaved (see TextureGroup), with build_mips levels when
// `mips`. Each map's channels are Image::rgb_at's (grey expanded).
std::vector<TextureGroup> group_textures(const Image* albedo, const Image* normal,
                                         const Image* roughness, bool mips);

// Trilinear lookup of a group at glTF UV: bilinear at levels floor(lod) and floor(lod) + 1,
// blended; lod <= 0 (or no mips) reads level 0, lod past the last level reads the last. Writes
// group.stride floats (all 0 for a non-finite uv or an empty level).
void sample_texture_group(const TextureGroup& group, const Vec2f& uv, float lod, float* out);

// Per-light visibility of a sample: out[k] = cache.interpolated(tri, bary, candidate_index[k]),
// for k < candidate_index.size().
void sample_light_visibility(const VisibilityCache& cache, const Vec3i& tri, const Vec3f& bary,
                             std::span<const int> candidate_index, float* out);

// The shading geometry the equation needs, read back from a feature row (by the layout); T is
// the row's scalar (float rows from sample_features, double rows in float64 batches). The
// trainer and the runtime both read it here, so they shade the same albedo.
// With `effective_albedo` (ModelTerms::effective_albedo, version-6 models only), a subsurface
// material's albedo is a(A) of core/shading/effective_albedo.h; otherwise, and for opaque
// materials always, the map's A, which is what the ground truth shows.
template <typename T>
struct ShadeGeometry {
    Vec3<T> n, wo, albedo;
    T roughness, ior;
};
// The mirror direction r = 2 (n . wo) n - wo of a sample, where its specular looks (the
// prefiltered map's lookup, and the visibility cache's mirror_visibility toward it).
inline Vec3f mirror_direction(const Vec3f& n, const Vec3f& wo) {
    return (n * (2.0f * n.dot(wo)) - wo).normalized();
}
template <typename T>
inline ShadeGeometry<T> shade_geometry_from_row(const FeatureLayout& L, const T* row,
                                                bool effective_albedo = false) {
    ShadeGeometry<T> g{Vec3<T>(row[L.n_shading], row[L.n_shading + 1], row[L.n_shading + 2]),
                       Vec3<T>(row[L.wo], row[L.wo + 1], row[L.wo + 2]),
                       Vec3<T>(row[L.albedo], row[L.albedo + 1], row[L.albedo + 2]),
                       row[L.roughness], row[L.ior]};
    if (effective_albedo && row[L.subsurface] > T(0.5))
        g.albedo = shading::effective_albedo(g.albedo, g.ior);
    return g;
}

}  // namespace lsf
