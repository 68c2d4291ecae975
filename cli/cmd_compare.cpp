// `lsf compare --test A.exr --reference B.exr [--mask M.exr] [--json]`: the project's image
// metrics (core/metrics.h: masked, tone-mapped PSNR and SSIM by the reference's exposure, and
// relative MSE in linear HDR) for any two images, e.g. a render of any renderer against a
// dataset beauty or a high-spp reference. The mask may be a dataset G-buffer (its mask.Y channel),
// an RGBA render (its alpha) or any image whose first channel > 0.5 selects a pixel.
//
// Two weights files (.lsfw) compare tensor by tensor instead: whether they are bit-identical,
// the largest absolute difference and the largest relative one, max |a - b| / max |b| per
// tensor (the worst tensor), e.g. a data-parallel run against a 1-process run.
#include "cli/command.h"
#include "core/error.h"
#include "core/image.h"
#include "core/metrics.h"
#include "model/weights_file.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include <iostream>

namespace lsf::cli {
namespace compare_cmd {

struct Options {
    std::string test, reference, mask;
    bool json = false;
};

// The mask channel of an image file: mask.Y (G-buffer), A (RGBA render) or the first channel.
Image load_mask(const std::string& path) {
    const Image all = load_image_channels(path);
    int c = all.channel_index("mask.Y");
    if (c < 0) c = all.channel_index("A");
    if (c < 0) c = 0;
    Image m(all.width, all.height, 1, 0.0f);
    for (int y = 0; y < all.height; ++y)
        for (int x = 0; x < all.width; ++x) m.at(x, y)[0] = all.at(x, y)[c];
    return m;
}

int compare_weights(const Options& o) {
    const WeightsFile a = read_weights_file(o.test), b = read_weights_file(o.reference);
    if (a.tensors.size() != b.tensors.size())
        fail(o.test, "{} tensors, the reference has {} ({})", a.tensors.size(), b.tensors.size(),
             o.reference);
    bool identical = true;
    double max_abs = 0.0, max_rel = 0.0;
    std::string worst;
    for (const WeightsTensor& ta : a.tensors) {
        const WeightsTensor& tb = b.at(ta.name);
        if (ta.shape != tb.shape)
            fail(o.test, "tensor {}: shape differs from the reference", ta.name);
        identical = identical && std::memcmp(ta.data.data(), tb.data.data(),
                                             ta.data.size() * sizeof(float)) == 0;
        double diff = 0.0, scale = 0.0;
        for (size_t i = 0; i < ta.data.size(); ++i) {
            diff = std::max(diff, std::abs(double(ta.data[i]) - double(tb.data[i])));
            scale = std::max(scale, std::abs(double(tb.data[i])));
        }
        const double rel = diff == 0.0 ? 0.0 : scale > 0.0 ? diff / scale : INFINITY;
        max_abs = std::max(max_abs, diff);
        if (worst.empty() || rel > max_rel) {
            max_rel = rel;
            worst = ta.name;
        }
    }
    if (o.json) {
        std::cout << nlohmann::json{{"test", o.test},
                                    {"reference", o.reference},
                                    {"tensors", a.tensors.size()},
                                    {"identical", identical},
                                    {"max_abs_diff", max_abs},
                                    {"max_rel_diff", max_rel},
                                    {"worst_tensor", worst}}
                         .dump()
                  << "\n";
    } else {
        std::cout << fmt::format("{} tensors: {}; max |a - b| {:.3g}, max relative {:.3g} ({})\n",
                                 a.tensors.size(), identical ? "bit-identical" : "different",
                                 max_abs, max_rel, worst);
    }
    return 0;
}

int run(const Options& o) {
    auto weights = [](const std::string& p) { return p.ends_with(".lsfw"); };
    if (weights(o.test) || weights(o.reference)) {
        if (!weights(o.test) || !weights(o.reference) || !o.mask.empty())
            fail(o.test,
                 "a weights file compares with a weights file (--test and --reference "
                 ".lsfw, no --mask)");
        return compare_weights(o);
    }
    const Image test = load_image(o.test);
    const Image reference = load_image(o.reference);
    if (test.width != reference.width || test.height != reference.height)
        fail(o.test, "size {} x {}: expected the reference's {} x {} ({})", test.width, test.height,
             reference.width, reference.height, o.reference);
    Image mask;
    if (!o.mask.empty()) {
        mask = load_mask(o.mask);
        if (mask.width != reference.width || mask.height != reference.height)
            fail(o.mask, "size {} x {}: expected the reference's {} x {}", mask.width, mask.height,
                 reference.width, reference.height);
    }
    const ImageMetrics m = compare_images(test, reference, mask.empty() ? nullptr : &mask);
    if (o.json) {
        nlohmann::json j = {{"test", o.test},
                            {"reference", o.reference},
                            {"mask", o.mask},
                            {"psnr", m.psnr},
                            {"ssim", m.ssim},
                            {"rel_mse", m.rel_mse},
                            {"pixels", m.pixels},
                            {"nonfinite_pixels", m.nonfinite_pixels},
                            {"exposure", m.exposure},
                            {"mean_ratio", {m.mean_ratio[0], m.mean_ratio[1], m.mean_ratio[2]}}};
        std::cout << j.dump() << "\n";
    } else {
        std::cout << fmt::format("PSNR {:.2f} dB  SSIM {:.4f}  relMSE {:.4g}  ({} pixels{})\n",
                                 m.psnr, m.ssim, m.rel_mse, m.pixels,
                                 m.nonfinite_pixels
                                     ? fmt::format(", {} non-finite", m.nonfinite_pixels)
                                     : std::string());
    }
    return 0;
}

Registrar reg("compare",
              "Image metrics (masked, tone-mapped PSNR / SSIM, relative MSE) of two images, or "
              "the differences of two weights files (.lsfw)",
              [](CLI::App& app) {
                  auto o = std::make_shared<Options>();
                  app.add_option("--test", o->test,
                                 "Image under test (EXR, HDR, PNG, ...) or weights file (.lsfw)")
                      ->required()
                      ->check(CLI::ExistingFile);
                  app.add_option("--reference", o->reference,
                                 "Reference image (sets the exposure) or weights file")
                      ->required()
                      ->check(CLI::ExistingFile);
                  app.add_option("--mask", o->mask,
                                 "Mask image: a G-buffer (mask.Y), an RGBA render (A) or any "
                                 "image whose first channel > 0.5 selects a pixel; default: all")
                      ->check(CLI::ExistingFile);
                  app.add_flag("--json", o->json, "Print one JSON object on stdout");
                  return [o]() { return run(*o); };
              });

}  // namespace compare_cmd
}  // namespace lsf::cli
