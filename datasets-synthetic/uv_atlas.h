// Automatic UV atlas for closed procedural meshes: box-projection charts grown without
// overlap, packed into one square texture.
//
// Contract:
//   - Every triangle is mapped by an orthographic projection along one of the six axes whose
//     direction is within acos(min_projection_cosine) of the triangle's normal, so texel
//     stretch is bounded by 1 / min_projection_cosine.
//   - Charts are grown from seeds over edge-adjacent triangles of the same axis; a triangle
//     that would overlap the chart's earlier triangles in UV starts or joins another chart.
//     So UVs are injective up to float round-off: every texel belongs to at most one triangle.
//   - Charts are packed (shelf packing, largest first) with `padding_texels` empty texels on
//     every side; UVs are in (0, 1), glTF convention (v = 0 at the image's top row).
//   - Vertices on chart boundaries are duplicated (same position), so the position-welded
//     topology of the input is unchanged.
//   - Deterministic.
#pragma once

#include "core/math.h"

#include <vector>

namespace lsf::data {

struct AtlasOptions {
    int texture_size = 1024;
    int padding_texels = 4;
    // Linear texel-density multiplier for charts projected along +Z (for a head: the face),
    // so the region the camera sees most gets more texels.
    float front_weight = 1.0f;
    float min_projection_cosine = 0.35f;
};

struct UvAtlas {
    std::vector<int> source_vertex;  // output vertex -> input vertex
    std::vector<Vec2f> uvs;          // per output vertex
    std::vector<Vec3i> triangles;    // input triangles re-indexed to output vertices, same order
    std::vector<int> triangle_chart;
    std::vector<int> chart_axis;  // per chart: 0..5 = +X, -X, +Y, -Y, +Z, -Z
    std::vector<float> chart_texels_per_meter;
    int chart_count() const { return int(chart_axis.size()); }
    float used_fraction = 0.0f;  // UV area of all triangles / texture area
};

UvAtlas build_uv_atlas(const std::vector<Vec3f>& positions, const std::vector<Vec3f>& normals,
                       const std::vector<Vec3i>& triangles, const AtlasOptions& options);

}  // namespace lsf::data
