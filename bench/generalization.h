// `lsf bench generalization` (issue 18): a model on a world it never saw, against converged
// references, binned the way a user would ask "does it work for my asset?".
//
// The held-out world, built here from seeds no dataset preset uses:
//   - procedural heads at three Monk Skin Tone levels, one per bin (MST 2, 5, 8.5: light, medium,
//     dark), each with its own head shape (the generator's seeded proportions) and mesh density
//     (15K, 30K, 60K triangles);
//   - a procedural jade object (its seeded IOR, mean free path and carving);
//   - a mesh from outside the generator: `external_mesh`, by default Wuson, the MilkShape 3D
//     character of the Open Asset Import Library's test models (Debian `assimp-testmodels`,
//     BSD-3-clause; /usr/share/assimp/models/OBJ/WusonOBJ.obj: 3732 triangles, no UVs), scaled to
//     a head's 25 cm and given the MST 5 skin material;
//   - one HDRI of each kind (studio, sky, interior, overcast, random), seeded rotations.
// Every asset is seen under every HDRI from its own seeded view at `sizes[0]` (96^2); the larger
// sizes (256^2) render `large_images` of those cases, and the contact sheet `sheet_images` at
// `sheet_size` (512^2, against `sheet_spp` references: what a person looks at, and the outlier
// check at that size).
//
// Per image, against the path tracer at `spp` (1024), masked by its hit mask:
//   - PSNR (core/metrics.h compare_images: tone-mapped, the metrics' exposure);
//   - the per-channel mean ratio, sum(runtime) / sum(reference) over the mask
//     (ImageMetrics::mean_ratio: a blue shift that tone-mapped PSNR hides shows here);
//   - outlier pixels: runtime luminance below 0.35x or above 3x the reference's, blurred over
//     the mask (Gaussian, sigma 1.5 px), counting only pixels whose 5 x 5 neighbourhood is all
//     surface (silhouettes apart) and where the blurred reference is above 1e-3 of its masked
//     median (a black shadow has no ratio).
// Bins (skin tones, jade, heads, external mesh, HDRI kinds, sizes, sheet) take the mean and the
// worst PSNR, the mean of their images' channel ratios, and the outliers (total and the worst
// image's); each target of the issue is checked.
// References are cached in <out>/references (EXR + mask + JSON sidecar; another spp or seed
// renders again); the runtime's images go to <out>/renders (EXR + PNG), and every image's scene
// (asset .glb, HDRI .exr, scene JSON) to <out>/scenes, so that any renderer can redo one case.
#pragma once

#include "core/image.h"
#include "core/math.h"

#include <nlohmann/json.hpp>

#include <cstdint>

#include <filesystem>
#include <string>
#include <vector>

namespace lsf::bench {

struct GeneralizationOptions {
    std::filesystem::path model;  // weights file; empty: the built-in general model
    std::filesystem::path out;    // references, renders, scenes, the report and the contact sheet
    std::vector<int> sizes = {96, 256};
    int spp = 1024;        // references
    int large_images = 2;  // cases rendered at each size after the first
    int sheet_size = 512;  // 0: no contact sheet
    int sheet_spp = 32;
    int sheet_images = 3;
    int head_texture = 512;
    std::filesystem::path external_mesh = "/usr/share/assimp/models/OBJ/WusonOBJ.obj";
    // The three skin heads share the first one's shape and mesh (15K triangles), so that the
    // skin-tone bins differ in tone alone (a control for the tone bins' gap).
    bool same_head_shape = false;
    uint64_t seed = 0x9e4e7a11;  // the held-out world's
    bool progress = true;
};

// One image's outlier pixels (see the header comment) among the `checked` ones (interior,
// reference lit). `test` RGB or RGBA, `reference` RGB, same size. (The per-channel mean ratio
// is compare_images' ImageMetrics::mean_ratio.)
struct OutlierPixels {
    int64_t outliers = 0, checked = 0;
};
OutlierPixels outlier_pixels(const Image& test, const Image& reference,
                             const std::vector<uint8_t>& mask);

struct GeneralizationResult {
    nlohmann::json report;  // images, bins, targets, worst bin, model, settings
};

// Writes <out>/generalization.{json,md} and <out>/generalization_sheet.png. Throws lsf::Error
// for bad options or a missing external mesh (naming the file and the Debian package).
GeneralizationResult run_generalization(const GeneralizationOptions& options);

// The report's markdown table (bins, then targets).
std::string generalization_markdown(const nlohmann::json& report);

}  // namespace lsf::bench
