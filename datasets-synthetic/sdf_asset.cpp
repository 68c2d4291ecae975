#include "datasets-synthetic/sdf_asset.h"

#include "core/error.h"
#include "datasets-synthetic/mesh_simplify.h"
#include "datasets-synthetic/texture_bake.h"

#include <spdlog/spdlog.h>

#include <chrono>

namespace lsf::data {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

SdfAsset build_sdf_asset(const ScalarField& sdf, const SurfaceFields& fields,
                         const SdfAssetOptions& options) {
    LSF_CHECK(fields.albedo != nullptr);
    LSF_CHECK(options.cell > 0.0f);
    SdfAsset out;
    auto t0 = std::chrono::steady_clock::now();

    // Mesh: closed by construction; relaxation evens out the marching-cubes slivers.
    const float eps = 0.1f * options.cell;
    IsoMesh iso;
    {
        const ScalarGrid grid = sample_field(sdf, options.bounds, options.cell, options.lipschitz);
        out.stats.grid_samples = int64_t(grid.values.size());
        iso = extract_isosurface(grid);
    }
    if (iso.triangles.empty()) fail(options.where, "the shape's distance field has no surface");
    out.stats.marching_cubes_triangles = int64_t(iso.triangles.size());
    relax_on_surface(iso, sdf, options.relax_iterations, 0.5f, eps);
    if (options.target_triangles > 0) {
        SimplifyOptions simplify;
        simplify.target_triangles = options.target_triangles;
        simplify.max_edge_length = options.max_edge;
        // Two Newton steps (one gradient) put a collapsed vertex back onto f = 0.
        simplify_mesh(iso, simplify, [&](Vec3f x) {
            const Vec3f g = field_gradient(sdf, x, eps);
            const float g2 = g.squaredNorm();
            if (!(g2 > 0.0f)) return x;
            for (int it = 0; it < 2; ++it) x -= g * (sdf(x) / g2);
            return x;
        });
    }
    project_to_surface(iso, sdf, eps);
    const std::vector<Vec3f> normals = field_normals(iso, sdf, 0.25f * options.cell);
    out.stats.seconds_mesh = seconds_since(t0);

    // UV atlas; vertices are split along chart borders (same positions).
    t0 = std::chrono::steady_clock::now();
    AtlasOptions atlas_options;
    atlas_options.texture_size = options.texture_size;
    // Gutter: 4 texels at 1024^2 and above, fewer for small maps so the charts still fit.
    const int dilate = std::clamp(options.texture_size / 256, 1, options.dilate_texels);
    atlas_options.padding_texels = dilate + 1;
    atlas_options.front_weight = options.front_weight;
    const UvAtlas atlas = build_uv_atlas(iso.positions, normals, iso.triangles, atlas_options);
    out.stats.charts = atlas.chart_count();
    out.stats.uv_used_fraction = atlas.used_fraction;
    Mesh& mesh = out.asset.mesh;
    const size_t nv = atlas.source_vertex.size();
    mesh.positions.resize(nv);
    mesh.normals.resize(nv);
    for (size_t v = 0; v < nv; ++v) {
        mesh.positions[v] = iso.positions[atlas.source_vertex[v]];
        mesh.normals[v] = normals[atlas.source_vertex[v]];
    }
    mesh.uvs = atlas.uvs;
    mesh.triangles = atlas.triangles;
    compute_tangents(mesh);
    out.stats.seconds_atlas = seconds_since(t0);

    // Bake albedo (3), tangent-space normal (3) and roughness (1) in one pass per texel.
    t0 = std::chrono::steady_clock::now();
    const TexelCoverage coverage = rasterize_uvs(mesh, options.texture_size);
    out.stats.covered_texels = coverage.covered;
    out.stats.overlapped_texels = coverage.overlapped;
    const bool with_roughness = fields.roughness != nullptr;
    const int channels = with_roughness ? 7 : 6;
    Image baked = bake(mesh, coverage, channels, [&](const TexelSample& s, float* texel) {
        const Vec3f albedo = fields.albedo(s.position, s.normal, s.footprint);
        for (int c = 0; c < 3; ++c) texel[c] = std::clamp(albedo[c], 0.0f, 1.0f);
        Vec3f grad = Vec3f::Zero();
        if (fields.height) {
            // Surface gradient of the height by central differences in the tangent plane,
            // at half a texel: the field is band-limited to the texel already.
            const float eps = std::max(0.5f * s.footprint, 1e-6f);
            for (const Vec3f& d : {s.tangent, s.bitangent}) {
                const float hp = fields.height(s.position + eps * d, s.normal, s.footprint);
                const float hm = fields.height(s.position - eps * d, s.normal, s.footprint);
                grad += d * ((hp - hm) / (2.0f * eps));
            }
        }
        const Vec3f nt = encode_tangent_normal(s, grad);
        for (int c = 0; c < 3; ++c) texel[3 + c] = nt[c];
        if (with_roughness)
            texel[6] = std::clamp(fields.roughness(s.position, s.normal, s.footprint), 0.0f, 1.0f);
    });
    dilate_gutter(baked, coverage, dilate);
    const int size = options.texture_size;
    Image albedo = Image::rgb(size, size), normal = Image::rgb(size, size);
    std::optional<Image> roughness;
    if (with_roughness) roughness = Image::rgb(size, size);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const float* b = baked.at(x, y);
            albedo.set_rgb(x, y, Vec3f(b[0], b[1], b[2]));
            normal.set_rgb(x, y, Vec3f(b[3], b[4], b[5]));
            // glTF metallicRoughness: G = roughness, B = metallic (0); R unused (1).
            if (with_roughness) roughness->set_rgb(x, y, Vec3f(1.0f, b[6], 0.0f));
        }
    out.asset.albedo_map = std::move(albedo);
    out.asset.normal_map = std::move(normal);
    out.asset.metallic_roughness_map = std::move(roughness);
    out.stats.seconds_bake = seconds_since(t0);

    if (options.centre_on_bounds) {
        Eigen::AlignedBox3f box;
        for (const Vec3f& p : mesh.positions) box.extend(p);
        out.translation = -box.center();
        for (Vec3f& p : mesh.positions) p += out.translation;
    }
    finalize_mesh(mesh, out.asset.report, options.where);
    spdlog::debug(
        "{}: {} vertices, {} triangles, {} charts ({:.0f}% of the texture used), "
        "mesh {:.2f}s, atlas {:.2f}s, bake {:.2f}s",
        options.where, mesh.vertex_count(), mesh.triangle_count(), out.stats.charts,
        100.0 * out.stats.uv_used_fraction, out.stats.seconds_mesh, out.stats.seconds_atlas,
        out.stats.seconds_bake);
    return out;
}

}  // namespace lsf::data
