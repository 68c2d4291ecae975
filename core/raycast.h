// Ray casting against a triangle mesh (Embree 3 behind this seam; no Embree type leaks out).
//
// A RayScene is built once from a Mesh (copied: the Mesh may go away) and then answers closest
// hit and occlusion queries, one ray at a time or in batches that run in parallel on the TBB
// pool (core/parallel.h). All queries are const and thread-safe. The scene is built with
// Embree's robust flag (watertight-style traversal, no cracks between neighbours) and high
// build quality (queries dominate: a visibility cache casts 800 rays per vertex).
//
// Ray semantics: hits with t in [tmin, tmax] count; d need not be unit (t is then in units of
// |d|). Triangles are double-sided for queries; Hit::ng tells which side was hit.
//
// Self-intersection: a ray leaving a surface must start at offset_ray_origin(p, n) rather than
// at p, with tmin = 0 [1]. The offset is a few hundred float ULPs of p (or 2^-16 m near the
// origin): tiny against the millimetre features of a life-sized face, large against Embree's
// intersection error.
//
// [1] C. Waechter, N. Binder, "A Fast and Robust Method for Avoiding Self-Intersection",
//     Ray Tracing Gems, ch. 6, 2019.
#pragma once

#include "core/asset.h"
#include "core/math.h"
#include "core/ray.h"

#include <cstdint>
#include <limits>
#include <memory>
#include <span>

namespace lsf {

struct Hit {
    float t = std::numeric_limits<float>::infinity();
    int prim = -1;             // triangle index in the Mesh the scene was built from
    float u = 0.0f, v = 0.0f;  // barycentrics: p = (1 - u - v) p0 + u p1 + v p2
    Vec3f ng = Vec3f::Zero();  // unit geometric normal normalize((p1 - p0) x (p2 - p0))
    bool valid() const { return prim >= 0; }
    // Barycentric weights of the triangle's three vertices.
    Vec3f barycentrics() const { return {1.0f - u - v, u, v}; }
};

class RayScene {
public:
    // How the scene is built and traversed. Robust (Embree's RTC_SCENE_FLAG_ROBUST, a
    // high-quality BVH) keeps rays from slipping through the edge two triangles share. Fast drops
    // the flag and builds a medium-quality BVH: 0.69-0.85x the time of a visibility cache, but on
    // meshes from outside it lets rays through (`lsf bench raycast --visibility --mesh FILE`:
    // 0.74% of the bits of assimp's 2CylinderEngine.glb, 99% of them leaks; 32 of 377K on its
    // spider.obj; none on the procedural head), so everything lsf renders and prepares traces
    // robustly, and Fast exists for that measurement (bench/RESULTS.md, "Neural runtime").
    enum class Traversal { Robust, Fast };
    // Throws lsf::Error if Embree cannot create the device or build the scene. An empty mesh
    // gives a scene in which every ray misses.
    explicit RayScene(const Mesh& mesh, Traversal traversal = Traversal::Robust);
    ~RayScene();
    RayScene(RayScene&&) noexcept;
    RayScene& operator=(RayScene&&) noexcept;
    RayScene(const RayScene&) = delete;
    RayScene& operator=(const RayScene&) = delete;

    // Closest hit in [tmin, tmax]; !valid() on a miss.
    Hit intersect(const Ray& ray) const;
    // True when anything lies in [tmin, tmax] (any hit, cheaper than intersect).
    bool occluded(const Ray& ray) const;

    // Batches, parallel over fixed chunks; hits.size() / occluded.size() must equal
    // rays.size(). occluded[i] = 1 when ray i is blocked, else 0.
    void intersect(std::span<const Ray> rays, std::span<Hit> hits) const;
    void occluded(std::span<const Ray> rays, std::span<uint8_t> occluded) const;

    // How a batch of closest-hit rays is traced.
    struct TraceOptions {
        // Rays in neighbouring directions from nearby origins in order (a camera's pixels),
        // which Embree traces as packets (RTC_INTERSECT_CONTEXT_FLAG_COHERENT; the same hits,
        // ~20% less time for primary rays).
        bool coherent = false;
        // Hit::ng; off leaves it zero (primary rays read t, prim, u, v only).
        bool geometric_normal = true;
    };
    // The same batches on the calling thread only (for callers already inside a parallel
    // loop). Rays go to Embree in small streams.
    void intersect_serial(std::span<const Ray> rays, std::span<Hit> hits) const {
        intersect_serial(rays, hits, TraceOptions{});
    }
    void intersect_serial(std::span<const Ray> rays, std::span<Hit> hits,
                          const TraceOptions& options) const;
    void occluded_serial(std::span<const Ray> rays, std::span<uint8_t> occluded) const;

    size_t triangle_count() const;
    size_t vertex_count() const;
    // The vertices' bounding box (empty for an empty mesh): no ray hits outside it.
    const Eigen::AlignedBox3f& bounds() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Origin for a ray leaving a surface point p on the side `n` points to (n: the geometric
// normal, flipped towards the outgoing direction; need not be unit but should be ~1).
Vec3f offset_ray_origin(const Vec3f& p, const Vec3f& n);
// Convenience: offsets to the side of ng that the direction d leaves towards.
Vec3f offset_ray_origin(const Vec3f& p, const Vec3f& ng, const Vec3f& d);

// Interpolation from a valid hit on `mesh` (the mesh the scene was built from).
Vec3f hit_position(const Mesh& mesh, const Hit& hit);
Vec3f hit_shading_normal(const Mesh& mesh, const Hit& hit);  // unit; ng if no normals
Vec2f hit_uv(const Mesh& mesh, const Hit& hit);              // (0, 0) if no UVs
Vec4f hit_tangent(const Mesh& mesh, const Hit& hit);         // unit xyz, w of vertex 0

}  // namespace lsf
