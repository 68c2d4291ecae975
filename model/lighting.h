// Prepared lighting of one HDRI (DESIGN.md section 4): the SkyDome LightSet, the energy
// normaliser E and the token arrays the lighting encoder embeds (the encoder network and its
// pooling are in model/model_config.h and the model; this file only builds the inputs).
//
// Energy normaliser: E = luminance(env.energy()) = integral of lum(L) over the sphere (> 0), or
// 0 for a black map. Token colours are divided by E and the field's output is multiplied by it,
// so every network input is invariant to the HDRI's scale and render(k x HDRI) = k x
// render(HDRI) to float rounding. A black map gives E = 0, zero colours (inv_energy = 0, no
// NaN), no lights and a black image.
//
// Token rows, kTokenWidth = 7 floats: direction (3, unit, world frame, rotation applied),
// colour (3), solid angle (1):
//   environment tokens: one per pixel of env.downsample(token_height, token_width)
//                       (area-correct, DESIGN.md: 100 x 150), row-major from the zenith row;
//   light tokens:       one per kept SkyDome light, in LightSet order, direction w_k and
//                       radiance L_k = L_Omega_k / Omega_k.
//   colour  c = 4 pi L / E per channel: a uniform grey environment has c = 1. With
//           colour_encoding = Log1p (default) the token holds log1p(c), which keeps a 1e5 x sun
//           in a range an MLP can use; Linear keeps c.
//   solid angle input  Omega * count / (4 pi): 1 for a cell of the mean size (count = tokens
//           of the map, or the SkyDome's candidate count for lights).
// Pooling weights (what the encoder's solid-angle-weighted sum uses): Omega / (4 pi) per token
// (they sum to 1 over the environment tokens).
#pragma once

#include "core/envmap.h"
#include "core/skydome.h"
#include "core/specular_map.h"

#include <nlohmann/json_fwd.hpp>

#include <array>

#include <string>
#include <vector>

namespace lsf {

inline constexpr int kTokenWidth = 7;

enum class ColourEncoding { Linear, Log1p };

struct LightingSettings {
    int token_height = 100;  // H of the downsampled HDRI
    int token_width = 150;   // W
    ColourEncoding colour_encoding = ColourEncoding::Log1p;

    void validate(const std::string& where = "LightingSettings") const;
    nlohmann::json to_json() const;  // {"token_height": 100, "token_width": 150,
                                     //  "colour_encoding": "log1p" | "linear"}
    static LightingSettings from_json(const nlohmann::json& j,
                                      const std::string& where = "LightingSettings");
    bool operator==(const LightingSettings&) const = default;
};

struct PreparedLighting {
    LightSet lights;
    double energy = 0.0;      // E (luminance), 0 for a black map
    float inv_energy = 0.0f;  // 1 / E, or 0 when E = 0
    // Row-major [count, kTokenWidth] token arrays and their pooling weights Omega / 4 pi.
    std::vector<float> env_tokens;
    std::vector<float> env_weights;
    std::vector<float> light_tokens;
    std::vector<float> light_weights;

    // The environment's order-2 SH projection (of the token map) over E, [i * 3 + channel]:
    // what a transfer field (ModelTerms::transfer_field) maps to the field SH.
    std::array<float, 27> env_sh{};
    // The same for the residual SH (LightSet::residual: the cells not kept as explicit lights).
    std::array<float, 27> residual_sh{};
    // The environment prefiltered by the GGX lobe (ModelTerms::env_specular), or empty.
    SpecularMap specular;

    int env_token_count() const { return int(env_weights.size()); }
    int light_token_count() const { return int(light_weights.size()); }
    // E as the multiplier of the field's SH output.
    float field_scale() const { return float(energy); }
};

// Builds the LightSet (build_skydome) and the tokens, and with `specular_map` the prefiltered
// environment (a model with terms.env_specular; ~0.3-0.9 s for a 1024-wide map, so only then).
// Throws lsf::Error for invalid settings.
PreparedLighting prepare_lighting(const EnvMap& env, const SkyDomeSettings& skydome = {},
                                  const LightingSettings& settings = {}, bool specular_map = false);

}  // namespace lsf
