// Iso-surface extraction from a sampled scalar field: closed, manifold, welded triangle meshes.
//
// Contract:
//   - Inside is f < 0 (signed distance convention). Samples on the grid's border are treated as
//     outside, so the output is always closed, even if the shape touches the box.
//   - Every output edge is shared by exactly two triangles with opposite orientation (the
//     surface is a closed oriented 2-manifold); triangles wind counter-clockwise seen from
//     outside (normals point towards f > 0). Vertices are welded: one per crossed grid edge.
//   - Deterministic: the output depends only on the samples.
//
// Method: marching cubes without a case table. Each cell's polygons are traced on the cube's
// faces: every face contributes segments that cut off its inside corners, with the face
// ambiguity (alternating signs) resolved by the bilinear saddle value (the "asymptotic
// decider" [1]); segments chain into closed loops that are fan-triangulated. A face's
// decision depends only on its four samples, so the two cells sharing it agree and the
// surface has no cracks.
//
// References:
//   [1] G. Nielson, B. Hamann, "The Asymptotic Decider: Resolving the Ambiguity in Marching
//       Cubes", IEEE Visualization 1991.
#pragma once

#include "core/math.h"

#include <functional>
#include <vector>

namespace lsf::data {

using ScalarField = std::function<float(const Vec3f&)>;

// Samples at origin + cell * (i, j, k), 0 <= i < nx etc., x fastest.
struct ScalarGrid {
    Vec3f origin = Vec3f::Zero();
    float cell = 0.0f;
    int nx = 0, ny = 0, nz = 0;
    std::vector<float> values;

    float at(int i, int j, int k) const { return values[(int64_t(k) * ny + j) * nx + i]; }
    Vec3f point(int i, int j, int k) const {
        return origin + cell * Vec3f(float(i), float(j), float(k));
    }
};

// Samples `field` on a grid of spacing `cell` covering `box` (grown to whole cells plus one
// cell of margin on every side). Parallel, deterministic.
//
// With lipschitz > 0 only a narrow band is evaluated exactly: the field is first sampled every
// 4 cells, and a 4x4x4 block is evaluated in full only if its corner values allow the surface
// to pass through it given |grad f| <= lipschitz; samples of the other blocks get a value of
// the right sign (the block's corners' sign times the band width), which leaves the extracted
// surface unchanged. Use a lipschitz bound with margin for inexact distance fields.
ScalarGrid sample_field(const ScalarField& field, const Eigen::AlignedBox3f& box, float cell,
                        float lipschitz = 0.0f);

struct IsoMesh {
    std::vector<Vec3f> positions;
    std::vector<Vec3i> triangles;
};

// The f = 0 surface of the grid (see the contract above).
IsoMesh extract_isosurface(const ScalarGrid& grid);

// Central-difference gradient of `field` at p with step `eps`.
Vec3f field_gradient(const ScalarField& field, const Vec3f& p, float eps);

// Improves triangle shapes without changing topology: each iteration moves every vertex a
// fraction `lambda` towards its neighbours' centroid within the tangent plane, then back onto
// the f = 0 surface by a Newton step. `eps` is the gradient step (a small fraction of a cell).
void relax_on_surface(IsoMesh& mesh, const ScalarField& field, int iterations, float lambda,
                      float eps);

// Newton steps x -= f(x) grad f / |grad f|^2 (fresh gradient each step) for every vertex: puts
// vertices that are already close onto f = 0 to float accuracy.
void project_to_surface(IsoMesh& mesh, const ScalarField& field, float eps, int steps = 2);

// Unit normals of the field at the vertices (gradient direction; +Y where it vanishes).
std::vector<Vec3f> field_normals(const IsoMesh& mesh, const ScalarField& field, float eps);

// Topology summary on the vertex indices as given (no welding).
struct MeshTopology {
    int64_t edges = 0;
    int64_t boundary_edges = 0;        // used by one triangle
    int64_t non_manifold_edges = 0;    // used by more than two
    int64_t inconsistent_edges = 0;    // used twice in the same direction (orientation flip)
    int64_t components = 0;            // connected components of triangles
    int64_t euler_characteristic = 0;  // V - E + F over referenced vertices
    double signed_volume = 0.0;        // > 0 for outward (counter-clockwise) winding
};
MeshTopology mesh_topology(const std::vector<Vec3f>& positions,
                           const std::vector<Vec3i>& triangles);

}  // namespace lsf::data
