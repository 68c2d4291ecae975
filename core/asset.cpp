// Asset dispatch, mesh validation / clean-up and the attribute generators.
#include "core/asset.h"

#include "core/json.h"
#include "core/scene.h"

#include "core/asset_internal.h"
#include "core/error.h"
#include "core/limits.h"

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <algorithm>

namespace lsf {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// A triangle is degenerate when |(p1 - p0) x (p2 - p0)| <= kDegenerateSine * (longest edge)^2,
// i.e. its smallest angle's sine is below ~1e-7: float round-off of the cross product is
// ~6e-8 L^2, so such triangles have no reliable normal and break the area weighting.
constexpr float kDegenerateSine = 1e-7f;

bool degenerate(const Mesh& mesh, const Vec3i& t) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return true;
    const Vec3f& p0 = mesh.positions[t[0]];
    const Vec3f& p1 = mesh.positions[t[1]];
    const Vec3f& p2 = mesh.positions[t[2]];
    const Vec3f e1 = p1 - p0, e2 = p2 - p0, e3 = p2 - p1;
    const float longest2 = std::max({e1.squaredNorm(), e2.squaredNorm(), e3.squaredNorm()});
    return !(e1.cross(e2).norm() > kDegenerateSine * longest2);
}

const char* nonfinite_word(float a, float b, float c, float d = 0.0f) {
    return (std::isnan(a) || std::isnan(b) || std::isnan(c) || std::isnan(d)) ? "NaN" : "infinite";
}

void warn(AssetReport& report, const std::string& where, const std::string& msg) {
    spdlog::warn("{}: {}", where, msg);
    report.warnings.push_back(msg);
}

// Corner angle at p0 of triangle (p0, p1, p2), for tangent weighting.
float corner_angle(const Vec3f& p0, const Vec3f& p1, const Vec3f& p2) {
    const Vec3f a = p1 - p0, b = p2 - p0;
    return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

Eigen::AlignedBox3f Asset::bounds() const {
    Eigen::AlignedBox3f box;
    for (const Vec3f& p : mesh.positions) box.extend(p);
    return box;
}

float meters_per(LengthUnit unit) {
    switch (unit) {
        case LengthUnit::Meter: return 1.0f;
        case LengthUnit::Centimeter: return 0.01f;
        case LengthUnit::Millimeter: return 0.001f;
        case LengthUnit::Inch: return 0.0254f;
    }
    return 1.0f;
}

const char* unit_name(LengthUnit unit) {
    switch (unit) {
        case LengthUnit::Meter: return "m";
        case LengthUnit::Centimeter: return "cm";
        case LengthUnit::Millimeter: return "mm";
        case LengthUnit::Inch: return "in";
    }
    return "m";
}

LengthUnit parse_length_unit(const std::string& text, const std::string& where) {
    static const std::pair<const char*, LengthUnit> kNames[] = {
        {"m", LengthUnit::Meter},       {"meters", LengthUnit::Meter},
        {"cm", LengthUnit::Centimeter}, {"centimeters", LengthUnit::Centimeter},
        {"mm", LengthUnit::Millimeter}, {"millimeters", LengthUnit::Millimeter},
        {"in", LengthUnit::Inch},       {"inches", LengthUnit::Inch}};
    for (const auto& [name, unit] : kNames)
        if (text == name) return unit;
    fail(where, "expected a length unit m, cm, mm or in, got '{}'", text);
}

namespace {

// A warning when the size says the unit is wrong. lsf's subjects (heads, hands, carvings)
// span about 2 cm to 1.5 m; a scan in centimetres reads as a 25 m head, one in millimetres as
// 250 m, and metres read as millimetres give a 0.25 mm head. The unit that brings the extent
// into range is suggested.
void check_unit_plausible(const Asset& asset, LengthUnit unit, AssetReport& report,
                          const std::string& where) {
    const float extent = asset.bounds().sizes().maxCoeff();
    if (!(extent > 0.0f) || (extent >= 0.02f && extent <= 1.5f)) return;
    const float in_units = extent / meters_per(unit);
    std::string suggestion;
    for (const LengthUnit u :
         {LengthUnit::Meter, LengthUnit::Centimeter, LengthUnit::Millimeter, LengthUnit::Inch}) {
        const float m = in_units * meters_per(u);
        if (u != unit && m >= 0.1f && m <= 0.5f) {
            suggestion = fmt::format("; if it is a head, its unit is probably {} (units: \"{}\")",
                                     unit_name(u), unit_name(u));
            break;
        }
    }
    const std::string msg = fmt::format(
        "the mesh is {:.4g} m across when read in {}: not the size of a head or a carving, and "
        "subsurface scattering depends on size{}",
        extent, unit_name(unit), suggestion);
    spdlog::warn("{}: {}", where, msg);
    report.warnings.push_back(msg);
}

}  // namespace

Asset load_asset(const fs::path& path, const AssetLoadOptions& options) {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (!fs::exists(path)) fail(path.string(), "file not found");
    if (fs::is_directory(path)) fail(path.string(), "is a folder, expected a mesh file");
    Asset asset;
    if (ext == ".gltf" || ext == ".glb")
        asset = detail::load_gltf(path);
    else if (ext == ".obj")
        asset = detail::load_obj(path);
    else if (ext == ".off")
        asset = detail::load_off(path);
    else
        fail(path.string(), "unknown asset extension '{}' (expected .gltf, .glb, .obj or .off)",
             ext);
    asset.source = path;
    if (options.units != LengthUnit::Meter)
        for (Vec3f& p : asset.mesh.positions) p *= meters_per(options.units);
    finalize_mesh(asset.mesh, asset.report, path.string());
    if (asset.mesh.triangles.empty()) {
        std::string why;
        for (const std::string& w : asset.report.warnings) why += (why.empty() ? "" : "; ") + w;
        fail(path.string(), "no triangles left after clean-up{}",
             why.empty() ? std::string() : " (" + why + ")");
    }
    check_unit_plausible(asset, options.units, asset.report, path.string());
    spdlog::debug("{}: {} vertices, {} triangles", path.string(), asset.mesh.vertex_count(),
                  asset.mesh.triangle_count());
    return asset;
}

namespace {

// Structure: counts per vertex, and indices in range. A bad index means the file is broken, not
// just a bad value: an error naming the triangle, since a user must find it in the file.
void check_mesh_structure(const Mesh& mesh, const std::string& where) {
    const size_t n = mesh.positions.size();
    auto check_count = [&](size_t count, const char* name) {
        if (count != 0 && count != n)
            fail(where, "{} {} for {} vertices (expected one per vertex or none)", count, name, n);
    };
    check_count(mesh.normals.size(), "normals");
    check_count(mesh.uvs.size(), "UVs");
    check_count(mesh.tangents.size(), "tangents");
    // The caps of core/limits.h; a loader checks them before it allocates, this once for all.
    if (n > size_t(kMaxVertices) || mesh.triangles.size() > size_t(kMaxTriangles))
        fail(where, "{} vertices and {} triangles exceed the limits of {} and {}", n,
             mesh.triangles.size(), kMaxVertices, kMaxTriangles);

    for (size_t t = 0; t < mesh.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) {
            const int idx = mesh.triangles[t][k];
            if (idx < 0 || size_t(idx) >= n)
                fail(where, "triangle {}: index {} out of range ({} vertices)", t, idx, n);
        }
}

void remove_nonfinite(Mesh& mesh, AssetReport& report, const std::string& where) {
    const size_t n = mesh.positions.size();
    // Non-finite values (scans and exporters produce a few): a vertex without a finite position
    // is removed with the triangles that use it (the mesh gets a hole, counted below as open
    // edges); a non-finite normal is regenerated, a non-finite UV becomes (0, 0), a non-finite
    // tangent is rebuilt. The first bad vertex is named in the warning.
    int64_t first_bad = -1, bad_positions = 0;
    std::vector<char> bad(n, 0);
    for (size_t i = 0; i < n; ++i)
        if (!mesh.positions[i].allFinite()) {
            bad[i] = 1;
            if (bad_positions++ == 0) first_bad = int64_t(i);
        }
    if (bad_positions > 0) {
        const Vec3f p = mesh.positions[size_t(first_bad)];  // a copy: compaction overwrites it
        const size_t before = mesh.triangles.size();
        std::erase_if(mesh.triangles, [&](const Vec3i& t) {
            return bad[size_t(t[0])] || bad[size_t(t[1])] || bad[size_t(t[2])];
        });
        const int64_t dropped = int64_t(before - mesh.triangles.size());
        report.dropped_nonfinite_triangles += dropped;
        report.removed_nonfinite_vertices += bad_positions;
        // Compact the vertex arrays (every user of a removed vertex is gone).
        std::vector<int> remap(n, -1);
        size_t kept = 0;
        for (size_t i = 0; i < n; ++i) {
            if (bad[i]) continue;
            remap[i] = int(kept);
            mesh.positions[kept] = mesh.positions[i];
            if (!mesh.normals.empty()) mesh.normals[kept] = mesh.normals[i];
            if (!mesh.uvs.empty()) mesh.uvs[kept] = mesh.uvs[i];
            if (!mesh.tangents.empty()) mesh.tangents[kept] = mesh.tangents[i];
            ++kept;
        }
        mesh.positions.resize(kept);
        if (!mesh.normals.empty()) mesh.normals.resize(kept);
        if (!mesh.uvs.empty()) mesh.uvs.resize(kept);
        if (!mesh.tangents.empty()) mesh.tangents.resize(kept);
        for (Vec3i& t : mesh.triangles)
            for (int k = 0; k < 3; ++k) t[k] = remap[size_t(t[k])];
        warn(report, where,
             fmt::format("{} vertices with a non-finite position (first: vertex {}, {}) removed "
                         "with the {} triangles that use them",
                         bad_positions, first_bad, nonfinite_word(p.x(), p.y(), p.z()), dropped));
    }
    int64_t bad_uvs = 0, bad_tangents = 0;
    for (Vec3f& v : mesh.normals)  // regenerated below with the zero-length ones
        if (!v.allFinite()) v = Vec3f::Zero();
    for (Vec2f& v : mesh.uvs)
        if (!v.allFinite()) v = Vec2f::Zero(), ++bad_uvs;
    for (Vec4f& v : mesh.tangents)
        if (!v.allFinite()) v = Vec4f::Zero(), ++bad_tangents;  // rebuilt below
    if (bad_uvs > 0) warn(report, where, fmt::format("{} non-finite UVs set to (0, 0)", bad_uvs));
    if (bad_tangents > 0)
        warn(report, where, fmt::format("{} non-finite tangents rebuilt", bad_tangents));
}

void drop_degenerate_triangles(Mesh& mesh, AssetReport& report, const std::string& where) {
    // Degenerate triangles carry no area and no normal: dropped, counted.
    const size_t before = mesh.triangles.size();
    std::erase_if(mesh.triangles, [&](const Vec3i& t) { return degenerate(mesh, t); });
    const int64_t dropped = int64_t(before - mesh.triangles.size());
    report.dropped_degenerate_triangles += dropped;
    if (dropped > 0) warn(report, where, fmt::format("dropped {} degenerate triangles", dropped));
}

// Fills report.open_boundary_edges and non_manifold_edges.
void count_edge_topology(const Mesh& mesh, AssetReport& report, const std::string& where) {
    // Edge topology on welded positions: a UV or normal seam duplicates vertices but is not a
    // hole. Undirected edges are sorted so counting is a linear scan (and deterministic).
    const std::vector<int> welded = detail::weld_positions(mesh.positions);
    std::vector<uint64_t> edges;
    edges.reserve(mesh.triangles.size() * 3);
    for (const Vec3i& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) {
            uint32_t a = uint32_t(welded[t[k]]), b = uint32_t(welded[t[(k + 1) % 3]]);
            if (a > b) std::swap(a, b);
            edges.push_back((uint64_t(a) << 32) | b);
        }
    std::sort(edges.begin(), edges.end());
    int64_t open = 0, non_manifold = 0;
    for (size_t i = 0; i < edges.size();) {
        size_t j = i;
        while (j < edges.size() && edges[j] == edges[i]) ++j;
        if (j - i == 1)
            ++open;
        else if (j - i > 2)
            ++non_manifold;
        i = j;
    }
    report.open_boundary_edges = open;
    report.non_manifold_edges = non_manifold;
    if (open > 0)
        warn(report, where,
             fmt::format("mesh is open: {} boundary edges (random walks can leak through holes)",
                         open));
    if (non_manifold > 0)
        warn(
            report, where,
            fmt::format("{} non-manifold edges (shared by more than two triangles)", non_manifold));
}

void orient_outward(Mesh& mesh, AssetReport& report, const std::string& where) {
    // The renderers take the outside as where the wound normals point (features, the
    // visibility cache, horizon culling): a component wound inside out sees every light as
    // occluded, whatever its given normals say. Scans and exporters produce both mixed and
    // inverted winding; the path tracer does not care, so neither may we.
    const detail::OrientationReport o = detail::orient_components(mesh);
    report.components = o.components;
    report.mended_triangles = o.mended_triangles;
    report.turned_components = o.turned_components;
    report.cavities = o.cavities;
    if (o.mended_triangles > 0)
        warn(report, where,
             fmt::format("mixed winding: {} triangles wound against their neighbours turned to "
                         "agree",
                         o.mended_triangles));
    if (o.turned_components > 0)
        warn(report, where,
             fmt::format("{} of {} connected components wound inside out: turned right side out",
                         o.turned_components, o.components));
    if (o.non_orientable_edges > 0)
        warn(report, where,
             fmt::format("{} edges join triangles no winding can agree on (non-orientable)",
                         o.non_orientable_edges));
    report.negated_normals = detail::orient_normals_with_faces(mesh, o.triangle_component);
    if (report.negated_normals > 0)
        warn(report, where,
             fmt::format("{} given normals faced into the surface: negated",
                         report.negated_normals));
}

// Normals, UVs and tangents: generated when absent, repaired when given.
void complete_attributes(Mesh& mesh, AssetReport& report, const std::string& where) {
    const size_t nv = mesh.positions.size();
    // Normals: generated when absent; given ones renormalised, zero-length ones regenerated.
    if (mesh.normals.empty()) {
        const int64_t fallback = detail::generate_normals(mesh);
        report.generated_normals = true;
        warn(report, where, "no normals: generated smooth area-weighted normals");
        if (fallback > 0)
            warn(report, where,
                 fmt::format("{} vertices without triangles got normal +Y", fallback));
    } else {
        std::vector<size_t> zero;
        for (size_t i = 0; i < nv; ++i) {
            const float len = mesh.normals[i].norm();
            if (len > 0.0f)
                mesh.normals[i] /= len;
            else
                zero.push_back(i);
        }
        if (!zero.empty()) {
            Mesh tmp;
            tmp.positions = mesh.positions;
            tmp.triangles = mesh.triangles;
            detail::generate_normals(tmp);
            for (size_t i : zero) mesh.normals[i] = tmp.normals[i];
            warn(report, where,
                 fmt::format("{} zero-length or non-finite normals replaced by generated ones",
                             zero.size()));
        }
    }

    if (mesh.uvs.empty()) {
        detail::generate_uvs(mesh);
        report.generated_uvs = true;
        warn(report, where, "no UVs: generated a spherical projection about the bounds centre");
    }

    if (mesh.tangents.empty()) {
        const int64_t fallback = detail::generate_tangents(mesh);
        report.generated_tangents = true;
        warn(report, where, "no tangents: generated from UV derivatives");
        if (fallback > 0)
            warn(report, where,
                 fmt::format("{} vertices have degenerate UVs: tangent from an "
                             "arbitrary orthonormal basis",
                             fallback));
    } else {
        // Keep given tangents but make them a valid frame: orthogonal to n, unit, w = +-1.
        for (size_t i = 0; i < nv; ++i) {
            const Vec3f& nn = mesh.normals[i];
            Vec3f t = mesh.tangents[i].head<3>();
            t -= nn * nn.dot(t);
            const float len = t.norm();
            Vec3f b;
            if (len > 1e-6f)
                t /= len;
            else
                orthonormal_basis(nn, t, b);
            const float w = mesh.tangents[i].w() < 0.0f ? -1.0f : 1.0f;
            mesh.tangents[i] = Vec4f(t.x(), t.y(), t.z(), w);
        }
    }
}

}  // namespace

void finalize_mesh(Mesh& mesh, AssetReport& report, const std::string& where) {
    check_mesh_structure(mesh, where);
    remove_nonfinite(mesh, report, where);
    report.welded_vertices = detail::weld_vertices(mesh);
    if (report.welded_vertices > 0)
        spdlog::debug("{}: welded {} duplicate vertices", where, report.welded_vertices);
    drop_degenerate_triangles(mesh, report, where);
    report.unused_vertices = detail::remove_unused_vertices(mesh);
    if (report.unused_vertices > 0)
        warn(report, where,
             fmt::format("{} vertices used by no triangle removed", report.unused_vertices));
    count_edge_topology(mesh, report, where);
    orient_outward(mesh, report, where);
    complete_attributes(mesh, report, where);
}

namespace detail {

int64_t generate_normals(Mesh& mesh) {
    const std::vector<int> welded = detail::weld_positions(mesh.positions);
    std::vector<Vec3f> sum(mesh.positions.size(), Vec3f::Zero());
    for (const Vec3i& t : mesh.triangles) {
        const Vec3f& p0 = mesh.positions[t[0]];
        // |cross| = 2 area: the sum is the area-weighted average direction.
        const Vec3f c = (mesh.positions[t[1]] - p0).cross(mesh.positions[t[2]] - p0);
        for (int k = 0; k < 3; ++k) sum[welded[t[k]]] += c;
    }
    mesh.normals.resize(mesh.positions.size());
    int64_t fallback = 0;
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
        const Vec3f& s = sum[welded[i]];
        const float len = s.norm();
        if (len > 0.0f && std::isfinite(len)) {
            mesh.normals[i] = s / len;
        } else {
            mesh.normals[i] = Vec3f(0.0f, 1.0f, 0.0f);
            ++fallback;
        }
    }
    return fallback;
}

void generate_uvs(Mesh& mesh) {
    Eigen::AlignedBox3f box;
    for (const Vec3f& p : mesh.positions) box.extend(p);
    const Vec3f centre = mesh.positions.empty() ? Vec3f(Vec3f::Zero()) : Vec3f(box.center());
    mesh.uvs.resize(mesh.positions.size());
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
        const Vec3f d = mesh.positions[i] - centre;
        const float len = d.norm();
        mesh.uvs[i] = len > 0.0f ? direction_to_equirect(d / len) : Vec2f(0.5f, 0.5f);
    }
}

int64_t generate_tangents(Mesh& mesh) {
    LSF_CHECK_EQ(mesh.normals.size(), mesh.positions.size());
    LSF_CHECK_EQ(mesh.uvs.size(), mesh.positions.size());
    const size_t n = mesh.positions.size();
    std::vector<Vec3f> dpdu(n, Vec3f::Zero()), dpdv(n, Vec3f::Zero());
    for (const Vec3i& t : mesh.triangles) {
        const Vec3f &p0 = mesh.positions[t[0]], &p1 = mesh.positions[t[1]],
                    &p2 = mesh.positions[t[2]];
        const Vec2f &w0 = mesh.uvs[t[0]], &w1 = mesh.uvs[t[1]], &w2 = mesh.uvs[t[2]];
        const Vec3f e1 = p1 - p0, e2 = p2 - p0;
        const Vec2f d1 = w1 - w0, d2 = w2 - w0;
        const float det = d1.x() * d2.y() - d2.x() * d1.y();
        // A triangle with (near) collinear UVs has no defined dP/du: it contributes nothing.
        if (!(std::abs(det) > 1e-12f)) continue;
        const float r = 1.0f / det;
        Vec3f su = (e1 * d2.y() - e2 * d1.y()) * r;  // dP/du
        Vec3f sv = (e2 * d1.x() - e1 * d2.x()) * r;  // dP/dv
        const float lu = su.norm(), lv = sv.norm();
        if (!(lu > 0.0f) || !(lv > 0.0f) || !std::isfinite(lu) || !std::isfinite(lv)) continue;
        su /= lu;
        sv /= lv;
        // Corner-angle weights (as MikkTSpace) make the result independent of how a polygon
        // was split into triangles.
        const float a0 = corner_angle(p0, p1, p2), a1 = corner_angle(p1, p2, p0),
                    a2 = corner_angle(p2, p0, p1);
        const float a[3] = {a0, a1, a2};
        for (int k = 0; k < 3; ++k) {
            dpdu[t[k]] += a[k] * su;
            dpdv[t[k]] += a[k] * sv;
        }
    }
    mesh.tangents.resize(n);
    int64_t fallback = 0;
    for (size_t i = 0; i < n; ++i) {
        const Vec3f& nn = mesh.normals[i];
        Vec3f t = dpdu[i] - nn * nn.dot(dpdu[i]);  // Gram-Schmidt
        const float len = t.norm();
        float w = 1.0f;
        if (len > 1e-6f * std::max(dpdu[i].norm(), 1e-30f) && len > 0.0f) {
            t /= len;
            // b = w n x t must point along -dP/dv (towards the image top, see asset.h).
            w = nn.cross(t).dot(-dpdv[i]) < 0.0f ? -1.0f : 1.0f;
        } else {
            Vec3f b;
            orthonormal_basis(nn, t, b);
            ++fallback;
        }
        mesh.tangents[i] = Vec4f(t.x(), t.y(), t.z(), w);
    }
    return fallback;
}

}  // namespace detail

// ---- material JSON ----

namespace {

const char* const kMaterialTypes[] = {"skin", "jade", "lambert", "ggx"};

}  // namespace

Material material_from_json(const nlohmann::json& j, const Material& base,
                            const std::string& where) {
    JsonObject r(j, where, "an object of lsf material parameters");
    Material m = base;
    r.string("type", m.type);
    if (std::find(std::begin(kMaterialTypes), std::end(kMaterialTypes), m.type) ==
        std::end(kMaterialTypes))
        fail(r.field("type"), "expected one of skin, jade, lambert, ggx, got '{}'", m.type);
    r.vec3("albedo", m.albedo);
    r.number("roughness", m.roughness);
    r.number("ior", m.ior);
    r.vec3("mfp_mm", m.mfp_mm);
    r.boolean("normal_map_directx", m.normal_map_directx);
    // Other tools put their own keys beside ours: warned, not fatal.
    for (const std::string& key : r.unread())
        spdlog::warn("{}: unknown lsf material parameter, ignored", r.field(key));
    validate_material(m, where);
    return m;
}

nlohmann::json material_to_json(const Material& m) {
    return nlohmann::json{{"type", m.type},
                          {"albedo", json::array({m.albedo.x(), m.albedo.y(), m.albedo.z()})},
                          {"roughness", m.roughness},
                          {"ior", m.ior},
                          {"mfp_mm", json::array({m.mfp_mm.x(), m.mfp_mm.y(), m.mfp_mm.z()})},
                          {"normal_map_directx", m.normal_map_directx}};
}

}  // namespace lsf
