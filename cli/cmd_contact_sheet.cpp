// `lsf contact-sheet --data DIR --renders DIR --split test_hdri --out sheet.png`: one row per
// dataset image of the split: prediction | reference | error heatmap, each exposed by the
// reference's metric exposure (core/metrics.h) so the two halves are directly comparable, the
// row's PSNR in the log. Predictions are `<renders>/<asset>_<hdri>_<view>.exr` (what
// `lsf render --scene DIR/scenes/<same>.json --out ...` writes); images without one are skipped.
#include "cli/command.h"
#include "core/error.h"
#include "core/image.h"
#include "core/metrics.h"
#include "datasets-synthetic/dataset.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>

namespace lsf::cli {
namespace contact_sheet_cmd {

namespace fs = std::filesystem;

struct Options {
    std::string data, renders, split = "test_hdri", out;
    int max_rows = 16;
};

std::vector<uint8_t> mask_of(const data::Dataset& d, const data::DatasetImage& im, int W, int H) {
    std::vector<uint8_t> m(size_t(W) * H, 1);
    const data::DatasetGBuffer* g = d.gbuffer(im.asset, im.view);
    if (!g) return m;
    const Image gb = load_image_channels(d.resolve(g->path));
    const int c = gb.channel_index("mask.Y");
    if (c < 0 || gb.width != W || gb.height != H) return m;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) m[size_t(y) * W + x] = gb.at(x, y)[c] > 0.5f ? 1 : 0;
    return m;
}

int run(const Options& o) {
    const data::Dataset d = data::load_dataset(o.data);
    std::vector<const data::DatasetImage*> rows;
    for (const data::DatasetImage* im : d.images_in(o.split)) {
        const fs::path pred = fs::path(o.renders) / (im->path.stem().string() + ".exr");
        if (fs::exists(pred)) rows.push_back(im);
        if (int(rows.size()) >= o.max_rows) break;
    }
    if (rows.empty())
        fail(o.renders, "no renders named <asset>_<hdri>_<view>.exr for split '{}' of {}", o.split,
             o.data);
    const Image first = load_image(d.resolve(rows[0]->path));
    const int W = first.width, H = first.height;
    Image sheet = Image::rgb(3 * W, H * int(rows.size()));
    for (size_t r = 0; r < rows.size(); ++r) {
        const data::DatasetImage& im = *rows[r];
        const Image ref = load_image(d.resolve(im.path));
        const Image pred = load_image(fs::path(o.renders) / (im.path.stem().string() + ".exr"));
        if (ref.width != W || ref.height != H || pred.width != W || pred.height != H)
            fail(o.renders, "{}: size {} x {} (reference {} x {}): expected {} x {} for every row",
                 im.path.stem().string(), pred.width, pred.height, ref.width, ref.height, W, H);
        const std::vector<uint8_t> mask = mask_of(d, im, W, H);
        const ImageMetrics m = compare_images(pred, ref, mask);
        const Image strip = comparison_strip(pred, ref, mask, m.exposure);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < 3 * W; ++x) sheet.set_rgb(x, int(r) * H + y, strip.rgb_at(x, y));
        spdlog::info("{}: PSNR {:.2f} dB, SSIM {:.4f}", im.path.stem().string(), m.psnr, m.ssim);
    }
    write_png(o.out, sheet);
    spdlog::info("contact sheet ({} rows: prediction | reference | error) -> {}", rows.size(),
                 o.out);
    return 0;
}

Registrar reg("contact-sheet",
              "Prediction | reference | error rows for a dataset split, as one PNG",
              [](CLI::App& app) {
                  auto o = std::make_shared<Options>();
                  app.add_option("--data", o->data, "Dataset folder")
                      ->required()
                      ->check(CLI::ExistingDirectory);
                  app.add_option("--renders", o->renders,
                                 "Folder of predictions named <asset>_<hdri>_<view>.exr")
                      ->required()
                      ->check(CLI::ExistingDirectory);
                  app.add_option("--split", o->split,
                                 "Split or prefix (test_hdri, test, val, ...)");
                  app.add_option("--max-rows", o->max_rows, "At most this many rows")
                      ->check(CLI::PositiveNumber);
                  app.add_option("--out", o->out, "Output PNG")->required();
                  return [o]() { return run(*o); };
              });

}  // namespace contact_sheet_cmd
}  // namespace lsf::cli
