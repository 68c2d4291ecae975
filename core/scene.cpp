#include "core/scene.h"

#include "core/envmap.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/procedural_mesh.h"

#include <set>

namespace lsf {
namespace fs = std::filesystem;
using nlohmann::json;

namespace json_field {

std::string join(const std::string& where, const std::string& key) {
    return (where.ends_with(": ") ? where : where + ".") + key;
}

namespace {
const json* find(const json& j, const char* key) {
    auto it = j.find(key);
    return it == j.end() ? nullptr : &*it;
}
// `where` is "<file>: <field path>" or just "<file>: " at the top level.
std::string field(const std::string& where, const char* key) { return join(where, key); }
}  // namespace

float number(const json& j, const char* key, const std::string& where) {
    const json* v = find(j, key);
    if (!v) fail(field(where, key), "missing; expected a number");
    if (!v->is_number()) fail(field(where, key), "expected a number, got {}", v->dump());
    const double d = v->get<double>();
    if (!std::isfinite(d)) fail(field(where, key), "expected a finite number");
    return float(d);
}

float number(const json& j, const char* key, const std::string& where, float def) {
    return find(j, key) ? number(j, key, where) : def;
}

int integer(const json& j, const char* key, const std::string& where, int def) {
    const json* v = find(j, key);
    if (!v) return def;
    if (!v->is_number_integer()) fail(field(where, key), "expected an integer, got {}", v->dump());
    return v->get<int>();
}

Vec3f vec3(const json& j, const char* key, const std::string& where) {
    const json* v = find(j, key);
    if (!v) fail(field(where, key), "missing; expected [x, y, z]");
    if (!v->is_array() || v->size() != 3)
        fail(field(where, key), "expected an array of 3 numbers, got {}", v->dump());
    Vec3f out;
    for (int k = 0; k < 3; ++k) {
        if (!(*v)[k].is_number() || !std::isfinite((*v)[k].get<double>()))
            fail(field(where, key), "expected an array of 3 finite numbers, got {}", v->dump());
        out[k] = (*v)[k].get<float>();
    }
    return out;
}

Vec3f vec3(const json& j, const char* key, const std::string& where, const Vec3f& def) {
    return find(j, key) ? vec3(j, key, where) : def;
}

std::string string(const json& j, const char* key, const std::string& where,
                   const std::string& def) {
    const json* v = find(j, key);
    if (!v) return def;
    if (!v->is_string()) fail(field(where, key), "expected a string, got {}", v->dump());
    return v->get<std::string>();
}

}  // namespace json_field

namespace {

void reject_unknown_keys(const json& j, const std::string& where,
                         const std::set<std::string>& known) {
    for (auto it = j.begin(); it != j.end(); ++it) {
        if (!known.count(it.key())) {
            std::string list;
            for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
            fail(json_field::join(where, it.key()), "unknown field (expected one of: {})", list);
        }
    }
}

fs::path resolve(const fs::path& base, const std::string& p) {
    fs::path path(p);
    return path.is_absolute() || base.empty() ? path : base / path;
}

AssetRef parse_asset(const json& j, const std::string& where, const fs::path& base) {
    AssetRef ref;
    if (j.is_string()) {
        ref.path = resolve(base, j.get<std::string>());
        return ref;
    }
    if (!j.is_object()) fail(where, "expected a file name or {{\"procedural\": ...}}");
    reject_unknown_keys(j, where, {"procedural", "radius", "size", "path"});
    if (j.contains("path")) {
        ref.path = resolve(base, json_field::string(j, "path", where, ""));
        return ref;
    }
    ref.procedural = json_field::string(j, "procedural", where, "");
    static const std::set<std::string> kKinds = {"sphere", "icosphere", "slab", "plane"};
    if (!kKinds.count(ref.procedural))
        fail(where + ".procedural", "expected sphere, icosphere, slab or plane, got \"{}\"",
             ref.procedural);
    ref.radius = json_field::number(j, "radius", where, ref.radius);
    if (!(ref.radius > 0.0f)) fail(where + ".radius", "expected a positive number");
    ref.size = json_field::vec3(j, "size", where, ref.size);
    if (!(ref.size.minCoeff() > 0.0f)) fail(where + ".size", "expected positive extents");
    return ref;
}

HdriRef parse_hdri(const json& j, const std::string& where, const fs::path& base) {
    HdriRef ref;
    if (j.is_string()) {
        ref.path = resolve(base, j.get<std::string>());
        return ref;
    }
    if (!j.is_object())
        fail(where, "expected a file name, {{\"path\": ...}} or {{\"constant\": [r,g,b]}}");
    reject_unknown_keys(j, where, {"path", "constant", "rotation_deg", "scale"});
    if (j.contains("constant")) {
        ref.constant = json_field::vec3(j, "constant", where);
        if (ref.constant->minCoeff() < 0.0f)
            fail(where + ".constant", "expected non-negative radiance");
    } else {
        const std::string p = json_field::string(j, "path", where, "");
        if (p.empty()) fail(where, "needs \"path\" or \"constant\"");
        ref.path = resolve(base, p);
    }
    ref.rotation_deg = json_field::number(j, "rotation_deg", where, 0.0f);
    ref.scale = json_field::number(j, "scale", where, 1.0f);
    if (!(ref.scale >= 0.0f)) fail(where + ".scale", "expected a non-negative number");
    return ref;
}

}  // namespace

MaterialOverride parse_material_override(const json& j, const std::string& where) {
    MaterialOverride o;
    if (!j.is_object()) fail(where, "expected an object");
    reject_unknown_keys(j, where, {"type", "albedo", "roughness", "ior", "mfp_mm"});
    if (j.contains("type")) o.type = json_field::string(j, "type", where, "");
    if (j.contains("albedo")) o.albedo = json_field::vec3(j, "albedo", where);
    if (j.contains("roughness")) o.roughness = json_field::number(j, "roughness", where);
    if (j.contains("ior")) o.ior = json_field::number(j, "ior", where);
    if (j.contains("mfp_mm")) o.mfp_mm = json_field::vec3(j, "mfp_mm", where);
    return o;
}

void apply_material_override(Material& m, const MaterialOverride& o) {
    if (o.type) m.type = *o.type;
    if (o.albedo) m.albedo = *o.albedo;
    if (o.roughness) m.roughness = *o.roughness;
    if (o.ior) m.ior = *o.ior;
    if (o.mfp_mm) m.mfp_mm = *o.mfp_mm;
}

void validate_material(const Material& m, const std::string& where) {
    static const std::set<std::string> kTypes = {"skin", "jade", "lambert", "ggx"};
    if (!kTypes.count(m.type))
        fail(where + ".type", "expected skin, jade, lambert or ggx, got \"{}\"", m.type);
    if (!(m.albedo.minCoeff() >= 0.0f && m.albedo.maxCoeff() <= 1.0f))
        fail(where + ".albedo", "expected values in [0, 1]");
    if (!(m.roughness >= 0.0f && m.roughness <= 1.0f))
        fail(where + ".roughness", "expected a value in [0, 1], got {}", m.roughness);
    if (!(m.ior >= 1.0f && m.ior <= 3.0f))
        fail(where + ".ior", "expected a value in [1, 3], got {}", m.ior);
    if (!(m.mfp_mm.minCoeff() > 0.0f && m.mfp_mm.maxCoeff() < 1e4f))
        fail(where + ".mfp_mm", "expected positive mean free paths in millimetres");
}

SceneDesc parse_scene(const json& j, const std::string& where, const fs::path& base_dir) {
    if (!j.is_object()) fail(where, "expected a JSON object");
    const std::string top = where + ": ";
    reject_unknown_keys(j, top, {"asset", "material", "hdri", "camera"});
    SceneDesc s;
    for (const char* key : {"asset", "hdri", "camera"})
        if (!j.contains(key)) fail(top + key, "missing (required)");
    s.asset = parse_asset(j["asset"], top + "asset", base_dir);
    if (j.contains("material"))
        s.material = parse_material_override(j["material"], top + "material");
    s.hdri = parse_hdri(j["hdri"], top + "hdri", base_dir);
    s.camera = camera_from_json(j["camera"], where, "camera");
    return s;
}

SceneDesc load_scene_file(const fs::path& path) {
    const std::string text = read_file_text(path);
    json j;
    try {
        j = json::parse(text);
    } catch (const json::parse_error& e) {
        fail(path.string(), "invalid JSON: {}", e.what());
    }
    SceneDesc s = parse_scene(j, path.string(), path.parent_path());
    s.file = path;
    return s;
}

json scene_to_json(const SceneDesc& s) {
    json j;
    if (s.asset.procedural.empty()) {
        j["asset"] = s.asset.path.string();
    } else {
        j["asset"] = {{"procedural", s.asset.procedural}};
        if (s.asset.procedural == "sphere")
            j["asset"]["radius"] = s.asset.radius;
        else
            j["asset"]["size"] = {s.asset.size.x(), s.asset.size.y(), s.asset.size.z()};
    }
    json m = json::object();
    if (s.material.type) m["type"] = *s.material.type;
    if (s.material.albedo)
        m["albedo"] = {s.material.albedo->x(), s.material.albedo->y(), s.material.albedo->z()};
    if (s.material.roughness) m["roughness"] = *s.material.roughness;
    if (s.material.ior) m["ior"] = *s.material.ior;
    if (s.material.mfp_mm)
        m["mfp_mm"] = {s.material.mfp_mm->x(), s.material.mfp_mm->y(), s.material.mfp_mm->z()};
    if (!m.empty()) j["material"] = m;
    if (s.hdri.constant)
        j["hdri"] = {
            {"constant", {s.hdri.constant->x(), s.hdri.constant->y(), s.hdri.constant->z()}}};
    else
        j["hdri"] = {{"path", s.hdri.path.string()}};
    j["hdri"]["rotation_deg"] = s.hdri.rotation_deg;
    j["hdri"]["scale"] = s.hdri.scale;
    j["camera"] = camera_to_json(s.camera);
    return j;
}

Asset load_scene_asset(const SceneDesc& s) {
    Asset asset;
    if (!s.asset.procedural.empty()) {
        asset = make_procedural_asset(s.asset.procedural, s.asset.radius, s.asset.size,
                                      "procedural " + s.asset.procedural);
    } else {
        asset = load_asset(s.asset.path);
    }
    apply_material_override(asset.material, s.material);
    const std::string where = s.file.empty() ? std::string("scene") : s.file.string();
    validate_material(asset.material, where + ": material");
    return asset;
}

EnvMap load_scene_environment(const SceneDesc& s, bool strict) {
    EnvMap env;
    if (s.hdri.constant) {
        env = EnvMap::constant(*s.hdri.constant);
    } else {
        ImageLoadOptions opts;
        opts.strict = strict;
        env = EnvMap::load(s.hdri.path, 0.0f, 1.0f, opts);
    }
    env.set_rotation_deg(s.hdri.rotation_deg);
    env.set_scale(s.hdri.scale);
    return env;
}

}  // namespace lsf
