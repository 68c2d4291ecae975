// Per-vertex SkyDome visibility cache (DESIGN.md section 5, "Visibility").
//
// For every vertex v and every Fibonacci candidate direction d_c (core/fibonacci.h, same N as
// the SkyDome, default 800), one bit: 1 when the ray from the vertex along d_c escapes the
// mesh. The ray starts at offset_ray_origin(p_v, n_v) (core/raycast.h) so the vertex's own
// triangles do not block it.
//
// Below-horizon convention: when n_v . d_c <= 0 the bit is 0. A ray into the vertex's own
// surface is not light the vertex can receive, and on a closed mesh it would (correctly) be
// occluded anyway; the rule makes open meshes behave the same and saves those rays. Callers
// still multiply by the cosine (n . d)+; visibility is not pre-multiplied.
//
// Layout (for serialisation): vertex-major, words_per_vertex() = ceil(N / 64) uint64 words per
// vertex; candidate c is bit (c % 64) of word (c / 64), least significant bit first. Unused
// high bits of the last word are 0.
#pragma once

#include "core/asset.h"
#include "core/error.h"
#include "core/math.h"

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace lsf {

class RayScene;

class VisibilityCache {
public:
    VisibilityCache() = default;
    // All bits 0; one normal per vertex (unit), N candidates (> 0).
    VisibilityCache(std::vector<Vec3f> normals, int candidates);
    // Rebuilds a cache from its raw words (e.g. read from a file); throws lsf::Error naming
    // `where` if the sizes disagree or an unused bit is set.
    static VisibilityCache from_words(std::vector<Vec3f> normals, int candidates,
                                      std::vector<uint64_t> words,
                                      const std::string& where = "visibility cache");

    int vertex_count() const { return int(normals_.size()); }
    int candidates() const { return candidates_; }
    int words_per_vertex() const { return words_per_vertex_; }
    const std::vector<Vec3f>& directions() const { return directions_; }  // fibonacci_sphere(N)
    const std::vector<Vec3f>& normals() const { return normals_; }

    bool visible(int vertex, int candidate) const {
        LSF_DCHECK(vertex >= 0 && vertex < vertex_count() && candidate >= 0 &&
                   candidate < candidates_);
        return (words_[size_t(vertex) * words_per_vertex_ + (candidate >> 6)] >> (candidate & 63)) &
               1u;
    }
    void set_visible(int vertex, int candidate, bool visible);

    // Barycentric interpolation of the three vertices' bits, in [0, 1]:
    // bary[0] V(tri[0], c) + bary[1] V(tri[1], c) + bary[2] V(tri[2], c).
    float interpolated(const Vec3i& tri, const Vec3f& bary, int candidate) const {
        return bary[0] * float(visible(tri[0], candidate)) +
               bary[1] * float(visible(tri[1], candidate)) +
               bary[2] * float(visible(tri[2], candidate));
    }

    // Cosine-weighted fraction of the upper-hemisphere candidates that are visible:
    // sum_c V_c (n . d_c)+ / sum_c (n . d_c)+. 1 = fully open, 0 = fully occluded
    // (an "accessibility"; 1 - ambient_occlusion is the occluded share).
    float ambient_occlusion(int vertex) const;
    // Number of visible candidates of a vertex.
    int visible_count(int vertex) const;

    std::span<const uint64_t> vertex_words(int vertex) const {
        return {words_.data() + size_t(vertex) * words_per_vertex_, size_t(words_per_vertex_)};
    }
    std::span<const uint64_t> words() const { return words_; }

private:
    std::vector<Vec3f> normals_;
    std::vector<Vec3f> directions_;
    std::vector<uint64_t> words_;
    int candidates_ = 0;
    int words_per_vertex_ = 0;
};

// The visibility toward any direction d (a specular's mirror direction) from the cache: the
// kNearest candidates nearest d, weighted by exp(-theta^2 / (2 s^2)) with s the candidates'
// spacing sqrt(4 pi / N), and normalised by the same weights over the candidates above each
// vertex's horizon, so that an open surface sees 1 up to its horizon (the below-horizon bits
// are 0 by convention, not occlusion). Per vertex, then barycentric; in [0, 1]; 0 when d is
// below all three vertices' horizons. The nearest candidates come from an equirect grid of
// kGridHeight x 2 kGridHeight cells built once per N (mirror_lookup, thread-safe).
class MirrorLookup {
public:
    static constexpr int kNearest = 4;
    static constexpr int kGridHeight = 64;
    explicit MirrorLookup(int candidates);
    int candidates() const { return int(directions_.size()); }
    const std::vector<Vec3f>& directions() const { return directions_; }
    // The candidates nearest (unit) d and their weights (unnormalised).
    void nearest(const Vec3f& d, int* index, float* weight) const;

private:
    std::vector<Vec3f> directions_;
    std::vector<std::array<int, kNearest>> cells_;
    float inv_two_s2_ = 0.0f;
};
const MirrorLookup& mirror_lookup(int candidates);
float mirror_visibility(const VisibilityCache& cache, const MirrorLookup& lookup, const Vec3i& tri,
                        const Vec3f& bary, const Vec3f& d);

// Casts (n . d > 0 candidates) x (vertices) occlusion rays in parallel against `scene`, which
// must have been built from `mesh`. Shows a progress bar for big meshes. `candidates` > 0.
VisibilityCache build_visibility_cache(const RayScene& scene, const Mesh& mesh,
                                       int candidates = 800);

}  // namespace lsf
