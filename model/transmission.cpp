#include "model/transmission.h"

#include "model/diffusion.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/raycast.h"
#include "core/skydome.h"

namespace lsf {

VisibilityCache build_back_visibility_cache(const RayScene& scene, const Mesh& mesh, int candidates,
                                            float max_thickness_m) {
    if (mesh.normals.size() != mesh.positions.size())
        fail("back visibility", "mesh has {} normals for {} vertices (run finalize_mesh first)",
             mesh.normals.size(), mesh.positions.size());
    if (!(max_thickness_m > 0.0f))
        fail("back visibility", "max thickness must be > 0, got {}", max_thickness_m);
    const int64_t nv = int64_t(mesh.positions.size());
    std::vector<Vec3f> back_normals(static_cast<size_t>(nv));
    for (int64_t v = 0; v < nv; ++v) back_normals[size_t(v)] = -mesh.normals[size_t(v)];
    VisibilityCache proto(back_normals, candidates);
    const std::vector<Vec3f>& dirs = proto.directions();
    const int wpv = proto.words_per_vertex();
    std::vector<uint64_t> words(size_t(nv) * size_t(wpv), 0);
    parallel_chunks(nv, 64, [&](int64_t, int64_t b, int64_t e) {
        std::vector<Ray> rays;
        std::vector<int> cand;
        std::vector<uint8_t> occluded;
        for (int64_t v = b; v < e; ++v) {
            const Vec3f nb = back_normals[size_t(v)];
            const Vec3f p = mesh.positions[size_t(v)];
            Ray t{offset_ray_origin(p, nb), nb, 0.0f, max_thickness_m};
            const Hit h = scene.intersect(t);
            if (!h.valid()) continue;  // thicker than the maximum (or open): no transmission
            const Vec3f o = offset_ray_origin(t.at(h.t), nb);
            rays.clear();
            cand.clear();
            for (int c = 0; c < candidates; ++c) {
                if (!(nb.dot(dirs[size_t(c)]) > 0.0f)) continue;
                rays.push_back(Ray{o, dirs[size_t(c)]});
                cand.push_back(c);
            }
            occluded.assign(rays.size(), 0);
            scene.occluded_serial(rays, occluded);
            for (size_t i = 0; i < rays.size(); ++i)
                if (!occluded[i])
                    words[size_t(v) * wpv + size_t(cand[i] >> 6)] |= uint64_t(1) << (cand[i] & 63);
        }
    });
    return VisibilityCache::from_words(std::move(back_normals), candidates, std::move(words),
                                       "back visibility");
}

std::vector<Vec3f> back_irradiance(const VisibilityCache& back, const LightSet& lights) {
    // The back cache's normals are -n_v, so this is the cache irradiance on the back side.
    return cache_irradiance(back, lights);
}

}  // namespace lsf
