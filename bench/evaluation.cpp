#include "bench/evaluation.h"
#include "bench/timing.h"

#include "bench/baselines.h"
#include "core/asset.h"
#include "core/envmap.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/metrics.h"
#include "core/plot.h"
#include "model/weights_file.h"
#include "datasets-synthetic/dataset.h"
#include "datasets-synthetic/path_tracer.h"
#include "datasets-synthetic/sampler.h"
#include "lsf/shader.h"
#include "train/export.h"
#include "train/trainer.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <set>

namespace lsf::bench {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

const std::vector<std::string> kTestSplits = {"test_hdri", "test_view", "test_asset"};

std::string image_name(const data::DatasetImage& im) {
    return im.asset + "_" + im.hdri + "_" + im.view;
}

// The assets and HDRIs of the selected images, loaded once and shared by every method.
struct SceneCache {
    const data::Dataset& d;
    std::map<std::string, std::shared_ptr<const Asset>> assets;
    std::map<std::string, std::shared_ptr<const EnvMap>> envs;

    const std::shared_ptr<const Asset>& asset(const std::string& id) {
        auto it = assets.find(id);
        if (it == assets.end())
            it = assets
                     .emplace(
                         id, std::make_shared<const Asset>(load_asset(d.resolve(d.asset(id).path))))
                     .first;
        return it->second;
    }
    const std::shared_ptr<const EnvMap>& env(const std::string& id) {
        auto it = envs.find(id);
        if (it == envs.end()) {
            const auto& h = d.hdri(id);
            it = envs.emplace(id, std::make_shared<const EnvMap>(
                                      EnvMap::load(d.resolve(h.path), h.rotation_deg)))
                     .first;
        }
        return it->second;
    }
};

struct ImageScore {
    double psnr = 0, ssim = 0, ms = 0;
};

// Fills row.all / row.splits / row.images from one score per image.
void fill_scores(MethodRow& row, const std::vector<EvalImage>& images,
                 const std::vector<ImageScore>& scores) {
    row.all = {};
    row.splits.clear();
    row.images = json::array();
    auto add = [](SplitScore& s, const ImageScore& x) {
        ++s.images, s.psnr += x.psnr, s.ssim += x.ssim, s.ms += x.ms;
    };
    for (size_t i = 0; i < images.size(); ++i) {
        add(row.all, scores[i]);
        add(row.splits[images[i].image->split], scores[i]);
        row.images.push_back({{"image", images[i].name},
                              {"split", images[i].image->split},
                              {"psnr", scores[i].psnr},
                              {"ssim", scores[i].ssim},
                              {"ms", scores[i].ms}});
    }
    auto mean = [](SplitScore& s) {
        if (s.images == 0) return;
        s.psnr /= s.images, s.ssim /= s.images, s.ms /= s.images;
    };
    mean(row.all);
    for (auto& [_, s] : row.splits) mean(s);
}

ImageScore score(const Image& test, const EvalImage& e, double ms) {
    const ImageMetrics m = compare_images(test, e.reference, e.mask);
    return {m.psnr, m.ssim, ms};
}

// ---- neural runtime rows
// -------------------------------------------------------------------------

struct NeuralSetup {
    std::optional<SkyDomeSettings> skydome;  // override of the model's
    RenderOptions render;
};

MethodRow eval_neural(const Shader& shader, SceneCache& scenes,
                      const std::vector<EvalImage>& images, const NeuralSetup& setup, int repeats) {
    std::map<std::string, PreparedAsset> assets;
    std::map<std::string, PreparedEnvironment> envs;
    std::map<std::pair<std::string, std::string>, PreparedVertexTerms> lit;  // B, Delta
    std::vector<ImageScore> scores;
    double lights = 0, prepare_ms = 0;
    json last_stats;
    for (const EvalImage& e : images) {
        const auto& im = *e.image;
        const auto t0 = std::chrono::steady_clock::now();
        if (!assets.count(im.asset)) assets[im.asset] = shader.prepare(scenes.asset(im.asset));
        if (!envs.count(im.hdri))
            envs[im.hdri] = setup.skydome ? shader.prepare(*scenes.env(im.hdri), *setup.skydome)
                                          : shader.prepare(*scenes.env(im.hdri));
        RenderOptions ro = setup.render;
        ro.background = scenes.env(im.hdri).get();  // the references show the HDRI
        ro.vertex_cache = false;  // exact: the vertex terms carry B and Delta only
        const auto pair = std::make_pair(im.asset, im.hdri);
        if (!lit.count(pair)) lit[pair] = shader.prepare(assets[im.asset], envs[im.hdri], ro);
        prepare_ms +=
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        const Camera& cam = scenes.d.view(im.view).camera;
        const PreparedVertexTerms& vt = lit[pair];
        RenderResult r = shader.render(assets[im.asset], envs[im.hdri], cam, ro, vt);  // warm
        std::vector<double> ms;
        for (int k = 0; k < std::max(1, repeats); ++k) {
            r = shader.render(assets[im.asset], envs[im.hdri], cam, ro, vt);
            ms.push_back(r.stats.total_ms);
        }
        lights += r.stats.lights;
        last_stats = r.stats.to_json();
        scores.push_back(score(r.image, e, median(ms)));
    }
    MethodRow row;
    fill_scores(row, images, scores);
    row.info = {{"mean_lights", lights / double(std::max<size_t>(1, images.size()))},
                {"prepare_ms", prepare_ms},
                {"exact_visibility", setup.render.exact_visibility},
                {"antialias", setup.render.antialias},
                {"antialias_all_pixels", setup.render.antialias_all_pixels},
                {"last_frame_stats", last_stats}};  // where the time goes
    if (setup.skydome) row.info["skydome"] = setup.skydome->to_json();
    return row;
}

// Every candidate an explicit light: no intensity clip, no importance threshold.
SkyDomeSettings uniform_skydome(const SkyDomeSettings& model) {
    SkyDomeSettings s = model;
    s.tau_I = 0.0f;
    s.tau_w = 0.0f;
    s.K_max = s.candidates;
    s.min_energy_in_lights = 1.0f;
    return s;
}

// ---- trained variants --------------------------------------------------------------------------

// The direct-only variant: no light sampling field of either kind, so no encoder either.
void drop_field(ModelConfig& c) {
    c.terms.field = false;
    c.terms.direct_code = false;
    c.terms.transfer_field = false;
}

// The model's trainer settings with `edit` applied to its model config; trained (or reused) under
// out/variants/<name>; returns the weights file.
fs::path trained_variant(const fs::path& data_dir, const fs::path& model_path, const fs::path& out,
                         const std::string& name, const std::function<void(ModelConfig&)>& edit,
                         int64_t steps, bool progress) {
    const WeightsFile base = read_weights_file(model_path);
    train::TrainConfig cfg;
    if (base.header.contains("producer") && base.header["producer"].is_object() &&
        base.header["producer"].contains("train_config"))
        cfg = train::TrainConfig::from_json(base.header["producer"]["train_config"],
                                            model_path.string() + ":header.producer.train_config");
    cfg.model = base.config;
    edit(cfg.model);
    if (steps > 0) cfg.steps = steps;
    cfg.validate(name + " variant");
    const fs::path dir = out / "variants" / name;
    const fs::path weights = dir / "model.lsfw";
    const json wanted = cfg.to_json();
    std::error_code ec;
    if (fs::exists(weights, ec)) {
        const WeightsFile have = read_weights_file(weights);
        if (have.header.contains("producer") && have.header["producer"].contains("train_config") &&
            have.header["producer"]["train_config"] == wanted) {
            spdlog::info("variant {}: reusing {}", name, weights.string());
            return weights;
        }
        spdlog::info("variant {}: {} was trained with other settings; retraining", name,
                     weights.string());
    }
    const fs::path run = dir / "run";
    fs::remove_all(run, ec);
    fs::create_directories(run);
    spdlog::info("variant {}: training {} steps into {}", name, cfg.steps, run.string());
    train::TrainOptions to;
    to.run_dir = run;
    to.progress = progress;
    to.write_previews = false;
    train::run_training(data_dir, cfg, to);
    train::export_run(run, weights);
    return weights;
}

// ---- path tracer
// ---------------------------------------------------------------------------------

std::vector<MethodRow> eval_path_tracer(SceneCache& scenes, const std::vector<EvalImage>& images,
                                        const std::vector<int>& spps, uint64_t seed,
                                        bool progress_on) {
    int64_t total = 0;
    for (const EvalImage& e : images)
        for (int spp : spps) total += int64_t(e.reference.pixel_count()) * spp;
    Progress progress("path tracer curve", total);
    if (!progress_on) progress.finish();
    std::vector<MethodRow> rows;
    for (int spp : spps) {
        std::vector<ImageScore> scores;
        double paths_per_s = 0;
        for (const EvalImage& e : images) {
            const auto& im = *e.image;
            data::RenderSettings rs;
            rs.spp = spp;
            // Unlike the reference's seed (and the dataset's): independent noise.
            rs.seed = data::mix64(im.seed ^ seed ^ (uint64_t(spp) << 40));
            rs.progress = false;
            const data::PathTraceResult r = data::render_reference(
                *scenes.asset(im.asset), *scenes.env(im.hdri), scenes.d.view(im.view).camera, rs);
            scores.push_back(score(r.beauty, e, r.seconds * 1000.0));
            paths_per_s += r.paths_per_second();
            progress.add(int64_t(e.reference.pixel_count()) * spp);
        }
        MethodRow row;
        row.method = fmt::format("path tracer {} spp", spp);
        row.kind = "path_tracer";
        row.id = fmt::format("pt_{}", spp);
        row.spp = spp;
        fill_scores(row, images, scores);
        row.info = {{"paths_per_second", paths_per_s / double(images.size())}};
        rows.push_back(std::move(row));
    }
    progress.finish();
    return rows;
}

// ---- baselines
// -----------------------------------------------------------------------------------

// Prepared baseline state of the selected images, shared by both baselines.
struct BaselineCache {
    SceneCache& scenes;
    SkyDomeSettings sky;
    std::map<std::string, BaselineAsset> assets;
    std::map<std::string, BaselineEnvironment> envs;

    const BaselineAsset& asset(const std::string& id) {
        auto it = assets.find(id);
        if (it == assets.end())
            it = assets.emplace(id, prepare_baseline_asset(scenes.asset(id), sky.candidates)).first;
        return it->second;
    }
    const BaselineEnvironment& env(const std::string& id) {
        auto it = envs.find(id);
        if (it == envs.end())
            it = envs.emplace(id, prepare_baseline_environment(*scenes.env(id), sky)).first;
        return it->second;
    }
};

using BaselineFn =
    std::function<BaselineRender(const BaselineAsset&, const BaselineEnvironment&, const Camera&)>;

MethodRow eval_baseline(BaselineCache& cache, const std::vector<EvalImage>& images,
                        const BaselineFn& render, std::string id, std::string method) {
    std::vector<ImageScore> scores;
    for (const EvalImage& e : images) {
        const auto& im = *e.image;
        const BaselineAsset& a = cache.asset(im.asset);
        const BaselineEnvironment& env = cache.env(im.hdri);
        const Camera& cam = cache.scenes.d.view(im.view).camera;
        (void)render(a, env, cam);  // warm-up, like the runtime's
        const BaselineRender r = render(a, env, cam);
        scores.push_back(score(r.image, e, r.ms));
    }
    MethodRow row;
    row.method = std::move(method);
    row.kind = "baseline";
    row.id = std::move(id);
    fill_scores(row, images, scores);
    return row;
}

MethodRow eval_lambert_sh(BaselineCache& cache, const std::vector<EvalImage>& images) {
    return eval_baseline(cache, images, render_lambert_sh, "lambert_sh",
                         "Lambert + order-2 SH irradiance");
}

MethodRow eval_analytic(BaselineCache& cache, const std::vector<EvalImage>& images, int fit_pixels,
                        bool progress) {
    const data::Dataset& d = cache.scenes.d;
    const auto train_images = d.images_in("train");
    if (train_images.empty())
        fail(d.root.string(), "no training images to fit the analytic shader to");
    AnalyticFitOptions fo;
    fo.pixels = fit_pixels;
    fo.progress = progress;
    fo.skydome = cache.sky;
    const AnalyticFit fit = fit_analytic(d, train_images, fo);
    spdlog::info("analytic shader: Ceres fit on {} pixels, cost {:.4g} -> {:.4g} in {:.1f} s: {}",
                 fit.pixels, fit.initial_cost, fit.final_cost, fit.seconds,
                 fit.params.to_json().dump());
    MethodRow row = eval_baseline(
        cache, images,
        [&](const BaselineAsset& a, const BaselineEnvironment& e, const Camera& c) {
            return render_analytic(a, e, c, fit.params);
        },
        "analytic", "analytic GGX + Burley (Ceres fit)");
    row.info = {{"params", fit.params.to_json()},       {"fit_pixels", fit.pixels},
                {"fit_initial_cost", fit.initial_cost}, {"fit_final_cost", fit.final_cost},
                {"fit_iterations", fit.iterations},     {"fit_seconds", fit.seconds}};
    return row;
}

// ---- outputs
// -------------------------------------------------------------------------------------

json row_json(const MethodRow& r) {
    json splits = json::object();
    for (const auto& [k, s] : r.splits)
        splits[k] = {{"images", s.images}, {"psnr", s.psnr}, {"ssim", s.ssim}, {"ms", s.ms}};
    return {{"id", r.id},         {"method", r.method},       {"kind", r.kind},
            {"spp", r.spp},       {"ms_per_frame", r.all.ms}, {"psnr", r.all.psnr},
            {"ssim", r.all.ssim}, {"splits", splits},         {"images", r.images},
            {"info", r.info}};
}

std::string rows_csv(const std::vector<MethodRow>& rows) {
    std::string s = "id,method,kind,spp,ms_per_frame,psnr,ssim";
    for (const auto& sp : kTestSplits) s += fmt::format(",{0}_psnr,{0}_ssim,{0}_ms", sp);
    s += "\n";
    for (const MethodRow& r : rows) {
        s += fmt::format("{},\"{}\",{},{},{:.4f},{:.4f},{:.5f}", r.id, r.method, r.kind, r.spp,
                         r.all.ms, r.all.psnr, r.all.ssim);
        for (const auto& sp : kTestSplits) {
            auto it = r.splits.find(sp);
            if (it == r.splits.end())
                s += ",,,";
            else
                s += fmt::format(",{:.4f},{:.5f},{:.4f}", it->second.psnr, it->second.ssim,
                                 it->second.ms);
        }
        s += "\n";
    }
    return s;
}

std::string ms_text(double ms) {
    if (ms >= 1000.0) return fmt::format("{:.2f} s", ms / 1000.0);
    if (ms >= 10.0) return fmt::format("{:.1f} ms", ms);
    return fmt::format("{:.2f} ms", ms);
}

void write_outputs(const fs::path& out, const std::string& stem, const std::vector<MethodRow>& rows,
                   const std::string& markdown, const json& j, const Image& plot) {
    fs::create_directories(out);
    atomic_write_text(out / (stem + ".csv"), rows_csv(rows));
    atomic_write_text(out / (stem + ".md"), markdown);
    atomic_write_text(out / (stem + ".json"), j.dump(2) + "\n");
    write_png(out / (stem + ".png"), plot);
}

}  // namespace

std::vector<const data::DatasetImage*> pick_diverse(
    const std::vector<const data::DatasetImage*>& all, int n) {
    std::vector<const data::DatasetImage*> out;
    std::set<std::string> assets, hdris, views;
    std::vector<bool> taken(all.size(), false);
    while (int(out.size()) < n && out.size() < all.size()) {
        int best = -1, best_new = -1;
        for (size_t i = 0; i < all.size(); ++i) {
            if (taken[i]) continue;
            const int fresh = int(!assets.count(all[i]->asset)) + int(!hdris.count(all[i]->hdri)) +
                              int(!views.count(all[i]->view));
            if (fresh > best_new) best = int(i), best_new = fresh;
        }
        taken[size_t(best)] = true;
        out.push_back(all[size_t(best)]);
        assets.insert(all[size_t(best)]->asset);
        hdris.insert(all[size_t(best)]->hdri);
        views.insert(all[size_t(best)]->view);
    }
    return out;
}

namespace {

std::vector<EvalImage> references_in(SceneCache& scenes, int images_per_split,
                                     const ReferenceOptions& o);

// The benches' images, loading assets and HDRIs into the cache the methods then share.
std::vector<EvalImage> images_for(SceneCache& scenes, int per_split, ReferenceOptions ref,
                                  const fs::path& out) {
    if (ref.dir.empty()) ref.dir = out / "references";
    return references_in(scenes, per_split, ref);
}

}  // namespace

// ---- references
// ----------------------------------------------------------------------------------

std::vector<EvalImage> select_and_reference(const data::Dataset& d, int images_per_split,
                                            const ReferenceOptions& o) {
    SceneCache scenes{d, {}, {}};
    return references_in(scenes, images_per_split, o);
}

namespace {

std::vector<EvalImage> references_in(SceneCache& scenes, int images_per_split,
                                     const ReferenceOptions& o) {
    const data::Dataset& d = scenes.d;
    if (images_per_split < 1)
        fail("--images-per-split", "is {}; expected at least 1", images_per_split);
    if (o.spp < 1) fail("--reference-spp", "is {}; expected at least 1", o.spp);
    std::vector<EvalImage> sel;
    for (const std::string& split : kTestSplits) {
        const auto all = d.images_in(split);
        if (all.empty()) {
            spdlog::warn("{}: no image in split {}; it is left out of the scores", d.root.string(),
                         split);
            continue;
        }
        for (const data::DatasetImage* im : pick_diverse(all, images_per_split)) {
            EvalImage e;
            e.image = im;
            e.name = image_name(*im);
            sel.push_back(std::move(e));
        }
    }
    if (sel.empty())
        fail(d.root.string(),
             "no image in the held-out splits (test_hdri, test_view, "
             "test_asset): nothing to score");
    fs::create_directories(o.dir);
    int64_t total = 0;
    for (EvalImage& e : sel) {
        const fs::path side = o.dir / (e.name + ".json");
        std::error_code ec;
        if (fs::exists(side, ec) && fs::exists(o.dir / (e.name + ".exr"), ec)) {
            const json j = json::parse(read_file_text(side), nullptr, false);
            e.reference_cached = j.is_object() && j.value("spp", 0) == o.spp &&
                                 j.value("seed", uint64_t(0)) == o.seed &&
                                 j.value("dataset_seed", uint64_t(0)) == e.image->seed;
            if (e.reference_cached) e.reference_seconds = j.value("seconds", 0.0);
        }
        if (!e.reference_cached) {
            const Camera& c = d.view(e.image->view).camera;
            total += int64_t(c.width) * c.height * o.spp;
        }
    }
    Progress progress(fmt::format("references at {} spp", o.spp), std::max<int64_t>(1, total));
    if (!o.progress || total == 0) progress.finish();
    for (EvalImage& e : sel) {
        const auto& im = *e.image;
        const fs::path exr = o.dir / (e.name + ".exr"), side = o.dir / (e.name + ".json");
        if (e.reference_cached) {
            e.reference = load_image(exr);
        } else {
            data::RenderSettings rs;
            rs.spp = o.spp;
            rs.seed = data::mix64(im.seed ^ o.seed);
            rs.progress = false;
            const Camera& cam = d.view(im.view).camera;
            const data::PathTraceResult r =
                data::render_reference(*scenes.asset(im.asset), *scenes.env(im.hdri), cam, rs);
            write_exr(exr, r.beauty);
            atomic_write_text(side, json{{"image", e.name},
                                         {"split", im.split},
                                         {"spp", o.spp},
                                         {"seed", o.seed},
                                         {"dataset_seed", im.seed},
                                         {"seconds", r.seconds}}
                                        .dump(2));
            e.reference = r.beauty;
            e.reference_seconds = r.seconds;
            progress.add(int64_t(cam.width) * cam.height * o.spp);
        }
        e.mask =
            data::load_gbuffer_mask(d, im.asset, im.view, e.reference.width, e.reference.height);
        if (e.mask.empty())
            fail(d.root.string(), "no G-buffer for asset {} view {}: the metrics need its mask",
                 im.asset, im.view);
        // A preview to look at, exposed like the metrics (masked median -> 0.18).
        const fs::path png = o.dir / (e.name + ".png");
        std::error_code ec;
        if (!fs::exists(png, ec))
            write_png(png, e.reference, float(std::log2(metrics_exposure(e.reference, e.mask))));
    }
    progress.finish();
    return sel;
}

}  // namespace

EqualPsnrTime path_tracer_time_at(std::vector<std::pair<double, double>> pts, double psnr) {
    if (pts.empty()) fail("path_tracer_time_at", "no path tracer points");
    for (const auto& [ms, p] : pts)
        if (!(ms > 0) || !std::isfinite(p))
            fail("path_tracer_time_at", "point ({} ms, {} dB): expected ms > 0 and a finite PSNR",
                 ms, p);
    std::sort(pts.begin(), pts.end());
    EqualPsnrTime t;
    if (psnr <= pts.front().second) {
        t.ms = pts.front().first;
        t.below_range = psnr < pts.front().second;
        return t;
    }
    for (size_t i = 1; i < pts.size(); ++i) {
        const auto [m0, p0] = pts[i - 1];
        const auto [m1, p1] = pts[i];
        if (psnr <= p1 && p1 > p0 && psnr >= p0) {
            const double u = (psnr - p0) / (p1 - p0);
            t.ms = std::exp(std::log(m0) + u * (std::log(m1) - std::log(m0)));
            return t;
        }
    }
    t.ms = pts.back().first;
    t.above_range = true;
    return t;
}

std::string rows_markdown(const std::vector<MethodRow>& rows) {
    std::string s =
        "| method | ms / frame | PSNR (dB) | SSIM | held-out HDRIs | held-out views | "
        "held-out asset |\n|---|---|---|---|---|---|---|\n";
    for (const MethodRow& r : rows) {
        s += fmt::format("| {} | {} | {:.2f} | {:.4f}", r.method, ms_text(r.all.ms), r.all.psnr,
                         r.all.ssim);
        for (const auto& sp : kTestSplits) {
            auto it = r.splits.find(sp);
            s += it == r.splits.end() ? std::string(" | ")
                                      : fmt::format(" | {:.2f}", it->second.psnr);
        }
        s += " |\n";
    }
    return s;
}

// ---- time vs error
// -------------------------------------------------------------------------------

json TimeVsErrorResult::to_json() const {
    json rj = json::array();
    for (const MethodRow& r : rows) rj.push_back(row_json(r));
    return {{"rows", rj},
            {"speedup_at_equal_psnr", speedup},
            {"path_tracer_ms_at_equal_psnr", equal_psnr.ms},
            {"speedup_is_lower_bound", equal_psnr.above_range},
            {"speedup_is_upper_bound", equal_psnr.below_range},
            {"split_speedup", split_speedup}};
}

TimeVsErrorResult run_time_vs_error(const TimeVsErrorOptions& o) {
    if (o.path_tracer_spp.empty()) fail("--spp", "expected at least one path tracer spp");
    for (int s : o.path_tracer_spp)
        if (s < 1) fail("--spp", "{} is not a sample count; expected >= 1", s);
    const data::Dataset d = data::load_dataset(o.data);
    const Shader shader = Shader::load(o.model);
    SceneCache scenes{d, {}, {}};
    const std::vector<EvalImage> images =
        images_for(scenes, o.images_per_split, o.reference, o.out);
    TimeVsErrorResult res;

    res.rows = eval_path_tracer(scenes, images, o.path_tracer_spp, 0x7ace7ace, o.progress);

    spdlog::info("time vs error: neural runtime");
    MethodRow neural = eval_neural(shader, scenes, images, {}, o.repeats);
    neural.method = "lsf neural runtime";
    neural.kind = "neural";
    neural.id = "neural";
    res.rows.push_back(neural);

    if (o.baselines) {
        fs::path direct = o.direct_only_model;
        if (direct.empty()) {
            direct = trained_variant(o.data, o.model, o.out, "no_field", drop_field, o.train_steps,
                                     o.progress);
        }
        spdlog::info("time vs error: direct-only model {}", direct.string());
        const Shader direct_shader = Shader::load(direct);
        MethodRow row = eval_neural(direct_shader, scenes, images, {}, o.repeats);
        row.method = "direct-only (no field)";
        row.kind = "baseline";
        row.id = "direct_only";
        row.info["model"] = direct.string();
        res.rows.push_back(row);

        spdlog::info("time vs error: uniform SkyDome");
        row = eval_neural(shader, scenes, images, {uniform_skydome(shader.config().skydome), {}},
                          o.repeats);
        row.method = "uniform SkyDome (no thresholds)";
        row.kind = "baseline";
        row.id = "uniform_skydome";
        res.rows.push_back(row);

        BaselineCache cache{scenes, shader.config().skydome, {}, {}};
        spdlog::info("time vs error: Lambert + SH");
        res.rows.push_back(eval_lambert_sh(cache, images));
        spdlog::info("time vs error: analytic GGX + Burley (Ceres fit)");
        res.rows.push_back(eval_analytic(cache, images, o.fit_pixels, o.progress));
    }

    // Speed-up at equal PSNR, overall and per split.
    auto curve = [&](const std::string& split) {
        std::vector<std::pair<double, double>> pts;
        for (const MethodRow& r : res.rows)
            if (r.kind == "path_tracer") {
                const SplitScore& s = split.empty() ? r.all : r.splits.at(split);
                pts.emplace_back(s.ms, s.psnr);
            }
        return pts;
    };
    res.equal_psnr = path_tracer_time_at(curve(""), neural.all.psnr);
    res.speedup = res.equal_psnr.ms / std::max(1e-9, neural.all.ms);
    for (const auto& [sp, s] : neural.splits)
        res.split_speedup[sp] = path_tracer_time_at(curve(sp), s.psnr).ms / std::max(1e-9, s.ms);

    // Outputs.
    PlotSpec plot;
    plot.title = fmt::format("PSNR against time per frame ({} test images vs {} spp)",
                             images.size(), o.reference.spp);
    plot.x_label = "time per frame (log)";
    plot.y_label = "PSNR (dB)";
    plot.log_x = true;
    PlotSeries pt{"path tracer", {}, {}, {}, plot_black(), true, true};
    for (const MethodRow& r : res.rows)
        if (r.kind == "path_tracer") {
            pt.x.push_back(r.all.ms);
            pt.y.push_back(r.all.psnr);
            pt.point_labels.push_back(fmt::format("{} spp", r.spp));
        }
    plot.series.push_back(pt);
    int c = 0;
    for (const MethodRow& r : res.rows)
        if (r.kind != "path_tracer")
            plot.series.push_back(
                {r.method, {r.all.ms}, {r.all.psnr}, {r.id}, plot_colour(c++), false, true});
    std::string md = rows_markdown(res.rows);
    std::vector<std::string> per_split;
    for (const auto& [sp, x] : res.split_speedup)
        per_split.push_back(fmt::format("{} {:.0f}x", sp, x));
    md += fmt::format(
        "\nSpeed-up of the neural runtime over the path tracer at equal PSNR ({:.2f} dB): "
        "{}{:.0f}x (path tracer {} interpolated on its curve, runtime {}); per split: {}.\n",
        neural.all.psnr,
        res.equal_psnr.above_range   ? ">= "
        : res.equal_psnr.below_range ? "<= "
                                     : "",
        res.speedup, ms_text(res.equal_psnr.ms), ms_text(neural.all.ms),
        fmt::join(per_split, ", "));
    json j = res.to_json();
    j["data"] = o.data.string();
    j["model"] = o.model.string();
    j["reference_spp"] = o.reference.spp;
    j["images"] = json::array();
    for (const EvalImage& e : images)
        j["images"].push_back({{"image", e.name}, {"split", e.image->split}});
    write_outputs(o.out, "time_vs_error", res.rows, md, j, plot_chart(plot));
    return res;
}

// ---- ablations
// -----------------------------------------------------------------------------------

std::vector<std::string> ablation_ids() {
    return {"thresholds",    "paper_clip",       "k_max_64",         "k_max_128",
            "k_max_256",     "exact_visibility", "antialias_1",      "antialias_2",
            "antialias_all", "no_field",         "field_kind",       "no_subsurface",
            "transmission",  "diffusion",        "effective_albedo", "shell"};
}

json AblationResult::to_json() const {
    json rj = json::array();
    for (const MethodRow& r : rows) rj.push_back(row_json(r));
    return {{"rows", rj}};
}

AblationResult run_ablations(const AblationOptions& o) {
    const std::vector<std::string> known = ablation_ids();
    for (const std::string& id : o.only)
        if (std::find(known.begin(), known.end(), id) == known.end())
            fail("--only", "unknown ablation \"{}\" (expected one of: {})", id,
                 fmt::join(known, ", "));
    auto want = [&](const std::string& id) {
        return o.only.empty() || std::find(o.only.begin(), o.only.end(), id) != o.only.end();
    };
    const data::Dataset d = data::load_dataset(o.data);
    const Shader shader = Shader::load(o.model);
    const ModelConfig& mc = shader.config();
    SceneCache scenes{d, {}, {}};
    const std::vector<EvalImage> images =
        images_for(scenes, o.images_per_split, o.reference, o.out);
    AblationResult res;

    auto push = [&](MethodRow row, std::string id, std::string method) {
        row.id = std::move(id);
        row.method = std::move(method);
        row.kind = row.id == "full" ? "neural" : "ablation";
        spdlog::info("ablation {}: {:.2f} dB, {}", row.id, row.all.psnr, ms_text(row.all.ms));
        res.rows.push_back(std::move(row));
    };
    push(eval_neural(shader, scenes, images, {}, o.repeats), "full",
         fmt::format("full model (K_max {}, {} visibility)", mc.skydome.K_max, "cached"));

    if (want("thresholds"))
        push(eval_neural(shader, scenes, images, {uniform_skydome(mc.skydome), {}}, o.repeats),
             "thresholds", "no importance thresholds (uniform SkyDome)");
    if (want("paper_clip")) {
        SkyDomeSettings s = mc.skydome;
        s.intensity_mode = s.intensity_mode == IntensityMode::EnergyKeeping
                               ? IntensityMode::PaperClip
                               : IntensityMode::EnergyKeeping;
        push(eval_neural(shader, scenes, images, {s, {}}, o.repeats), "paper_clip",
             s.intensity_mode == IntensityMode::PaperClip ? "paper clip (intensity energy lost)"
                                                          : "energy keeping intensity mode");
    }
    for (int k : {64, 128, 256}) {
        const std::string id = fmt::format("k_max_{}", k);
        if (!want(id) || k == mc.skydome.K_max) continue;  // the model's own K_max is "full"
        SkyDomeSettings s = mc.skydome;
        s.K_max = k;
        push(eval_neural(shader, scenes, images, {s, {}}, o.repeats), id,
             fmt::format("K_max {} lights", k));
    }
    if (want("exact_visibility")) {
        NeuralSetup s;
        s.render.exact_visibility = true;
        push(eval_neural(shader, scenes, images, s, o.repeats), "exact_visibility",
             "exact visibility (shadow rays)");
    }
    for (int n : {1, 2}) {
        const std::string id = fmt::format("antialias_{}", n);
        if (!want(id) || n == RenderOptions{}.antialias) continue;
        NeuralSetup s;
        s.render.antialias = n;
        push(eval_neural(shader, scenes, images, s, o.repeats), id,
             n == 1 ? std::string("pixel centres only (no antialiasing)")
                    : fmt::format("{0} x {0} sub-pixel rays on edge pixels", n));
    }
    if (want("antialias_all")) {
        NeuralSetup s;
        s.render.antialias_all_pixels = true;
        push(eval_neural(shader, scenes, images, s, o.repeats), "antialias_all",
             fmt::format("every pixel supersampled ({0} x {0})", s.render.antialias));
    }
    auto trained = [&](const std::string& id, const std::string& method,
                       const std::function<void(ModelConfig&)>& edit) {
        ModelConfig probe = mc;
        edit(probe);
        if (probe == mc) {
            spdlog::info("ablation {}: the model already is this variant; skipped", id);
            return;
        }
        const fs::path w =
            trained_variant(o.data, o.model, o.out, id, edit, o.train_steps, o.progress);
        MethodRow row = eval_neural(Shader::load(w), scenes, images, {}, o.repeats);
        row.info["model"] = w.string();
        push(std::move(row), id, method);
    };
    if (want("no_field")) trained("no_field", "no light sampling field (trained)", drop_field);
    if (want("field_kind") && mc.terms.field) {
        const bool to_transfer = !mc.terms.transfer_field;
        trained(to_transfer ? "transfer_field" : "code_field",
                to_transfer ? "transfer field instead of the code field (trained)"
                            : "code field instead of the transfer field (trained)",
                [to_transfer](ModelConfig& c) { c.terms.transfer_field = to_transfer; });
    }
    if (want("no_subsurface"))
        trained("no_subsurface", "no subsurface branch (trained: sigma = 0)",
                [](ModelConfig& c) { c.terms.learned_scattering = false; });
    if (want("transmission"))
        trained(mc.terms.transmission ? "no_transmission" : "transmission",
                mc.terms.transmission ? "no transmission term (trained)"
                                      : "with the transmission term (trained)",
                [](ModelConfig& c) { c.terms.transmission = !c.terms.transmission; });
    if (want("diffusion"))
        trained(mc.terms.diffusion ? "no_diffusion" : "diffusion",
                mc.terms.diffusion ? "no diffusion term (trained)"
                                   : "with the diffusion term (trained)",
                [](ModelConfig& c) { c.terms.diffusion = !c.terms.diffusion; });
    if (want("effective_albedo"))
        trained(mc.terms.effective_albedo ? "map_albedo" : "effective_albedo",
                mc.terms.effective_albedo ? "the map's albedo, not the effective one (trained)"
                                          : "version 6's effective albedo (trained)",
                [](ModelConfig& c) { c.terms.effective_albedo = !c.terms.effective_albedo; });
    if (want("shell")) {
        const int S = mc.shell.samples > 1 ? 1 : 3;
        trained(S == 1 ? "shell_1" : "shell_3",
                fmt::format("{} shell sample{} (trained)", S, S == 1 ? "" : "s"),
                [S](ModelConfig& c) { c.shell.samples = S; });
    }

    PlotSpec plot;
    plot.title =
        fmt::format("Ablations: PSNR against time per frame ({} test images)", images.size());
    plot.x_label = "time per frame (log)";
    plot.y_label = "PSNR (dB)";
    plot.log_x = true;
    for (size_t i = 0; i < res.rows.size(); ++i)
        plot.series.push_back({res.rows[i].method,
                               {res.rows[i].all.ms},
                               {res.rows[i].all.psnr},
                               {res.rows[i].id},
                               i == 0 ? plot_black() : plot_colour(int(i) - 1),
                               false,
                               true});
    std::string md = rows_markdown(res.rows);
    json j = res.to_json();
    j["data"] = o.data.string();
    j["model"] = o.model.string();
    j["reference_spp"] = o.reference.spp;
    write_outputs(o.out, "ablations", res.rows, md, j, plot_chart(plot));
    return res;
}

}  // namespace lsf::bench
