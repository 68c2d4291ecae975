#include "datasets-synthetic/uv_atlas.h"

#include "core/error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <numeric>
#include <unordered_map>

namespace lsf::data {
namespace {

// Projection axes and, per axis, a 2D basis (right, up) with right x up = axis, so a
// triangle facing the axis stays counter-clockwise in (right, up).
const Vec3f kAxis[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
const Vec3f kRight[6] = {{0, 0, -1}, {0, 0, 1}, {1, 0, 0}, {1, 0, 0}, {1, 0, 0}, {-1, 0, 0}};
const Vec3f kUp[6] = {{0, 1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}, {0, 1, 0}, {0, 1, 0}};
constexpr int kPlusZ = 4;

// Charts smaller than this are offered to their neighbours (fewer, larger charts waste less
// gutter).
constexpr int kSmallChart = 24;

Vec2f project(int axis, const Vec3f& p) { return {kRight[axis].dot(p), kUp[axis].dot(p)}; }

struct Tri2 {
    Vec2f p[3];
};

// Separating-axis test: true when the interiors overlap. Touching (shared edge or vertex)
// is not an overlap.
bool interiors_overlap(const Tri2& a, const Tri2& b) {
    // 10 nm: far below any edge length, far above the round-off of projecting shared vertices.
    constexpr float kTouch = 1e-8f;
    for (const Tri2* t : {&a, &b})
        for (int e = 0; e < 3; ++e) {
            const Vec2f d = t->p[(e + 1) % 3] - t->p[e];
            const float len = d.norm();
            if (!(len > 0.0f)) continue;
            const Vec2f n(-d.y() / len, d.x() / len);
            float amin = 1e30f, amax = -1e30f, bmin = 1e30f, bmax = -1e30f;
            for (int k = 0; k < 3; ++k) {
                const float pa = n.dot(a.p[k]), pb = n.dot(b.p[k]);
                amin = std::min(amin, pa);
                amax = std::max(amax, pa);
                bmin = std::min(bmin, pb);
                bmax = std::max(bmax, pb);
            }
            if (amax <= bmin + kTouch || bmax <= amin + kTouch) return false;
        }
    return true;
}

// Per-chart spatial hash of projected triangles, for the overlap test.
class ChartBins {
public:
    explicit ChartBins(float bin) : inv_bin_(1.0f / bin) {}

    template <typename Fn>
    void for_each_near(int chart, const Tri2& t, Fn&& fn) const {
        int x0, y0, x1, y1;
        range(t, x0, y0, x1, y1);
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                auto it = bins_.find(key(chart, x, y));
                if (it == bins_.end()) continue;
                for (int tri : it->second) fn(tri);
            }
    }
    void insert(int chart, const Tri2& t, int tri) {
        int x0, y0, x1, y1;
        range(t, x0, y0, x1, y1);
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) bins_[key(chart, x, y)].push_back(tri);
    }

private:
    void range(const Tri2& t, int& x0, int& y0, int& x1, int& y1) const {
        const Vec2f lo = t.p[0].cwiseMin(t.p[1]).cwiseMin(t.p[2]) * inv_bin_;
        const Vec2f hi = t.p[0].cwiseMax(t.p[1]).cwiseMax(t.p[2]) * inv_bin_;
        x0 = int(std::floor(lo.x()));
        y0 = int(std::floor(lo.y()));
        x1 = int(std::floor(hi.x()));
        y1 = int(std::floor(hi.y()));
    }
    static uint64_t key(int chart, int x, int y) {
        return (uint64_t(uint32_t(chart)) << 40) ^ (uint64_t(uint32_t(x) & 0xFFFFF) << 20) ^
               uint64_t(uint32_t(y) & 0xFFFFF);
    }
    float inv_bin_;
    std::unordered_map<uint64_t, std::vector<int>> bins_;
};

struct Placement {
    int x = 0, y = 0;  // texel offset of the chart's padded box
};

// Shelf packing of (w, h) boxes (texels) into a square of side `size`; false if they don't fit.
bool shelf_pack(const std::vector<Vec2f>& sizes_m, const std::vector<float>& weight, float density,
                int padding, int size, std::vector<Placement>& out) {
    const int n = int(sizes_m.size());
    std::vector<int> w(n), h(n), order(n);
    for (int c = 0; c < n; ++c) {
        w[c] = int(std::ceil(sizes_m[c].x() * density * weight[c])) + 2 * padding;
        h[c] = int(std::ceil(sizes_m[c].y() * density * weight[c])) + 2 * padding;
        if (w[c] > size || h[c] > size) return false;
    }
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return h[a] > h[b]; });
    out.assign(n, {});
    int x = 0, y = 0, row = 0;
    for (int c : order) {
        if (x + w[c] > size) {
            y += row;
            x = 0;
            row = 0;
        }
        if (y + h[c] > size) return false;
        out[c] = {x, y};
        x += w[c];
        row = std::max(row, h[c]);
    }
    return true;
}

}  // namespace

UvAtlas build_uv_atlas(const std::vector<Vec3f>& positions, const std::vector<Vec3f>& normals,
                       const std::vector<Vec3i>& triangles, const AtlasOptions& options) {
    LSF_CHECK_EQ(positions.size(), normals.size());
    LSF_CHECK_GE(options.texture_size, 16);
    const int nt = int(triangles.size());
    UvAtlas atlas;
    if (nt == 0) return atlas;

    // Geometric normals and edge adjacency.
    std::vector<Vec3f> face_normal(nt);
    double edge_sum = 0.0;
    for (int t = 0; t < nt; ++t) {
        const Vec3f &p0 = positions[triangles[t][0]], &p1 = positions[triangles[t][1]],
                    &p2 = positions[triangles[t][2]];
        const Vec3f c = (p1 - p0).cross(p2 - p0);
        const float len = c.norm();
        face_normal[t] = len > 0.0f ? Vec3f(c / len) : Vec3f(0, 0, 1);
        edge_sum += (p1 - p0).norm() + (p2 - p1).norm() + (p0 - p2).norm();
    }
    const float mean_edge = float(edge_sum / (3.0 * nt));
    std::vector<std::array<int, 3>> adjacent(nt, {-1, -1, -1});
    {
        std::vector<std::pair<uint64_t, int>> halves;
        halves.reserve(size_t(nt) * 3);
        for (int t = 0; t < nt; ++t)
            for (int k = 0; k < 3; ++k) {
                const uint32_t a = uint32_t(triangles[t][k]),
                               b = uint32_t(triangles[t][(k + 1) % 3]);
                halves.emplace_back((uint64_t(std::min(a, b)) << 32) | std::max(a, b), t * 3 + k);
            }
        std::sort(halves.begin(), halves.end());
        for (size_t i = 0; i + 1 < halves.size(); ++i)
            if (halves[i].first == halves[i + 1].first) {
                const int x = halves[i].second, y = halves[i + 1].second;
                adjacent[x / 3][x % 3] = y / 3;
                adjacent[y / 3][y % 3] = x / 3;
            }
    }

    // Axis labels from the smooth normal (smooth chart borders), valid for the face normal.
    auto cosine = [&](int t, int axis) { return face_normal[t].dot(kAxis[axis]); };
    std::vector<int> label(nt);
    for (int t = 0; t < nt; ++t) {
        const Vec3f ns =
            (normals[triangles[t][0]] + normals[triangles[t][1]] + normals[triangles[t][2]])
                .normalized();
        int best = 0, best_geo = 0;
        for (int a = 1; a < 6; ++a) {
            if (ns.dot(kAxis[a]) > ns.dot(kAxis[best])) best = a;
            if (cosine(t, a) > cosine(t, best_geo)) best_geo = a;
        }
        label[t] = cosine(t, best) >= options.min_projection_cosine ? best : best_geo;
    }
    // Majority filter: a triangle whose neighbours agree on another valid axis joins them.
    for (int pass = 0; pass < 2; ++pass) {
        std::vector<int> next = label;
        for (int t = 0; t < nt; ++t) {
            const auto& adj = adjacent[t];
            for (int k = 0; k < 3; ++k) {
                if (adj[k] < 0) continue;
                const int l = label[adj[k]];
                int votes = 0;
                for (int m = 0; m < 3; ++m) votes += adj[m] >= 0 && label[adj[m]] == l;
                if (l != label[t] && votes >= 2 && cosine(t, l) >= options.min_projection_cosine)
                    next[t] = l;
            }
        }
        label.swap(next);
    }

    auto tri2 = [&](int t, int axis) {
        Tri2 r;
        for (int k = 0; k < 3; ++k) r.p[k] = project(axis, positions[triangles[t][k]]);
        return r;
    };
    ChartBins bins(2.0f * mean_edge);
    std::vector<int> chart(nt, -1);
    std::vector<int> chart_axis;
    auto fits = [&](int t, int c) {
        const Tri2 q = tri2(t, chart_axis[c]);
        bool ok = true;
        bins.for_each_near(c, q, [&](int other) {
            if (ok && other != t && chart[other] == c &&
                interiors_overlap(q, tri2(other, chart_axis[c])))
                ok = false;
        });
        return ok;
    };

    // Grow charts from the best-aligned seeds, breadth first.
    std::vector<int> seeds(nt);
    std::iota(seeds.begin(), seeds.end(), 0);
    std::stable_sort(seeds.begin(), seeds.end(),
                     [&](int a, int b) { return cosine(a, label[a]) > cosine(b, label[b]); });
    std::deque<int> queue;
    for (int seed : seeds) {
        if (chart[seed] >= 0) continue;
        const int c = int(chart_axis.size());
        chart_axis.push_back(label[seed]);
        chart[seed] = c;
        bins.insert(c, tri2(seed, label[seed]), seed);
        queue.push_back(seed);
        while (!queue.empty()) {
            const int t = queue.front();
            queue.pop_front();
            for (int n : adjacent[t]) {
                if (n < 0 || chart[n] >= 0 || label[n] != label[seed]) continue;
                if (!fits(n, c)) continue;
                chart[n] = c;
                bins.insert(c, tri2(n, label[seed]), n);
                queue.push_back(n);
            }
        }
    }

    // Offer the triangles of small charts to neighbouring charts they fit in.
    std::vector<int> chart_size(chart_axis.size(), 0);
    for (int t = 0; t < nt; ++t) ++chart_size[chart[t]];
    for (int pass = 0; pass < 3; ++pass)
        for (int t = 0; t < nt; ++t) {
            const int own = chart[t];
            if (chart_size[own] >= kSmallChart) continue;
            int best = -1;
            for (int n : adjacent[t]) {
                if (n < 0) continue;
                const int c = chart[n];
                if (c == own || chart_size[c] <= chart_size[own]) continue;
                if (best >= 0 && chart_size[c] <= chart_size[best]) continue;
                if (cosine(t, chart_axis[c]) < options.min_projection_cosine) continue;
                if (fits(t, c)) best = c;
            }
            if (best < 0) continue;
            chart[t] = best;
            --chart_size[own];
            ++chart_size[best];
            bins.insert(best, tri2(t, chart_axis[best]), t);
        }

    // Compact chart ids (drop emptied charts), keeping first-seen order.
    std::vector<int> remap(chart_axis.size(), -1);
    for (int t = 0; t < nt; ++t) {
        int& r = remap[chart[t]];
        if (r < 0) {
            r = int(atlas.chart_axis.size());
            atlas.chart_axis.push_back(chart_axis[chart[t]]);
        }
        chart[t] = r;
    }
    const int nc = atlas.chart_count();

    // Output vertices: one per (input vertex, chart).
    std::unordered_map<uint64_t, int> vertex_of;
    vertex_of.reserve(positions.size() * 5 / 4);
    atlas.triangles.resize(nt);
    atlas.triangle_chart = chart;
    for (int t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) {
            const int v = triangles[t][k];
            const uint64_t key = (uint64_t(v) << 24) | uint64_t(chart[t]);
            auto [it, inserted] = vertex_of.emplace(key, int(atlas.source_vertex.size()));
            if (inserted) atlas.source_vertex.push_back(v);
            atlas.triangles[t][k] = it->second;
        }
    const int nv = int(atlas.source_vertex.size());
    std::vector<int> vertex_chart(nv);
    for (int t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) vertex_chart[atlas.triangles[t][k]] = chart[t];

    // Per chart: the rotation (16 steps over 90 degrees) with the smallest bounding box.
    std::vector<std::vector<int>> chart_vertices(nc);
    for (int v = 0; v < nv; ++v) chart_vertices[vertex_chart[v]].push_back(v);
    std::vector<float> angle(nc, 0.0f);
    std::vector<Vec2f> lo(nc), hi(nc), extent(nc);
    for (int c = 0; c < nc; ++c) {
        float best_area = 1e30f;
        for (int step = 0; step < 16; ++step) {
            const float a = float(kPi / 2.0) * float(step) / 16.0f;
            const Eigen::Rotation2Df rot(a);
            Vec2f l = Vec2f::Constant(1e30f), h = Vec2f::Constant(-1e30f);
            for (int v : chart_vertices[c]) {
                const Vec2f q =
                    rot * project(atlas.chart_axis[c], positions[atlas.source_vertex[v]]);
                l = l.cwiseMin(q);
                h = h.cwiseMax(q);
            }
            const float area = (h - l).prod();
            if (area < best_area * 0.999f) {
                best_area = area;
                angle[c] = a;
                lo[c] = l;
                hi[c] = h;
            }
        }
        extent[c] = hi[c] - lo[c];
    }

    // Largest density whose packing fits (bisection on texels per meter).
    std::vector<float> weight(nc, 1.0f);
    double weighted_area = 0.0;
    for (int c = 0; c < nc; ++c) {
        if (atlas.chart_axis[c] == kPlusZ) weight[c] = options.front_weight;
        weighted_area += double(extent[c].prod()) * weight[c] * weight[c];
    }
    const int size = options.texture_size, pad = options.padding_texels;
    float density_lo = 0.0f;
    float density_hi = float(size) / float(std::sqrt(std::max(weighted_area, 1e-12)));
    std::vector<Placement> placement;
    for (int it = 0; it < 40; ++it) {
        const float mid = 0.5f * (density_lo + density_hi);
        if (shelf_pack(extent, weight, mid, pad, size, placement))
            density_lo = mid;
        else
            density_hi = mid;
    }
    if (!(density_lo > 0.0f) || !shelf_pack(extent, weight, density_lo, pad, size, placement))
        fail("uv atlas",
             "{} charts do not fit a {}x{} texture with {}-texel padding (use a "
             "larger texture)",
             nc, size, size, pad);

    atlas.uvs.resize(nv);
    atlas.chart_texels_per_meter.resize(nc);
    for (int c = 0; c < nc; ++c) atlas.chart_texels_per_meter[c] = density_lo * weight[c];
    for (int v = 0; v < nv; ++v) {
        const int c = vertex_chart[v];
        const Vec2f q = Eigen::Rotation2Df(angle[c]) *
                        project(atlas.chart_axis[c], positions[atlas.source_vertex[v]]);
        const float d = atlas.chart_texels_per_meter[c];
        const float x = float(placement[c].x + pad) + (q.x() - lo[c].x()) * d;
        const float y = float(placement[c].y + pad) + (hi[c].y() - q.y()) * d;  // image rows down
        atlas.uvs[v] = Vec2f(x / float(size), y / float(size));
    }
    double used = 0.0;
    for (const Vec3i& t : atlas.triangles) {
        const Vec2f e1 = atlas.uvs[t[1]] - atlas.uvs[t[0]], e2 = atlas.uvs[t[2]] - atlas.uvs[t[0]];
        used += 0.5 * std::abs(double(e1.x()) * e2.y() - double(e1.y()) * e2.x());
    }
    atlas.used_fraction = float(used);
    return atlas;
}

}  // namespace lsf::data
