// Light bounced once between surfaces of an asset: the source the light sampling field is
// missing (bench/RESULTS.md, "What is left: interreflection").
//
// The visibility cache knows which of a vertex's candidate directions are blocked by the asset
// itself, but not by what. The bounce cache casts those blocked directions once per asset
// (every `stride`-th candidate, closest hit) and keeps where each one lands. Per lighting, with
// the outgoing radiance L_u of every vertex (a diffuse surface: albedo / pi x its irradiance),
// the incoming bounce radiance at vertex v is, as degree-1 SH per channel,
//
//   b_v,k = sum over v's cast blocked candidates c of L(hit(v, c)) Y_k(d_c) Omega,
//   Omega = 4 pi stride / N,
//
// L(hit) interpolated barycentrically on the hit triangle. b is linear in the lighting, 0 on a
// convex body and at vertices that see only the environment.
#pragma once

#include "core/asset.h"
#include "core/math.h"

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace lsf {

class RayScene;
class VisibilityCache;

inline constexpr int kBounceShCount = 12;  // degree-1 SH (4) x RGB, [k * 3 + ch]
using BounceSh = std::array<float, kBounceShCount>;

struct BounceCache {
    int candidates = 0;            // the visibility cache's N
    int stride = 1;                // every stride-th candidate was cast
    std::vector<int64_t> offsets;  // vertices + 1 entries: v's hits are [offsets[v], offsets[v+1])
    std::vector<int32_t> candidate;  // the blocked candidate of each hit
    std::vector<int32_t> triangle;   // the triangle it lands on
    std::vector<Vec2f> uv;           // its barycentrics (u, v): p = (1 - u - v) p0 + u p1 + v p2
    int vertex_count() const { return offsets.empty() ? 0 : int(offsets.size()) - 1; }
    int64_t hits() const { return int64_t(candidate.size()); }
};

// Casts every stride-th candidate that `cache` marks blocked above each vertex's horizon.
// Throws lsf::Error when the cache does not match the mesh or stride < 1.
BounceCache build_bounce_cache(const RayScene& scene, const Mesh& mesh,
                               const VisibilityCache& cache, int stride = 4);

// b_v (above) for every vertex from the per-vertex outgoing radiance (RGB, size = vertices).
std::vector<BounceSh> bounce_radiance_sh(const BounceCache& bounce, const Mesh& mesh,
                                         const std::vector<Vec3f>& directions,
                                         std::span<const Vec3f> outgoing);

}  // namespace lsf
