// `lsf info FILE [--json]`: describes an HDRI (size, energy, SkyDome) or an asset (geometry,
// validation counts, textures, material).
#include "cli/command.h"
#include "model/weights_file.h"
#include "core/asset.h"
#include "core/envmap.h"
#include "core/error.h"
#include "core/skydome.h"
#include "datasets-synthetic/dataset.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>

namespace lsf::cli {
namespace info_cmd {
namespace fs = std::filesystem;
using nlohmann::json;

struct InfoOptions {
    std::string path;
    bool json = false;
    bool strict = false;
    int candidates = 800;
    std::string units = "m";
};

std::string lower_ext(const fs::path& p) {
    std::string e = p.extension().string();
    for (char& c : e) c = char(std::tolower(c));
    return e;
}

bool is_image_ext(const std::string& e) {
    return e == ".exr" || e == ".hdr" || e == ".png" || e == ".jpg" || e == ".jpeg" ||
           e == ".tif" || e == ".tiff" || e == ".pfm";
}

bool is_asset_ext(const std::string& e) {
    return e == ".gltf" || e == ".glb" || e == ".obj" || e == ".off";
}

json vec_json(const Vec3d& v) { return {v.x(), v.y(), v.z()}; }
json vec_json(const Vec3f& v) { return {v.x(), v.y(), v.z()}; }

json describe_hdri(const InfoOptions& o) {
    ImageLoadOptions load;
    load.strict = o.strict;
    ImageLoadReport report;
    EnvMap env = EnvMap::load(o.path, 0.0f, 1.0f, load, &report);
    SkyDomeSettings settings;
    settings.candidates = o.candidates;
    const LightSet lights = build_skydome(env, settings);
    json j;
    j["kind"] = "hdri";
    j["path"] = o.path;
    j["width"] = env.width();
    j["height"] = env.height();
    j["format"] = report.source_format;
    j["pixel_type"] = report.source_type;
    j["channels"] = report.source_channels;
    j["aspect_ok"] = env.width() == 2 * env.height();
    j["energy"] = vec_json(env.energy());
    j["energy_luminance"] = lights.stats.total_energy;
    j["sanitized_pixels"] = report.sanitized_pixels();
    j["nonfinite_pixels"] = report.nonfinite_pixels;
    j["negative_pixels"] = report.negative_pixels;
    j["saturated_pixels"] = report.saturated_pixels;
    j["sanitized"] = report.summary();
    j["skydome"] = lights.stats.to_json();
    j["skydome"]["kept_energy_fraction"] = lights.stats.kept_fraction;
    j["skydome"]["clipped_energy_fraction"] = lights.stats.clipped_fraction;
    j["skydome"]["residual_energy_fraction"] = lights.stats.residual_fraction;
    j["skydome"]["kept_lights"] = lights.stats.kept_lights;
    j["skydome"]["settings"] = settings.to_json();
    return j;
}

json describe_asset(const InfoOptions& o) {
    const Asset a = load_asset(o.path, {.units = parse_length_unit(o.units, "--units")});
    json j;
    j["kind"] = "asset";
    j["path"] = o.path;
    j["vertices"] = a.mesh.vertex_count();
    j["triangles"] = a.mesh.triangle_count();
    j["dropped_degenerate_triangles"] = a.report.dropped_degenerate_triangles;
    j["dropped_nonfinite_triangles"] = a.report.dropped_nonfinite_triangles;
    j["removed_nonfinite_vertices"] = a.report.removed_nonfinite_vertices;
    j["welded_vertices"] = a.report.welded_vertices;
    j["unused_vertices"] = a.report.unused_vertices;
    j["open_boundary_edges"] = a.report.open_boundary_edges;
    j["non_manifold_edges"] = a.report.non_manifold_edges;
    j["closed"] = a.is_closed();
    j["orientation"] = {{"components", a.report.components},
                        {"mended_triangles", a.report.mended_triangles},
                        {"turned_components", a.report.turned_components},
                        {"cavities", a.report.cavities},
                        {"negated_normals", a.report.negated_normals}};
    j["generated"] = {{"normals", a.report.generated_normals},
                      {"uvs", a.report.generated_uvs},
                      {"tangents", a.report.generated_tangents}};
    const auto b = a.bounds();
    j["bounds"] = {{"min", vec_json(Vec3f(b.min()))}, {"max", vec_json(Vec3f(b.max()))}};
    j["size_m"] = vec_json(Vec3f(b.sizes()));
    json tex = json::object();
    auto add_tex = [&](const char* name, const std::optional<Image>& img) {
        if (img) tex[name] = {{"width", img->width}, {"height", img->height}};
    };
    add_tex("albedo", a.albedo_map);
    add_tex("normal", a.normal_map);
    add_tex("metallic_roughness", a.metallic_roughness_map);
    j["textures"] = tex;
    j["material"] = material_to_json(a.material);
    j["warnings"] = a.report.warnings;
    return j;
}

void print_human(const json& j) {
    if (j["kind"] == "dataset") {
        std::cout << j["path"].get<std::string>() << ": dataset (preset "
                  << j["preset"].get<std::string>() << ")\n";
        std::cout << "  " << j["assets"] << " assets, " << j["hdris"] << " HDRIs, " << j["views"]
                  << " views, " << j["images"] << " images, "
                  << fmt::format("{:.1f}", j["total_render_seconds"].get<double>())
                  << " s of path tracing\n";
        for (auto it = j["splits"].begin(); it != j["splits"].end(); ++it)
            std::cout << fmt::format("  {:<11} {:>4} images at {} spp\n", it.key(),
                                     (*it)["images"].get<int>(), (*it)["spp"].get<int>());
        return;
    }
    if (j["kind"] == "hdri") {
        std::cout << j["path"].get<std::string>() << ": HDRI " << j["width"] << " x " << j["height"]
                  << " (" << j["format"].get<std::string>() << ", "
                  << j["pixel_type"].get<std::string>() << ")\n";
        if (!j["aspect_ok"].get<bool>())
            std::cout << "  warning: not 2:1 (equirectangular maps are 2:1)\n";
        std::cout << "  energy (integral of L over the sphere): " << j["energy"].dump() << "\n";
        std::cout << "  sanitised pixels: " << j["sanitized_pixels"];
        if (j["sanitized_pixels"].get<int64_t>() > 0)
            std::cout << " (" << j["sanitized"].get<std::string>() << ")";
        std::cout << "\n";
        const json& s = j["skydome"];
        std::cout << "  SkyDome: " << s["candidates"] << " candidates, " << s["kept_lights"]
                  << " kept lights\n";
        std::cout << fmt::format(
            "    energy in lights {:.4f}, clipped {:.4f}, residual SH {:.4f}\n",
            s["kept_energy_fraction"].get<double>(), s["clipped_energy_fraction"].get<double>(),
            s["residual_energy_fraction"].get<double>());
        return;
    }
    if (j["kind"] == "weights") {
        std::cout << j["path"].get<std::string>() << ": lsf weights file, format version "
                  << j["format_version"] << ", " << j["bytes"] << " bytes, checksum "
                  << j["checksum_fnv1a64"].get<std::string>() << "\n";
        std::cout << "  " << j["parameters"] << " parameters in " << j["tensors"].size()
                  << " tensors\n";
        for (const json& n : j["networks"])
            std::cout << "  " << n["name"].get<std::string>() << ": " << n["widths"].dump() << " "
                      << n["activation"].get<std::string>() << " -> "
                      << n["output_activation"].get<std::string>() << "\n";
        std::cout << "  model config version " << j["model"].value("version", 0) << ", terms "
                  << j["model"]["terms"].dump() << "\n";
        if (j["model"].contains("diffusion"))
            std::cout << "  diffusion " << j["model"]["diffusion"].dump() << "\n";
        if (j.contains("producer") && j["producer"].is_object()) {
            const json& pr = j["producer"];
            std::cout << "  producer " << pr.value("producer", std::string("?")) << ", run "
                      << pr.value("run", std::string("?")) << ", step "
                      << pr.value("step", int64_t(0)) << "\n";
        }
        return;
    }
    std::cout << j["path"].get<std::string>() << ": asset\n";
    std::cout << "  vertices " << j["vertices"] << ", triangles " << j["triangles"]
              << ", dropped degenerate " << j["dropped_degenerate_triangles"]
              << ", dropped for NaN / Inf vertices " << j["dropped_nonfinite_triangles"] << "\n";
    std::cout << "  open boundary edges " << j["open_boundary_edges"] << ", non-manifold edges "
              << j["non_manifold_edges"] << (j["closed"].get<bool>() ? " (closed)" : " (open)")
              << "\n";
    const json& orient = j["orientation"];
    std::cout << "  components " << orient["components"] << ", winding mended on "
              << orient["mended_triangles"] << " triangles, turned right side out "
              << orient["turned_components"] << ", normals negated " << orient["negated_normals"]
              << "\n";
    std::cout << "  size (m) " << j["size_m"].dump() << "\n";
    std::cout << "  textures " << j["textures"].dump() << "\n";
    std::cout << "  material " << j["material"].dump() << "\n";
}

int run(const InfoOptions& o) {
    const fs::path p(o.path);
    if (!fs::exists(p)) fail(o.path, "file not found");
    const std::string ext = lower_ext(p);
    json j;
    if (fs::is_directory(p))
        j = data::describe_dataset(data::load_dataset(p));
    else if (is_image_ext(ext))
        j = describe_hdri(o);
    else if (is_asset_ext(ext))
        j = describe_asset(o);
    else if (ext == ".lsfw") {
        j = describe_weights_file(read_weights_file(p));
        j["path"] = o.path;
    } else
        fail(o.path,
             "unknown file type '{}' (expected an HDRI .exr/.hdr/.png/.jpg, an asset "
             ".gltf/.glb/.obj/.off or a weights file .lsfw)",
             ext);
    if (o.json)
        std::cout << j.dump(2) << "\n";
    else
        print_human(j);
    return 0;
}

Registrar reg(
    "info", "Describe an HDRI, an asset, a weights file or a dataset folder", [](CLI::App& app) {
        auto o = std::make_shared<InfoOptions>();
        app.add_option(
               "path", o->path,
               "HDRI (.exr, .hdr, ...), asset (.gltf, .glb, .obj, .off), weights file (.lsfw) or "
               "dataset folder")
            ->required();
        app.add_flag("--json", o->json, "Print one JSON object on stdout");
        app.add_flag("--strict", o->strict,
                     "Reject HDRIs with NaN, Inf, negative or overflowing pixels");
        app.add_option("--candidates", o->candidates, "SkyDome candidate directions")
            ->check(CLI::Range(1, 100000));
        app.add_option("--units", o->units,
                       "Length unit of an OBJ / OFF asset's positions: m, cm, mm or in")
            ->capture_default_str();
        return [o]() { return run(*o); };
    });

}  // namespace info_cmd
}  // namespace lsf::cli
