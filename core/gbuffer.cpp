#include "core/gbuffer.h"

#include "core/math.h"
#include "core/parallel.h"
#include "core/raycast.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace lsf {

namespace {

// Camera rays: coherent, and the G-buffer reads no geometric normal from the hit.
constexpr RayScene::TraceOptions kPrimaryTrace{.coherent = true, .geometric_normal = false};

// The pixels whose centre ray can reach `box`: the bounding rectangle of the box's eight
// projected corners (its projection's convex hull lies inside it), grown by a pixel for rounding;
// the whole image when a corner is not in front of the camera. [x0, x1) x [y0, y1).
struct PixelRect {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

PixelRect reachable_pixels(const Camera& camera, const Eigen::AlignedBox3f& box) {
    const PixelRect all{0, 0, camera.width, camera.height};
    if (box.isEmpty()) return {};
    if (!box.min().allFinite() || !box.max().allFinite()) return all;
    Vec2f lo(std::numeric_limits<float>::max(), std::numeric_limits<float>::max());
    Vec2f hi = -lo;
    for (int k = 0; k < 8; ++k) {
        // project() leaves q untouched for a corner behind the camera.
        Vec2f q(std::numeric_limits<float>::quiet_NaN(), 0.0f);
        camera.project(box.corner(Eigen::AlignedBox3f::CornerType(k)), &q);
        if (!q.allFinite()) return all;
        lo = lo.cwiseMin(q);
        hi = hi.cwiseMax(q);
    }
    const auto clamp_to = [](float x, int n) { return int(std::clamp(x, 0.0f, float(n))); };
    PixelRect r{clamp_to(std::floor(lo.x()) - 1.0f, camera.width),
                clamp_to(std::floor(lo.y()) - 1.0f, camera.height),
                clamp_to(std::ceil(hi.x()) + 1.0f, camera.width),
                clamp_to(std::ceil(hi.y()) + 1.0f, camera.height)};
    if (r.x0 >= r.x1 || r.y0 >= r.y1) return {};
    return r;
}

}  // namespace

float pixel_angle(const Camera& camera) {
    return 2.0f * std::tan(0.5f * float(camera.fov_y_deg) * float(kPi / 180.0)) /
           float(std::max(1, camera.height));
}

std::vector<GBufferSample> cast_primary(const Camera& camera, const RayScene& scene) {
    const int W = camera.width;
    const float angle = pixel_angle(camera);
    const CameraBasis basis = camera.basis();
    // Only the pixels that can see the scene's box get a ray. They are traced in bands of kTile
    // rows, each band as kTile x kTile tiles in order (one tile is one of Embree's coherent
    // packets: nearby directions); hits are compacted back to pixel order per band and the bands
    // joined in order, so the result is the same for any thread count.
    constexpr int kTile = 4;
    const PixelRect rect = reachable_pixels(camera, scene.bounds());
    const int rw = rect.x1 - rect.x0;
    const int64_t bands = rw > 0 ? (rect.y1 - rect.y0 + kTile - 1) / kTile : 0;
    std::vector<std::vector<GBufferSample>> parts(static_cast<size_t>(bands));
    parallel_chunks(bands, 1, [&](int64_t band, int64_t, int64_t) {
        const int y0 = rect.y0 + int(band) * kTile, y1 = std::min(y0 + kTile, rect.y1);
        const int rows = y1 - y0;
        std::vector<Ray> rays(size_t(rows) * size_t(rw));
        std::vector<int32_t> slot(rays.size());  // pixel (row-major in the band) -> ray
        size_t k = 0;
        for (int tx = 0; tx < rw; tx += kTile)
            for (int y = y0; y < y1; ++y)
                for (int x = rect.x0 + tx; x < rect.x0 + std::min(tx + kTile, rw); ++x) {
                    slot[size_t(y - y0) * rw + size_t(x - rect.x0)] = int32_t(k);
                    rays[k++] = camera.generate_ray(basis, float(x) + 0.5f, float(y) + 0.5f);
                }
        std::vector<Hit> hits(rays.size());
        scene.intersect_serial(rays, hits, kPrimaryTrace);
        std::vector<GBufferSample>& out = parts[size_t(band)];
        for (size_t q = 0; q < slot.size(); ++q) {
            const size_t i = size_t(slot[q]);
            const Hit& h = hits[i];
            if (!h.valid()) continue;
            GBufferSample g;
            g.pixel = (y0 + int(q / size_t(rw))) * W + rect.x0 + int(q % size_t(rw));
            g.tri = h.prim;
            g.bary = h.barycentrics();
            g.position = rays[i].at(h.t);
            g.wo = -rays[i].d.normalized();
            g.footprint_m = h.t * angle;  // generate_ray's directions are unit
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

std::vector<uint8_t> edge_pixels(const Camera& camera, const std::vector<GBufferSample>& centre,
                                 bool depth_edges) {
    const int W = camera.width, H = camera.height;
    // Centre distance per pixel, -1 for a miss; and the hits' pixel rectangle, outside which
    // (grown by the window's one pixel) every pixel and neighbour is a miss: no edges there.
    std::vector<float> dist(size_t(W) * size_t(H), -1.0f);
    int x_lo = W, x_hi = -1, y_lo = H, y_hi = -1;
    for (const GBufferSample& g : centre) {
        const int x = g.pixel % W, y = g.pixel / W;
        x_lo = std::min(x_lo, x), x_hi = std::max(x_hi, x);
        y_lo = std::min(y_lo, y), y_hi = std::max(y_hi, y);
    }
    std::vector<uint8_t> edge(dist.size(), 0);
    if (centre.empty()) return edge;
    parallel_chunks(int64_t(centre.size()), 8192, [&](int64_t, int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) {
            const GBufferSample& g = centre[size_t(i)];
            dist[size_t(g.pixel)] = (g.position - camera.position).norm();
        }
    });
    x_lo = std::max(x_lo - 1, 0), x_hi = std::min(x_hi + 1, W - 1);
    y_lo = std::max(y_lo - 1, 0), y_hi = std::min(y_hi + 1, H - 1);
    // Branch-free over the 3 x 3 window clipped to the image: the pixel itself never differs
    // from itself, so including it changes nothing.
    const float k = depth_edges ? kDepthEdgeRelative : -1.0f;  // -1: no depth test
    parallel_chunks(y_hi - y_lo + 1, 16, [&](int64_t, int64_t r0, int64_t r1) {
        for (int y = y_lo + int(r0); y < y_lo + int(r1); ++y) {
            const int v0 = std::max(y - 1, 0), v1 = std::min(y + 1, H - 1);
            for (int x = x_lo; x <= x_hi; ++x) {
                const float d = dist[size_t(y) * W + x];
                const bool hit = d >= 0.0f;
                const bool depth = hit && k >= 0.0f;
                const int u0 = std::max(x - 1, 0), u1 = std::min(x + 1, W - 1);
                bool is_edge = false;
                for (int v = v0; v <= v1; ++v) {
                    const float* row = dist.data() + size_t(v) * W;
                    for (int u = u0; u <= u1; ++u) {
                        const float e = row[u];
                        is_edge |= hit != (e >= 0.0f);
                        is_edge |= depth && std::abs(d - e) > k * d;
                    }
                }
                edge[size_t(y) * W + x] = is_edge;
            }
        }
    });
    return edge;
}

PrimarySamples cast_primary_antialiased(const Camera& camera, const RayScene& scene, int n,
                                        bool all_pixels) {
    if (n < 1) n = 1;
    PrimarySamples out;
    std::vector<GBufferSample> centre = cast_primary(camera, scene);
    out.masked_pixels = int64_t(centre.size());
    if (n == 1) {
        out.weight.assign(centre.size(), 1.0f);
        out.hits = std::move(centre);
        return out;
    }
    const int W = camera.width;
    std::vector<uint8_t> edge = edge_pixels(camera, centre, /*depth_edges=*/true);
    if (all_pixels)
        for (const GBufferSample& g : centre) edge[size_t(g.pixel)] = 1;
    std::vector<int> edges;
    for (size_t p = 0; p < edge.size(); ++p)
        if (edge[p]) edges.push_back(int(p));
    out.edge_pixels = int64_t(edges.size());

    // Sub-pixel rays of the edge pixels, in parallel chunks joined in order.
    const CameraBasis basis = camera.basis();
    const int n2 = n * n;
    const float w = 1.0f / float(n2);
    const float sub_angle = pixel_angle(camera) / float(n);
    constexpr int64_t kEdgeChunk = 256;
    const int64_t E = int64_t(edges.size());
    const int64_t chunks = (E + kEdgeChunk - 1) / kEdgeChunk;
    std::vector<std::vector<GBufferSample>> hit_parts(static_cast<size_t>(chunks));
    std::vector<std::vector<PrimarySamples::Miss>> miss_parts(static_cast<size_t>(chunks));
    parallel_chunks(E, kEdgeChunk, [&](int64_t c, int64_t b, int64_t e) {
        std::vector<Ray> rays(static_cast<size_t>((e - b) * n2));
        for (int64_t i = b; i < e; ++i) {
            const int p = edges[size_t(i)];
            for (int s = 0; s < n2; ++s)
                rays[size_t((i - b) * n2 + s)] =
                    camera.generate_ray(basis, float(p % W) + (float(s % n) + 0.5f) / float(n),
                                        float(p / W) + (float(s / n) + 0.5f) / float(n));
        }
        std::vector<Hit> hits(rays.size());
        scene.intersect_serial(rays, hits, kPrimaryTrace);
        for (size_t k = 0; k < rays.size(); ++k) {
            const int p = edges[size_t(b + int64_t(k) / n2)];
            const Vec3f& d = rays[k].d;
            if (!hits[k].valid()) {
                miss_parts[size_t(c)].push_back({p, d, w});
                continue;
            }
            GBufferSample g;
            g.pixel = p;
            g.tri = hits[k].prim;
            g.bary = hits[k].barycentrics();
            g.position = rays[k].at(hits[k].t);
            g.wo = -d;
            g.footprint_m = hits[k].t * sub_angle;
            hit_parts[size_t(c)].push_back(g);
        }
    });
    std::vector<GBufferSample> sub;
    for (const auto& part : hit_parts) sub.insert(sub.end(), part.begin(), part.end());
    for (const auto& part : miss_parts)
        out.misses.insert(out.misses.end(), part.begin(), part.end());

    // Merge: the centre hits of the other pixels and the edge pixels' sub-pixel hits, both in
    // pixel order.
    out.hits.reserve(centre.size() + sub.size());
    out.weight.reserve(centre.size() + sub.size());
    size_t j = 0;
    for (const GBufferSample& g : centre) {
        if (edge[size_t(g.pixel)]) continue;
        while (j < sub.size() && sub[j].pixel < g.pixel) {
            out.hits.push_back(sub[j++]);
            out.weight.push_back(w);
        }
        out.hits.push_back(g);
        out.weight.push_back(1.0f);
    }
    for (; j < sub.size(); ++j) {
        out.hits.push_back(sub[j]);
        out.weight.push_back(w);
    }
    return out;
}

}  // namespace lsf
