// A textured Asset from a signed distance field and 3D material fields: the shared pipeline
// of the procedural head and jade generators.
//
//   SDF -> narrow-band grid samples -> marching cubes (closed, manifold) -> tangential
//   relaxation onto the surface -> quadric simplification (topology kept) -> Newton
//   projection onto f = 0 -> normals from the SDF gradient -> UV atlas -> tangents -> baked
//   albedo, normal (from a height field) and roughness maps -> finalize_mesh.
//
// Units are meters. Fields are evaluated in the SDF's frame; the mesh is then translated by
// `translation` (the negated bounds centre when centre_on_bounds), reported in the result.
#pragma once

#include "core/asset.h"
#include "datasets-synthetic/marching_cubes.h"
#include "datasets-synthetic/uv_atlas.h"

#include <functional>
#include <string>

namespace lsf::data {

struct SurfaceFields {
    // Linear RGB albedo in [0, 1] at a surface point with normal n; `footprint` is the texel
    // size in meters (features smaller than ~2 footprints must be faded out).
    std::function<Vec3f(const Vec3f& p, const Vec3f& n, float footprint)> albedo;
    // Height above the surface (meters) for the normal map; empty = flat normal map.
    std::function<float(const Vec3f& p, const Vec3f& n, float footprint)> height;
    // Roughness multiplier in (0, 1] (glTF: roughness = material.roughness * G); empty = no map.
    std::function<float(const Vec3f& p, const Vec3f& n, float footprint)> roughness;
};

struct SdfAssetOptions {
    Eigen::AlignedBox3f bounds;  // must contain the shape
    float cell = 0.002f;         // grid spacing, meters
    float lipschitz = 1.5f;      // narrow-band sampling bound on |grad sdf| (0 = dense grid)
    int relax_iterations = 2;
    // Quadric simplification after meshing (0 = keep the marching-cubes mesh); edges never
    // grow beyond max_edge.
    int64_t target_triangles = 0;
    float max_edge = 0.008f;
    int texture_size = 1024;
    int dilate_texels = 3;      // gutter fill (fewer below 1024^2); atlas padding = this + 1
    float front_weight = 1.0f;  // extra texel density for +Z charts (see AtlasOptions)
    bool centre_on_bounds = true;
    std::string where = "procedural asset";  // names the asset in messages
};

struct SdfAssetStats {
    int64_t grid_samples = 0;
    int64_t marching_cubes_triangles = 0;
    int charts = 0;
    float uv_used_fraction = 0.0f;
    int64_t overlapped_texels = 0;
    int64_t covered_texels = 0;
    double seconds_mesh = 0.0, seconds_atlas = 0.0, seconds_bake = 0.0;
};

struct SdfAsset {
    Asset asset;
    Vec3f translation = Vec3f::Zero();  // asset position = SDF-frame position + translation
    SdfAssetStats stats;
};

// Builds the mesh and maps; the caller sets asset.material afterwards.
SdfAsset build_sdf_asset(const ScalarField& sdf, const SurfaceFields& fields,
                         const SdfAssetOptions& options);

}  // namespace lsf::data
