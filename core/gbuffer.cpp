#include "core/gbuffer.h"

#include "core/parallel.h"
#include "core/raycast.h"

#include <vector>

namespace lsf {

std::vector<GBufferSample> cast_primary(const Camera& camera, const RayScene& scene) {
    const int W = camera.width, H = camera.height;
    const CameraBasis basis = camera.basis();
    // Ray generation, tracing and G-buffer compaction all in parallel chunks of pixels; each
    // chunk keeps its hits in pixel order and the chunks are joined in order, so the result is
    // the same for any thread count.
    constexpr int64_t kPixelChunk = 4096;
    const int64_t n = int64_t(W) * H;
    const int64_t chunks = (n + kPixelChunk - 1) / kPixelChunk;
    std::vector<std::vector<GBufferSample>> parts(static_cast<size_t>(chunks));
    parallel_chunks(n, kPixelChunk, [&](int64_t c, int64_t b, int64_t e) {
        std::vector<Ray> rays(static_cast<size_t>(e - b));
        for (int64_t i = b; i < e; ++i)
            rays[size_t(i - b)] = camera.generate_ray(basis, float(i % W) + 0.5f, float(i / W) + 0.5f);
        std::vector<Hit> hits(rays.size());
        scene.intersect_serial(rays, hits);
        std::vector<GBufferSample>& out = parts[size_t(c)];
        for (size_t k = 0; k < rays.size(); ++k) {
            const Hit& h = hits[k];
            if (!h.valid()) continue;
            GBufferSample g;
            g.pixel = int(b + int64_t(k));
            g.tri = h.prim;
            g.bary = h.barycentrics();
            g.position = rays[k].at(h.t);
            g.wo = -rays[k].d.normalized();
            out.push_back(g);
        }
    });
    size_t total = 0;
    for (const auto& p : parts) total += p.size();
    std::vector<GBufferSample> out;
    out.reserve(total);
    for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
    return out;
}

}  // namespace lsf
