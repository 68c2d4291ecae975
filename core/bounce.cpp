#include "core/bounce.h"

#include "core/error.h"
#include "core/parallel.h"
#include "core/raycast.h"
#include "core/sh.h"
#include "core/visibility.h"

#include <cmath>

namespace lsf {

namespace {

constexpr int64_t kVerticesPerChunk = 64;

}  // namespace

BounceCache build_bounce_cache(const RayScene& scene, const Mesh& mesh,
                               const VisibilityCache& cache, int stride) {
    if (stride < 1) fail("bounce cache", "stride is {}; expected >= 1", stride);
    if (cache.vertex_count() != int(mesh.positions.size()) ||
        mesh.normals.size() != mesh.positions.size())
        fail("bounce cache", "the visibility cache has {} vertices, the mesh {} ({} normals)",
             cache.vertex_count(), mesh.positions.size(), mesh.normals.size());
    const int64_t nv = int64_t(mesh.positions.size());
    const std::vector<Vec3f>& dirs = cache.directions();
    // Per chunk, its hits in vertex order; concatenated in chunk order afterwards, so the cache
    // is the same for any thread count.
    const int64_t chunks = (nv + kVerticesPerChunk - 1) / kVerticesPerChunk;
    struct Part {
        std::vector<int32_t> count, candidate, triangle;
        std::vector<Vec2f> uv;
    };
    std::vector<Part> parts(static_cast<size_t>(chunks));
    parallel_chunks(nv, kVerticesPerChunk, [&](int64_t chunk, int64_t begin, int64_t end) {
        Part& part = parts[size_t(chunk)];
        std::vector<Ray> rays;
        std::vector<int32_t> ray_candidate;
        std::vector<int32_t> ray_vertex;
        for (int64_t v = begin; v < end; ++v) {
            const Vec3f& n = mesh.normals[size_t(v)];
            const Vec3f o = offset_ray_origin(mesh.positions[size_t(v)], n);
            for (int c = 0; c < cache.candidates(); c += stride) {
                if (!(n.dot(dirs[size_t(c)]) > 0.0f) || cache.visible(int(v), c)) continue;
                Ray r;
                r.o = o;
                r.d = dirs[size_t(c)];
                rays.push_back(r);
                ray_candidate.push_back(c);
                ray_vertex.push_back(int32_t(v - begin));
            }
        }
        std::vector<Hit> hits(rays.size());
        scene.intersect_serial(rays, hits);
        part.count.assign(size_t(end - begin), 0);
        for (size_t i = 0; i < rays.size(); ++i) {
            if (!hits[i].valid()) continue;  // blocked by an any-hit the closest hit missed
            ++part.count[size_t(ray_vertex[i])];
            part.candidate.push_back(ray_candidate[i]);
            part.triangle.push_back(hits[i].prim);
            part.uv.emplace_back(hits[i].u, hits[i].v);
        }
    });
    BounceCache b;
    b.candidates = cache.candidates();
    b.stride = stride;
    b.offsets.reserve(size_t(nv) + 1);
    b.offsets.push_back(0);
    for (const Part& p : parts) {
        for (int32_t c : p.count) b.offsets.push_back(b.offsets.back() + c);
        b.candidate.insert(b.candidate.end(), p.candidate.begin(), p.candidate.end());
        b.triangle.insert(b.triangle.end(), p.triangle.begin(), p.triangle.end());
        b.uv.insert(b.uv.end(), p.uv.begin(), p.uv.end());
    }
    return b;
}

std::vector<BounceSh> bounce_radiance_sh(const BounceCache& bounce, const Mesh& mesh,
                                         const std::vector<Vec3f>& directions,
                                         std::span<const Vec3f> outgoing) {
    const int nv = bounce.vertex_count();
    if (outgoing.size() != mesh.positions.size() || size_t(nv) != mesh.positions.size() ||
        directions.size() != size_t(bounce.candidates))
        fail("bounce",
             "{} outgoing radiances, {} cache vertices, {} directions for a mesh of {} "
             "vertices and {} candidates",
             outgoing.size(), nv, directions.size(), mesh.positions.size(), bounce.candidates);
    const float omega = float(4.0 * kPi * bounce.stride / bounce.candidates);
    std::vector<BounceSh> out(static_cast<size_t>(nv));
    parallel_chunks(nv, kVerticesPerChunk, [&](int64_t, int64_t begin, int64_t end) {
        for (int64_t v = begin; v < end; ++v) {
            BounceSh b{};
            for (int64_t h = bounce.offsets[size_t(v)]; h < bounce.offsets[size_t(v) + 1]; ++h) {
                const Vec3i t = mesh.triangles[size_t(bounce.triangle[size_t(h)])];
                const Vec2f uv = bounce.uv[size_t(h)];
                const Vec3f L = (1.0f - uv[0] - uv[1]) * outgoing[size_t(t[0])] +
                                uv[0] * outgoing[size_t(t[1])] + uv[1] * outgoing[size_t(t[2])];
                const std::array<float, 4> Y =
                    sh_basis<4>(directions[size_t(bounce.candidate[size_t(h)])]);
                for (int k = 0; k < 4; ++k)
                    for (int ch = 0; ch < 3; ++ch)
                        b[size_t(k * 3 + ch)] += omega * Y[size_t(k)] * L[ch];
            }
            out[size_t(v)] = b;
        }
    });
    return out;
}

}  // namespace lsf
