#include "core/scene.h"

#include "core/envmap.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/json.h"
#include "core/procedural_mesh.h"

#include <set>
#include <type_traits>

namespace lsf {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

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
    JsonObject r(j, where, "a file name or {\"procedural\": ...}");
    if (r.get("path")) {
        std::string p;
        r.string("path", p);
        ref.path = resolve(base, p);
        std::string units = unit_name(ref.units);
        r.string("units", units);
        ref.units = parse_length_unit(units, r.field("units"));
        r.finish();
        return ref;
    }
    r.known_keys({"path", "procedural", "radius", "size"});
    r.string("procedural", ref.procedural, kRequired);
    static const std::set<std::string> kKinds = {"sphere", "icosphere", "slab", "plane"};
    require_field(kKinds.count(ref.procedural) > 0, where, "procedural",
                  "sphere, icosphere, slab or plane", ref.procedural);
    r.number("radius", ref.radius);
    require_field(ref.radius > 0.0f, where, "radius", "a positive number", ref.radius);
    r.vec3("size", ref.size);
    require_field(ref.size.minCoeff() > 0.0f, where, "size", "positive extents",
                  ref.size.minCoeff());
    r.finish();
    return ref;
}

HdriRef parse_hdri(const json& j, const std::string& where, const fs::path& base) {
    HdriRef ref;
    if (j.is_string()) {
        ref.path = resolve(base, j.get<std::string>());
        return ref;
    }
    JsonObject r(j, where, "a file name, {\"path\": ...} or {\"constant\": [r,g,b]}");
    if (r.get("constant")) {
        Vec3f c = Vec3f::Zero();
        r.vec3("constant", c);
        require_field(c.minCoeff() >= 0.0f, where, "constant", "non-negative radiance",
                      c.minCoeff());
        ref.constant = c;
    } else {
        std::string p;
        r.string("path", p);
        if (p.empty()) fail(json_object_path(where), "needs \"path\" or \"constant\"");
        ref.path = resolve(base, p);
    }
    r.number("rotation_deg", ref.rotation_deg);
    r.number("scale", ref.scale);
    require_field(ref.scale >= 0.0f, where, "scale", "a non-negative number", ref.scale);
    r.finish();
    return ref;
}

template <typename T>
void optional_field(JsonObject& r, std::string_view key, std::optional<T>& out) {
    if (!r.get(key)) return;
    T v{};
    if constexpr (std::is_same_v<T, Vec3f>)
        r.vec3(key, v);
    else if constexpr (std::is_same_v<T, std::string>)
        r.string(key, v);
    else
        r.number(key, v);
    out = v;
}

}  // namespace

MaterialOverride parse_material_override(const json& j, const std::string& where) {
    MaterialOverride o;
    JsonObject r(j, where, "an object of material parameters");
    optional_field(r, "type", o.type);
    optional_field(r, "albedo", o.albedo);
    optional_field(r, "roughness", o.roughness);
    optional_field(r, "ior", o.ior);
    optional_field(r, "mfp_mm", o.mfp_mm);
    r.finish();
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
    require_field(kTypes.count(m.type) > 0, where, "type", "skin, jade, lambert or ggx", m.type);
    require_field(m.albedo.minCoeff() >= 0.0f && m.albedo.maxCoeff() <= 1.0f, where, "albedo",
                  "values in [0, 1]",
                  fmt::format("[{}, {}, {}]", m.albedo.x(), m.albedo.y(), m.albedo.z()));
    require_field(m.roughness >= 0.0f && m.roughness <= 1.0f, where, "roughness",
                  "a value in [0, 1]", m.roughness);
    require_field(m.ior >= 1.0f && m.ior <= 3.0f, where, "ior", "a value in [1, 3]", m.ior);
    require_field(m.mfp_mm.minCoeff() > 0.0f && m.mfp_mm.maxCoeff() < 1e4f, where, "mfp_mm",
                  "positive mean free paths in millimetres (below 10 m)",
                  fmt::format("[{}, {}, {}]", m.mfp_mm.x(), m.mfp_mm.y(), m.mfp_mm.z()));
}

SceneDesc parse_scene(const json& j, const std::string& where, const fs::path& base_dir) {
    const std::string top = where + ":";
    JsonObject r(j, top, "a JSON object (a scene)");
    r.known_keys({"asset", "material", "hdri", "camera"});
    SceneDesc s;
    s.asset = parse_asset(r.require("asset"), r.field("asset"), base_dir);
    if (const json* m = r.get("material"))
        s.material = parse_material_override(*m, r.field("material"));
    s.hdri = parse_hdri(r.require("hdri"), r.field("hdri"), base_dir);
    s.camera = camera_from_json(r.require("camera"), where, "camera");
    r.finish();
    return s;
}

SceneDesc load_scene_file(const fs::path& path) {
    SceneDesc s = parse_scene(read_json_file(path), path.string(), path.parent_path());
    s.file = path;
    return s;
}

json scene_to_json(const SceneDesc& s) {
    json j;
    if (s.asset.procedural.empty()) {
        j["asset"] = s.asset.path.string();
        if (s.asset.units != LengthUnit::Meter)
            j["asset"] = {{"path", s.asset.path.string()}, {"units", unit_name(s.asset.units)}};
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
        asset = load_asset(s.asset.path, AssetLoadOptions{.units = s.asset.units});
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
