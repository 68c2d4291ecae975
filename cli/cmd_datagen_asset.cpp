// `lsf datagen asset --seed S --out head.glb [--kind head|jade] [--texture-size N]
//                    [--cell-mm C] [--triangles T] [--no-roughness-map] [--json]`:
// a seeded procedural asset written as glTF 2.0 (datasets-synthetic/procedural_head.h,
// procedural_jade.h).
#include "cli/command.h"
#include "core/asset.h"
#include "core/error.h"
#include "datasets-synthetic/procedural_head.h"
#include "datasets-synthetic/procedural_jade.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>

namespace datagen_asset_cmd {

struct Opts {
    uint64_t seed = 0;
    std::string kind = "head";
    std::string out;
    int texture_size = 1024;
    std::optional<float> cell_mm;
    std::optional<int64_t> triangles;
    bool no_roughness_map = false;
    bool json = false;
    float monk = 0.0f;
};

nlohmann::json vec(const lsf::Vec3f& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

int run(const Opts& o) {
    namespace fs = std::filesystem;
    const fs::path out(o.out);
    std::string ext = out.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (ext != ".glb" && ext != ".gltf")
        lsf::fail(o.out, "--out: expected a .glb or .gltf file name");
    const auto t0 = std::chrono::steady_clock::now();
    lsf::Asset asset;
    lsf::data::SdfAssetStats stats;
    if (o.kind == "head") {
        lsf::data::HeadOptions h;
        h.seed = o.seed;
        h.texture_size = o.texture_size;
        if (o.cell_mm) h.cell_mm = *o.cell_mm;
        if (o.triangles) h.target_triangles = *o.triangles;
        h.roughness_map = !o.no_roughness_map;
        h.monk_level = o.monk;
        auto head = lsf::data::make_procedural_head(h);
        asset = std::move(head.asset);
        stats = head.stats;
    } else if (o.kind == "jade") {
        lsf::data::JadeOptions j;
        j.seed = o.seed;
        j.texture_size = o.texture_size;
        if (o.cell_mm) j.cell_mm = *o.cell_mm;
        if (o.triangles) j.target_triangles = *o.triangles;
        j.roughness_map = !o.no_roughness_map;
        auto jade = lsf::data::make_procedural_jade(j);
        asset = std::move(jade.asset);
        stats = jade.stats;
    } else {
        lsf::fail("--kind", "unknown asset kind '{}' (expected head or jade)", o.kind);
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (out.has_parent_path()) fs::create_directories(out.parent_path());
    lsf::write_gltf(out, asset);

    const Eigen::AlignedBox3f box = asset.bounds();
    spdlog::info(
        "{}: {} seed {}: {} vertices, {} triangles, {} UV charts, {}^2 maps, "
        "{:.3f} m tall, generated in {:.2f}s",
        o.out, o.kind, o.seed, asset.mesh.vertex_count(), asset.mesh.triangle_count(), stats.charts,
        o.texture_size, box.sizes().y(), seconds);
    if (o.json) {
        const lsf::Material& m = asset.material;
        nlohmann::json j = {{"out", o.out},
                            {"kind", o.kind},
                            {"seed", o.seed},
                            {"vertices", asset.mesh.vertex_count()},
                            {"triangles", asset.mesh.triangle_count()},
                            {"open_boundary_edges", asset.report.open_boundary_edges},
                            {"uv_charts", stats.charts},
                            {"uv_used_fraction", stats.uv_used_fraction},
                            {"texture_size", o.texture_size},
                            {"bounds_min", vec(box.min())},
                            {"bounds_max", vec(box.max())},
                            {"material",
                             {{"type", m.type},
                              {"roughness", m.roughness},
                              {"ior", m.ior},
                              {"mfp_mm", vec(m.mfp_mm)}}},
                            {"seconds", seconds},
                            {"seconds_mesh", stats.seconds_mesh},
                            {"seconds_atlas", stats.seconds_atlas},
                            {"seconds_bake", stats.seconds_bake}};
        fmt::print("{}\n", j.dump());
    }
    return 0;
}

lsf::cli::Registrar reg(
    "datagen asset",
    "Seeded procedural asset as glTF 2.0: a closed, life-sized, textured head (default) or a "
    "translucent jade carving",
    [](CLI::App& app) {
        auto o = std::make_shared<Opts>();
        app.add_option("--seed", o->seed, "Random seed: the same seed gives the same asset");
        app.add_option("--kind", o->kind, "head (skin, ~0.27 m tall, face towards +Z) or jade")
            ->check(CLI::IsMember({"head", "jade"}));
        app.add_option("--out", o->out, "Output file, .glb (textures embedded) or .gltf")
            ->required();
        app.add_option("--texture-size", o->texture_size,
                       "Albedo / normal / roughness map size in texels (square, 64..8192)")
            ->check(CLI::Range(64, 8192));
        app.add_option("--cell-mm", o->cell_mm,
                       "Marching-cubes grid spacing in mm (head 1.5, jade 1.0); finer = slower")
            ->check(CLI::Range(0.5, 8.0));
        app.add_option("--triangles", o->triangles,
                       "Triangle budget after simplification (head 60000, jade 40000; 0 = keep "
                       "the full marching-cubes mesh)")
            ->check(CLI::NonNegativeNumber);
        app.add_option("--monk", o->monk,
                       "Head skin tone on the Monk Skin Tone scale, 1 (lightest) .. 10 (darkest); "
                       "default: seeded")
            ->check(CLI::Range(1.0, 10.0));
        app.add_flag("--no-roughness-map", o->no_roughness_map,
                     "Constant roughness (no metallicRoughness texture)");
        app.add_flag("--json", o->json, "Print one JSON object with the asset's figures on stdout");
        return [o]() { return run(*o); };
    });

}  // namespace datagen_asset_cmd
