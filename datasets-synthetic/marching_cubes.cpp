#include "datasets-synthetic/marching_cubes.h"

#include "core/error.h"
#include "core/parallel.h"

#include <algorithm>
#include <array>
#include <numeric>
#include <unordered_map>

namespace lsf::data {
namespace {

// Cube corners are numbered c = x + 2y + 4z. Faces list their corners counter-clockwise seen
// from outside the cube (the order the segment rule below relies on).
constexpr int kFaces[6][4] = {
    {0, 4, 6, 2},  // -x
    {1, 3, 7, 5},  // +x
    {0, 1, 5, 4},  // -y
    {2, 6, 7, 3},  // +y
    {0, 2, 3, 1},  // -z
    {4, 5, 7, 6},  // +z
};

// The 12 cube edges as (base corner, axis): the base has a 0 bit on the axis.
struct CubeEdges {
    int id[8][8];  // corner pair -> edge 0..11 (or -1)
    int base[12], axis[12];
    int faces[12] = {};  // bit mask of the two kFaces containing the edge
    CubeEdges() {
        for (auto& row : id) std::fill(std::begin(row), std::end(row), -1);
        int n = 0;
        for (int c = 0; c < 8; ++c)
            for (int a = 0; a < 3; ++a)
                if (!(c & (1 << a))) {
                    const int d = c | (1 << a);
                    id[c][d] = id[d][c] = n;
                    base[n] = c;
                    axis[n] = a;
                    ++n;
                }
        for (int f = 0; f < 6; ++f)
            for (int e = 0; e < 4; ++e) faces[id[kFaces[f][e]][kFaces[f][(e + 1) % 4]]] |= 1 << f;
    }
};
const CubeEdges kEdges;

}  // namespace

ScalarGrid sample_field(const ScalarField& field, const Eigen::AlignedBox3f& box, float cell,
                        float lipschitz) {
    LSF_CHECK(cell > 0.0f);
    LSF_CHECK(!box.isEmpty());
    ScalarGrid g;
    g.cell = cell;
    g.origin = box.min() - Vec3f::Constant(cell);
    const Vec3f extent = box.max() - box.min();
    g.nx = int(std::ceil(extent.x() / cell)) + 3;
    g.ny = int(std::ceil(extent.y() / cell)) + 3;
    g.nz = int(std::ceil(extent.z() / cell)) + 3;
    g.values.resize(size_t(g.nx) * g.ny * g.nz);
    if (lipschitz <= 0.0f) {
        // One task per (j, k) row: each writes its own slice, so the result is thread-count free.
        parallel_for(0, int64_t(g.ny) * g.nz, 8, [&](int64_t row) {
            const int j = int(row % g.ny), k = int(row / g.ny);
            float* out = g.values.data() + row * g.nx;
            for (int i = 0; i < g.nx; ++i) out[i] = field(g.point(i, j, k));
        });
        return g;
    }

    // Coarse samples every kBlock cells (the last one clamped to the border).
    constexpr int kBlock = 4;
    const int bx = (g.nx - 2) / kBlock + 1, by = (g.ny - 2) / kBlock + 1,
              bz = (g.nz - 2) / kBlock + 1;
    auto coarse_index = [](int c, int n) { return std::min(c * kBlock, n - 1); };
    std::vector<float> coarse(size_t(bx + 1) * (by + 1) * (bz + 1));
    parallel_for(0, int64_t(by + 1) * (bz + 1), 8, [&](int64_t row) {
        const int cj = int(row % (by + 1)), ck = int(row / (by + 1));
        for (int ci = 0; ci <= bx; ++ci)
            coarse[size_t(row) * (bx + 1) + ci] = field(
                g.point(coarse_index(ci, g.nx), coarse_index(cj, g.ny), coarse_index(ck, g.nz)));
    });
    auto coarse_at = [&](int ci, int cj, int ck) {
        return coarse[(size_t(ck) * (by + 1) + cj) * (bx + 1) + ci];
    };
    // A block may contain the surface unless all corners share a sign and every corner is
    // farther than lipschitz x (block diagonal) from it.
    const float band = lipschitz * float(kBlock) * std::sqrt(3.0f) * cell;
    std::vector<int8_t> block_state(size_t(bx) * by * bz);  // 0 = evaluate, +-1 = sign
    for (int ck = 0; ck < bz; ++ck)
        for (int cj = 0; cj < by; ++cj)
            for (int ci = 0; ci < bx; ++ci) {
                bool pos = true, neg = true, far = true;
                for (int c = 0; c < 8; ++c) {
                    const float v =
                        coarse_at(ci + (c & 1), cj + ((c >> 1) & 1), ck + ((c >> 2) & 1));
                    pos &= v >= 0.0f;
                    neg &= v < 0.0f;
                    far &= std::abs(v) > band;
                }
                block_state[(size_t(ck) * by + cj) * bx + ci] = far && pos   ? 1
                                                                : far && neg ? -1
                                                                             : 0;
            }
    // Per fine sample: evaluated if any block containing it must be; rows are independent.
    parallel_for(0, int64_t(g.ny) * g.nz, 8, [&](int64_t row) {
        const int j = int(row % g.ny), k = int(row / g.ny);
        float* out = g.values.data() + row * g.nx;
        auto blocks = [](int i, int nb, int& b0, int& b1) {
            b1 = std::min(i / kBlock, nb - 1);
            b0 = (i % kBlock == 0 && i > 0) ? std::min(i / kBlock - 1, nb - 1) : b1;
        };
        int j0, j1, k0, k1;
        blocks(j, by, j0, j1);
        blocks(k, bz, k0, k1);
        for (int i = 0; i < g.nx; ++i) {
            int i0, i1;
            blocks(i, bx, i0, i1);
            int sign = 0;
            bool evaluate = false;
            for (int bk = k0; bk <= k1 && !evaluate; ++bk)
                for (int bj = j0; bj <= j1 && !evaluate; ++bj)
                    for (int bi = i0; bi <= i1 && !evaluate; ++bi) {
                        const int s = block_state[(size_t(bk) * by + bj) * bx + bi];
                        if (s == 0)
                            evaluate = true;
                        else
                            sign = s;
                    }
            out[i] = evaluate ? field(g.point(i, j, k)) : float(sign) * band;
        }
    });
    return g;
}

IsoMesh extract_isosurface(const ScalarGrid& grid) {
    IsoMesh mesh;
    const int nx = grid.nx, ny = grid.ny, nz = grid.nz;
    if (nx < 2 || ny < 2 || nz < 2) return mesh;
    // Border samples count as outside: the surface closes inside the grid.
    auto value = [&](int i, int j, int k) {
        if (i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1)
            return std::max(grid.at(i, j, k), 1e-30f);
        return grid.at(i, j, k);
    };
    std::unordered_map<int64_t, int> vertex_of_edge;
    vertex_of_edge.reserve(1 << 16);

    float f[8];
    bool in[8];
    int edge_vertex[12];
    int next[12];
    for (int k = 0; k + 1 < nz; ++k)
        for (int j = 0; j + 1 < ny; ++j)
            for (int i = 0; i + 1 < nx; ++i) {
                int mask = 0;
                for (int c = 0; c < 8; ++c) {
                    f[c] = value(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                    in[c] = f[c] < 0.0f;
                    mask |= int(in[c]) << c;
                }
                if (mask == 0 || mask == 255) continue;

                // Segments on each face, directed so the inside lies on their right seen from
                // outside the cube. A crossing is "entering" (outside -> inside) or "leaving"
                // going counter-clockwise; each segment runs from an entering crossing to a
                // leaving one.
                std::fill(std::begin(next), std::end(next), -1);
                for (const auto& face : kFaces) {
                    int enter[2], leave[2], ne = 0, nl = 0;
                    for (int e = 0; e < 4; ++e) {
                        const int a = face[e], b = face[(e + 1) % 4];
                        if (in[a] == in[b]) continue;
                        if (in[b])
                            enter[ne++] = e;
                        else
                            leave[nl++] = e;
                    }
                    auto edge = [&](int e) { return kEdges.id[face[e]][face[(e + 1) % 4]]; };
                    if (ne == 1) {
                        next[edge(enter[0])] = edge(leave[0]);
                    } else if (ne == 2) {
                        // Alternating signs: the bilinear interpolant's saddle value decides
                        // whether the two inside corners connect through the face centre.
                        const float f0 = f[face[0]], f1 = f[face[1]], f2 = f[face[2]],
                                    f3 = f[face[3]];
                        const float saddle = (f0 * f2 - f1 * f3) / (f0 - f1 + f2 - f3);
                        const bool connected = saddle < 0.0f;
                        for (int s = 0; s < 2; ++s) {
                            const int e = enter[s];
                            // Separated: pair with the next leaving crossing counter-clockwise;
                            // connected: with the previous one.
                            const int partner = connected ? (e + 3) % 4 : (e + 1) % 4;
                            next[edge(e)] = edge(partner);
                        }
                    }
                }

                // Chain segments into loops; fan-triangulate each.
                for (int e = 0; e < 12; ++e) edge_vertex[e] = -1;
                auto vertex = [&](int e) {
                    if (edge_vertex[e] >= 0) return edge_vertex[e];
                    const int c0 = kEdges.base[e], c1 = c0 | (1 << kEdges.axis[e]);
                    const int gi = i + (c0 & 1), gj = j + ((c0 >> 1) & 1), gk = k + ((c0 >> 2) & 1);
                    const int64_t key = ((int64_t(gk) * ny + gj) * nx + gi) * 3 + kEdges.axis[e];
                    auto [it, inserted] = vertex_of_edge.emplace(key, int(mesh.positions.size()));
                    if (inserted) {
                        // Clamped away from the grid points so no two vertices coincide.
                        const float t = std::clamp(f[c0] / (f[c0] - f[c1]), 0.01f, 0.99f);
                        Vec3f p = grid.point(gi, gj, gk);
                        p[kEdges.axis[e]] += t * grid.cell;
                        mesh.positions.push_back(p);
                    }
                    return edge_vertex[e] = it->second;
                };
                int loop[12], loop_edge[12];
                for (int start = 0; start < 12; ++start) {
                    if (next[start] < 0) continue;
                    int n = 0, e = start;
                    while (e >= 0 && n < 12) {
                        loop_edge[n] = e;
                        loop[n++] = vertex(e);
                        const int after = next[e];
                        next[e] = -1;
                        e = after;
                        if (e == start) break;
                    }
                    LSF_CHECK(e == start);
                    // A fan diagonal joining two crossings of the same (ambiguous) face could
                    // be created again by the neighbour sharing that face, giving an edge with
                    // four triangles. Pick an apex with no such diagonal; if none exists, add
                    // a centre vertex (relaxation later moves it onto the surface).
                    int apex = -1;
                    for (int a = 0; a < n && apex < 0; ++a) {
                        bool ok = true;
                        for (int d = 2; d + 1 < n && ok; ++d)
                            ok = !(kEdges.faces[loop_edge[a]] &
                                   kEdges.faces[loop_edge[(a + d) % n]]);
                        if (ok) apex = a;
                    }
                    if (apex >= 0) {
                        for (int t = 1; t + 1 < n; ++t)
                            mesh.triangles.emplace_back(loop[apex], loop[(apex + t) % n],
                                                        loop[(apex + t + 1) % n]);
                    } else {
                        Vec3f centre = Vec3f::Zero();
                        for (int t = 0; t < n; ++t) centre += mesh.positions[loop[t]];
                        const int c = int(mesh.positions.size());
                        mesh.positions.push_back(centre / float(n));
                        for (int t = 0; t < n; ++t)
                            mesh.triangles.emplace_back(c, loop[t], loop[(t + 1) % n]);
                    }
                }
            }
    return mesh;
}

Vec3f field_gradient(const ScalarField& field, const Vec3f& p, float eps) {
    Vec3f g;
    for (int a = 0; a < 3; ++a) {
        Vec3f d = Vec3f::Zero();
        d[a] = eps;
        g[a] = (field(p + d) - field(p - d)) / (2.0f * eps);
    }
    return g;
}

namespace {

// Vertex neighbours in CSR form, sorted (deterministic).
void vertex_neighbours(const IsoMesh& mesh, std::vector<int>& offsets, std::vector<int>& adj) {
    std::vector<std::pair<int, int>> edges;
    edges.reserve(mesh.triangles.size() * 6);
    for (const Vec3i& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) {
            edges.emplace_back(t[k], t[(k + 1) % 3]);
            edges.emplace_back(t[(k + 1) % 3], t[k]);
        }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    offsets.assign(mesh.positions.size() + 1, 0);
    for (const auto& e : edges) ++offsets[e.first + 1];
    std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
    adj.resize(edges.size());
    for (size_t i = 0; i < edges.size(); ++i) adj[i] = edges[i].second;
}

}  // namespace

void relax_on_surface(IsoMesh& mesh, const ScalarField& field, int iterations, float lambda,
                      float eps) {
    std::vector<int> offsets, adj;
    vertex_neighbours(mesh, offsets, adj);
    std::vector<Vec3f> moved(mesh.positions.size());
    for (int it = 0; it < iterations; ++it) {
        parallel_for(0, int64_t(mesh.positions.size()), 256, [&](int64_t v) {
            const Vec3f p = mesh.positions[v];
            const int begin = offsets[v], end = offsets[v + 1];
            if (end == begin) {
                moved[v] = p;
                return;
            }
            Vec3f centroid = Vec3f::Zero();
            for (int a = begin; a < end; ++a) centroid += mesh.positions[adj[a]];
            centroid /= float(end - begin);
            Vec3f n = field_gradient(field, p, eps);
            const float len = n.norm();
            Vec3f d = centroid - p;
            if (len > 0.0f) {
                n /= len;
                d -= n * n.dot(d);  // tangential only: the shape must not shrink
            }
            Vec3f q = p + lambda * d;
            // Newton step back onto f = 0; the gradient at p serves (q is a fraction of an
            // edge away, where the field's direction barely changes).
            if (len > 0.0f) q -= n * (field(q) / len);
            moved[v] = q;
        });
        mesh.positions.swap(moved);
    }
}

void project_to_surface(IsoMesh& mesh, const ScalarField& field, float eps, int steps) {
    parallel_for(0, int64_t(mesh.positions.size()), 256, [&](int64_t v) {
        Vec3f x = mesh.positions[v];
        for (int s = 0; s < steps; ++s) {
            const Vec3f g = field_gradient(field, x, eps);
            const float g2 = g.squaredNorm();
            if (!(g2 > 0.0f)) break;
            x -= g * (field(x) / g2);
        }
        if (x.allFinite()) mesh.positions[v] = x;
    });
}

std::vector<Vec3f> field_normals(const IsoMesh& mesh, const ScalarField& field, float eps) {
    std::vector<Vec3f> normals(mesh.positions.size());
    parallel_for(0, int64_t(mesh.positions.size()), 256, [&](int64_t v) {
        const Vec3f g = field_gradient(field, mesh.positions[v], eps);
        const float len = g.norm();
        normals[v] = len > 0.0f ? Vec3f(g / len) : Vec3f(0.0f, 1.0f, 0.0f);
    });
    return normals;
}

MeshTopology mesh_topology(const std::vector<Vec3f>& positions,
                           const std::vector<Vec3i>& triangles) {
    MeshTopology topo;
    // Directed edges sorted by their undirected key; a manifold oriented edge appears once in
    // each direction.
    struct Half {
        uint64_t key;
        bool forward;
    };
    std::vector<Half> halves;
    halves.reserve(triangles.size() * 3);
    for (const Vec3i& t : triangles)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = uint32_t(t[k]), b = uint32_t(t[(k + 1) % 3]);
            halves.push_back({(uint64_t(std::min(a, b)) << 32) | std::max(a, b), a < b});
        }
    std::sort(halves.begin(), halves.end(), [](const Half& x, const Half& y) {
        return x.key != y.key ? x.key < y.key : x.forward < y.forward;
    });
    for (size_t i = 0; i < halves.size();) {
        size_t j = i;
        while (j < halves.size() && halves[j].key == halves[i].key) ++j;
        ++topo.edges;
        if (j - i == 1)
            ++topo.boundary_edges;
        else if (j - i > 2)
            ++topo.non_manifold_edges;
        else if (halves[i].forward == halves[i + 1].forward)
            ++topo.inconsistent_edges;
        i = j;
    }
    // Components by union-find over vertices.
    std::vector<int> parent(positions.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    std::vector<char> used(positions.size(), 0);
    for (const Vec3i& t : triangles)
        for (int k = 0; k < 3; ++k) {
            used[t[k]] = 1;
            parent[find(t[k])] = find(t[(k + 1) % 3]);
        }
    int64_t vertices = 0;
    for (size_t v = 0; v < positions.size(); ++v)
        if (used[v]) {
            ++vertices;
            if (find(int(v)) == int(v)) ++topo.components;
        }
    topo.euler_characteristic = vertices - topo.edges + int64_t(triangles.size());
    for (const Vec3i& t : triangles)
        topo.signed_volume +=
            double(positions[t[0]].cast<double>().dot(
                positions[t[1]].cast<double>().cross(positions[t[2]].cast<double>()))) /
            6.0;
    return topo;
}

}  // namespace lsf::data
