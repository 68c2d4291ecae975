// `lsf datagen hdri --kind sky|studio|random|interior|overcast --seed S --out env.exr [--width W]
//                   [--sun-factor F] [--sun-elevation DEG] [--sun-azimuth DEG] [--json]`:
// a seeded procedural environment map, 2:1 float EXR (datasets-synthetic/procedural_hdri.h).
#include "cli/command.h"
#include "core/error.h"
#include "core/image.h"
#include "datasets-synthetic/procedural_hdri.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <memory>
#include <optional>

namespace datagen_hdri_cmd {

struct Opts {
    std::string kind = "sky";
    uint64_t seed = 0;
    std::string out;
    int width = 2048;
    std::optional<float> sun_factor, sun_elevation, sun_azimuth;
    bool json = false;
};

int run(const Opts& o) {
    namespace fs = std::filesystem;
    const fs::path out(o.out);
    std::string ext = out.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (ext != ".exr") lsf::fail(o.out, "--out: expected an .exr file name (float EXR)");
    lsf::data::HdriOptions h;
    h.kind = lsf::data::parse_hdri_kind(o.kind);
    h.seed = o.seed;
    h.width = o.width;
    h.sun_factor = o.sun_factor;
    h.sun_elevation_deg = o.sun_elevation;
    h.sun_azimuth_deg = o.sun_azimuth;
    if (h.kind != lsf::data::HdriKind::Sky && (o.sun_factor || o.sun_elevation || o.sun_azimuth))
        lsf::fail("--sun-*", "sun options apply to --kind sky only");
    const lsf::data::ProceduralHdri hdri = lsf::data::make_procedural_hdri(h);
    if (out.has_parent_path()) fs::create_directories(out.parent_path());
    lsf::write_exr(out, hdri.image, /*half=*/false);
    spdlog::info("{}: {} HDRI, seed {}, {}x{}", o.out, o.kind, o.seed, hdri.image.width,
                 hdri.image.height);
    if (o.json) {
        nlohmann::json j = hdri.description;
        j["out"] = o.out;
        fmt::print("{}\n", j.dump());
    }
    return 0;
}

lsf::cli::Registrar reg(
    "datagen hdri",
    "Seeded procedural HDRI (2:1 float EXR): sky with a 0.53 degree sun, studio softboxes, "
    "random coloured lobes, an interior with windows and lamps (a third at night), or an "
    "overcast sky",
    [](CLI::App& app) {
        auto o = std::make_shared<Opts>();
        app.add_option("--kind", o->kind, "sky, studio, random, interior or overcast")
            ->check(CLI::IsMember({"sky", "studio", "random", "interior", "overcast"}));
        app.add_option("--seed", o->seed, "Random seed: the same seed gives the same map");
        app.add_option("--out", o->out, "Output .exr (32-bit float RGB)")->required();
        app.add_option("--width", o->width, "Width in pixels, even, 8..16384 (height = width / 2)")
            ->check(CLI::Range(8, 16384));
        app.add_option("--sun-factor", o->sun_factor,
                       "sky: sun radiance / mean sky luminance (default seeded in 1e3..1e5)")
            ->check(CLI::NonNegativeNumber);
        app.add_option("--sun-elevation", o->sun_elevation,
                       "sky: sun elevation in degrees (default seeded in 2..85)")
            ->check(CLI::Range(-90.0, 90.0));
        app.add_option("--sun-azimuth", o->sun_azimuth,
                       "sky: sun azimuth in degrees about +Y from -Z towards +X (default seeded)");
        app.add_flag("--json", o->json, "Print the map's parameters (sun energy, ...) as JSON");
        return [o]() { return run(*o); };
    });

}  // namespace datagen_hdri_cmd
