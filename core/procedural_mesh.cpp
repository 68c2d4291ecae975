#include "core/procedural_mesh.h"

#include "core/error.h"

#include <cstring>
#include <map>
#include <unordered_map>

namespace lsf {

namespace {

// Longitude angle phi = atan2(x, -z) of the (mirrored) sphere layout, from u.
float phi_of_u(float u) { return float(kTwoPi) * (0.5f - u); }

// Unit direction for (u, v) of the layout: (sin theta sin phi, cos theta, -sin theta cos phi).
Vec3f sphere_direction(float u, float v) {
    const float phi = phi_of_u(u), theta = float(kPi) * v;
    const float st = std::sin(theta);
    return {st * std::sin(phi), std::cos(theta), -st * std::cos(phi)};
}

// dP/du direction, unit: u grows as phi falls, so t = -d(dir)/dphi / sin(theta).
// Defined at the poles too (it only depends on u), where it is still perpendicular to n.
Vec4f sphere_tangent(float u) {
    const float phi = phi_of_u(u);
    return Vec4f(-std::cos(phi), 0.0f, -std::sin(phi), 1.0f);
}

float sphere_u(const Vec3f& d) {
    float u = 0.5f - std::atan2(d.x(), -d.z()) * float(0.5 * kInvPi);
    u -= std::floor(u);
    return u;
}

void check_positive(float x, const char* what) {
    if (!(x > 0.0f) || !std::isfinite(x))
        fail("procedural mesh", "{} must be positive and finite, got {}", what, x);
}

}  // namespace

Mesh make_uv_sphere(float radius, int segments, int rings) {
    check_positive(radius, "radius");
    if (segments < 3 || rings < 2)
        fail("procedural mesh", "UV sphere needs segments >= 3 and rings >= 2, got {} and {}",
             segments, rings);
    Mesh m;
    auto add = [&](float u, float v, const Vec3f& d) {
        m.positions.push_back(radius * d);
        m.normals.push_back(d);
        m.uvs.emplace_back(u, v);
        m.tangents.push_back(sphere_tangent(u));
        return int(m.positions.size()) - 1;
    };
    const Vec3f north(0, 1, 0), south(0, -1, 0);
    // Row index: north pole vertices (one per segment, u at the segment centre), then
    // interior rings of segments + 1 vertices (the seam column duplicated), then south pole.
    std::vector<int> north_ids(segments), south_ids(segments);
    std::vector<std::vector<int>> row(rings + 1);
    for (int j = 0; j < segments; ++j) north_ids[j] = add((j + 0.5f) / segments, 0.0f, north);
    for (int i = 1; i < rings; ++i) {
        const float v = float(i) / rings;
        const Vec3f seam = sphere_direction(0.0f, v);
        for (int j = 0; j <= segments; ++j) {
            const float u = float(j) / segments;
            // The u = 1 column repeats the u = 0 position bit for bit (sin(pi) != sin(-pi) in
            // float), so welding by position closes the seam.
            row[i].push_back(add(u, v, j == segments ? seam : sphere_direction(u, v)));
        }
    }
    for (int j = 0; j < segments; ++j) south_ids[j] = add((j + 0.5f) / segments, 1.0f, south);

    for (int j = 0; j < segments; ++j)
        m.triangles.emplace_back(north_ids[j], row[1][j], row[1][j + 1]);
    for (int i = 1; i + 1 < rings; ++i)
        for (int j = 0; j < segments; ++j) {
            const int a0 = row[i][j], a1 = row[i][j + 1], b0 = row[i + 1][j],
                      b1 = row[i + 1][j + 1];
            m.triangles.emplace_back(a0, b0, b1);
            m.triangles.emplace_back(a0, b1, a1);
        }
    for (int j = 0; j < segments; ++j)
        m.triangles.emplace_back(row[rings - 1][j], south_ids[j], row[rings - 1][j + 1]);
    return m;
}

Mesh make_icosphere(float radius, int subdivisions) {
    check_positive(radius, "radius");
    if (subdivisions < 0 || subdivisions > 8)
        fail("procedural mesh", "icosphere subdivisions must be in [0, 8], got {}", subdivisions);
    const double g = (1.0 + std::sqrt(5.0)) / 2.0;
    std::vector<Eigen::Vector3d> dirs = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0},
                                         {0, -1, g}, {0, 1, g}, {0, -1, -g}, {0, 1, -g},
                                         {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
    for (auto& d : dirs) d.normalize();
    std::vector<Vec3i> tris = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                               {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                               {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                               {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    for (int s = 0; s < subdivisions; ++s) {
        std::map<std::pair<int, int>, int> midpoint;
        auto mid = [&](int a, int b) {
            const auto key = std::minmax(a, b);
            auto it = midpoint.find(key);
            if (it != midpoint.end()) return it->second;
            dirs.push_back((dirs[a] + dirs[b]).normalized());
            return midpoint[key] = int(dirs.size()) - 1;
        };
        std::vector<Vec3i> next;
        next.reserve(tris.size() * 4);
        for (const Vec3i& t : tris) {
            const int ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
            next.emplace_back(t[0], ab, ca);
            next.emplace_back(t[1], bc, ab);
            next.emplace_back(t[2], ca, bc);
            next.emplace_back(ab, bc, ca);
        }
        tris.swap(next);
    }

    // Per-corner UVs: a triangle straddling the seam gets u + 1 on its small-u corners (the
    // texture repeats), and a pole corner takes the mean u of the other two, so no triangle
    // smears the whole texture. Corners are then de-indexed on (direction, u).
    Mesh m;
    std::map<std::pair<int, float>, int> vertex_of;
    constexpr double kPoleEps = 1e-9;  // |x|, |z| below this: u is undefined at a pole
    for (const Vec3i& t : tris) {
        float u[3];
        bool pole[3];
        for (int k = 0; k < 3; ++k) {
            const Eigen::Vector3d& d = dirs[t[k]];
            pole[k] = std::abs(d.x()) < kPoleEps && std::abs(d.z()) < kPoleEps;
            u[k] = pole[k] ? 0.0f : sphere_u(d.cast<float>());
        }
        float lo = 2.0f, hi = -1.0f;
        for (int k = 0; k < 3; ++k)
            if (!pole[k]) {
                lo = std::min(lo, u[k]);
                hi = std::max(hi, u[k]);
            }
        if (hi - lo > 0.5f)
            for (int k = 0; k < 3; ++k)
                if (!pole[k] && u[k] < 0.5f) u[k] += 1.0f;
        for (int k = 0; k < 3; ++k)
            if (pole[k]) u[k] = 0.5f * (u[(k + 1) % 3] + u[(k + 2) % 3]);
        Vec3i out;
        for (int k = 0; k < 3; ++k) {
            auto [it, inserted] = vertex_of.emplace(std::pair{t[k], u[k]}, int(m.positions.size()));
            if (inserted) {
                const Vec3f d = dirs[t[k]].cast<float>();
                m.positions.push_back(radius * d);
                m.normals.push_back(d);
                m.uvs.emplace_back(u[k], std::acos(std::clamp(d.y(), -1.0f, 1.0f)) * float(kInvPi));
                m.tangents.push_back(sphere_tangent(u[k]));
            }
            out[k] = it->second;
        }
        m.triangles.push_back(out);
    }
    return m;
}

Mesh make_slab(const Vec3f& size) {
    for (int k = 0; k < 3; ++k) check_positive(size[k], "slab size");
    Mesh m;
    const Vec3f half = 0.5f * size;
    // (normal, tangent); b = n x t is "up" in each face's texture.
    const std::pair<Vec3f, Vec3f> faces[6] = {{{1, 0, 0}, {0, 0, -1}}, {{-1, 0, 0}, {0, 0, 1}},
                                              {{0, 1, 0}, {1, 0, 0}},  {{0, -1, 0}, {1, 0, 0}},
                                              {{0, 0, 1}, {1, 0, 0}},  {{0, 0, -1}, {-1, 0, 0}}};
    for (const auto& [n, t] : faces) {
        const Vec3f b = n.cross(t);
        const Vec3f c = n.cwiseProduct(half);
        const Vec3f et = t.cwiseAbs().cwiseProduct(size), eb = b.cwiseAbs().cwiseProduct(size);
        const float st = et.sum(), sb = eb.sum();
        const int base = int(m.positions.size());
        // Corners in (u, v): bottom-left (0,1), bottom-right (1,1), top-right (1,0), top-left
        // (0,0).
        const Vec2f uv[4] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
        for (const Vec2f& w : uv) {
            m.positions.push_back(c + (w.x() - 0.5f) * st * t + (0.5f - w.y()) * sb * b);
            m.normals.push_back(n);
            m.uvs.push_back(w);
            m.tangents.emplace_back(t.x(), t.y(), t.z(), 1.0f);
        }
        m.triangles.emplace_back(base, base + 1, base + 2);
        m.triangles.emplace_back(base, base + 2, base + 3);
    }
    return m;
}

Mesh make_plane(float size_x, float size_z, int subdivisions) {
    check_positive(size_x, "plane size x");
    check_positive(size_z, "plane size z");
    if (subdivisions < 1)
        fail("procedural mesh", "plane subdivisions must be >= 1, got {}", subdivisions);
    Mesh m;
    const int k = subdivisions;
    for (int j = 0; j <= k; ++j)
        for (int i = 0; i <= k; ++i) {
            const float u = float(i) / k, v = float(j) / k;
            m.positions.emplace_back((u - 0.5f) * size_x, 0.0f, (v - 0.5f) * size_z);
            m.normals.emplace_back(0.0f, 1.0f, 0.0f);
            m.uvs.emplace_back(u, v);
            m.tangents.emplace_back(1.0f, 0.0f, 0.0f, 1.0f);
        }
    auto id = [&](int i, int j) { return j * (k + 1) + i; };
    for (int j = 0; j < k; ++j)
        for (int i = 0; i < k; ++i) {
            // Seen from +Y (x right, -z up) the quad (p01, p11, p10, p00) runs counter-clockwise.
            const int p00 = id(i, j), p10 = id(i + 1, j), p01 = id(i, j + 1),
                      p11 = id(i + 1, j + 1);
            m.triangles.emplace_back(p01, p11, p10);
            m.triangles.emplace_back(p01, p10, p00);
        }
    return m;
}

Asset make_procedural_asset(const std::string& kind, float radius, const Vec3f& size,
                            const std::string& where) {
    Asset asset;
    try {
        if (kind == "sphere")
            asset.mesh = make_uv_sphere(radius, 128, 64);
        else if (kind == "icosphere")
            asset.mesh = make_icosphere(radius, 5);
        else if (kind == "slab")
            asset.mesh = make_slab(size);
        else if (kind == "plane")
            asset.mesh = make_plane(size.x(), size.z(), 1);
        else
            fail(where, "unknown procedural asset '{}' (expected sphere, icosphere, slab or plane)",
                 kind);
    } catch (const Error& e) {
        if (e.where() == where) throw;
        throw Error(where, e.what());
    }
    asset.source = "procedural:" + kind;
    finalize_mesh(asset.mesh, asset.report, where);
    return asset;
}

}  // namespace lsf
