// Quadric-error edge-collapse simplification of closed manifold meshes [1].
//
// Contract: the input is a closed, oriented 2-manifold (as extract_isosurface produces). Only
// collapses that satisfy the link condition [2] are made, so the output is still a closed
// oriented manifold with the same genus and components; collapses that would turn a triangle
// by more than acos(min_normal_cosine), make one worse than min_quality, or create an edge
// longer than max_edge_length are skipped. Each kept vertex is moved by `project` (e.g. back
// onto an implicit surface) when given. Deterministic.
//
// References:
//   [1] M. Garland, P. Heckbert, "Surface Simplification Using Quadric Error Metrics",
//       SIGGRAPH 1997.
//   [2] T. Dey, H. Edelsbrunner, S. Guha, D. Nekhayev, "Topology Preserving Edge Contraction",
//       Publ. Inst. Math. 1999.
#pragma once

#include "datasets-synthetic/marching_cubes.h"

#include <functional>

namespace lsf::data {

struct SimplifyOptions {
    int64_t target_triangles = 0;
    float max_edge_length = 0.0f;  // meters; 0 = unbounded
    float min_normal_cosine = 0.5f;
    float min_quality = 0.15f;  // 4 sqrt(3) area / sum of squared edges; 1 = equilateral
};

struct SimplifyStats {
    int64_t collapses = 0;
    int64_t rejected = 0;
};

SimplifyStats simplify_mesh(IsoMesh& mesh, const SimplifyOptions& options,
                            const std::function<Vec3f(const Vec3f&)>& project = {});

}  // namespace lsf::data
