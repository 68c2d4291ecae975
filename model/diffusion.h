// Subsurface light carried sideways: the diffusion term of the shading model
// (model/shading_model.h, Delta).
//
// The equation's subsurface bracket is local: a sample in shadow gets no direct light, although
// in the path tracer red light enters a lit neighbour a few millimetres away, wanders under the
// skin and leaves here (the red rim of a shadow, the glow around a lit eye socket). A per-vertex
// blur of the direct irradiance over the mean free path restores that, the idea of texture-space
// diffusion in real-time skin shaders, here on the mesh:
//
//   D_v       = sum_k V_k(v) (L_k Omega_k) max0(n_v . w_k)          (the visibility cache's bits)
//   Delta_v,c = sum_u W_c(v, u) D_u,c - D_v,c,
//   W_c(v, u) = a_u exp(-|p_u - p_v|^2 / (2 s_c^2)) / sum_u' (same),  |p_u - p_v| <= 3 s_c
//
// with a_u the vertex's area (a third of its triangles') so that the blur does not depend on
// the tessellation, and s_c the kernel width per channel (diffusion_widths_m: the material's
// mean free path, capped, times the model's width scale). Delta is linear in the lighting, zero
// under uniform irradiance and sums to zero over a closed surface's area weights only
// approximately (the kernel is normalised per receiving vertex). The equation scales it by a
// learned per-channel weight beta in (0, 1): 0 keeps the local irradiance, 1 replaces it by the
// blurred one. A sample interpolates Delta barycentrically, like the visibility.
#pragma once

#include "core/asset.h"
#include "core/math.h"

#include <cstdint>
#include <vector>

namespace lsf {

class VisibilityCache;
struct LightSet;

// Kernel widths are capped so that a very translucent material (jade's mean free path is
// centimetres) keeps a bounded neighbourhood: 3 x 4 mm covers ~100 vertices at 2 mm spacing.
inline constexpr float kDiffusionMaxWidthMm = 4.0f;

// s_c = scale x min(mfp_c, max_width_mm) in metres (ModelConfig::diffusion's
// width_scale); (0, 0, 0) for materials without subsurface. With `mean_albedo` (the asset's
// mean albedo per channel, ModelConfig::diffusion's albedo_width) s_c is also multiplied by
// burley_width_factor(A_c): the more the medium absorbs, the less far light travels.
Vec3f diffusion_widths_m(const Material& material, float scale = 1.0f,
                         const Vec3f* mean_albedo = nullptr,
                         float max_width_mm = kDiffusionMaxWidthMm);

// Christensen and Burley's normalized diffusion [1]: the profile's width is d = mfp / s(A), with
// their searchlight fit s(A) = 1.85 - A + 7 |A - 0.8|^3 of the random walk. The factor is
// s(0.8) / s(A), 1 at a light skin's red: 0.77 at 0.57 (a green), 0.33 at 0.2.
//  [1] P. H. Christensen, B. Burley, "Approximate Reflectance Profiles for Efficient Subsurface
//      Scattering", Pixar technical memo 15-04, 2015.
float burley_width_factor(float albedo);

// The widths of an asset's kernel, the trainer's and the runtime's: diffusion_widths_m of its
// material, with its mean albedo when `albedo_width`.
Vec3f asset_diffusion_widths_m(const Asset& asset, float scale, bool albedo_width,
                               float max_width_mm = kDiffusionMaxWidthMm);

// The mean albedo per channel of an asset: material.albedo x the mean of its albedo map's texels
// (the material's alone without a map), clamped to [0, 1].
Vec3f asset_mean_albedo(const Asset& asset);

// W as a sparse row per node (CSR), the node itself included. The nodes are the vertices, unless
// the mesh is so dense (a fine scan) that the rows would exceed kDiffusionMaxEntries: then they
// are area-weighted clusters of a voxel grid sized to fit, D_node is the area-weighted mean of
// its vertices' and a vertex's Delta is its cluster's blurred irradiance minus its own D_v (the
// blur is then piecewise constant per cluster, and a channel of zero width blurs over one
// cluster). Empty (no rows) when every width is 0.
inline constexpr int64_t kDiffusionMaxEntries = int64_t(4) << 20;  // 4M rows = 64 MB

struct DiffusionKernel {
    std::vector<int64_t> offsets;     // nodes + 1 entries, or empty
    std::vector<int32_t> neighbours;  // node indices
    std::vector<Vec3f> weights;       // per channel; each row's weights sum to 1 per channel
    std::vector<int32_t> node_of;     // per vertex its cluster; empty: the nodes are the vertices
    std::vector<float> vertex_share;  // per vertex its share of its cluster's mean (clusters only)
    int vertices = 0;
    bool empty() const { return offsets.empty(); }
    int vertex_count() const { return offsets.empty() ? 0 : vertices; }
    bool clustered() const { return !node_of.empty(); }
};

// Throws lsf::Error for negative or non-finite widths or a mesh without triangles.
DiffusionKernel build_diffusion_kernel(const Mesh& mesh, const Vec3f& widths_m);

// D_v of the header for every vertex of `cache` (its normals, its bits), accumulated in light
// order. Throws lsf::Error for a light set inconsistent with the cache.
std::vector<Vec3f> cache_irradiance(const VisibilityCache& cache, const LightSet& lights);

// Delta of the header; all zero for an empty kernel. Throws lsf::Error if the sizes disagree.
std::vector<Vec3f> diffusion_delta(const DiffusionKernel& kernel, const std::vector<Vec3f>& D);

// The equation's per-vertex inputs that depend on the lighting but not on the camera, for one
// light set: B of the transmission term (model/transmission.h back_irradiance, from the back
// cache) and Delta (from the kernel and the front cache). Each is empty when its source is null
// or an empty kernel. The trainer keeps one per (asset, HDRI), the runtime per (asset,
// environment): the one definition of both.
struct VertexLighting {
    std::vector<Vec3f> back, delta;
};
VertexLighting vertex_lighting(const VisibilityCache& cache, const VisibilityCache* back,
                               const DiffusionKernel* kernel, const LightSet& lights);

}  // namespace lsf
