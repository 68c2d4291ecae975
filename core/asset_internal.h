// Private to the asset loaders (core/asset*.cpp): per-format readers and the attribute
// generators finalize_mesh uses, exposed so the glTF reader can fill in an attribute for one
// primitive when the others of the same mesh carry it.
#pragma once

#include "core/asset.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace lsf::detail {

// Readers return the raw mesh (not yet finalized), material and maps.
Asset load_gltf(const std::filesystem::path& path);
Asset load_obj(const std::filesystem::path& path);
Asset load_off(const std::filesystem::path& path);

// welded[i] = the representative (smallest index) of the vertices within 1e-6 of the bounds'
// diagonal of vertex i: what "the same point" means for topology, normals and orientation.
// Non-finite positions weld to themselves.
std::vector<int> weld_positions(const std::vector<Vec3f>& positions);

// Merges vertices at one welded position whose normal, UV and tangent agree (an unwelded
// export, an OBJ's per-corner vertices), so the per-vertex caches and the topology see one
// vertex where the file meant one. Returns how many vertices were merged away.
int64_t weld_vertices(Mesh& mesh);

// Removes vertices no triangle uses (cut-away parts of a scan, dropped triangles' corners):
// they would move the bounds, and the bounds place the position encoding and generated UVs.
// Returns how many.
int64_t remove_unused_vertices(Mesh& mesh);

struct OrientationReport {
    int64_t components = 0;               // connected over manifold edges of the welded mesh
    int64_t open_components = 0;          // with a boundary or non-manifold edge
    int64_t mended_triangles = 0;         // wound against their component: turned to agree
    int64_t turned_components = 0;        // wound inside out: turned
    int64_t cavities = 0;                 // closed, inside an odd number of other closed ones
    int64_t non_orientable_edges = 0;     // no winding agrees across them (Moebius-like)
    std::vector<int> triangle_component;  // per triangle
};

// Orients every connected component consistently (a walk over manifold edges; the majority
// winding wins) and then outward: a closed component by its signed volume (negative for a
// cavity: one inside an odd number of other closed components), an open one by ray
// parity (rays along an outward normal cross the mesh an even number of times) when the votes
// are clear; a bowl or a sheet keeps its winding. Normals are not touched.
OrientationReport orient_components(Mesh& mesh);

// Negates the given normals of every component whose normals mostly face away from its
// (oriented) faces: they followed the old winding. A lone normal at a crease that disagrees
// with its faces is the author's and stays. Returns how many normals were negated.
int64_t orient_normals_with_faces(Mesh& mesh, const std::vector<int>& triangle_component);

// Smooth vertex normals: sum of the incident triangles' (p1 - p0) x (p2 - p0) (area weighting)
// over the position-welded topology, so vertices split at UV seams get the same normal.
// Vertices with no non-degenerate triangle get +Y. Returns how many fell back to +Y.
int64_t generate_normals(Mesh& mesh);

// Spherical projection about the bounds centre, in the equirect layout of DESIGN.md section 3.
void generate_uvs(Mesh& mesh);

// Per-vertex tangents from per-triangle UV derivatives, corner-angle weighted, Gram-Schmidt
// against the normal; handedness from dP/dv. Vertices whose triangles all have degenerate UVs
// fall back to orthonormal_basis(n). Requires normals and UVs. Returns the fallback count.
int64_t generate_tangents(Mesh& mesh);

// 8-bit PNG bytes of an image in [0,1]: sRGB-encoded when `srgb`, else value * 255.
// 1, 3 or 4 channels (others keep the first three).
std::vector<uint8_t> encode_png(const Image& image, bool srgb, const std::string& where);

}  // namespace lsf::detail
