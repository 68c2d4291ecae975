// `lsf compare --test A.exr --reference B.exr [--mask M.exr] [--json]`: the project's image
// metrics (core/metrics.h: masked, tone-mapped PSNR and SSIM by the reference's exposure, and
// relative MSE in linear HDR) for any two images, e.g. a render of any renderer against a
// dataset beauty or a high-spp reference. The mask may be a dataset G-buffer (its mask.Y channel),
// an RGBA render (its alpha) or any image whose first channel > 0.5 selects a pixel.
#include "cli/command.h"
#include "core/error.h"
#include "core/image.h"
#include "core/metrics.h"

#include <nlohmann/json.hpp>

#include <iostream>

namespace lsf::cli {
namespace {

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

int run(const Options& o) {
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
              "Image metrics (masked, tone-mapped PSNR / SSIM, relative MSE) of two images",
              [](CLI::App& app) {
                  auto o = std::make_shared<Options>();
                  app.add_option("--test", o->test, "Image under test (EXR, HDR, PNG, ...)")
                      ->required()
                      ->check(CLI::ExistingFile);
                  app.add_option("--reference", o->reference, "Reference image; sets the exposure")
                      ->required()
                      ->check(CLI::ExistingFile);
                  app.add_option("--mask", o->mask,
                                 "Mask image: a G-buffer (mask.Y), an RGBA render (A) or any "
                                 "image whose first channel > 0.5 selects a pixel; default: all")
                      ->check(CLI::ExistingFile);
                  app.add_flag("--json", o->json, "Print one JSON object on stdout");
                  return [o]() { return run(*o); };
              });

}  // namespace
}  // namespace lsf::cli
