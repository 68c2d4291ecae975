// `lsf render [--model M.lsfw] (--scene scene.json | --asset A --hdri H --camera C.json)
//             --out img.exr|img.png [--exposure E] [--stats] [--json]
//             [--exact-visibility] [--vertex-cache] [--no-cull] [--keep-opaque-subsurface]
//             [--learned-opaque]
//             [--layer all|specular|diffuse] [--cache DIR]`
//
// Renders with the neural runtime (runtime/include/lsf/shader.h), with the built-in general
// model (Shader::general, models/general.lsfw) unless --model is given. An .exr output is linear
// RGBA (A = the mask); a .png is exposed by 2^E (--exposure, stops) or, without it, by the
// DESIGN.md rule (masked median luminance -> 0.18), then clamped and sRGB-encoded. Outputs are
// written atomically. --stats logs the render stats; --json prints one object (prepare and render
// stats) on stdout.
#include "cli/command.h"
#include "core/camera.h"
#include "core/clock.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/image.h"
#include "core/json.h"
#include "core/metrics.h"
#include "core/scene.h"
#include "lsf/shader.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>

namespace render_cmd {

namespace fs = std::filesystem;
using lsf::ms_since;

struct Opts {
    std::string model, scene, asset, hdri, camera, out;
    std::optional<float> exposure;
    float hdri_rotation = 0.0f, hdri_scale = 1.0f;
    bool stats = false, json = false;
    bool exact_visibility = false, vertex_cache = false, no_cull = false,
         keep_opaque_subsurface = false, learned_opaque = false;
    int antialias = lsf::RenderOptions{}.antialias;
    bool antialias_all = false;
    std::string background = "env";
    std::string layer = "all";
    std::string units = "m";
    std::string cache;
};

int run(const Opts& o) {
    const fs::path out = o.out;
    const std::string ext = out.extension().string();
    if (ext != ".exr" && ext != ".png")
        lsf::fail("--out", "expected a path ending in .exr or .png, got '{}'", o.out);
    const bool have_scene = !o.scene.empty();
    const bool have_parts = !o.asset.empty() || !o.hdri.empty() || !o.camera.empty();
    if (have_scene == have_parts ||
        (have_parts && (o.asset.empty() || o.hdri.empty() || o.camera.empty())))
        lsf::fail("lsf render", "give either --scene, or all of --asset, --hdri and --camera");

    auto t0 = lsf::Clock::now();
    const lsf::Shader shader =
        o.model.empty() ? lsf::Shader::general() : lsf::Shader::load(o.model);
    spdlog::info("render: model {}",
                 o.model.empty() ? "built-in general (models/general.lsfw)" : o.model);
    const double load_ms = ms_since(t0);

    lsf::Asset asset;
    lsf::EnvMap env;
    lsf::Camera camera;
    if (have_scene) {
        const lsf::SceneDesc scene = lsf::load_scene_file(o.scene);
        asset = lsf::load_scene_asset(scene);
        env = lsf::load_scene_environment(scene);
        camera = scene.camera;
    } else {
        asset = lsf::load_asset(o.asset, {.units = lsf::parse_length_unit(o.units, "--units")});
        env = lsf::EnvMap::load(o.hdri, o.hdri_rotation, o.hdri_scale);
        const nlohmann::json cj = lsf::read_json_file(o.camera);
        camera = lsf::camera_from_json(cj.contains("camera") ? cj["camera"] : cj, o.camera);
    }

    t0 = lsf::Clock::now();
    const lsf::PreparedAsset pa =
        shader.prepare(std::make_shared<const lsf::Asset>(std::move(asset)), o.cache);
    const double prep_asset_ms = ms_since(t0);
    t0 = lsf::Clock::now();
    const lsf::PreparedEnvironment pe = shader.prepare(env);
    const double prep_env_ms = ms_since(t0);
    lsf::RenderOptions ro;
    ro.exact_visibility = o.exact_visibility;
    ro.cull_lights = !o.no_cull;
    ro.opaque_skips_subsurface = !o.keep_opaque_subsurface;
    ro.opaque_physical = !o.learned_opaque;
    ro.antialias = o.antialias;
    ro.antialias_all_pixels = o.antialias_all;
    if (o.background == "env") ro.background = &env;
    ro.vertex_cache = o.vertex_cache;
    ro.layer = o.layer == "specular"  ? lsf::RenderOptions::Layer::Specular
               : o.layer == "diffuse" ? lsf::RenderOptions::Layer::Diffuse
                                      : lsf::RenderOptions::Layer::All;
    std::optional<lsf::PreparedVertexTerms> vt;
    double prep_vt_ms = 0.0;
    if (o.vertex_cache) {
        t0 = lsf::Clock::now();
        vt = shader.prepare(pa, pe, ro);
        prep_vt_ms = ms_since(t0);
    }
    const lsf::RenderResult r = shader.render(pa, pe, camera, ro, vt ? &*vt : nullptr);

    if (!out.parent_path().empty()) fs::create_directories(out.parent_path());
    double exposure_stops = 0.0;
    if (ext == ".exr") {
        lsf::write_exr(out, r.image);
    } else {
        if (o.exposure) {
            exposure_stops = *o.exposure;
        } else {
            std::vector<uint8_t> mask = lsf::coverage_mask(r.image);
            if (r.stats.samples_shaded == 0) mask.clear();
            const double k = lsf::metrics_exposure(r.image, mask);
            exposure_stops = k > 0.0 ? std::log2(k) : 0.0;
        }
        lsf::Image rgb = lsf::Image::rgb(r.image.width, r.image.height);
        for (int64_t p = 0; p < r.image.pixel_count(); ++p)
            for (int c = 0; c < 3; ++c)
                rgb.pixels[size_t(p * 3 + c)] = r.image.pixels[size_t(p * 4 + c)];
        lsf::write_png(out, rgb, float(exposure_stops));
    }

    nlohmann::json prepare = {{"load_ms", load_ms},
                              {"asset_ms", prep_asset_ms},
                              {"environment_ms", prep_env_ms},
                              {"vertex_terms_ms", prep_vt_ms},
                              {"asset", pa.stats()},
                              {"environment", pe.stats()}};
    if (o.json) {
        nlohmann::json j = {{"model", o.model.empty() ? std::string("built-in general") : o.model},
                            {"out", out.string()},
                            {"prepare", prepare},
                            {"render", r.stats.to_json()}};
        if (ext == ".png") j["exposure_stops"] = exposure_stops;
        fmt::print("{}\n", j.dump());
    }
    if (o.stats) {
        spdlog::info("prepare: load {:.1f} ms, asset {:.1f} ms, environment {:.1f} ms{}", load_ms,
                     prep_asset_ms, prep_env_ms,
                     o.vertex_cache ? fmt::format(", vertex terms {:.1f} ms", prep_vt_ms) : "");
        spdlog::info("render: {}", r.stats.to_json().dump());
    }
    if (!o.json)
        spdlog::info("{} x {}: {} samples, {:.1f} lights/sample, {:.1f} ms -> {}", r.stats.width,
                     r.stats.height, r.stats.samples_shaded, r.stats.mean_lights_per_sample(),
                     r.stats.total_ms, out.string());
    return 0;
}

lsf::cli::Registrar reg(
    "render", "Render with the neural runtime (the built-in general model or a .lsfw weights file)",
    [](CLI::App& app) {
        auto o = std::make_shared<Opts>();
        app.add_option("--model", o->model,
                       "Weights file (.lsfw, from `lsf export`; default: the built-in general "
                       "model, models/general.lsfw)")
            ->check(CLI::ExistingFile);
        app.add_option("--scene", o->scene, "Scene file (JSON, DESIGN.md section 3)")
            ->check(CLI::ExistingFile);
        app.add_option("--asset", o->asset,
                       "Asset (.glb/.gltf/.obj/.off), with --hdri and --camera")
            ->check(CLI::ExistingFile);
        app.add_option("--units", o->units,
                       "Length unit of the --asset file's positions: m, cm, mm or in (glTF is m)")
            ->capture_default_str();
        app.add_option("--hdri", o->hdri, "Equirectangular HDRI (.exr/.hdr)")
            ->check(CLI::ExistingFile);
        app.add_option("--hdri-rotation", o->hdri_rotation, "HDRI rotation about +Y, degrees");
        app.add_option("--hdri-scale", o->hdri_scale, "HDRI radiance scale")
            ->check(CLI::NonNegativeNumber);
        app.add_option("--camera", o->camera,
                       "Camera JSON (position, look_at, up, fov_y_deg, "
                       "width, height)")
            ->check(CLI::ExistingFile);
        app.add_option("--out", o->out, "Output .exr (linear RGBA) or .png (exposed, sRGB)")
            ->required();
        app.add_option("--exposure", o->exposure,
                       "PNG exposure in stops (default: masked median luminance -> 0.18)");
        app.add_option("--cache", o->cache,
                       "Folder of prepared assets (visibility, features, diffusion kernel), keyed "
                       "by the asset's content and the model: a second render of the same asset "
                       "skips their ray tracing");
        app.add_flag("--stats", o->stats, "Log prepare and render stats");
        app.add_flag("--json", o->json, "Print one JSON object on stdout");
        app.add_flag("--exact-visibility", o->exact_visibility,
                     "Per-sample shadow rays instead of the per-vertex visibility cache");
        app.add_flag("--vertex-cache", o->vertex_cache,
                     "Read the view-independent terms (the field at six viewing angles, the direct "
                     "subsurface light) from a per-vertex cache and interpolate: faster per "
                     "frame, approximate (>= 44 dB against per-sample rendering on the bench's "
                     "turntable)");
        app.add_flag("--no-cull", o->no_cull, "Evaluate every light for every sample (reference)");
        app.add_flag(
            "--learned-opaque", o->learned_opaque,
            "Shade opaque materials (lambert, ggx) with the model's learned gain and field "
            "too, not the physical terms alone (for a model trained on opaque materials)");
        app.add_flag("--keep-opaque-subsurface", o->keep_opaque_subsurface,
                     "Keep learned scattering and shell samples for opaque materials (with "
                     "--learned-opaque)");
        lsf::cli::add_antialias_options(app, o->antialias, o->antialias_all);
        app.add_option("--background", o->background,
                       "What rays that miss the asset see: env (the HDRI, as the path tracer shows "
                       "it) or none (black, alpha = coverage)")
            ->default_val("env")
            ->check(CLI::IsMember({"env", "none"}));
        app.add_option("--layer", o->layer,
                       "Which light to show: all, specular (reflected at the surface; the path "
                       "tracer's albedo-0 image is its ground truth) or diffuse (what entered it)")
            ->default_val("all")
            ->check(CLI::IsMember({"all", "specular", "diffuse"}));
        return [o]() { return run(*o); };
    });

}  // namespace render_cmd
