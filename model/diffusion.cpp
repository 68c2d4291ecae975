#include "model/diffusion.h"

#include "core/error.h"
#include "core/parallel.h"
#include "core/skydome.h"
#include "model/visibility.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace lsf {

namespace {

// Voxel cell of p (cell size h) and a hash key for it; far cells may share a key (21 bits per
// axis), which only adds candidates that the distance test drops.
Vec3i voxel(const Vec3f& p, double h) {
    return Vec3i(int(std::floor(p[0] / h)), int(std::floor(p[1] / h)), int(std::floor(p[2] / h)));
}
int64_t voxel_key(const Vec3i& i) {
    return ((int64_t(i[0]) & 0x1fffff) << 42) | ((int64_t(i[1]) & 0x1fffff) << 21) |
           (int64_t(i[2]) & 0x1fffff);
}

}  // namespace

float burley_width_factor(float albedo) {
    const auto s = [](float A) { return 1.85f - A + 7.0f * std::pow(std::abs(A - 0.8f), 3.0f); };
    return s(0.8f) / s(std::clamp(albedo, 0.0f, 1.0f));
}

Vec3f asset_mean_albedo(const Asset& asset) {
    Vec3d mean = Vec3d::Ones();
    if (asset.albedo_map && asset.albedo_map->width > 0 && asset.albedo_map->height > 0) {
        const Image& m = *asset.albedo_map;
        Vec3d sum = Vec3d::Zero();
        for (int y = 0; y < m.height; ++y)
            for (int x = 0; x < m.width; ++x) sum += m.rgb_at(x, y).cast<double>();
        mean = sum / double(int64_t(m.width) * m.height);
    }
    Vec3f A;
    for (int c = 0; c < 3; ++c)
        A[c] = std::clamp(float(mean[c]) * asset.material.albedo[c], 0.0f, 1.0f);
    return A;
}

Vec3f asset_diffusion_widths_m(const Asset& asset, float scale, bool albedo_width,
                               float max_width_mm) {
    if (!albedo_width) return diffusion_widths_m(asset.material, scale, nullptr, max_width_mm);
    const Vec3f A = asset_mean_albedo(asset);
    return diffusion_widths_m(asset.material, scale, &A, max_width_mm);
}

Vec3f diffusion_widths_m(const Material& material, float scale, const Vec3f* mean_albedo,
                         float max_width_mm) {
    if (!material.has_subsurface()) return Vec3f::Zero();
    Vec3f s;
    for (int c = 0; c < 3; ++c) {
        s[c] = scale * std::min(std::max(material.mfp_mm[c], 0.0f), max_width_mm) * 1e-3f;
        if (mean_albedo) s[c] *= burley_width_factor((*mean_albedo)[c]);
    }
    return s;
}

DiffusionKernel build_diffusion_kernel(const Mesh& mesh, const Vec3f& widths_m) {
    for (int c = 0; c < 3; ++c)
        if (!std::isfinite(widths_m[c]) || widths_m[c] < 0.0f)
            fail("diffusion kernel", "width {} is {}; expected a finite width >= 0", c,
                 widths_m[c]);
    if (mesh.triangles.empty()) fail("diffusion kernel", "the mesh has no triangles");
    DiffusionKernel k;
    const float smax = widths_m.maxCoeff();
    if (!(smax > 0.0f)) return k;
    const int64_t nvert = int64_t(mesh.positions.size());
    k.vertices = int(nvert);

    // Vertex areas: a third of each adjacent triangle's.
    std::vector<float> varea(static_cast<size_t>(nvert), 0.0f);
    double total_area = 0.0;
    for (const Vec3i& t : mesh.triangles) {
        const Vec3f& a = mesh.positions[size_t(t[0])];
        const float A =
            0.5f *
            (mesh.positions[size_t(t[1])] - a).cross(mesh.positions[size_t(t[2])] - a).norm() /
            3.0f;
        for (int c = 0; c < 3; ++c) varea[size_t(t[c])] += A;
        total_area += 3.0 * double(A);
    }

    // The nodes the blur runs on: the vertices, or on a mesh so dense that each vertex would
    // have more than kDiffusionMaxEntries / n neighbours, area-weighted clusters of a voxel
    // grid of cell h chosen so that clusters x neighbours stays within the budget:
    // (A / h^2) (pi (3 s)^2 / h^2) = budget.
    std::vector<Vec3f> pos;
    std::vector<float> area;
    const double support = kPi * 9.0 * double(smax) * double(smax);
    const double expected = double(nvert) * double(nvert) * support / std::max(total_area, 1e-30);
    if (expected <= double(kDiffusionMaxEntries) || !(total_area > 0.0)) {
        pos = mesh.positions;
        area = varea;
    } else {
        // Half the budget for a flat tiling: a curved surface cuts more, smaller pieces out of
        // the voxels (measured 1.7x the flat count on a 473K-vertex head).
        const double h =
            std::pow(total_area * support / (0.5 * double(kDiffusionMaxEntries)), 0.25);
        std::unordered_map<int64_t, int32_t> cluster;
        k.node_of.resize(size_t(nvert));
        std::vector<Vec3d> acc;
        std::vector<int64_t> first;
        for (int64_t v = 0; v < nvert; ++v) {
            const Vec3f& p = mesh.positions[size_t(v)];
            auto [it, added] = cluster.emplace(voxel_key(voxel(p, h)), int32_t(area.size()));
            if (added) {
                area.push_back(0.0f);
                acc.push_back(Vec3d::Zero());
                first.push_back(v);
            }
            const int32_t c = it->second;
            k.node_of[size_t(v)] = c;
            area[size_t(c)] += varea[size_t(v)];
            acc[size_t(c)] += double(varea[size_t(v)]) * p.cast<double>();
        }
        pos.resize(area.size());
        for (size_t c = 0; c < area.size(); ++c)
            pos[c] = area[c] > 0.0f ? Vec3f((acc[c] / double(area[c])).cast<float>())
                                    : mesh.positions[size_t(first[c])];
        k.vertex_share.resize(size_t(nvert));
        for (int64_t v = 0; v < nvert; ++v) {
            const float A = area[size_t(k.node_of[size_t(v)])];
            k.vertex_share[size_t(v)] = A > 0.0f ? varea[size_t(v)] / A : 0.0f;
        }
        // A cluster of zero area (isolated vertices) averages its vertices evenly.
        std::vector<int> members(area.size(), 0);
        for (int32_t c : k.node_of) ++members[size_t(c)];
        for (int64_t v = 0; v < nvert; ++v)
            if (!(area[size_t(k.node_of[size_t(v)])] > 0.0f))
                k.vertex_share[size_t(v)] = 1.0f / float(members[size_t(k.node_of[size_t(v)])]);
    }
    const int64_t nv = int64_t(pos.size());

    // Uniform grid of cell 3 smax: a vertex's support lies in its cell's 27 neighbours.
    const float cell = 3.0f * smax;
    std::unordered_map<int64_t, std::vector<int32_t>> grid;
    for (int64_t v = 0; v < nv; ++v)
        grid[voxel_key(voxel(pos[size_t(v)], cell))].push_back(int32_t(v));

    std::vector<std::vector<int32_t>> rows(static_cast<size_t>(nv));
    std::vector<std::vector<Vec3f>> wrows(static_cast<size_t>(nv));
    Vec3f inv2s2;
    for (int c = 0; c < 3; ++c)
        inv2s2[c] = widths_m[c] > 0.0f ? 1.0f / (2.0f * widths_m[c] * widths_m[c]) : 0.0f;
    const float r2max = cell * cell;
    parallel_chunks(nv, 256, [&](int64_t, int64_t b, int64_t e) {
        for (int64_t v = b; v < e; ++v) {
            const Vec3f p = pos[size_t(v)];
            auto& nb = rows[size_t(v)];
            auto& wr = wrows[size_t(v)];
            const Vec3i home = voxel(p, cell);
            Vec3f sum = Vec3f::Zero();
            for (int dx = -1; dx <= 1; ++dx)
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dz = -1; dz <= 1; ++dz) {
                        const auto it = grid.find(voxel_key(home + Vec3i(dx, dy, dz)));
                        if (it == grid.end()) continue;
                        for (int32_t u : it->second) {
                            const float d2 = (pos[size_t(u)] - p).squaredNorm();
                            if (d2 > r2max) continue;
                            Vec3f w;
                            for (int c = 0; c < 3; ++c)
                                // A zero width is a delta: the vertex keeps its own value.
                                w[c] = widths_m[c] > 0.0f
                                           ? (d2 <= 9.0f * widths_m[c] * widths_m[c]
                                                  ? area[size_t(u)] * std::exp(-d2 * inv2s2[c])
                                                  : 0.0f)
                                           : (u == v ? 1.0f : 0.0f);
                            // The node itself stays in its row even at zero weight (the
                            // fallback below needs it).
                            if (w.maxCoeff() <= 0.0f && u != int32_t(v)) continue;
                            nb.push_back(u);
                            wr.push_back(w);
                            sum += w;
                        }
                    }
            for (int c = 0; c < 3; ++c) {
                // An isolated vertex of zero area keeps its own value.
                if (!(sum[c] > 0.0f)) {
                    for (size_t i = 0; i < nb.size(); ++i) wr[i][c] = nb[i] == v ? 1.0f : 0.0f;
                    continue;
                }
                for (auto& w : wr) w[c] /= sum[c];
            }
        }
    });
    k.offsets.assign(size_t(nv) + 1, 0);
    for (int64_t v = 0; v < nv; ++v)
        k.offsets[size_t(v) + 1] = k.offsets[size_t(v)] + int64_t(rows[size_t(v)].size());
    k.neighbours.reserve(size_t(k.offsets.back()));
    k.weights.reserve(size_t(k.offsets.back()));
    for (int64_t v = 0; v < nv; ++v) {
        k.neighbours.insert(k.neighbours.end(), rows[size_t(v)].begin(), rows[size_t(v)].end());
        k.weights.insert(k.weights.end(), wrows[size_t(v)].begin(), wrows[size_t(v)].end());
    }
    return k;
}

namespace {

void check_lights(const VisibilityCache& cache, const LightSet& lights) {
    if (lights.candidate_index.size() != lights.size() || lights.L_Omega.size() != lights.size())
        fail("cache irradiance", "light set has {} directions, {} candidate indices, {} L_Omega",
             lights.size(), lights.candidate_index.size(), lights.L_Omega.size());
    for (int c : lights.candidate_index)
        if (c < 0 || c >= cache.candidates())
            fail("cache irradiance", "light candidate {} is outside the cache's {} candidates", c,
                 cache.candidates());
}

Vec3f irradiance_at(const VisibilityCache& cache, const LightSet& lights, int v) {
    const auto w = cache.vertex_words(v);
    bool any = false;
    for (uint64_t x : w) any = any || x != 0;
    if (!any) return Vec3f::Zero();
    const Vec3f n = cache.normals()[size_t(v)];
    Vec3f acc = Vec3f::Zero();
    for (size_t k = 0; k < lights.size(); ++k) {
        const int c = lights.candidate_index[k];
        if (!((w[size_t(c >> 6)] >> (c & 63)) & 1u)) continue;
        const float cosn = n.dot(lights.directions[k]);
        if (cosn > 0.0f) acc += cosn * lights.L_Omega[k];
    }
    return acc;
}

// sum_u W(node, u) D_u over the node's row.
Vec3f blur_at(const DiffusionKernel& kernel, const std::vector<Vec3f>& D, int64_t node) {
    Vec3f acc = Vec3f::Zero();
    for (int64_t i = kernel.offsets[size_t(node)]; i < kernel.offsets[size_t(node) + 1]; ++i)
        acc += kernel.weights[size_t(i)].cwiseProduct(D[size_t(kernel.neighbours[size_t(i)])]);
    return acc;
}

}  // namespace

std::vector<Vec3f> cache_irradiance(const VisibilityCache& cache, const LightSet& lights) {
    check_lights(cache, lights);
    const int nv = cache.vertex_count();
    std::vector<Vec3f> D(size_t(nv), Vec3f::Zero());
    parallel_chunks(nv, 256, [&](int64_t, int64_t b, int64_t e) {
        for (int64_t v = b; v < e; ++v) D[size_t(v)] = irradiance_at(cache, lights, int(v));
    });
    return D;
}

std::vector<Vec3f> diffusion_delta(const DiffusionKernel& kernel, const std::vector<Vec3f>& D) {
    std::vector<Vec3f> delta(D.size(), Vec3f::Zero());
    if (kernel.empty()) return delta;
    if (size_t(kernel.vertex_count()) != D.size())
        fail("diffusion delta", "kernel has {} vertices, irradiance {}", kernel.vertex_count(),
             D.size());
    if (kernel.node_of.empty()) {  // the nodes are the vertices
        parallel_chunks(int64_t(D.size()), 512, [&](int64_t, int64_t b, int64_t e) {
            for (int64_t v = b; v < e; ++v) delta[size_t(v)] = blur_at(kernel, D, v) - D[size_t(v)];
        });
        return delta;
    }
    // Clusters: their area-weighted mean irradiance, blurred, minus each vertex's own.
    const int64_t nodes = int64_t(kernel.offsets.size()) - 1;
    std::vector<Vec3f> Dn(static_cast<size_t>(nodes), Vec3f::Zero());
    for (size_t v = 0; v < D.size(); ++v)
        Dn[size_t(kernel.node_of[v])] += kernel.vertex_share[v] * D[v];
    std::vector<Vec3f> blurred(static_cast<size_t>(nodes));
    parallel_chunks(nodes, 512, [&](int64_t, int64_t b, int64_t e) {
        for (int64_t n = b; n < e; ++n) blurred[size_t(n)] = blur_at(kernel, Dn, n);
    });
    for (size_t v = 0; v < D.size(); ++v) delta[v] = blurred[size_t(kernel.node_of[v])] - D[v];
    return delta;
}

VertexLighting vertex_lighting(const VisibilityCache& cache, const VisibilityCache* back,
                               const DiffusionKernel* kernel, const LightSet& lights) {
    VertexLighting out;
    // back_irradiance is the cache irradiance of the back cache (normals -n_v).
    if (back) out.back = cache_irradiance(*back, lights);
    if (kernel && !kernel->empty())
        out.delta = diffusion_delta(*kernel, cache_irradiance(cache, lights));
    return out;
}

}  // namespace lsf
