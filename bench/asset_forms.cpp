#include "bench/asset_forms.h"

#include "core/error.h"
#include "core/fs.h"
#include "core/metrics.h"
#include "datasets-synthetic/mesh_simplify.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <map>

namespace lsf::stress {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The asset as load_asset returns it from a plain glTF: what every form is measured against.
Asset read_back(const Asset& a, const fs::path& file) {
    write_gltf(file, a);
    return load_asset(file);
}

void flip_all(Mesh& m) {
    for (Vec3i& t : m.triangles) std::swap(t[1], t[2]);
}

// Drops the triangles below `fraction` of the height: an open neck, as scans are cut.
void cut_bottom(Mesh& m, float fraction) {
    Eigen::AlignedBox3f box;
    for (const Vec3f& p : m.positions) box.extend(p);
    const float y_cut = box.min().y() + fraction * box.sizes().y();
    std::erase_if(m.triangles, [&](const Vec3i& t) {
        return std::min({m.positions[t[0]].y(), m.positions[t[1]].y(), m.positions[t[2]].y()}) <
               y_cut;
    });
}

// Every triangle its own three corners, each rounded differently in the last bit (an exporter
// that writes triangle soup).
Mesh unwelded(const Mesh& m) {
    Mesh out;
    int k = 0;
    for (const Vec3i& t : m.triangles) {
        const int base = int(out.positions.size());
        for (int c = 0; c < 3; ++c, ++k) {
            Vec3f p = m.positions[t[c]];
            p.x() = std::nextafter(p.x(), k % 2 ? 1e30f : -1e30f);
            out.positions.push_back(p);
            out.normals.push_back(m.normals[t[c]]);
            out.uvs.push_back(m.uvs[t[c]]);
            out.tangents.push_back(m.tangents[t[c]]);
        }
        out.triangles.push_back({base, base + 1, base + 2});
    }
    return out;
}

// Positions only: a scan tool's export, no UVs, no normals.
void write_obj_positions(const fs::path& path, const Mesh& m, float scale) {
    std::string text = "# lsf stress: a scan-like export (positions and faces only)\n";
    for (const Vec3f& p : m.positions)
        text +=
            fmt::format("v {:.9g} {:.9g} {:.9g}\n", p.x() * scale, p.y() * scale, p.z() * scale);
    for (const Vec3i& t : m.triangles)
        text += fmt::format("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    atomic_write_text(path, text);
}

// The mesh with exactly equal positions merged (UV seams closed), simplified to `triangles`.
Mesh coarse_copy(const Mesh& m, int64_t triangles) {
    data::IsoMesh iso;
    std::map<std::tuple<float, float, float>, int> index;
    std::vector<int> remap(m.positions.size());
    for (size_t i = 0; i < m.positions.size(); ++i) {
        const Vec3f& p = m.positions[i];
        const auto [it, fresh] =
            index.emplace(std::tuple{p.x(), p.y(), p.z()}, int(iso.positions.size()));
        if (fresh) iso.positions.push_back(p);
        remap[i] = it->second;
    }
    for (const Vec3i& t : m.triangles)
        iso.triangles.push_back({remap[size_t(t[0])], remap[size_t(t[1])], remap[size_t(t[2])]});
    data::SimplifyOptions so;
    so.target_triangles = triangles;
    data::simplify_mesh(iso, so);
    Mesh out;
    out.positions = iso.positions;
    out.triangles = iso.triangles;
    return out;
}

Asset with_mesh(const Asset& like, Mesh mesh, bool textures) {
    Asset a;
    a.material = like.material;
    a.mesh = std::move(mesh);
    if (textures) {
        a.albedo_map = like.albedo_map;
        a.normal_map = like.normal_map;
        a.metallic_roughness_map = like.metallic_roughness_map;
    }
    return a;
}

}  // namespace

std::vector<AssetForm> asset_forms(const Asset& clean, const fs::path& dir,
                                   int64_t coarse_triangles) {
    fs::create_directories(dir);
    LSF_CHECK(!clean.mesh.uvs.empty() && !clean.mesh.normals.empty());
    std::vector<AssetForm> forms;
    const Asset expected = read_back(clean, dir / "clean.glb");
    auto add = [&](std::string name, std::string description, fs::path file, Asset exp,
                   double min_psnr, AssetLoadOptions load = {}) {
        forms.push_back({std::move(name), std::move(description), std::move(file), load,
                         std::move(exp), min_psnr});
    };

    {  // Clockwise, normals still outward (the usual exporter mistake).
        Asset a = clean;
        flip_all(a.mesh);
        write_gltf(dir / "clockwise.glb", a);
        add("clockwise", "every triangle wound clockwise, normals outward", dir / "clockwise.glb",
            expected, 60.0);
    }
    {  // Inside out entirely: winding and normals.
        Asset a = clean;
        flip_all(a.mesh);
        for (Vec3f& n : a.mesh.normals) n = -n;
        write_gltf(dir / "inside_out.glb", a);
        add("inside_out", "wound clockwise with inward normals", dir / "inside_out.glb", expected,
            60.0);
    }
    {  // Mixed: every third triangle the other way (patches merged by a scan tool).
        Asset a = clean;
        for (size_t i = 0; i < a.mesh.triangles.size(); i += 3)
            std::swap(a.mesh.triangles[i][1], a.mesh.triangles[i][2]);
        write_gltf(dir / "mixed.glb", a);
        add("mixed_winding", "every third triangle wound the other way", dir / "mixed.glb",
            expected, 60.0);
    }
    {  // Open neck, clockwise: no signed volume, only ray parity can tell.
        Asset cut = clean;
        cut_bottom(cut.mesh, 0.08f);
        Asset a = cut;
        flip_all(a.mesh);
        write_gltf(dir / "open_clockwise.glb", a);
        add("open_neck_clockwise", "neck cut open (lowest 8%), wound clockwise",
            dir / "open_clockwise.glb", read_back(cut, dir / "open_clean.glb"), 60.0);
    }
    {  // Triangle soup.
        write_gltf(dir / "unwelded.glb", with_mesh(clean, unwelded(clean.mesh), true));
        add("unwelded", "every triangle its own corners (last-bit rounding apart)",
            dir / "unwelded.glb", expected, 45.0);
    }
    {  // Centimetres, told.
        Asset a = clean;
        for (Vec3f& p : a.mesh.positions) p *= 100.0f;
        write_gltf(dir / "centimetres.glb", a);
        add("centimetres", "positions in cm, loaded with units cm", dir / "centimetres.glb",
            expected, 50.0, {.units = LengthUnit::Centimeter});
    }
    {
        write_gltf(dir / "draco.glb", clean, {.draco = true});
        add("draco", "KHR_draco_mesh_compression .glb", dir / "draco.glb", expected, 35.0);
        write_gltf(dir / "quantized.gltf", clean, {.quantize = true});
        add("quantized", "KHR_mesh_quantization (16-bit positions, 8-bit normals)",
            dir / "quantized.gltf", expected, 35.0);
    }
    {  // Node transform: the mesh stored rotated and scaled, the node undoing it.
        const Eigen::Quaternionf q(Eigen::AngleAxisf(0.7f, Vec3f(0.3f, 1.0f, 0.2f).normalized()));
        const float s = 40.0f;
        Asset a = clean;
        for (Vec3f& p : a.mesh.positions) p = q.conjugate() * p / s;
        for (Vec3f& n : a.mesh.normals) n = q.conjugate() * n;
        for (Vec4f& t : a.mesh.tangents) t.head<3>() = q.conjugate() * Vec3f(t.head<3>());
        write_gltf(dir / "node.gltf", a);
        json j = json::parse(read_file_text(dir / "node.gltf"));
        j["nodes"] = json::array({json{{"children", {1}}, {"scale", {s, s, s}}},
                                  json{{"mesh", 0}, {"rotation", {q.x(), q.y(), q.z(), q.w()}}}});
        atomic_write_text(dir / "node.gltf", j.dump(1));
        add("node_transform", "mesh under a rotated node, scaled by its parent", dir / "node.gltf",
            expected, 50.0);
    }
    {  // A coarse scan: decimated, open, clockwise, no UVs or normals, OBJ in millimetres.
        Asset coarse = with_mesh(clean, coarse_copy(clean.mesh, coarse_triangles), false);
        cut_bottom(coarse.mesh, 0.08f);
        AssetReport report;
        Asset ref = coarse;
        ref.material = Material{};  // an OBJ without a .mtl gets lsf's defaults
        finalize_mesh(ref.mesh, report, "coarse scan");  // smooth normals, spherical UVs
        Mesh scan = coarse.mesh;
        flip_all(scan);
        write_obj_positions(dir / "scan.obj", scan, 1000.0f);
        add("coarse_scan",
            fmt::format("{} triangles, neck open, clockwise, no UVs or normals, OBJ in mm",
                        scan.triangle_count()),
            dir / "scan.obj", read_back(ref, dir / "scan_clean.glb"), 45.0,
            {.units = LengthUnit::Millimeter});
    }
    return forms;
}

Camera asset_form_camera(const Asset& a, int size) {
    const Eigen::AlignedBox3f b = a.bounds();
    Camera c;
    c.look_at = b.center();
    c.position = c.look_at + Vec3f(0.25f, 0.05f, 1.0f).normalized() * 4.2f * b.sizes().maxCoeff();
    c.fov_y_deg = 16.0f;
    c.width = c.height = size;
    return c;
}

FormComparison compare_renders(const Image& test, const Image& reference) {
    LSF_CHECK(test.width == reference.width && test.height == reference.height);
    LSF_CHECK(test.channels == 4 && reference.channels >= 3);
    std::vector<uint8_t> mask(size_t(test.width) * test.height, 0);
    const size_t rc = size_t(reference.channels);
    for (size_t i = 0; i < mask.size(); ++i)
        mask[i] = test.pixels[i * 4 + 3] > 0.5f && (rc < 4 || reference.pixels[i * rc + 3] > 0.5f);
    const ImageMetrics m = compare_images(test, reference, mask);
    return {m.psnr, m.mean_ratio, m.pixels};
}

}  // namespace lsf::stress
