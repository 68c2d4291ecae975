// Assets: a triangle mesh, its textures and its lsf material parameters.
//
// Loaders: glTF 2.0 (.gltf / .glb via tinygltf) with baseColor, normal and metallicRoughness
// textures and lsf parameters in the material's `extras`; OBJ (tinyobjloader); OFF.
// Units are meters, +Y up. Textures are decoded to linear float (baseColor from sRGB; normal and
// metallicRoughness maps are data, kept as stored / 255).
// Bad mesh policy (finalize_mesh; every loader applies it):
//   - an out-of-range index, or attribute arrays of the wrong length: lsf::Error naming the
//     file and the element (the file is broken);
//   - a vertex whose position is NaN / Inf: removed with the triangles that use it (counted,
//     warned with the first vertex; the mesh gets a hole);
//   - a non-finite normal, UV or tangent: regenerated / (0, 0) / rebuilt, counted, warned;
//   - vertices at the same point (within 1e-6 of the bounds) with the same attributes: merged,
//     counted (unwelded exports; OBJ corners);
//   - degenerate triangles (zero area, repeated or coincident vertices): dropped and counted;
//   - vertices no triangle uses: removed and counted;
//   - open boundary and non-manifold edges: counted and warned (renderers handle both);
//   - winding: each connected component is wound consistently (mixed winding mended) and
//     outward (signed volume where closed, a cavity inside another closed component facing
//     into itself; ray parity where open); given normals that mostly face into their
//     component's surface are negated. Counted in the report and warned;
//   - nothing left (no triangle survives): lsf::Error from load_asset.
// Missing normals, UVs or tangents are generated with a warning.
#pragma once

#include "core/image.h"
#include "core/math.h"

#include <nlohmann/json_fwd.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lsf {

// lsf material parameters (DESIGN.md sections 3 and 5). Stored in glTF material extras as
// {"lsf": {"type": "skin", "albedo": [..], "roughness": .., "ior": .., "mfp_mm": [..]}}.
struct Material {
    std::string type = "skin";               // skin | jade | lambert | ggx
    Vec3f albedo = Vec3f(0.8f, 0.6f, 0.5f);  // used where there is no albedo map (multiplies it)
    float roughness = 0.4f;                  // perceptual; alpha = roughness^2
    float ior = 1.4f;
    Vec3f mfp_mm = Vec3f(3.67f, 1.37f, 0.68f);  // mean free path per channel, millimetres
    bool normal_map_directx = false;            // flip green (DirectX convention)
    bool has_subsurface() const { return type == "skin" || type == "jade"; }
    // The IOR the shading sees: a Lambert surface has no interface (no specular, no Fresnel
    // loss: albedo / pi exactly, as the path tracer's Lambert BSDF), which is an IOR of 1.
    float shading_ior() const { return type == "lambert" ? 1.0f : ior; }
};

struct Mesh {
    std::vector<Vec3f> positions;
    std::vector<Vec3f> normals;   // per vertex, unit
    std::vector<Vec2f> uvs;       // per vertex, glTF convention: v = 0 at the image's top row
    std::vector<Vec4f> tangents;  // per vertex, xyz unit + w handedness (bitangent = w n x t)
                                  // t points along +u; b along -v (towards the image's top
                                  // row), i.e. MikkTSpace with OpenGL-style v: a +Y (green)
                                  // normal-map texel bends the normal towards b.
    std::vector<Vec3i> triangles;

    size_t vertex_count() const { return positions.size(); }
    size_t triangle_count() const { return triangles.size(); }
};

// A per-vertex value at a point of triangle `tri`: the barycentric mean of its three vertices'.
inline Vec3f interpolate_vertex(const std::vector<Vec3f>& values, const Vec3i& tri,
                                const Vec3f& bary) {
    return bary[0] * values[size_t(tri[0])] + bary[1] * values[size_t(tri[1])] +
           bary[2] * values[size_t(tri[2])];
}

struct AssetReport {
    int64_t dropped_degenerate_triangles = 0;
    int64_t dropped_nonfinite_triangles = 0;  // used a vertex with a NaN / Inf position
    int64_t removed_nonfinite_vertices = 0;
    int64_t welded_vertices = 0;  // merged into an equal vertex (same point and attributes)
    int64_t unused_vertices = 0;  // used by no triangle: removed
    int64_t open_boundary_edges = 0;
    int64_t non_manifold_edges = 0;
    // Orientation (renderers take the wound normal as the outside; DESIGN.md section 3):
    int64_t components = 0;         // connected components of the welded mesh
    int64_t mended_triangles = 0;   // wound against their neighbours: turned to agree
    int64_t turned_components = 0;  // wound inside out: turned right side out
    int64_t cavities = 0;           // closed, inside another closed component: face the hole
    int64_t negated_normals = 0;    // given normals that faced into the surface
    bool generated_normals = false;
    bool generated_uvs = false;
    bool generated_tangents = false;
    std::vector<std::string> warnings;
};

struct Asset {
    std::filesystem::path source;
    Mesh mesh;
    Material material;
    std::optional<Image> albedo_map;              // linear RGB
    std::optional<Image> normal_map;              // tangent space, RGB in [0,1]
    std::optional<Image> metallic_roughness_map;  // glTF: G = roughness, B = metallic
    AssetReport report;

    // Axis-aligned bounds of the positions.
    Eigen::AlignedBox3f bounds() const;
    bool is_closed() const { return report.open_boundary_edges == 0; }
};

// The length unit a mesh file is in. glTF is metres by its spec; OBJ and OFF carry no unit, so
// lsf takes metres unless told (scene "asset": {"path", "units"}, `--units`).
enum class LengthUnit { Meter, Centimeter, Millimeter, Inch };
float meters_per(LengthUnit unit);
const char* unit_name(LengthUnit unit);  // "m", "cm", "mm", "in"
// Parses "m", "cm", "mm", "in" (also "meters", "centimeters", "millimeters", "inches");
// throws naming `where`.
LengthUnit parse_length_unit(const std::string& text, const std::string& where);

struct AssetLoadOptions {
    LengthUnit units = LengthUnit::Meter;
};

// Loads by extension (.gltf, .glb, .obj, .off), scaling positions to metres. Warns when the
// bounds look like a head or a hand-held object in another unit (a 25 m "head" scatters as
// glass: the mean free paths are physical). Throws lsf::Error on bad input.
Asset load_asset(const std::filesystem::path& path, const AssetLoadOptions& options = {});

// How write_gltf stores the mesh. Both forms are what other tools write and lsf must read.
struct GltfWriteOptions {
    bool draco = false;     // KHR_draco_mesh_compression (16-bit positions, 12-bit normals)
    bool quantize = false;  // KHR_mesh_quantization: integer attributes, dequantizing node
};

// Writes glTF 2.0 (.glb embeds textures as PNG; .gltf writes PNGs beside it). Atomic.
void write_gltf(const std::filesystem::path& path, const Asset& asset,
                const GltfWriteOptions& options = {});

// Cleans a mesh in place by the bad mesh policy above (throws on out-of-range indices, naming
// `where`), drops degenerate triangles, counts open / non-manifold edges, generates missing
// normals, UVs and tangents. Loaders call it; procedural generators should too.
void finalize_mesh(Mesh& mesh, AssetReport& report, const std::string& where);

// lsf material parameters <-> JSON {"type", "albedo", "roughness", "ior", "mfp_mm",
// "normal_map_directx"}. Absent fields keep `base`; unknown keys warn. Ranges: type in
// {skin, jade, lambert, ggx}, albedo in [0,1]^3, roughness in [0,1], ior in [1,3],
// mfp_mm > 0. Errors name `where` plus the field, e.g.
// "x.gltf:materials[0].extras.lsf.mfp_mm: expected 3 positive numbers, got [1,-2,3]".
Material material_from_json(const nlohmann::json& j, const Material& base,
                            const std::string& where);
nlohmann::json material_to_json(const Material& m);

}  // namespace lsf
