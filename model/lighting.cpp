#include "model/lighting.h"

#include "core/json.h"

#include "core/sh.h"

#include "core/error.h"
#include "core/math.h"

#include <nlohmann/json.hpp>

#include <cmath>

namespace lsf {

void LightingSettings::validate(const std::string& where) const {
    require_field(token_height >= 1 && token_height <= 4096, where, "token_height", "1 .. 4096",
                  token_height);
    require_field(token_width >= 1 && token_width <= 8192, where, "token_width", "1 .. 8192",
                  token_width);
}

nlohmann::json LightingSettings::to_json() const {
    return {{"token_height", token_height},
            {"token_width", token_width},
            {"colour_encoding", colour_encoding == ColourEncoding::Log1p ? "log1p" : "linear"}};
}

LightingSettings LightingSettings::from_json(const nlohmann::json& j, const std::string& where) {
    JsonObject r(j, where, "a JSON object of lighting settings");
    LightingSettings s;
    r.integer("token_height", s.token_height);
    r.integer("token_width", s.token_width);
    r.choice("colour_encoding", s.colour_encoding,
             {{"log1p", ColourEncoding::Log1p}, {"linear", ColourEncoding::Linear}});
    r.finish();
    s.validate(where);
    return s;
}

namespace {

// One token row: direction, encoded colour c = 4 pi L / E, solid-angle input.
void write_token(float* row, const Vec3f& dir, const Vec3d& L, double inv_energy,
                 ColourEncoding enc, double omega_input) {
    row[0] = dir[0];
    row[1] = dir[1];
    row[2] = dir[2];
    for (int c = 0; c < 3; ++c) {
        const double v = 4.0 * kPi * L[c] * inv_energy;
        row[3 + c] = float(enc == ColourEncoding::Log1p ? std::log1p(v) : v);
    }
    row[6] = float(omega_input);
}

}  // namespace

PreparedLighting prepare_lighting(const EnvMap& env, const SkyDomeSettings& skydome,
                                  const LightingSettings& settings, bool specular_map) {
    skydome.validate("prepare_lighting:skydome");
    settings.validate("prepare_lighting:lighting");
    PreparedLighting P;
    P.lights = build_skydome(env, skydome);
    P.energy = luminance(env.energy());
    if (!(P.energy > 0.0) || !std::isfinite(P.energy)) P.energy = 0.0;
    // In double so that k x HDRI gives the same normalised colours up to one float rounding.
    const double inv_E = P.energy > 0.0 ? 1.0 / P.energy : 0.0;
    P.inv_energy = float(inv_E);

    if (!env.empty()) {
        const EnvMap small = env.downsample(settings.token_height, settings.token_width);
        const int H = small.height(), W = small.width();
        const double count = double(H) * W;
        P.env_tokens.resize(size_t(count) * kTokenWidth);
        P.env_weights.resize(size_t(count));
        for (int j = 0; j < H; ++j) {
            const double omega = small.pixel_solid_angle(j);
            for (int i = 0; i < W; ++i) {
                const size_t t = size_t(j) * W + i;
                write_token(P.env_tokens.data() + t * kTokenWidth, small.pixel_direction(i, j),
                            small.pixel(i, j).cast<double>(), inv_E, settings.colour_encoding,
                            omega * count / (4.0 * kPi));
                P.env_weights[t] = float(omega / (4.0 * kPi));
            }
        }
        if (specular_map) P.specular = SpecularMap::build(env);
        const SH9d sh = sh_project_double(small);
        for (int i = 0; i < 9; ++i)
            for (int c = 0; c < 3; ++c)
                P.env_sh[size_t(i * 3 + c)] = float(sh[size_t(i)][c] * inv_E);
    }

    for (int i = 0; i < 9; ++i)
        for (int c = 0; c < 3; ++c)
            P.residual_sh[size_t(i * 3 + c)] =
                float(double(P.lights.residual[size_t(i)][c]) * inv_E);

    const size_t K = P.lights.size();
    P.light_tokens.resize(K * kTokenWidth);
    P.light_weights.resize(K);
    const double N = double(P.lights.settings.candidates);
    for (size_t k = 0; k < K; ++k) {
        const double omega = std::max(double(P.lights.solid_angle[k]), 1e-30);
        const Vec3d L = P.lights.L_Omega[k].cast<double>() / omega;
        write_token(P.light_tokens.data() + k * kTokenWidth, P.lights.directions[k], L, inv_E,
                    settings.colour_encoding, omega * N / (4.0 * kPi));
        P.light_weights[k] = float(omega / (4.0 * kPi));
    }
    return P;
}

}  // namespace lsf
