// `lsf render-reference --scene scene.json --spp N --out img.exr [--aov] [--seed S]
//                       [--time-limit SECONDS] [--max-depth D] [--json]`
//
// Renders any scene file (DESIGN.md section 3) with the reference path tracer
// (datasets-synthetic/path_tracer.h) and writes:
//   - <out>.exr: the beauty as R, G, B (linear float). With --aov the AOV channels are added
//     to the same EXR as named channels: position.X/Y/Z, normal_geo.X/Y/Z, normal.X/Y/Z,
//     uv.U/V, albedo.R/G/B, mask.Y, depth.Z (see path_tracer.h for their definitions).
//   - <out>.png beside it: an 8-bit preview exposed by the DESIGN.md rule (the masked median
//     luminance maps to 0.18; the mask is the pixel-centre hit mask), clamped, sRGB.
// --time-limit stops after the last whole spp pass that fits (every pixel has the same spp);
// --threads (global) caps the worker threads; the image does not depend on it.
// --json prints one object: spp done, seconds, paths/s, rays/s, counts and the output paths.
#include "cli/command.h"
#include "core/error.h"
#include "core/image.h"
#include "core/metrics.h"
#include "core/scene.h"
#include "datasets-synthetic/path_tracer.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

namespace render_reference_cmd {

namespace fs = std::filesystem;

struct Opts {
    std::string scene;
    std::string out;
    lsf::data::RenderSettings settings;
    bool aov = false;
    bool json = false;
    bool no_compensation = false;
    bool channel_split = false;
    bool glossy_boundary = false;
    bool no_interreflection = false;
};

// Beauty R, G, B followed by the AOV channels.
lsf::Image with_aovs(const lsf::Image& beauty, const lsf::Image& aovs) {
    lsf::Image out(beauty.width, beauty.height, 3 + aovs.channels);
    out.channel_names = {"R", "G", "B"};
    out.channel_names.insert(out.channel_names.end(), aovs.channel_names.begin(),
                             aovs.channel_names.end());
    for (int y = 0; y < beauty.height; ++y)
        for (int x = 0; x < beauty.width; ++x) {
            float* o = out.at(x, y);
            const float* b = beauty.at(x, y);
            const float* a = aovs.at(x, y);
            for (int k = 0; k < 3; ++k) o[k] = b[k];
            for (int k = 0; k < aovs.channels; ++k) o[3 + k] = a[k];
        }
    return out;
}

int run(Opts o) {
    const fs::path out = o.out;
    if (out.extension() != ".exr")
        lsf::fail("--out", "expected a path ending in .exr, got '{}'", o.out);
    const lsf::SceneDesc scene = lsf::load_scene_file(o.scene);
    o.settings.aovs = true;  // the mask sets the preview exposure; written only with --aov
    o.settings.energy_compensation = !o.no_compensation;
    o.settings.channel_split = o.channel_split;
    o.settings.diffuse_boundary = !o.glossy_boundary;
    o.settings.interreflection = !o.no_interreflection;
    const lsf::data::PathTraceResult r = lsf::data::render_reference(scene, o.settings);

    if (!out.parent_path().empty()) fs::create_directories(out.parent_path());
    lsf::write_exr(out, o.aov ? with_aovs(r.beauty, r.aovs) : r.beauty);

    std::vector<uint8_t> mask(size_t(r.beauty.pixel_count()), 0);
    const int mask_channel = r.aovs.channel_index("mask.Y");
    int64_t masked = 0;
    for (int y = 0; y < r.aovs.height; ++y)
        for (int x = 0; x < r.aovs.width; ++x)
            if (r.aovs.at(x, y)[mask_channel] > 0.5f) {
                mask[size_t(y) * r.aovs.width + x] = 1;
                ++masked;
            }
    if (masked == 0) mask.clear();  // nothing hit: expose the whole frame
    const double exposure = lsf::metrics_exposure(r.beauty, mask);
    fs::path preview = out;
    preview.replace_extension(".png");
    lsf::write_png(preview, r.beauty, float(std::log2(exposure)));

    if (o.json) {
        nlohmann::json j = {{"scene", o.scene},
                            {"out", out.string()},
                            {"preview", preview.string()},
                            {"width", r.beauty.width},
                            {"height", r.beauty.height},
                            {"spp", r.spp_done},
                            {"spp_requested", o.settings.spp},
                            {"seed", o.settings.seed},
                            {"seconds", r.seconds},
                            {"paths", r.paths},
                            {"rays", r.rays},
                            {"paths_per_second", r.paths_per_second()},
                            {"rays_per_second", r.rays_per_second()},
                            {"nonfinite_samples", r.nonfinite_samples},
                            {"truncated_walks", r.truncated_walks},
                            {"leaked_walks", r.leaked_walks},
                            {"preview_exposure", exposure}};
        fmt::print("{}\n", j.dump());
    } else {
        spdlog::info("{}: {} x {}, {} spp in {:.2f} s ({:.3g} paths/s, {:.3g} rays/s) -> {}",
                     o.scene, r.beauty.width, r.beauty.height, r.spp_done, r.seconds,
                     r.paths_per_second(), r.rays_per_second(), out.string());
    }
    return 0;
}

lsf::cli::Registrar reg(
    "render-reference", "Render a scene file with the reference path tracer", [](CLI::App& app) {
        auto o = std::make_shared<Opts>();
        app.add_option("--scene", o->scene, "Scene file (JSON, DESIGN.md section 3)")
            ->required()
            ->check(CLI::ExistingFile);
        app.add_option("--out", o->out, "Output EXR (a PNG preview is written beside it)")
            ->required();
        app.add_option("--spp", o->settings.spp, "Samples per pixel")
            ->default_val(64)
            ->check(CLI::PositiveNumber);
        app.add_option("--seed", o->settings.seed, "Image seed (same seed, same image)")
            ->default_val(0);
        app.add_option("--time-limit", o->settings.time_limit_s,
                       "Stop after the last whole spp pass within SECONDS (0 = no limit)")
            ->default_val(0.0)
            ->check(CLI::NonNegativeNumber);
        app.add_option("--max-depth", o->settings.max_depth, "Surface vertices per path")
            ->default_val(64)
            ->check(CLI::PositiveNumber);
        app.add_flag("--aov", o->aov,
                     "Add AOV channels (position, normal_geo, normal, uv, albedo, mask, depth) "
                     "to the EXR");
        app.add_flag("--no-energy-compensation", o->no_compensation,
                     "Leave the rough dielectric's single-scattering energy loss uncompensated");
        app.add_flag("--glossy-boundary,--glossy-exit", o->glossy_boundary,
                     "Subsurface: walks enter and leave through the rough dielectric instead of "
                     "the diffuse boundary (a diagnostic: the albedo inversion assumes the "
                     "diffuse one)");
        app.add_flag(
            "--channel-split", o->channel_split,
            "Subsurface: one path per channel per sample instead of one spectral-MIS path");
        app.add_flag("--no-interreflection", o->no_interreflection,
                     "End paths whose ray leaving the surface hits the asset again (no light "
                     "bounced between surfaces; a diagnostic)");
        app.add_flag("--json", o->json, "Print one JSON object on stdout");
        return [o]() { return run(*o); };
    });

}  // namespace render_reference_cmd
