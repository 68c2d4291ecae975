// `lsf eval --model M.lsfw --data DIR [--split test] [--json]`
//
// Renders every image of a dataset split (datasets-synthetic/dataset.h) with the neural runtime
// and compares it with the path-traced reference: masked PSNR / SSIM on tone-mapped images and
// relative MSE (core/metrics.h), per image, per split (test_hdri / test_view / test_asset: held
// out HDRIs, views, assets) and overall, with milliseconds per frame (render only; prepare is
// reported apart). The mask is the dataset's G-buffer mask, or the runtime's alpha without one.
// `--split` is a prefix: "test" takes the three held-out splits, "val", "train", "test_view"...
#include "cli/command.h"
#include "core/error.h"
#include "core/image.h"
#include "core/metrics.h"
#include "datasets-synthetic/dataset.h"
#include "lsf/shader.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>

namespace eval_cmd {

struct Opts {
    std::string model, data, split = "test";
    bool json = false;
    bool exact_visibility = false;
    int antialias = lsf::RenderOptions{}.antialias;
    bool antialias_all = false;
};

struct Acc {
    int count = 0;
    double psnr = 0, ssim = 0, rel_mse = 0, ms = 0;
    void add(double p, double s, double r, double m) {
        ++count, psnr += p, ssim += s, rel_mse += r, ms += m;
    }
    nlohmann::json mean() const {
        const double n = std::max(count, 1);
        return {{"images", count},
                {"psnr", psnr / n},
                {"ssim", ssim / n},
                {"rel_mse", rel_mse / n},
                {"ms_per_frame", ms / n}};
    }
};

int run(const Opts& o) {
    using Clock = std::chrono::steady_clock;
    const lsf::Shader shader = lsf::Shader::load(o.model);
    const lsf::data::Dataset d = lsf::data::load_dataset(o.data);
    const auto images = d.images_in(o.split);
    if (images.empty())
        lsf::fail(o.data,
                  "no images in split \"{}\" (splits: train, val, test_hdri, test_view, "
                  "test_asset; a prefix such as \"test\" takes several)",
                  o.split);

    std::map<std::string, lsf::PreparedAsset> assets;
    std::map<std::string, lsf::PreparedEnvironment> envs;
    std::map<std::string, lsf::EnvMap> maps;  // the background of each HDRI's renders
    double prepare_ms = 0.0;
    lsf::RenderOptions ro;
    ro.exact_visibility = o.exact_visibility;
    ro.antialias = o.antialias;
    ro.antialias_all_pixels = o.antialias_all;
    nlohmann::json rows = nlohmann::json::array();
    std::map<std::string, Acc> by_split;
    Acc all;
    std::vector<double> frame_ms;
    for (const lsf::data::DatasetImage* im : images) {
        const auto t0 = Clock::now();
        if (!assets.count(im->asset))
            assets[im->asset] = shader.prepare(lsf::load_asset(d.resolve(d.asset(im->asset).path)));
        if (!envs.count(im->hdri)) {
            const auto& h = d.hdri(im->hdri);
            maps[im->hdri] = lsf::EnvMap::load(d.resolve(h.path), h.rotation_deg);
            envs[im->hdri] = shader.prepare(maps[im->hdri]);
        }
        // The references show the HDRI where the pixel is not covered.
        ro.background = &maps[im->hdri];
        prepare_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        const lsf::RenderResult r =
            shader.render(assets[im->asset], envs[im->hdri], d.view(im->view).camera, ro);
        const lsf::Image ref = lsf::load_image(d.resolve(im->path));
        std::vector<uint8_t> mask =
            lsf::data::load_gbuffer_mask(d, im->asset, im->view, r.image.width, r.image.height);
        if (mask.empty()) mask = lsf::coverage_mask(r.image);
        const lsf::ImageMetrics m = lsf::compare_images(r.image, ref, mask);
        rows.push_back({{"asset", im->asset},
                        {"hdri", im->hdri},
                        {"view", im->view},
                        {"split", im->split},
                        {"psnr", m.psnr},
                        {"ssim", m.ssim},
                        {"rel_mse", m.rel_mse},
                        {"ms", r.stats.total_ms},
                        {"lights_per_sample", r.stats.mean_lights_per_sample()}});
        by_split[im->split].add(m.psnr, m.ssim, m.rel_mse, r.stats.total_ms);
        all.add(m.psnr, m.ssim, m.rel_mse, r.stats.total_ms);
        frame_ms.push_back(r.stats.total_ms);
        if (!o.json)
            fmt::print("{:<12} {:<10} {:<10} {:<8}  PSNR {:6.2f} dB  SSIM {:.4f}  {:7.1f} ms\n",
                       im->split, im->asset, im->hdri, im->view, m.psnr, m.ssim, r.stats.total_ms);
    }
    std::sort(frame_ms.begin(), frame_ms.end());
    nlohmann::json splits = nlohmann::json::object();
    for (const auto& [name, acc] : by_split) splits[name] = acc.mean();
    nlohmann::json mean = all.mean();
    mean["median_ms_per_frame"] = frame_ms[frame_ms.size() / 2];
    if (o.json) {
        fmt::print("{}\n", nlohmann::json{{"model", o.model},
                                          {"data", o.data},
                                          {"split", o.split},
                                          {"images", rows},
                                          {"by_split", splits},
                                          {"mean", mean},
                                          {"prepare_ms", prepare_ms}}
                               .dump());
    } else {
        for (const auto& [name, acc] : by_split) {
            const auto j = acc.mean();
            fmt::print("{:<12} {} images  PSNR {:6.2f} dB  SSIM {:.4f}  {:7.1f} ms/frame\n", name,
                       acc.count, j["psnr"].get<double>(), j["ssim"].get<double>(),
                       j["ms_per_frame"].get<double>());
        }
        fmt::print(
            "mean         {} images  PSNR {:6.2f} dB  SSIM {:.4f}  {:7.1f} ms/frame "
            "(prepare {:.0f} ms total)\n",
            all.count, mean["psnr"].get<double>(), mean["ssim"].get<double>(),
            mean["ms_per_frame"].get<double>(), prepare_ms);
    }
    return 0;
}

lsf::cli::Registrar reg(
    "eval", "PSNR / SSIM and ms per frame of a .lsfw model on a dataset split", [](CLI::App& app) {
        auto o = std::make_shared<Opts>();
        app.add_option("--model", o->model, "Weights file (.lsfw)")
            ->required()
            ->check(CLI::ExistingFile);
        app.add_option("--data", o->data, "Dataset folder (manifest.json)")
            ->required()
            ->check(CLI::ExistingDirectory);
        app.add_option("--split", o->split,
                       "Split or prefix: test (= test_hdri + test_view + test_asset), val, train")
            ->default_val("test");
        app.add_flag("--exact-visibility", o->exact_visibility,
                     "Per-sample shadow rays instead of the visibility cache");
        lsf::cli::add_antialias_options(app, o->antialias, o->antialias_all);
        app.add_flag("--json", o->json, "Print one JSON object on stdout");
        return [o]() { return run(*o); };
    });

}  // namespace eval_cmd
