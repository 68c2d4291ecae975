#include "bench/stress_bench.h"
#include "bench/timing.h"

#include "bench/asset_forms.h"
#include "bench/stress_cases.h"
#include "core/error.h"
#include "model/lighting.h"
#include "datasets-synthetic/dataset.h"
#include "datasets-synthetic/path_tracer.h"
#include "datasets-synthetic/procedural_head.h"
#include "lsf/shader.h"
#include "train/model.h"
#include "train/export.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <functional>
#include <random>

namespace lsf::bench {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json vec(const Vec3d& v) { return {v.x(), v.y(), v.z()}; }

// Runs one case: `body` fills the figures and returns "" (passed) or why it failed. An
// lsf::Error is a clear error (expected for unusable inputs only); anything else thrown is a
// FAIL, as is an unusable input that `body` got through.
struct Runner {
    StressBenchResult& result;

    void run(const std::string& group, const std::string& name, const std::string& renderer,
             const std::string& tried, bool unusable,
             const std::function<std::string(json&)>& body) {
        StressCaseResult c;
        c.group = group;
        c.name = name;
        c.renderer = renderer;
        c.tried = tried;
        const auto t0 = Clock::now();
        try {
            const std::string problem = body(c.figures);
            if (unusable) {
                c.outcome = StressOutcome::Fail;
                c.message = "an unusable input was accepted";
            } else if (!problem.empty()) {
                c.outcome = StressOutcome::Fail;
                c.message = problem;
            }
        } catch (const Error& e) {
            c.outcome = unusable ? StressOutcome::ClearError : StressOutcome::Fail;
            c.message = e.what();
        } catch (const std::exception& e) {
            c.outcome = StressOutcome::Fail;
            c.message = fmt::format("unexpected exception: {}", e.what());
        }
        c.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
        spdlog::info("stress {}/{}/{}: {}{}", group, name, renderer, outcome_name(c.outcome),
                     c.message.empty() ? "" : " (" + c.message + ")");
        result.cases.push_back(std::move(c));
    }
};

json render_figures(const stress::RenderCheck& c) {
    json j = {{"finite", c.finite},        {"nonfinite_samples", c.nonfinite_samples},
              {"shaded_pixels", c.shaded}, {"mean", vec(c.mean)},
              {"max", c.max_value},        {"seconds", c.seconds}};
    if (c.scale_k != 0.0f) {
        j["scale_k"] = c.scale_k;
        j["scale_error_ratio"] = c.scale_error_ratio;
    }
    return j;
}

std::string render_problem(const stress::RenderCheck& c) {
    if (!c.finite) return "non-finite output pixels";
    if (c.nonfinite_samples > 0)
        return fmt::format("{} non-finite samples dropped / zeroed", c.nonfinite_samples);
    if (c.scale_error_ratio > 1.0)
        return fmt::format("render(k x HDRI) != k x render(HDRI): error {:.3g} x the tolerance",
                           c.scale_error_ratio);
    return {};
}

json probe_figures(const stress::ProbeResult& p) {
    return {{"mean", vec(p.mean)},
            {"expected", vec(p.expected)},
            {"standard_error", vec(p.standard_error)},
            {"samples", p.samples},
            {"nonfinite", p.nonfinite},
            {"error_ratio", p.worst_ratio}};
}

std::string probe_problem(const stress::ProbeResult& p, const char* what) {
    if (p.nonfinite > 0) return fmt::format("{}: {} non-finite samples", what, p.nonfinite);
    if (p.worst_ratio > 1.0)
        return fmt::format(
            "{}: mean ({:.6g}, {:.6g}, {:.6g}) vs expected ({:.6g}, {:.6g}, "
            "{:.6g}): {:.3g} x the tolerance",
            what, p.mean.x(), p.mean.y(), p.mean.z(), p.expected.x(), p.expected.y(),
            p.expected.z(), p.worst_ratio);
    return {};
}

void hdri_cases(Runner& R, const StressBenchOptions& o, const Shader& shader,
                const std::vector<stress::HdriCase>& cases, const fs::path& dir) {
    const Asset skin = stress::sphere_asset();
    // The runtime's sphere: 1280 triangles (its visibility cache costs a ray per vertex and
    // candidate; the path tracer's 20K-triangle sphere would take seconds per prepare).
    const PreparedAsset skin_prepared =
        shader.prepare(stress::mesh_asset(stress::stress_sphere(), "stress sphere"));
    for (const stress::HdriCase& hc : cases) {
        const std::string size = fmt::format("{} x {}", hc.image.width, hc.image.height);
        EnvMap env;
        bool loaded = false;
        R.run("hdri", hc.name, "load",
              fmt::format("{} ({}, {}) written and read back by EnvMap::load", hc.description, size,
                          stress::storage_name(hc.storage)),
              hc.unusable, [&](json& f) {
                  ImageLoadReport report;
                  env = stress::load_hdri_case(hc, dir, &report);
                  loaded = true;
                  f = {{"width", env.width()},
                       {"height", env.height()},
                       {"nonfinite_pixels", report.nonfinite_pixels},
                       {"saturated_pixels", report.saturated_pixels},
                       {"negative_pixels", report.negative_pixels},
                       {"energy", vec(env.energy())}};
                  return std::string();
              });
        if (!loaded) continue;
        R.run("hdri", hc.name, "skydome",
              "build_skydome, energy keeping and paper clip, and prepare_lighting", false,
              [&](json& f) {
                  std::string problem;
                  for (const IntensityMode mode :
                       {IntensityMode::EnergyKeeping, IntensityMode::PaperClip}) {
                      SkyDomeSettings s;
                      s.intensity_mode = mode;
                      const LightSet lights = build_skydome(env, s);
                      const stress::LightSetCheck c = stress::check_light_set(env, lights);
                      const char* key =
                          mode == IntensityMode::EnergyKeeping ? "energy_keeping" : "paper_clip";
                      f[key] = {{"lights", lights.size()},
                                {"kept_fraction", lights.stats.kept_fraction},
                                {"residual_fraction", lights.stats.residual_fraction},
                                {"clipped_fraction", lights.stats.clipped_fraction},
                                {"supersampling", lights.stats.supersampling},
                                {"energy_rel_error", c.energy_rel_error}};
                      if (problem.empty() && !c.finite) problem = c.problem;
                      if (problem.empty() && !c.energy_ok())
                          problem = fmt::format(
                              "{}: lights + residual + clipped differ from the map's integral "
                              "by {:.3g} (relative; tolerance {:g})",
                              key, c.energy_rel_error, stress::kSkyDomeEnergyRelTol);
                  }
                  const PreparedLighting P = prepare_lighting(env);
                  bool tokens_finite = std::isfinite(P.energy) && std::isfinite(P.inv_energy);
                  for (const auto* v : {&P.env_tokens, &P.light_tokens, &P.env_weights})
                      for (float x : *v) tokens_finite &= std::isfinite(x);
                  f["lighting_tokens_finite"] = tokens_finite;
                  if (problem.empty() && !tokens_finite) problem = "non-finite lighting tokens";
                  return problem;
              });
        R.run("hdri", hc.name, "path_tracer",
              fmt::format("skin sphere {}^2 at {} spp; Lambert probe, {} normals", o.image_size,
                          o.spp, o.probe_samples),
              false, [&](json& f) {
                  const stress::RenderCheck c = stress::path_tracer_check(
                      skin, env, stress::front_camera(o.image_size), o.spp);
                  const stress::ProbeResult p = stress::lambert_probe(env, o.probe_samples);
                  const double pixels = luminance(env.energy());
                  f = {{"image", render_figures(c)},
                       {"lambert_probe", probe_figures(p)},
                       // What the path tracer sees (bilinear) vs the pixel sum the SkyDome keeps.
                       {"reconstruction_gap",
                        pixels > 0.0 ? luminance(p.expected) * 4.0 * kPi / pixels - 1.0 : 0.0}};
                  const std::string problem = render_problem(c);
                  return problem.empty() ? probe_problem(p, "Lambert probe") : problem;
              });
        R.run("hdri", hc.name, "runtime",
              fmt::format("skin sphere {}^2, untrained default model; render(k x HDRI) vs k x "
                          "render(HDRI)",
                          o.image_size),
              false, [&](json& f) {
                  const stress::RenderCheck c = stress::runtime_check(
                      shader, skin_prepared, env, stress::front_camera(o.image_size));
                  f = render_figures(c);
                  return render_problem(c);
              });
    }
}

void mesh_cases(Runner& R, const StressBenchOptions& o, const Shader& shader, const EnvMap& env) {
    for (const stress::MeshCase& mc : stress::mesh_cases()) {
        Asset asset;
        bool finalized = false;
        R.run("mesh", mc.name, "finalize", mc.description + ": finalize_mesh", false, [&](json& f) {
            asset = stress::mesh_asset(mc.mesh, mc.name);
            finalized = true;
            const AssetReport& r = asset.report;
            f = {{"triangles_in", mc.mesh.triangle_count()},
                 {"triangles", asset.mesh.triangle_count()},
                 {"dropped_degenerate", r.dropped_degenerate_triangles},
                 {"dropped_nonfinite", r.dropped_nonfinite_triangles},
                 {"removed_vertices", r.removed_nonfinite_vertices},
                 {"open_edges", r.open_boundary_edges},
                 {"non_manifold_edges", r.non_manifold_edges}};
            for (const Vec3f& p : asset.mesh.positions)
                if (!p.allFinite()) return std::string("a non-finite position survived");
            for (const Vec3f& n : asset.mesh.normals)
                if (!n.allFinite()) return std::string("a non-finite normal survived");
            return std::string();
        });
        if (!finalized) continue;
        const std::string tried =
            fmt::format("{}: skin, sun 1e6 map, {}^2", mc.description, o.image_size);
        R.run("mesh", mc.name, "path_tracer", tried, mc.unusable, [&](json& f) {
            const stress::RenderCheck c =
                stress::path_tracer_check(asset, env, stress::front_camera(o.image_size), o.spp);
            f = render_figures(c);
            return render_problem(c);
        });
        R.run("mesh", mc.name, "runtime", tried, mc.unusable, [&](json& f) {
            const stress::RenderCheck c = stress::runtime_check(
                shader, asset, env, stress::front_camera(o.image_size), false);
            f = render_figures(c);
            return render_problem(c);
        });
    }
}

// Asset forms (bench/asset_forms.h): the head as other tools write it must render like the
// head; with a trained model, also like the path tracer renders the form.
void asset_cases(Runner& R, const StressBenchOptions& o, const Shader& shader, const EnvMap& env,
                 const fs::path& dir) {
    data::HeadOptions ho;
    ho.texture_size = 256;
    ho.cell_mm = 2.0f;
    ho.target_triangles = 20000;
    const Asset clean = data::make_procedural_head(ho).asset;
    const Camera camera = stress::asset_form_camera(clean, o.asset_size);
    const PreparedEnvironment pe = shader.prepare(env);
    std::unique_ptr<Shader> trained;
    if (!o.model.empty()) trained = std::make_unique<Shader>(Shader::load(o.model));
    for (const stress::AssetForm& form : stress::asset_forms(clean, dir / "assets", 1500)) {
        const std::string tried =
            fmt::format("{}: runtime {}^2 against the clean head", form.description, o.asset_size);
        R.run("asset", form.name, "runtime", tried, false, [&](json& f) {
            const Asset a = load_asset(form.file, form.load);
            const Image got = shader.render(shader.prepare(a), pe, camera).image;
            const Image want = shader.render(shader.prepare(form.expected), pe, camera).image;
            const stress::FormComparison c = stress::compare_renders(got, want);
            f = {{"psnr_db", c.psnr_db},
                 {"min_psnr_db", form.min_psnr_db},
                 {"mean_ratio", vec(c.mean_ratio)},
                 {"pixels", c.pixels},
                 {"triangles", a.mesh.triangle_count()},
                 {"components", a.report.components},
                 {"mended_triangles", a.report.mended_triangles},
                 {"turned_components", a.report.turned_components},
                 {"negated_normals", a.report.negated_normals}};
            if (!stress::all_finite(got)) return std::string("non-finite output pixels");
            if (c.psnr_db < form.min_psnr_db)
                return fmt::format("{:.1f} dB against the clean head (needs {:.0f})", c.psnr_db,
                                   form.min_psnr_db);
            return std::string();
        });
        if (!trained) continue;
        R.run("asset", form.name, "runtime_vs_path_tracer",
              fmt::format("{}: trained runtime against the path tracer ({} spp), {}^2",
                          form.description, o.asset_spp, o.asset_size),
              false, [&](json& f) {
                  const Asset a = load_asset(form.file, form.load);
                  const Image got =
                      trained->render(trained->prepare(a), trained->prepare(env), camera).image;
                  data::RenderSettings settings;
                  settings.spp = o.asset_spp;
                  settings.progress = false;
                  const Image ref = data::render_reference(a, env, camera, settings).beauty;
                  const stress::FormComparison c = stress::compare_renders(got, ref);
                  f = {{"psnr_db", c.psnr_db}, {"mean_ratio", vec(c.mean_ratio)}};
                  return stress::all_finite(got) ? std::string() : "non-finite output pixels";
              });
    }
}

void camera_cases(Runner& R, const StressBenchOptions& o, const Shader& shader, const EnvMap& env) {
    const Asset plane = stress::stress_plane();
    const Asset sphere = stress::sphere_asset();
    struct Cam {
        const char* name;
        std::string what;
        const Asset* asset;
        Camera camera;
    };
    const int n = o.image_size;
    const std::vector<Cam> cams = {
        {"grazing_plane", "1 mm above a 4 m plane, rays 0 .. 0.1 degrees below the horizon", &plane,
         stress::grazing_plane_camera(n)},
        {"silhouette", "a 0.5 degree strip across the sphere's silhouette", &sphere,
         stress::silhouette_camera(n)},
        {"inside", "inside the sphere: every ray hits its back side", &sphere,
         stress::inside_camera(n)}};
    const Asset runtime_sphere = stress::mesh_asset(stress::stress_sphere(), "stress sphere");
    for (const Cam& cam : cams) {
        for (const char* material : {"skin", "ggx"}) {
            Asset a = *cam.asset;
            a.material.type = material;
            a.material.roughness = 0.0f;
            const std::string name = fmt::format("{}_{}", cam.name, material);
            const std::string tried =
                fmt::format("{}; {} roughness 0, sun 1e6 map, {}^2", cam.what, material, n);
            R.run("camera", name, "path_tracer", tried, false, [&](json& f) {
                const stress::RenderCheck c = stress::path_tracer_check(a, env, cam.camera, o.spp);
                f = render_figures(c);
                return render_problem(c);
            });
            Asset b = cam.asset == &sphere ? runtime_sphere : *cam.asset;
            b.material = a.material;
            R.run("camera", name, "runtime", tried, false, [&](json& f) {
                const stress::RenderCheck c =
                    stress::runtime_check(shader, b, env, cam.camera, false);
                f = render_figures(c);
                return render_problem(c);
            });
        }
    }
}

void material_cases(Runner& R, const StressBenchOptions& o, const Shader& shader,
                    const EnvMap& sun) {
    const EnvMap white = EnvMap::constant(Vec3f::Ones());
    for (const stress::MaterialCase& mc : stress::material_cases()) {
        const Material& m = mc.material;
        const stress::FurnaceExpectation e = stress::furnace_expectation(m);
        const char* check = e == stress::FurnaceExpectation::One    ? "= 1"
                            : e == stress::FurnaceExpectation::Zero ? "= 0"
                                                                    : "<= 1";
        R.run("material", mc.name, "path_tracer",
              fmt::format("{} albedo {} roughness {} ior {}: furnace probe (uniform white, the "
                          "material's own mean free paths), {} normals, expect {}; sphere {}^2 "
                          "under the sun map",
                          m.type, m.albedo.x(), m.roughness, m.ior, o.probe_samples, check,
                          o.image_size),
              false, [&](json& f) {
                  const stress::ProbeResult p = stress::surface_probe(
                      m, white,
                      e == stress::FurnaceExpectation::Zero ? Vec3d::Zero() : Vec3d::Ones(),
                      o.probe_samples);
                  const stress::RenderCheck c = stress::path_tracer_check(
                      stress::sphere_asset(m), sun, stress::front_camera(o.image_size), o.spp);
                  f = {{"furnace", probe_figures(p)},
                       {"furnace_check", check},
                       {"image", render_figures(c)}};
                  std::string problem = render_problem(c);
                  if (!problem.empty()) return problem;
                  if (stress::furnace_ok(p, e)) return std::string();
                  if (e != stress::FurnaceExpectation::AtMostOne)
                      return probe_problem(p, "furnace");
                  return fmt::format("furnace: reflects ({:.6g}, {:.6g}, {:.6g}), more than 1",
                                     p.mean.x(), p.mean.y(), p.mean.z());
              });
        R.run("material", mc.name, "runtime",
              fmt::format("{} albedo {} roughness {} ior {}: sphere {}^2 under the sun map", m.type,
                          m.albedo.x(), m.roughness, m.ior, o.image_size),
              false, [&](json& f) {
                  const stress::RenderCheck c = stress::runtime_check(
                      shader, stress::mesh_asset(stress::stress_sphere(), "stress sphere", m), sun,
                      stress::front_camera(o.image_size), false);
                  f = render_figures(c);
                  return render_problem(c);
              });
    }
}

void train_case(Runner& R, const StressBenchOptions& o, const fs::path& dir) {
    if (o.train_steps <= 0) return;
    R.run("train", "huge_lr", "trainer",
          fmt::format("{} steps at 1000 x the default learning rate on a micro dataset "
                      "(the trainer tests': 1 head, 1 HDRI, 2 views of 24^2)",
                      o.train_steps),
          false, [&](json& f) {
              const data::DatasetPreset p = data::dataset_preset("micro");
              data::DatasetOptions opts;
              opts.progress = false;
              opts.overwrite = true;
              const data::Dataset d = data::generate_dataset(p, dir / "micro-dataset", opts);
              const stress::TrainingCheck c =
                  stress::huge_lr_training(d, o.train_steps, dir / "huge-lr-run");
              f = {{"steps", c.steps},
                   {"lr", c.lr},
                   {"skipped_steps", c.skipped_steps},
                   {"max_abs_weight", c.max_abs_weight},
                   {"last_loss", c.last_loss},
                   {"weights_finite", c.weights_finite},
                   {"checkpoint_finite", c.checkpoint_finite},
                   {"export_finite", c.export_finite}};
              return c.ok() ? std::string() : c.problem;
          });
}

}  // namespace

const char* outcome_name(StressOutcome o) {
    switch (o) {
        case StressOutcome::Finite: return "finite";
        case StressOutcome::ClearError: return "clear error";
        case StressOutcome::Fail: return "FAIL";
    }
    return "?";
}

StressBenchResult run_stress_bench(const StressBenchOptions& options) {
    StressBenchResult r;
    r.options = options;
    r.threads = tbb::this_task_arena::max_concurrency();
    const auto t0 = Clock::now();
    fs::path dir = options.out;
    const bool temporary = dir.empty();
    if (temporary)
        dir = fs::temp_directory_path() / fmt::format("lsf-stress-{}", std::random_device{}());
    fs::create_directories(dir);

    // An untrained model of the default config through the real export path.
    const ModelConfig cfg;
    const train::Model model(cfg);
    const std::string bytes = encode_weights_file(cfg, train::weights_tensors(model));
    const Shader shader = Shader::from_bytes(
        std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()),
        "stress model");

    Runner R{r};
    hdri_cases(R, options, shader, stress::hdri_cases(options.hdri_width, options.hdri_height),
               dir / "hdri");
    if (options.large_width > 0 && options.large_height > 0) {
        stress::HdriCase large;
        large.name = fmt::format("sun_1e6_{}x{}", options.large_width, options.large_height);
        large.description = "sky + 1e6 sun, large";
        large.image = stress::sun_sky_image(options.large_width, options.large_height, 1e6f);
        hdri_cases(R, options, shader, {large}, dir / "hdri");
    }
    const EnvMap sun(stress::sun_sky_image(options.hdri_width, options.hdri_height, 1e6f));
    mesh_cases(R, options, shader, sun);
    camera_cases(R, options, shader, sun);
    material_cases(R, options, shader, sun);
    // A moderate sun for the asset forms: their figures are image comparisons, and a 1e6 sun
    // makes the path tracer's comparison a noise measurement.
    if (options.asset_size > 0)
        asset_cases(R, options, shader,
                    EnvMap(stress::sun_sky_image(options.hdri_width, options.hdri_height, 1e3f)),
                    dir);
    train_case(R, options, dir);

    for (const StressCaseResult& c : r.cases) {
        r.finite += c.outcome == StressOutcome::Finite;
        r.clear_errors += c.outcome == StressOutcome::ClearError;
        r.failures += c.outcome == StressOutcome::Fail;
    }
    if (temporary) {
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
    r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    return r;
}

json to_json(const StressBenchResult& r) {
    const StressBenchOptions& o = r.options;
    json cases = json::array();
    for (const StressCaseResult& c : r.cases)
        cases.push_back({{"group", c.group},
                         {"name", c.name},
                         {"renderer", c.renderer},
                         {"tried", c.tried},
                         {"outcome", outcome_name(c.outcome)},
                         {"message", c.message},
                         {"figures", c.figures},
                         {"seconds", c.seconds}});
    return {{"benchmark", "stress"},
            {"options",
             {{"hdri_width", o.hdri_width},
              {"hdri_height", o.hdri_height},
              {"large_width", o.large_width},
              {"large_height", o.large_height},
              {"image_size", o.image_size},
              {"spp", o.spp},
              {"probe_samples", o.probe_samples},
              {"train_steps", o.train_steps}}},
            {"threads", r.threads},
            {"seconds", r.seconds},
            {"finite", r.finite},
            {"clear_errors", r.clear_errors},
            {"failures", r.failures},
            {"cases", cases}};
}

namespace {

// The figures that say whether the energy is right, in one line.
std::string figure_summary(const StressCaseResult& c) {
    const json& f = c.figures;
    if (!f.is_object() || f.empty()) return {};
    // A missing key reads as null / 0 / false (a case that threw half-way has partial figures).
    static const json kNull;
    auto at = [](const json& j, const char* key) -> const json& {
        return j.is_object() && j.contains(key) ? j.at(key) : kNull;
    };
    auto num = [&](const json& j, const char* key) {
        const json& v = at(j, key);
        return v.is_number() ? v.get<double>() : 0.0;
    };
    auto flag = [&](const json& j, const char* key) {
        const json& v = at(j, key);
        return v.is_boolean() && v.get<bool>();
    };
    auto triple = [&](const json& j) {
        auto x = [&](size_t k) { return j[k].is_number() ? j[k].get<double>() : 0.0; };
        return j.is_array() && j.size() == 3
                   ? fmt::format("({:.4g}, {:.4g}, {:.4g})", x(0), x(1), x(2))
                   : std::string("-");
    };
    auto probe = [&](const json& p, const char* what) {
        return fmt::format("{} {} vs expected {} ({:.2f} x tolerance)", what, triple(at(p, "mean")),
                           triple(at(p, "expected")), num(p, "error_ratio"));
    };
    auto image = [&](const json& i) {
        return fmt::format("image finite {}, {} dropped samples, mean {}", flag(i, "finite"),
                           num(i, "nonfinite_samples"), triple(at(i, "mean")));
    };
    if (c.renderer == "load")
        return fmt::format("{} x {}; sanitised {} NaN/Inf, {} saturated, {} negative; energy {}",
                           num(f, "width"), num(f, "height"), num(f, "nonfinite_pixels"),
                           num(f, "saturated_pixels"), num(f, "negative_pixels"),
                           triple(at(f, "energy")));
    if (c.renderer == "skydome") {
        const json &ek = at(f, "energy_keeping"), &pc = at(f, "paper_clip");
        return fmt::format(
            "lights {} / {}; energy error {:.2g} (keeping), {:.2g} (clip, {:.3f} "
            "clipped)",
            num(ek, "lights"), num(pc, "lights"), num(ek, "energy_rel_error"),
            num(pc, "energy_rel_error"), num(pc, "clipped_fraction"));
    }
    if (f.contains("lambert_probe"))
        return image(at(f, "image")) + "; " + probe(at(f, "lambert_probe"), "Lambert probe") +
               fmt::format("; bilinear vs pixel-sum energy {:+.2e}", num(f, "reconstruction_gap"));
    if (f.contains("furnace")) {
        const json& p = at(f, "furnace");
        const bool bound = at(f, "furnace_check") == "<= 1";
        return image(at(f, "image")) + "; " +
               (bound ? fmt::format("furnace {} <= 1 (standard error {})", triple(at(p, "mean")),
                                    triple(at(p, "standard_error")))
                      : probe(p, "furnace"));
    }
    if (c.renderer == "finalize")
        return fmt::format(
            "triangles {} -> {} (degenerate {}, NaN/Inf {}), open edges {}, "
            "non-manifold {}",
            num(f, "triangles_in"), num(f, "triangles"), num(f, "dropped_degenerate"),
            num(f, "dropped_nonfinite"), num(f, "open_edges"), num(f, "non_manifold_edges"));
    if (c.renderer == "trainer")
        return fmt::format(
            "lr {:g}, {} steps, {} skipped, max |w| {:.3g}, loss {:.4g}; finite: "
            "weights {}, checkpoint {}, export {}",
            num(f, "lr"), num(f, "steps"), num(f, "skipped_steps"), num(f, "max_abs_weight"),
            num(f, "last_loss"), flag(f, "weights_finite"), flag(f, "checkpoint_finite"),
            flag(f, "export_finite"));
    std::string s = image(f);
    if (f.contains("scale_error_ratio"))
        s += fmt::format("; k = {:g}: scale error {:.2f} x tolerance", num(f, "scale_k"),
                         num(f, "scale_error_ratio"));
    return s;
}

}  // namespace

std::string to_text(const StressBenchResult& r) {
    std::string s = fmt::format(
        "lsf bench stress: {} cases, {} finite, {} clear errors, {} FAIL "
        "({:.1f} s, {} threads)\n",
        r.cases.size(), r.finite, r.clear_errors, r.failures, r.seconds, r.threads);
    for (const StressCaseResult& c : r.cases) {
        s += fmt::format("{:<8} {:<26} {:<11} {:<11} {:.2f} s  {}\n", c.group, c.name, c.renderer,
                         outcome_name(c.outcome), c.seconds, c.tried);
        const std::string figures = figure_summary(c);
        if (!figures.empty()) s += fmt::format("{:>10}{}\n", "", figures);
        if (!c.message.empty()) s += fmt::format("{:>10}{}\n", "", c.message);
    }
    return s;
}

}  // namespace lsf::bench
