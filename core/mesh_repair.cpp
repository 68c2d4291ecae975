// Mesh repairs of finalize_mesh that need the mesh's topology: tolerant position welding and
// outward orientation of every connected component.
#include "core/asset_internal.h"
#include "core/error.h"
#include "core/raycast.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_map>

namespace lsf::detail {

namespace {

// Welding tolerance, relative to the bounds' diagonal: exporters that write each triangle's
// corners separately round the same point differently in the last float bits (~6e-8
// relative); features of a face are 1e-4 of its size. 1e-6 joins the first, never the second.
constexpr double kWeldRelTol = 1e-6;

struct CellKey {
    int64_t x, y, z;
    bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellKeyHash {
    size_t operator()(const CellKey& k) const {
        uint64_t h = uint64_t(k.x) * 0x9E3779B97F4A7C15ull;
        h ^= (uint64_t(k.y) + 0x7F4A7C15ull + (h << 6) + (h >> 2)) * 0xBF58476D1CE4E5B9ull;
        h ^= (uint64_t(k.z) + 0x94D049BBull + (h << 6) + (h >> 2)) * 0x94D049BB133111EBull;
        return size_t(h ^ (h >> 31));
    }
};

}  // namespace

std::vector<int> weld_positions(const std::vector<Vec3f>& positions) {
    Eigen::AlignedBox3d box;
    for (const Vec3f& p : positions)
        if (p.allFinite()) box.extend(p.cast<double>());
    const double diag = box.isEmpty() ? 0.0 : box.diagonal().norm();
    const double eps = std::max(kWeldRelTol * diag, 1e-30);
    // Cells of 2 eps: the points within eps of p lie in at most 2 cells per axis. Cells count
    // from the box's corner, so a cell index is at most diag / 2 eps (5e5) whatever the
    // coordinates: from the origin, a point far from it on a tiny mesh overflowed int64.
    const double inv_cell = 1.0 / (2.0 * eps);
    const Vec3d origin = box.isEmpty() ? Vec3d::Zero() : box.min();
    std::unordered_map<CellKey, std::vector<int>, CellKeyHash> cells;
    cells.reserve(positions.size());
    std::vector<int> welded(positions.size());
    const double eps2 = eps * eps;
    for (size_t i = 0; i < positions.size(); ++i) {
        welded[i] = int(i);
        if (!positions[i].allFinite()) continue;
        const Vec3d q = positions[i].cast<double>();
        const Vec3d p = q - origin;
        int64_t lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
            lo[a] = int64_t(std::floor((p[a] - eps) * inv_cell));
            hi[a] = int64_t(std::floor((p[a] + eps) * inv_cell));
        }
        int best = -1;
        for (int64_t x = lo[0]; x <= hi[0]; ++x)
            for (int64_t y = lo[1]; y <= hi[1]; ++y)
                for (int64_t z = lo[2]; z <= hi[2]; ++z) {
                    const auto it = cells.find({x, y, z});
                    if (it == cells.end()) continue;
                    for (const int r : it->second)
                        if ((positions[size_t(r)].cast<double>() - q).squaredNorm() <= eps2 &&
                            (best < 0 || r < best))
                            best = r;
                }
        if (best >= 0) {
            welded[i] = best;
        } else {
            // A representative: the first vertex of its cluster.
            const CellKey own{int64_t(std::floor(p.x() * inv_cell)),
                              int64_t(std::floor(p.y() * inv_cell)),
                              int64_t(std::floor(p.z() * inv_cell))};
            cells[own].push_back(int(i));
        }
    }
    return welded;
}

namespace {

// The undirected edges of the welded mesh, sorted, each with the triangle and direction it
// came from: the adjacency both the topology count and the orientation walk read.
struct EdgeUse {
    uint64_t key;  // (min << 32) | max of the welded endpoints
    int triangle;
    bool forward;  // traversed min -> max
};

std::vector<EdgeUse> sorted_edges(const Mesh& mesh, const std::vector<int>& welded) {
    std::vector<EdgeUse> edges;
    edges.reserve(mesh.triangles.size() * 3);
    for (size_t t = 0; t < mesh.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = uint32_t(welded[size_t(mesh.triangles[t][k])]);
            const uint32_t b = uint32_t(welded[size_t(mesh.triangles[t][(k + 1) % 3])]);
            const uint32_t lo = std::min(a, b), hi = std::max(a, b);
            edges.push_back({(uint64_t(lo) << 32) | hi, int(t), a < b});
        }
    std::sort(edges.begin(), edges.end(), [](const EdgeUse& x, const EdgeUse& y) {
        return x.key != y.key ? x.key < y.key : x.triangle < y.triangle;
    });
    return edges;
}

// How many times the ray from `origin` along `d` crosses a triangle that `counts` before it
// escapes (at most `limit`; the others are passed through).
template <typename Counts>
int crossings(const RayScene& scene, const Mesh& mesh, Counts&& counts, Vec3f origin,
              const Vec3f& d, int limit) {
    int count = 0;
    for (int hits = 0; hits < 4 * limit && count < limit; ++hits) {
        const Hit h = scene.intersect(Ray{origin, d});
        if (!h.valid()) break;
        count += counts(h.prim) ? 1 : 0;
        origin = offset_ray_origin(hit_position(mesh, h), h.ng, d);
    }
    return count;
}

// Deterministic low-discrepancy point in a triangle (R2 sequence folded into the simplex), so
// the parity rays of neighbouring samples do not all pass through vertices or edges.
Vec3f sample_barycentric(int i) {
    const double g = 1.32471795724474602596;
    float u = float(std::fmod(0.5 + i / g, 1.0)), v = float(std::fmod(0.5 + i / (g * g), 1.0));
    if (u + v > 1.0f) u = 1.0f - u, v = 1.0f - v;
    u = 0.05f + 0.9f * u;
    v = 0.05f + 0.9f * v;
    if (u + v > 0.95f) u *= 0.95f / (u + v), v *= 0.95f / (u + v);
    return {1.0f - u - v, u, v};
}

Vec3f face_cross(const Mesh& mesh, const Vec3i& t) {
    const Vec3f& p0 = mesh.positions[size_t(t[0])];
    return (mesh.positions[size_t(t[1])] - p0).cross(mesh.positions[size_t(t[2])] - p0);
}

}  // namespace

OrientationReport orient_components(Mesh& mesh) {
    OrientationReport out;
    const size_t nt = mesh.triangles.size();
    if (nt == 0) return out;
    const std::vector<int> welded = weld_positions(mesh.positions);
    const std::vector<EdgeUse> edges = sorted_edges(mesh, welded);

    // Manifold adjacency: an edge shared by exactly two triangles joins them; `same` when both
    // traverse it the same way (their windings disagree). Edges with one or 3+ uses mark their
    // triangles' component as open (no inside the signed volume can measure).
    struct Link {
        int other;
        bool same;
    };
    std::vector<std::vector<Link>> links(nt);
    std::vector<char> on_open_edge(nt, 0);
    for (size_t i = 0; i < edges.size();) {
        size_t j = i;
        while (j < edges.size() && edges[j].key == edges[i].key) ++j;
        if (j - i == 2) {
            const EdgeUse &a = edges[i], &b = edges[i + 1];
            if (a.triangle != b.triangle) {
                links[size_t(a.triangle)].push_back({b.triangle, a.forward == b.forward});
                links[size_t(b.triangle)].push_back({a.triangle, a.forward == b.forward});
            }
        } else {
            for (size_t k = i; k < j; ++k) on_open_edge[size_t(edges[k].triangle)] = 1;
        }
        i = j;
    }

    // Walk each component, giving every triangle the winding of its first-reached neighbour.
    std::vector<int> component(nt, -1);
    std::vector<char> flip(nt, 0);
    std::vector<std::vector<int>> members;
    for (size_t seed = 0; seed < nt; ++seed) {
        if (component[seed] >= 0) continue;
        const int c = int(members.size());
        members.emplace_back();
        std::vector<int> stack{int(seed)};
        component[seed] = c;
        while (!stack.empty()) {
            const int t = stack.back();
            stack.pop_back();
            members[size_t(c)].push_back(t);
            for (const Link& l : links[size_t(t)]) {
                const char want = char(flip[size_t(t)] ^ (l.same ? 1 : 0));
                if (component[size_t(l.other)] < 0) {
                    component[size_t(l.other)] = c;
                    flip[size_t(l.other)] = want;
                    stack.push_back(l.other);
                } else if (flip[size_t(l.other)] != want) {
                    ++out.non_orientable_edges;  // Moebius-like: no consistent winding exists
                }
            }
        }
        // The majority's winding is the component's: the minority is what gets mended.
        int64_t flipped = 0;
        for (const int t : members[size_t(c)]) flipped += flip[size_t(t)];
        if (2 * flipped > int64_t(members[size_t(c)].size()))
            for (const int t : members[size_t(c)]) flip[size_t(t)] ^= 1;
    }
    out.non_orientable_edges /= 2;  // each disagreement is seen from both sides
    for (size_t t = 0; t < nt; ++t)
        if (flip[t]) {
            std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
            ++out.mended_triangles;
        }
    out.components = int64_t(members.size());
    out.triangle_component = component;

    // Outward. A closed component by its signed volume, positive unless it lies inside an odd
    // number of the other closed components: then it is a cavity (a bubble in jade), whose
    // outside is the material's inside. An open one by ray parity against itself.
    std::unique_ptr<RayScene> scene;
    std::vector<char> closed(members.size(), 1), turn(members.size(), 0);
    int64_t closed_count = 0;
    for (size_t c = 0; c < members.size(); ++c) {
        for (const int t : members[c]) closed[c] = closed[c] && !on_open_edge[size_t(t)];
        closed_count += closed[c];
    }
    for (size_t c = 0; c < members.size(); ++c) {
        const std::vector<int>& tris = members[c];
        if (closed[c]) {
            double volume6 = 0.0;
            for (const int t : tris) {
                const Vec3i& tri = mesh.triangles[size_t(t)];
                const Vec3d a = mesh.positions[size_t(tri[0])].cast<double>();
                volume6 += a.dot((mesh.positions[size_t(tri[1])].cast<double>() - a)
                                     .cross(mesh.positions[size_t(tri[2])].cast<double>() - a));
            }
            bool cavity = false;
            if (closed_count > 1) {
                if (!scene) scene = std::make_unique<RayScene>(mesh);
                const Vec3i& tri = mesh.triangles[size_t(tris.front())];
                const Vec3f p = interpolate_vertex(mesh.positions, tri, sample_barycentric(0));
                const Vec3f ng = face_cross(mesh, tri).normalized();
                // Three skewed directions, majority of the parities.
                int odd = 0;
                for (const Vec3f& d : {Vec3f(0.31f, 0.85f, 0.42f), Vec3f(-0.77f, 0.21f, 0.60f),
                                       Vec3f(0.18f, -0.62f, -0.76f)}) {
                    const Vec3f dn = d.normalized();
                    const auto other_closed = [&](int prim) {
                        const int k = component[size_t(prim)];
                        return k != int(c) && closed[size_t(k)];
                    };
                    odd += crossings(*scene, mesh, other_closed,
                                     offset_ray_origin(p, dn.dot(ng) >= 0.0f ? ng : Vec3f(-ng)), dn,
                                     256) %
                           2;
                }
                cavity = odd >= 2;
            }
            turn[c] = cavity ? volume6 > 0.0 : volume6 < 0.0;
            out.cavities += cavity;
            continue;
        }
        ++out.open_components;
        if (!scene) scene = std::make_unique<RayScene>(mesh);
        // Each sample votes twice: a ray along the wound normal of an outward surface crosses
        // its own component an even number of times, one against it an odd number. Samples spread
        // over the component by stride; a hole (an open neck) misleads only the rays through it.
        constexpr int kSamples = 64, kLimit = 64;
        const size_t stride = std::max<size_t>(1, tris.size() / kSamples);
        double outward = 0.0, votes = 0.0;
        int s = 0;
        for (size_t k = 0; k < tris.size() && s < kSamples; k += stride, ++s) {
            const Vec3i& tri = mesh.triangles[size_t(tris[k])];
            const Vec3f ng = face_cross(mesh, tri).normalized();
            const Vec3f p = interpolate_vertex(mesh.positions, tri, sample_barycentric(s));
            const auto own = [&](int prim) { return component[size_t(prim)] == int(c); };
            const int along = crossings(*scene, mesh, own, offset_ray_origin(p, ng), ng, kLimit);
            const int against =
                crossings(*scene, mesh, own, offset_ray_origin(p, -ng), Vec3f(-ng), kLimit);
            if (along < kLimit) outward += (along % 2 == 0) ? 1.0 : -1.0, votes += 1.0;
            if (against < kLimit) outward += (against % 2 == 1) ? 1.0 : -1.0, votes += 1.0;
        }
        // A clear majority only: a bowl or a sheet has no inside, and keeps its winding.
        turn[c] = votes > 0.0 && outward < -0.2 * votes;
    }
    for (size_t c = 0; c < members.size(); ++c) {
        if (!turn[c]) continue;
        ++out.turned_components;
        for (const int t : members[c]) {
            std::swap(mesh.triangles[size_t(t)][1], mesh.triangles[size_t(t)][2]);
        }
    }
    return out;
}

int64_t weld_vertices(Mesh& mesh) {
    const size_t n = mesh.positions.size();
    if (n == 0) return 0;
    const std::vector<int> welded = weld_positions(mesh.positions);
    // Within one position cluster, vertices whose attributes agree are one vertex. Tolerances:
    // a float written and read back, or quantised to 16 bits; a UV seam or a crease differs by
    // far more and stays split.
    auto same = [&](size_t a, size_t b) {
        if (!mesh.normals.empty() && (mesh.normals[a] - mesh.normals[b]).squaredNorm() > 1e-8f)
            return false;
        if (!mesh.uvs.empty() && (mesh.uvs[a] - mesh.uvs[b]).squaredNorm() > 1e-12f) return false;
        if (!mesh.tangents.empty() && (mesh.tangents[a] - mesh.tangents[b]).squaredNorm() > 1e-8f)
            return false;
        return true;
    };
    std::unordered_map<int, std::vector<int>> kept_of_cluster;  // cluster -> kept vertices
    std::vector<int> remap(n);
    std::vector<int> kept;
    kept.reserve(n);
    for (size_t i = 0; i < n; ++i) {
        std::vector<int>& candidates = kept_of_cluster[welded[i]];
        int target = -1;
        for (const int k : candidates)
            if (same(size_t(kept[size_t(k)]), i)) {
                target = k;
                break;
            }
        if (target < 0) {
            target = int(kept.size());
            kept.push_back(int(i));
            candidates.push_back(target);
        }
        remap[i] = target;
    }
    const int64_t merged = int64_t(n - kept.size());
    if (merged == 0) return 0;
    auto compact = [&](auto& values) {
        if (values.empty()) return;
        std::remove_reference_t<decltype(values)> out(kept.size());
        for (size_t k = 0; k < kept.size(); ++k) out[k] = values[size_t(kept[k])];
        values = std::move(out);
    };
    // Every merged vertex takes its cluster representative's position, so welded neighbours
    // share one point exactly.
    for (size_t k = 0; k < kept.size(); ++k)
        mesh.positions[size_t(kept[k])] = mesh.positions[size_t(welded[size_t(kept[k])])];
    compact(mesh.positions);
    compact(mesh.normals);
    compact(mesh.uvs);
    compact(mesh.tangents);
    for (Vec3i& t : mesh.triangles)
        for (int c = 0; c < 3; ++c) t[c] = remap[size_t(t[c])];
    return merged;
}

int64_t remove_unused_vertices(Mesh& mesh) {
    std::vector<int> remap(mesh.positions.size(), -1);
    for (const Vec3i& t : mesh.triangles)
        for (int c = 0; c < 3; ++c) remap[size_t(t[c])] = 0;
    int kept = 0;
    for (size_t i = 0; i < remap.size(); ++i)
        if (remap[i] == 0) {
            remap[i] = kept;
            mesh.positions[size_t(kept)] = mesh.positions[i];
            if (!mesh.normals.empty()) mesh.normals[size_t(kept)] = mesh.normals[i];
            if (!mesh.uvs.empty()) mesh.uvs[size_t(kept)] = mesh.uvs[i];
            if (!mesh.tangents.empty()) mesh.tangents[size_t(kept)] = mesh.tangents[i];
            ++kept;
        }
    const int64_t removed = int64_t(mesh.positions.size()) - kept;
    if (removed == 0) return 0;
    mesh.positions.resize(size_t(kept));
    if (!mesh.normals.empty()) mesh.normals.resize(size_t(kept));
    if (!mesh.uvs.empty()) mesh.uvs.resize(size_t(kept));
    if (!mesh.tangents.empty()) mesh.tangents.resize(size_t(kept));
    for (Vec3i& t : mesh.triangles)
        for (int c = 0; c < 3; ++c) t[c] = remap[size_t(t[c])];
    return removed;
}

int64_t orient_normals_with_faces(Mesh& mesh, const std::vector<int>& triangle_component) {
    if (mesh.normals.empty() || mesh.triangles.empty()) return 0;
    LSF_CHECK_EQ(triangle_component.size(), mesh.triangles.size());
    const int components =
        1 + *std::max_element(triangle_component.begin(), triangle_component.end());
    // Area-weighted agreement of each component's corner normals with its faces.
    std::vector<double> agree(size_t(components), 0.0);
    std::vector<int> vertex_component(mesh.positions.size(), -1);
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        const Vec3i& tri = mesh.triangles[t];
        const Vec3f c = face_cross(mesh, tri);
        const int k = triangle_component[t];
        for (int j = 0; j < 3; ++j) {
            agree[size_t(k)] += double(mesh.normals[size_t(tri[j])].normalized().dot(c));
            if (vertex_component[size_t(tri[j])] < 0) vertex_component[size_t(tri[j])] = k;
        }
    }
    int64_t negated = 0;
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
        const int k = vertex_component[i];
        if (k >= 0 && agree[size_t(k)] < 0.0) {
            mesh.normals[i] = -mesh.normals[i];
            ++negated;
        }
    }
    return negated;
}

}  // namespace lsf::detail
