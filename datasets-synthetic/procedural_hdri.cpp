#include "datasets-synthetic/procedural_hdri.h"

#include "core/error.h"
#include "core/parallel.h"
#include "datasets-synthetic/noise.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace lsf::data {
namespace {

using nlohmann::json;

constexpr float kSunDiameterDeg = 0.53f;
// Sub-samples across the sun's diameter when a pixel touches it: the disk's area is then
// estimated to ~0.3% even when it is smaller than one pixel.
constexpr int kSunSamplesAcross = 32;
constexpr int kMaxSunSubsamples = 1024;  // per pixel axis: >= 12 across the disk at any size

float smooth01(float e0, float e1, float x) {
    const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
    return t * t * (3.0f - 2.0f * t);
}

Vec3f with_luminance_one(const Vec3f& c) {
    const float y = luminance(c);
    return y > 0.0f ? Vec3f(c / y) : Vec3f::Ones();
}

json to_json(const Vec3f& v) { return json::array({v.x(), v.y(), v.z()}); }

// Direction from elevation above the horizon and azimuth about +Y from -Z towards +X.
Vec3f direction_from_angles(float elevation_deg, float azimuth_deg) {
    const float e = elevation_deg * kDegToRad, a = azimuth_deg * kDegToRad;
    return {std::cos(e) * std::sin(a), std::sin(e), -std::cos(e) * std::cos(a)};
}

Vec3f hsv_to_rgb(float h, float s, float v) {
    const float hh = (h - std::floor(h)) * 6.0f;
    const int sector = int(hh) % 6;
    const float f = hh - std::floor(hh);
    const float p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
    switch (sector) {
        case 0: return {v, t, p};
        case 1: return {q, v, p};
        case 2: return {p, v, t};
        case 3: return {p, q, v};
        case 4: return {t, p, v};
        default: return {v, p, q};
    }
}

// Pixel-centre direction of (i, j).
Vec3f pixel_direction(int i, int j, int width, int height) {
    return equirect_to_direction((float(i) + 0.5f) / float(width),
                                 (float(j) + 0.5f) / float(height));
}

// ---- sky ----

struct SkyModel {
    float turbidity;
    float A, B, C, D, E;  // Perez coefficients for luminance [2]
    Vec3f sun_dir;
    float sun_theta;    // zenith angle used by the sky (clamped to the horizon)
    float zenith_norm;  // 1 / F(0, theta_s): zenith luminance 1
    Vec3f zenith_color, horizon_color, glow_color;

    explicit SkyModel(float T, const Vec3f& sun) : turbidity(T), sun_dir(sun) {
        A = 0.1787f * T - 1.4630f;
        B = -0.3554f * T + 0.4275f;
        C = -0.0227f * T + 5.3251f;
        D = 0.1206f * T - 2.5771f;
        E = -0.0670f * T + 0.3703f;
        sun_theta = std::acos(std::clamp(sun.y(), 0.0f, 1.0f));
        zenith_norm = 1.0f / perez(1.0f, sun_theta);
        // Hazier skies are whiter.
        const float haze = std::clamp((T - 2.0f) / 8.0f, 0.0f, 1.0f);
        zenith_color =
            with_luminance_one(Vec3f(0.30f, 0.52f, 1.0f) * (1 - haze) + Vec3f::Ones() * haze);
        horizon_color = with_luminance_one(Vec3f(0.82f, 0.90f, 1.0f));
        glow_color = with_luminance_one(Vec3f(1.0f, 0.92f, 0.78f));
    }

    float perez(float cos_theta, float gamma) const {
        const float ct = std::max(cos_theta, 1e-3f);
        const float cg = std::cos(gamma);
        return (1.0f + A * std::exp(B / ct)) * (1.0f + C * std::exp(D * gamma) + E * cg * cg);
    }

    // Sky radiance towards d (d.y is clamped to the horizon).
    Vec3f radiance(const Vec3f& d) const {
        const float cos_theta = std::max(d.y(), 0.0f);
        const float gamma = std::acos(std::clamp(d.dot(sun_dir), -1.0f, 1.0f));
        const float Y = perez(cos_theta, gamma) * zenith_norm;
        const float to_horizon = std::pow(1.0f - cos_theta, 2.5f);
        Vec3f c = zenith_color + (horizon_color - zenith_color) * to_horizon;
        c = c + (glow_color - c) * (0.5f * std::exp(-gamma / 0.15f));
        return Y * with_luminance_one(c);
    }
};

// Mean luminance and irradiance (on an upward plane) of the sky over the upper hemisphere,
// midpoint rule in (cos theta, phi), which is uniform in solid angle.
void integrate_sky(const SkyModel& sky, float& mean_luminance, Vec3f& irradiance) {
    constexpr int kMu = 256, kPhi = 512;
    double lum = 0.0;
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    for (int a = 0; a < kMu; ++a) {
        const float mu = (float(a) + 0.5f) / float(kMu);
        const float st = std::sqrt(1.0f - mu * mu);
        for (int b = 0; b < kPhi; ++b) {
            const float phi = float(kTwoPi) * (float(b) + 0.5f) / float(kPhi);
            const Vec3f L = sky.radiance(Vec3f(st * std::sin(phi), mu, -st * std::cos(phi)));
            lum += luminance(L);
            e += (L * mu).cast<double>();
        }
    }
    const double n = double(kMu) * kPhi;
    mean_luminance = float(lum / n);
    irradiance = (e * (kTwoPi / n)).cast<float>();  // dw = dmu dphi, total 2 pi
}

ProceduralHdri make_sky(const HdriOptions& o, int width, int height) {
    Rng rng(derive_seed(o.seed, "hdri.sky"));
    const float turbidity = rng.uniform(2.0f, 6.0f);
    const float seeded_elevation = rng.uniform(2.0f, 85.0f);  // dawn to noon
    const float seeded_azimuth = rng.uniform(0.0f, 360.0f);
    const float seeded_factor = rng.log_uniform(1e3f, 1e5f);
    const Vec3f ground_albedo = Vec3f(0.18f, 0.16f, 0.12f) * rng.uniform(0.5f, 1.6f);

    const float elevation = o.sun_elevation_deg.value_or(seeded_elevation);
    const float azimuth = o.sun_azimuth_deg.value_or(seeded_azimuth);
    const float factor = o.sun_factor.value_or(seeded_factor);
    const Vec3f sun_dir = direction_from_angles(elevation, azimuth);
    const SkyModel sky(turbidity, sun_dir);

    SunInfo sun;
    sun.direction = sun_dir;
    sun.angular_diameter_deg = kSunDiameterDeg;
    const float radius = 0.5f * kSunDiameterDeg * kDegToRad;
    sun.solid_angle = float(kTwoPi * (1.0 - std::cos(double(radius))));
    Vec3f sky_irradiance;
    integrate_sky(sky, sun.sky_mean_luminance, sky_irradiance);
    // Redder towards the horizon (longer air mass).
    const float sun_kelvin = 3500.0f + 2300.0f * smooth01(0.0f, 40.0f, elevation);
    sun.radiance = factor * sun.sky_mean_luminance * color_temperature_rgb(sun_kelvin);
    sun.factor = factor;
    const bool sun_visible = elevation > -0.5f * kSunDiameterDeg;

    // Ground: Lambertian under sky + sun.
    const Vec3f ground_irradiance = sky_irradiance + sun.energy() * std::max(sun_dir.y(), 0.0f);
    const Vec3f ground = ground_albedo.cwiseProduct(ground_irradiance) * float(kInvPi);

    ProceduralHdri out;
    out.image = Image::rgb(width, height);
    const float dtheta = float(kPi) / float(height), dphi = float(kTwoPi) / float(width);
    const float pixel_radius = 0.5f * std::sqrt(dtheta * dtheta + dphi * dphi);
    const float cos_reach = std::cos(std::min(radius + pixel_radius, float(kPi)));
    const float cos_radius = std::cos(radius);
    const int sub =
        std::clamp(int(std::ceil(kSunSamplesAcross * std::max(dtheta, dphi) / (2.0f * radius))), 4,
                   kMaxSunSubsamples);
    const float horizon_band = 0.5f * kDegToRad;
    parallel_for(0, height, 4, [&](int64_t j) {
        for (int i = 0; i < width; ++i) {
            const Vec3f d = pixel_direction(i, int(j), width, height);
            const float elev = std::asin(std::clamp(d.y(), -1.0f, 1.0f));
            const float w = smooth01(-horizon_band, horizon_band, elev);
            Vec3f L = ground * (1.0f - w) + sky.radiance(d) * w;
            if (sun_visible && factor > 0.0f && d.dot(sun_dir) > cos_reach) {
                // Fraction of the pixel's solid angle inside the disk, by stratified
                // sub-samples weighted by sin(theta) (the solid-angle density in (u, v)).
                double inside = 0.0, total = 0.0;
                for (int b = 0; b < sub; ++b) {
                    const float v = (float(j) + (float(b) + 0.5f) / float(sub)) / float(height);
                    const float st = std::sin(float(kPi) * v);
                    for (int a = 0; a < sub; ++a) {
                        const float u = (float(i) + (float(a) + 0.5f) / float(sub)) / float(width);
                        const Vec3f ds = equirect_to_direction(u, v);
                        total += st;
                        if (ds.dot(sun_dir) >= cos_radius) inside += st;
                    }
                }
                if (total > 0.0) L += sun.radiance * float(inside / total);
            }
            out.image.set_rgb(i, int(j), L);
        }
    });
    if (sun_visible) out.sun = sun;
    out.description = {{"turbidity", turbidity},
                       {"ground_albedo", to_json(ground_albedo)},
                       {"sun",
                        {{"elevation_deg", elevation},
                         {"azimuth_deg", azimuth},
                         {"direction", to_json(sun_dir)},
                         {"angular_diameter_deg", kSunDiameterDeg},
                         {"factor", factor},
                         {"visible", sun_visible},
                         {"sky_mean_luminance", sun.sky_mean_luminance},
                         {"radiance", to_json(sun.radiance)},
                         {"solid_angle_sr", sun.solid_angle},
                         {"energy", to_json(sun.energy())}}}};
    return out;
}

// ---- studio ----

struct Softbox {
    Vec3f centre, right, up;
    float tan_half_w, tan_half_h;
    Vec3f radiance;  // at the centre line, before the hot spot
    float width_deg, height_deg, elevation_deg, azimuth_deg, kelvin, luminance;

    Vec3f eval(const Vec3f& d) const {
        const float c = d.dot(centre);
        if (c <= 0.0f) return Vec3f::Zero();
        const float x = d.dot(right) / c / tan_half_w, y = d.dot(up) / c / tan_half_h;
        const float edge = std::max(std::abs(x), std::abs(y));
        if (edge >= 1.0f) return Vec3f::Zero();
        // Soft 3% border and a diffuser hot spot.
        const float soft = smooth01(1.0f, 0.97f, edge);
        const float hot = 1.0f + 0.25f * (1.0f - x * x) * (1.0f - y * y);
        return radiance * (soft * hot);
    }
};

Softbox make_softbox(float width_deg, float height_deg, float elevation_deg, float azimuth_deg,
                     float kelvin, float luminance) {
    Softbox b;
    b.width_deg = width_deg;
    b.height_deg = height_deg;
    b.elevation_deg = elevation_deg;
    b.azimuth_deg = azimuth_deg;
    b.kelvin = kelvin;
    b.luminance = luminance;
    b.centre = direction_from_angles(b.elevation_deg, b.azimuth_deg);
    b.up = (Vec3f::UnitY() - b.centre * b.centre.y()).normalized();
    b.right = b.up.cross(b.centre);
    b.tan_half_w = std::tan(0.5f * b.width_deg * kDegToRad);
    b.tan_half_h = std::tan(0.5f * b.height_deg * kDegToRad);
    b.radiance = b.luminance * color_temperature_rgb(b.kelvin);
    return b;
}

// A room: walls of `background` x tint (a little brighter above), the boxes (softboxes,
// windows, lamps) 3x3 supersampled, and a Lambertian floor of `floor_albedo` lit by the room's
// upper hemisphere (summed over the map's own pixels).
ProceduralHdri room_environment(float background, const Vec3f& tint,
                                const std::vector<Softbox>& boxes, const Vec3f& floor_albedo,
                                int width, int height, const char* boxes_name) {
    Image room = Image::rgb(width, height);
    constexpr int kSub = 3;
    parallel_for(0, height, 4, [&](int64_t j) {
        for (int i = 0; i < width; ++i) {
            Vec3f L = Vec3f::Zero();
            for (int b = 0; b < kSub; ++b)
                for (int a = 0; a < kSub; ++a) {
                    const Vec3f d = equirect_to_direction((float(i) + (a + 0.5f) / kSub) / width,
                                                          (float(j) + (b + 0.5f) / kSub) / height);
                    Vec3f Ls = background * tint * (0.7f + 0.3f * std::max(d.y(), 0.0f));
                    for (const Softbox& box : boxes) Ls += box.eval(d);
                    L += Ls;
                }
            room.set_rgb(i, int(j), L / float(kSub * kSub));
        }
    });
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    for (int j = 0; j < height; ++j) {
        const Vec3f d0 = pixel_direction(0, j, width, height);
        if (d0.y() <= 0.0f) continue;
        const double w = double(equirect_pixel_solid_angle(j, width, height)) * d0.y();
        for (int i = 0; i < width; ++i) e += (room.rgb_at(i, j) * float(w)).cast<double>();
    }
    const Vec3f floor = floor_albedo.cwiseProduct(e.cast<float>()) * float(kInvPi);
    ProceduralHdri out;
    out.image = Image::rgb(width, height);
    const float band = 1.0f * kDegToRad;
    for (int j = 0; j < height; ++j) {
        const Vec3f d0 = pixel_direction(0, j, width, height);
        const float w = smooth01(-band, band, std::asin(std::clamp(d0.y(), -1.0f, 1.0f)));
        for (int i = 0; i < width; ++i) {
            // Lamps below the horizon (a table lamp) stay visible over the floor.
            Vec3f below = floor;
            if (w < 1.0f)
                for (const Softbox& box : boxes)
                    if (box.elevation_deg < 0.0f)
                        below += box.eval(pixel_direction(i, j, width, height));
            out.image.set_rgb(i, j, below * (1.0f - w) + room.rgb_at(i, j) * w);
        }
    }
    json list = json::array();
    for (const Softbox& b : boxes)
        list.push_back({{"elevation_deg", b.elevation_deg},
                        {"azimuth_deg", b.azimuth_deg},
                        {"width_deg", b.width_deg},
                        {"height_deg", b.height_deg},
                        {"kelvin", b.kelvin},
                        {"luminance", b.luminance}});
    out.description = {
        {"background", background}, {"floor_albedo", to_json(floor_albedo)}, {boxes_name, list}};
    return out;
}

ProceduralHdri make_studio(const HdriOptions& o, int width, int height) {
    Rng rng(derive_seed(o.seed, "hdri.studio"));
    const Vec3f tint =
        with_luminance_one(Vec3f(rng.uniform(0.9f, 1.1f), 1.0f, rng.uniform(0.9f, 1.1f)));
    const float background = rng.uniform(0.01f, 0.03f);
    const Vec3f floor_albedo =
        Vec3f::Constant(rng.uniform(0.1f, 0.4f))
            .cwiseProduct(Vec3f(rng.uniform(0.9f, 1.1f), 1.0f, rng.uniform(0.9f, 1.1f)));
    const int n = rng.uniform_int(2, 4);
    std::vector<Softbox> boxes;
    const float key_azimuth = rng.uniform(0.0f, 360.0f);
    for (int k = 0; k < n; ++k) {
        const float w = rng.uniform(20.0f, 50.0f), h = rng.uniform(15.0f, 40.0f);
        // Above the horizon with the whole box: elevation >= half height + 5 degrees.
        const float elevation = rng.uniform(0.5f * h + 5.0f, 60.0f);
        const float azimuth = k == 0 ? key_azimuth : key_azimuth + rng.uniform(60.0f, 300.0f);
        const float kelvin = rng.uniform(2800.0f, 7500.0f);
        const float luminance =
            k == 0 ? rng.log_uniform(5.0f, 40.0f) : rng.log_uniform(2.0f, 20.0f);
        boxes.push_back(make_softbox(w, h, elevation, azimuth, kelvin, luminance));
    }
    return room_environment(background, tint, boxes, floor_albedo, width, height, "softboxes");
}

// ---- interior ----

// A room lit by 1-3 windows (daylight: 5000-9000 K, bright against the walls, near the
// horizon) and 1-4 warm lamps (2400-3300 K, small and very bright, some below the horizon);
// a third of the rooms are at night: the windows dark blue, the lamps the only light.
ProceduralHdri make_interior(const HdriOptions& o, int width, int height) {
    Rng rng(derive_seed(o.seed, "hdri.interior"));
    const bool night = rng.uniform() < 0.34f;
    const Vec3f tint =
        with_luminance_one(Vec3f(rng.uniform(1.0f, 1.25f), 1.0f, rng.uniform(0.75f, 1.0f)));
    const float background = night ? rng.uniform(0.003f, 0.01f) : rng.uniform(0.02f, 0.08f);
    const Vec3f floor_albedo =
        Vec3f::Constant(rng.uniform(0.1f, 0.5f))
            .cwiseProduct(Vec3f(rng.uniform(1.0f, 1.2f), 1.0f, rng.uniform(0.7f, 1.0f)));
    std::vector<Softbox> boxes;
    const int windows = rng.uniform_int(1, 3);
    const float wall = rng.uniform(0.0f, 360.0f);
    for (int k = 0; k < windows; ++k) {
        const float w = rng.uniform(15.0f, 45.0f), h = rng.uniform(20.0f, 50.0f);
        const float elevation = rng.uniform(0.5f * h + 2.0f, 0.5f * h + 20.0f);
        const float azimuth = wall + float(k) * rng.uniform(25.0f, 60.0f);
        const float kelvin = night ? rng.uniform(9000.0f, 15000.0f) : rng.uniform(5000.0f, 9000.0f);
        const float luminance =
            night ? rng.log_uniform(0.002f, 0.02f) : rng.log_uniform(5.0f, 60.0f);
        boxes.push_back(make_softbox(w, h, elevation, azimuth, kelvin, luminance));
    }
    const int lamps = rng.uniform_int(1, 4);
    for (int k = 0; k < lamps; ++k) {
        const float size = rng.uniform(3.0f, 10.0f);
        const float elevation = rng.uniform(-25.0f, 70.0f);
        const float kelvin = rng.uniform(2400.0f, 3300.0f);
        const float luminance = rng.log_uniform(20.0f, 400.0f) * (night ? 0.5f : 1.0f);
        boxes.push_back(
            make_softbox(size, size, elevation, rng.uniform(0.0f, 360.0f), kelvin, luminance));
    }
    ProceduralHdri out =
        room_environment(background, tint, boxes, floor_albedo, width, height, "lights");
    out.description["night"] = night;
    return out;
}

// ---- overcast ----

// The CIE standard overcast sky, L(theta) = L_z (1 + 2 cos theta) / 3 (Moon and Spencer
// 1942): no sun, the zenith three times the horizon, a seeded grey-blue tint, over a ground of
// seeded albedo lit by it (E = 7 pi L_z / 9 on a horizontal plane).
ProceduralHdri make_overcast(const HdriOptions& o, int width, int height) {
    Rng rng(derive_seed(o.seed, "hdri.overcast"));
    const float zenith = rng.log_uniform(0.3f, 3.0f);
    const Vec3f tint =
        with_luminance_one(Vec3f(rng.uniform(0.92f, 1.0f), 1.0f, rng.uniform(1.0f, 1.15f)));
    const float ground_albedo = rng.uniform(0.08f, 0.3f);
    const Vec3f ground = tint * (ground_albedo * 7.0f * zenith / 9.0f);
    ProceduralHdri out;
    out.image = Image::rgb(width, height);
    const float band = 1.0f * kDegToRad;
    for (int j = 0; j < height; ++j) {
        const Vec3f d = pixel_direction(0, j, width, height);
        const float w = smooth01(-band, band, std::asin(std::clamp(d.y(), -1.0f, 1.0f)));
        const Vec3f sky = tint * (zenith * (1.0f + 2.0f * std::max(d.y(), 0.0f)) / 3.0f);
        for (int i = 0; i < width; ++i) out.image.set_rgb(i, j, ground * (1.0f - w) + sky * w);
    }
    out.description = {
        {"zenith_luminance", zenith}, {"tint", to_json(tint)}, {"ground_albedo", ground_albedo}};
    return out;
}

// ---- random lobes ----

ProceduralHdri make_random(const HdriOptions& o, int width, int height) {
    Rng rng(derive_seed(o.seed, "hdri.random"));
    const float level = rng.uniform(0.02f, 0.08f);
    const Vec3f top = with_luminance_one(hsv_to_rgb(rng.uniform(), rng.uniform(0.1f, 0.5f), 1.0f));
    const Vec3f bottom =
        with_luminance_one(hsv_to_rgb(rng.uniform(), rng.uniform(0.1f, 0.5f), 1.0f));
    struct Lobe {
        Vec3f mu, radiance;
        float kappa;
    };
    const int n = rng.uniform_int(3, 8);
    std::vector<Lobe> lobes(n);
    float kappa_max = 0.0f;
    json list = json::array();
    for (Lobe& l : lobes) {
        l.mu = rng.unit_vector();
        l.kappa = rng.log_uniform(4.0f, 400.0f);
        const Vec3f c =
            with_luminance_one(hsv_to_rgb(rng.uniform(), rng.uniform(0.3f, 1.0f), 1.0f));
        l.radiance = c * rng.log_uniform(0.5f, 50.0f);
        kappa_max = std::max(kappa_max, l.kappa);
        list.push_back({{"mu", to_json(l.mu)}, {"kappa", l.kappa}, {"peak", to_json(l.radiance)}});
    }
    // Supersample when a pixel is wider than a third of the sharpest lobe (~1/sqrt(kappa)).
    const float pixel = float(kPi) / float(height);
    const int sub = std::clamp(int(std::ceil(3.0f * pixel * std::sqrt(kappa_max))), 1, 8);
    ProceduralHdri out;
    out.image = Image::rgb(width, height);
    parallel_for(0, height, 4, [&](int64_t j) {
        for (int i = 0; i < width; ++i) {
            Vec3f L = Vec3f::Zero();
            for (int b = 0; b < sub; ++b)
                for (int a = 0; a < sub; ++a) {
                    const Vec3f d = equirect_to_direction((float(i) + (a + 0.5f) / sub) / width,
                                                          (float(j) + (b + 0.5f) / sub) / height);
                    const float t = 0.5f + 0.5f * d.y();
                    Vec3f Ls = level * (bottom * (1.0f - t) + top * t);
                    for (const Lobe& l : lobes)
                        Ls += l.radiance * std::exp(l.kappa * (d.dot(l.mu) - 1.0f));
                    L += Ls;
                }
            out.image.set_rgb(i, int(j), L / float(sub * sub));
        }
    });
    out.description = {{"base_level", level}, {"lobes", list}};
    return out;
}

}  // namespace

HdriKind parse_hdri_kind(const std::string& name, const std::string& where) {
    if (name == "sky") return HdriKind::Sky;
    if (name == "studio") return HdriKind::Studio;
    if (name == "random") return HdriKind::Random;
    if (name == "interior") return HdriKind::Interior;
    if (name == "overcast") return HdriKind::Overcast;
    fail(where, "unknown HDRI kind '{}' (expected sky, studio, random, interior or overcast)",
         name);
}

const char* hdri_kind_name(HdriKind kind) {
    switch (kind) {
        case HdriKind::Sky: return "sky";
        case HdriKind::Studio: return "studio";
        case HdriKind::Interior: return "interior";
        case HdriKind::Overcast: return "overcast";
        default: return "random";
    }
}

Vec3f color_temperature_rgb(float kelvin) {
    const float T = std::clamp(kelvin, 1667.0f, 25000.0f);
    const float T2 = T * T, T3 = T2 * T;
    // CIE 1931 xy of the Planckian locus, cubic splines of Kang et al. [3].
    const float x = T <= 4000.0f
                        ? -0.2661239e9f / T3 - 0.2343589e6f / T2 + 0.8776956e3f / T + 0.179910f
                        : -3.0258469e9f / T3 + 2.1070379e6f / T2 + 0.2226347e3f / T + 0.240390f;
    const float x2 = x * x, x3 = x2 * x;
    const float y =
        T <= 2222.0f   ? -1.1063814f * x3 - 1.34811020f * x2 + 2.18555832f * x - 0.20219683f
        : T <= 4000.0f ? -0.9549476f * x3 - 1.37418593f * x2 + 2.09137015f * x - 0.16748867f
                       : 3.0817580f * x3 - 5.87338670f * x2 + 3.75112997f * x - 0.37001483f;
    // xyY (Y = 1) -> XYZ -> linear Rec.709.
    const float X = x / y, Z = (1.0f - x - y) / y;
    const Vec3f rgb(3.2406f * X - 1.5372f - 0.4986f * Z, -0.9689f * X + 1.8758f + 0.0415f * Z,
                    0.0557f * X - 0.2040f + 1.0570f * Z);
    return with_luminance_one(rgb.cwiseMax(0.0f));
}

ProceduralHdri make_procedural_hdri(const HdriOptions& o) {
    const std::string where =
        fmt::format("procedural {} HDRI (seed {})", hdri_kind_name(o.kind), o.seed);
    if (o.width < 8 || o.width > 16384 || o.width % 2 != 0)
        fail(where, "width {} invalid (expected an even number in 8..16384; height = width / 2)",
             o.width);
    if (o.sun_factor && !(std::isfinite(*o.sun_factor) && *o.sun_factor >= 0.0f))
        fail(where, "sun factor {} invalid (expected a finite number >= 0)", *o.sun_factor);
    if (o.sun_elevation_deg && !(*o.sun_elevation_deg >= -90.0f && *o.sun_elevation_deg <= 90.0f))
        fail(where, "sun elevation {} invalid (expected -90..90 degrees)", *o.sun_elevation_deg);
    if (o.sun_azimuth_deg && !std::isfinite(*o.sun_azimuth_deg))
        fail(where, "sun azimuth {} invalid (expected a finite angle in degrees)",
             *o.sun_azimuth_deg);
    const int width = o.width, height = o.width / 2;
    ProceduralHdri out = o.kind == HdriKind::Sky        ? make_sky(o, width, height)
                         : o.kind == HdriKind::Studio   ? make_studio(o, width, height)
                         : o.kind == HdriKind::Interior ? make_interior(o, width, height)
                         : o.kind == HdriKind::Overcast ? make_overcast(o, width, height)
                                                        : make_random(o, width, height);
    json d = {
        {"kind", hdri_kind_name(o.kind)}, {"seed", o.seed}, {"width", width}, {"height", height}};
    d.update(out.description);
    out.description = d;
    return out;
}

}  // namespace lsf::data
