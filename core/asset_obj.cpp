// Wavefront OBJ reader (tinyobjloader). Polygons are fan-triangulated here rather than by
// tinyobjloader, so every index is range-checked before any position is touched. Per-corner
// attributes are de-indexed into one vertex per unique (v, vt, vn) triple. OBJ texture
// coordinates have v = 0 at the image bottom; they are flipped to the glTF convention.
#include "core/asset.h"

#include "core/asset_internal.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/limits.h"

#include <spdlog/spdlog.h>
#include <tiny_obj_loader.h>

#include <algorithm>
#include <map>
#include <sstream>
#include <unordered_map>

namespace lsf::detail {
namespace fs = std::filesystem;

namespace {

struct CornerKey {
    int v, vt, vn;
    bool operator==(const CornerKey& o) const { return v == o.v && vt == o.vt && vn == o.vn; }
};
struct CornerKeyHash {
    size_t operator()(const CornerKey& k) const {
        uint64_t h = uint64_t(uint32_t(k.v)) * 0x9E3779B97F4A7C15ull;
        h ^= (uint64_t(uint32_t(k.vt)) + (h << 6) + (h >> 2)) * 0xBF58476D1CE4E5B9ull;
        h ^= (uint64_t(uint32_t(k.vn)) + (h << 6) + (h >> 2)) * 0x94D049BB133111EBull;
        return size_t(h ^ (h >> 29));
    }
};

std::string one_line(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    for (char& c : s)
        if (c == '\n') c = ';';
    return s;
}

// The MTL files an OBJ names with "mtllib", resolved against the OBJ's folder and read by
// read_file_text (a regular file of bounded size), so a name in an untrusted file cannot make
// the parser read a FIFO or a device (tinyobjloader's own reader would, line by line, forever).
class MtlReader : public tinyobj::MaterialReader {
public:
    explicit MtlReader(fs::path dir) : dir_(std::move(dir)) {}
    bool operator()(const std::string& name, std::vector<tinyobj::material_t>* materials,
                    std::map<std::string, int>* ids, std::string* warn, std::string* err) override {
        std::string portable = name;  // exporters on Windows write backslashes
        std::replace(portable.begin(), portable.end(), '\\', '/');
        std::string text;
        try {
            text = read_file_text(dir_ / portable);
        } catch (const Error& e) {
            if (warn) *warn += fmt::format("material file not read: {}\n", e.what());
            return false;
        }
        std::istringstream in(text);
        tinyobj::LoadMtl(ids, materials, &in, warn, err);
        return true;
    }

private:
    fs::path dir_;
};

Image load_obj_texture(const fs::path& obj, const fs::path& dir, const std::string& name,
                       const std::string& slot, const std::string& material, bool srgb) {
    std::string portable = name;  // exporters on Windows write backslashes
    std::replace(portable.begin(), portable.end(), '\\', '/');
    const fs::path p = dir / portable;
    if (!fs::exists(p))
        fail(obj.string(), "{} texture: image file '{}' not found (material '{}', looked for {})",
             slot, name, material, p.string());
    ImageLoadOptions options;
    options.linearize_8bit = srgb;
    return load_image(p, options);
}

}  // namespace

Asset load_obj(const fs::path& path) {
    const std::string file = path.string();
    std::istringstream text(read_file_text(path));
    MtlReader mtl(path.parent_path());
    tinyobj::attrib_t attrib;
    std::vector<tinyobj::shape_t> shapes;
    std::vector<tinyobj::material_t> materials;
    std::string warn, err;
    if (!tinyobj::LoadObj(&attrib, &shapes, &materials, &warn, &err, &text, &mtl,
                          /*triangulate=*/false, /*default_vcols_fallback=*/false))
        fail(file, "cannot parse OBJ: {}", one_line(err));
    if (!warn.empty()) spdlog::warn("{}: {}", file, one_line(warn));
    // Each record's memory is the parser's, proportional to the text; the caps bound the mesh.
    if (attrib.vertices.size() / 3 > size_t(kMaxVertices))
        fail(file, "{} vertices exceed the limit of {}", attrib.vertices.size() / 3, kMaxVertices);
    const int nv = int(attrib.vertices.size() / 3);
    const int nn = int(std::min(attrib.normals.size() / 3, size_t(kMaxVertices)));
    const int nt = int(std::min(attrib.texcoords.size() / 2, size_t(kMaxVertices)));

    // An attribute is used only if every corner has one; otherwise it is generated.
    bool all_vn = true, all_vt = true;
    for (const auto& shape : shapes)
        for (const auto& idx : shape.mesh.indices) {
            all_vn &= idx.normal_index >= 0;
            all_vt &= idx.texcoord_index >= 0;
        }

    Asset asset;
    Mesh& mesh = asset.mesh;
    std::unordered_map<CornerKey, int, CornerKeyHash> unique;
    int64_t face = 0;
    int first_material = -1;
    for (const auto& shape : shapes) {
        size_t offset = 0;
        for (size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f, ++face) {
            const int fv = int(shape.mesh.num_face_vertices[f]);
            if (offset + fv > shape.mesh.indices.size())
                fail(file, "face {} (shape '{}'): corner indices missing", face, shape.name);
            if (first_material < 0 && f < shape.mesh.material_ids.size())
                first_material = shape.mesh.material_ids[f];
            std::vector<int> corner(fv);
            for (int c = 0; c < fv; ++c) {
                const tinyobj::index_t& idx = shape.mesh.indices[offset + c];
                if (idx.vertex_index < 0 || idx.vertex_index >= nv)
                    fail(file, "face {} (shape '{}'): vertex index {} out of range ({} vertices)",
                         face, shape.name, idx.vertex_index + 1, nv);
                if (all_vt && idx.texcoord_index >= nt)
                    fail(file,
                         "face {} (shape '{}'): texture coordinate index {} out of range ({} vt)",
                         face, shape.name, idx.texcoord_index + 1, nt);
                if (all_vn && idx.normal_index >= nn)
                    fail(file, "face {} (shape '{}'): normal index {} out of range ({} vn)", face,
                         shape.name, idx.normal_index + 1, nn);
                const CornerKey key{idx.vertex_index, all_vt ? idx.texcoord_index : -1,
                                    all_vn ? idx.normal_index : -1};
                auto [it, inserted] = unique.emplace(key, int(mesh.positions.size()));
                if (inserted) {
                    const float* p = &attrib.vertices[3 * size_t(key.v)];
                    mesh.positions.emplace_back(p[0], p[1], p[2]);
                    if (all_vt) {
                        const float* t = &attrib.texcoords[2 * size_t(key.vt)];
                        mesh.uvs.emplace_back(t[0], 1.0f - t[1]);
                    }
                    if (all_vn) {
                        const float* n = &attrib.normals[3 * size_t(key.vn)];
                        mesh.normals.emplace_back(n[0], n[1], n[2]);
                    }
                }
                corner[c] = it->second;
            }
            if (fv < 3)
                fail(file, "face {} (shape '{}'): {} corners, expected at least 3", face,
                     shape.name, fv);
            for (int c = 1; c + 1 < fv; ++c)
                mesh.triangles.emplace_back(corner[0], corner[c], corner[c + 1]);
            offset += fv;
        }
    }
    if (mesh.triangles.empty()) fail(file, "no faces");

    // Material: the first face's. OBJ's Kd multiplies map_Kd, as glTF's baseColorFactor does.
    if (first_material >= 0 && size_t(first_material) < materials.size()) {
        const tinyobj::material_t& mat = materials[first_material];
        for (int k = 0; k < 3; ++k) {
            if (!(mat.diffuse[k] >= 0.0f && mat.diffuse[k] <= 1.0f))
                spdlog::warn("{}: material '{}' Kd[{}] = {} clamped to [0, 1]", file, mat.name, k,
                             mat.diffuse[k]);
            asset.material.albedo[k] =
                std::clamp(std::isfinite(mat.diffuse[k]) ? mat.diffuse[k] : 1.0f, 0.0f, 1.0f);
        }
        const fs::path dir = path.parent_path();
        if (!mat.diffuse_texname.empty())
            asset.albedo_map =
                load_obj_texture(path, dir, mat.diffuse_texname, "albedo (map_Kd)", mat.name, true);
        if (!mat.normal_texname.empty())
            asset.normal_map =
                load_obj_texture(path, dir, mat.normal_texname, "normal (norm)", mat.name, false);
    }
    return asset;
}

}  // namespace lsf::detail
