// Baking 3D procedural fields into UV-space textures.
//
// Each texel whose centre lies in a triangle's UV image takes that triangle's surface point by
// barycentric interpolation (position, shading normal, tangent frame), evaluates the fields
// there, and the gutter around the charts is then filled by dilation so bilinear filtering
// and mip-mapping at chart borders do not bleed unrelated texels.
//
// Tangent frame convention (core/asset.h, glTF 2.0): tangent along +dP/du, bitangent
// b = w n x t along -dP/dv (towards the image's top row, the normal map's +Y, OpenGL).
// A tangent-space normal (x, y, z) means x t + y b + z n in the frame a renderer rebuilds
// from the interpolated vertex attributes: n normalised, t Gram-Schmidt'ed against n.
#pragma once

#include "core/asset.h"
#include "core/image.h"

#include <functional>
#include <vector>

namespace lsf::data {

// Per-vertex tangents from the UVs (corner-angle weighted, Gram-Schmidt against the normal,
// handedness w = +-1 as above). Requires normals and UVs.
void compute_tangents(Mesh& mesh);

// Which triangle (and barycentrics) owns each texel centre ((x + 0.5) / size, (y + 0.5) / size).
struct TexelCoverage {
    int size = 0;
    std::vector<int32_t> triangle;  // size * size, -1 for gutter texels
    std::vector<Vec3f> bary;        // barycentrics of the texel centre in that triangle
    int64_t covered = 0;
    int64_t overlapped = 0;  // texel centres strictly inside two triangles (UV overlap)
};
TexelCoverage rasterize_uvs(const Mesh& mesh, int size);

struct TexelSample {
    Vec3f position;
    Vec3f normal;              // interpolated shading normal, unit
    Vec3f tangent, bitangent;  // orthonormal with `normal`, the frame a renderer rebuilds
    int triangle = -1;
    float footprint = 0.0f;  // meters per texel here (band limit for the fields)
};

// fn(sample, out) writes `channels` floats for one texel; called in parallel.
using TexelFn = std::function<void(const TexelSample&, float* out)>;

// Evaluates fn at every covered texel; gutter texels are left 0 (see dilate_gutter).
Image bake(const Mesh& mesh, const TexelCoverage& coverage, int channels, const TexelFn& fn);

// Fills gutter texels: `passes` rounds of averaging covered/filled 8-neighbours, then every
// texel still empty gets the mean of the covered ones.
void dilate_gutter(Image& image, const TexelCoverage& coverage, int passes);

// Tangent-space normal-map texel (RGB in [0, 1]) of the surface displaced by a height field
// along n, given the height's surface gradient grad_s (meters per meter, in world space).
Vec3f encode_tangent_normal(const TexelSample& s, const Vec3f& grad_s);

}  // namespace lsf::data
