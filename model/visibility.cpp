#include "model/visibility.h"

#include "core/error.h"
#include "core/fibonacci.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/raycast.h"

#include <algorithm>
#include <bit>
#include <map>
#include <memory>
#include <mutex>
#include <optional>

namespace lsf {

namespace {

// Vertices per parallel chunk: 16 x 800 candidates ~ 6400 upper-hemisphere rays, enough work
// per task; ~1 task per 10 ms on one core.
constexpr int64_t kVerticesPerChunk = 16;
// Below this many rays the whole build takes well under a second: no progress bar.
constexpr int64_t kProgressMinRays = 4'000'000;

}  // namespace

VisibilityCache::VisibilityCache(std::vector<Vec3f> normals, int candidates)
    : normals_(std::move(normals)), candidates_(candidates) {
    if (candidates <= 0)
        fail("visibility cache", "candidate count must be positive, got {}", candidates);
    words_per_vertex_ = (candidates + 63) / 64;
    directions_ = fibonacci_sphere(candidates);
    words_.assign(normals_.size() * size_t(words_per_vertex_), 0);
}

VisibilityCache VisibilityCache::from_words(std::vector<Vec3f> normals, int candidates,
                                            std::vector<uint64_t> words, const std::string& where) {
    if (candidates <= 0) fail(where, "candidate count must be positive, got {}", candidates);
    VisibilityCache cache(std::move(normals), candidates);
    if (words.size() != cache.words_.size())
        fail(where, "{} words for {} vertices x {} candidates (expected {})", words.size(),
             cache.vertex_count(), candidates, cache.words_.size());
    if (candidates % 64 != 0) {
        const uint64_t unused = ~uint64_t(0) << (candidates % 64);
        for (int v = 0; v < cache.vertex_count(); ++v)
            if (words[size_t(v) * cache.words_per_vertex_ + cache.words_per_vertex_ - 1] & unused)
                fail(where, "vertex {}: bits beyond candidate {} are set", v, candidates - 1);
    }
    cache.words_ = std::move(words);
    return cache;
}

void VisibilityCache::set_visible(int vertex, int candidate, bool visible) {
    LSF_CHECK(vertex >= 0 && vertex < vertex_count() && candidate >= 0 && candidate < candidates_);
    uint64_t& w = words_[size_t(vertex) * words_per_vertex_ + (candidate >> 6)];
    const uint64_t bit = uint64_t(1) << (candidate & 63);
    w = visible ? (w | bit) : (w & ~bit);
}

float VisibilityCache::ambient_occlusion(int vertex) const {
    LSF_CHECK(vertex >= 0 && vertex < vertex_count());
    const Vec3f& n = normals_[vertex];
    double open = 0.0, total = 0.0;
    for (int c = 0; c < candidates_; ++c) {
        const float cos_theta = n.dot(directions_[c]);
        if (cos_theta <= 0.0f) continue;
        total += cos_theta;
        if (visible(vertex, c)) open += cos_theta;
    }
    return total > 0.0 ? float(open / total) : 0.0f;
}

int VisibilityCache::visible_count(int vertex) const {
    int count = 0;
    for (uint64_t w : vertex_words(vertex)) count += std::popcount(w);
    return count;
}

VisibilityCache build_visibility_cache(const RayScene& scene, const Mesh& mesh, int candidates) {
    if (mesh.normals.size() != mesh.positions.size())
        fail("visibility cache", "mesh has {} normals for {} vertices (run finalize_mesh first)",
             mesh.normals.size(), mesh.positions.size());
    LSF_CHECK_EQ(scene.vertex_count(), mesh.positions.size());
    VisibilityCache cache(mesh.normals, candidates);
    const std::vector<Vec3f>& dirs = cache.directions();
    const int64_t nv = int64_t(mesh.positions.size());
    const int words_per_vertex = cache.words_per_vertex();
    std::optional<Progress> progress;
    if (nv * candidates / 2 >= kProgressMinRays) progress.emplace("visibility", nv);

    std::vector<uint64_t> words(size_t(nv) * words_per_vertex, 0);
    parallel_chunks(nv, kVerticesPerChunk, [&](int64_t, int64_t begin, int64_t end) {
        std::vector<Ray> rays;
        std::vector<int> ray_candidate;
        std::vector<int64_t> ray_vertex;
        rays.reserve(size_t(end - begin) * candidates / 2 + 64);
        for (int64_t v = begin; v < end; ++v) {
            const Vec3f& n = mesh.normals[v];
            const Vec3f o = offset_ray_origin(mesh.positions[v], n);
            for (int c = 0; c < candidates; ++c) {
                if (!(n.dot(dirs[c]) > 0.0f)) continue;  // below the horizon: bit stays 0
                Ray r;
                r.o = o;
                r.d = dirs[c];
                rays.push_back(r);
                ray_candidate.push_back(c);
                ray_vertex.push_back(v);
            }
        }
        std::vector<uint8_t> occluded(rays.size());
        scene.occluded_serial(rays, occluded);
        for (size_t i = 0; i < rays.size(); ++i)
            if (!occluded[i]) {
                const int c = ray_candidate[i];
                words[size_t(ray_vertex[i]) * words_per_vertex + (c >> 6)] |= uint64_t(1)
                                                                              << (c & 63);
            }
        if (progress) progress->add(end - begin);
    });
    if (progress) progress->finish();
    return VisibilityCache::from_words(mesh.normals, candidates, std::move(words));
}

MirrorLookup::MirrorLookup(int candidates) : directions_(fibonacci_sphere(candidates)) {
    if (candidates < kNearest)
        fail("MirrorLookup", "{} candidates; expected at least {}", candidates, kNearest);
    const double s = std::sqrt(4.0 * kPi / candidates);
    inv_two_s2_ = float(1.0 / (2.0 * s * s));
    const int H = kGridHeight, W = 2 * H;
    cells_.resize(size_t(W * H));
    // Serial (~20 ms once per N): a caller inside a parallel loop would otherwise nest one under
    // mirror_lookup's lock.
    std::vector<std::pair<float, int>> by_dot(directions_.size());
    for (int j = 0; j < H; ++j) {
        for (int i = 0; i < W; ++i) {
            const Vec3f c =
                equirect_to_direction((i + 0.5f) / float(W), (float(j) + 0.5f) / float(H));
            for (size_t k = 0; k < directions_.size(); ++k)
                by_dot[k] = {-c.dot(directions_[k]), int(k)};
            std::partial_sort(by_dot.begin(), by_dot.begin() + kNearest, by_dot.end());
            for (int q = 0; q < kNearest; ++q)
                cells_[size_t(j * W + i)][size_t(q)] = by_dot[size_t(q)].second;
        }
    }
}

void MirrorLookup::nearest(const Vec3f& d, int* index, float* weight) const {
    const int H = kGridHeight, W = 2 * H;
    const Vec2f uv = direction_to_equirect(d);
    const int i = std::clamp(int(uv.x() * float(W)), 0, W - 1);
    const int j = std::clamp(int(uv.y() * float(H)), 0, H - 1);
    const std::array<int, kNearest>& cell = cells_[size_t(j * W + i)];
    for (int q = 0; q < kNearest; ++q) {
        const int c = cell[size_t(q)];
        const float cos_t = std::clamp(d.dot(directions_[size_t(c)]), -1.0f, 1.0f);
        const float theta = std::acos(cos_t);
        index[q] = c;
        weight[q] = std::exp(-theta * theta * inv_two_s2_);
    }
}

const MirrorLookup& mirror_lookup(int candidates) {
    static std::mutex mutex;
    static std::map<int, std::unique_ptr<MirrorLookup>> lookups;
    std::lock_guard<std::mutex> lock(mutex);
    std::unique_ptr<MirrorLookup>& slot = lookups[candidates];
    if (!slot) slot = std::make_unique<MirrorLookup>(candidates);
    return *slot;
}

float mirror_visibility(const VisibilityCache& cache, const MirrorLookup& lookup, const Vec3i& tri,
                        const Vec3f& bary, const Vec3f& d) {
    LSF_DCHECK(lookup.candidates() == cache.candidates());
    int idx[MirrorLookup::kNearest];
    float w[MirrorLookup::kNearest];
    lookup.nearest(d, idx, w);
    float V = 0.0f;
    for (int v = 0; v < 3; ++v) {
        const Vec3f& n = cache.normals()[size_t(tri[v])];
        float seen = 0.0f, open = 0.0f;
        for (int q = 0; q < MirrorLookup::kNearest; ++q) {
            if (!(n.dot(lookup.directions()[size_t(idx[q])]) > 0.0f)) continue;
            open += w[q];
            if (cache.visible(tri[v], idx[q])) seen += w[q];
        }
        if (open > 0.0f) V += bary[v] * (seen / open);
    }
    return std::clamp(V, 0.0f, 1.0f);
}

}  // namespace lsf
